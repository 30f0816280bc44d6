"""The ``headsway`` command's tools: single-trial work from a shell.

``headsway check``   reads raw trial files as the workflow would and says what it found
``headsway angles``  writes a raw trial's angles table, as the workflow makes it
``headsway prts``    writes a PRTS stimulus profile (``time_s,angle_deg`` CSV)
``headsway frf``     computes the band-averaged FRF of a response against a stimulus
``headsway fit``     fits a model variant to one trial's angles table

Run ``headsway COMMAND --help`` for the options.  Errors print one line naming the
problem and exit with status 2.  (``headsway stage`` runs a workflow stage:
:mod:`headsway.adapters.runner`; :mod:`headsway.adapters.cli` dispatches.)
"""

from __future__ import annotations

import argparse
import gzip
import math
import os
import sys
import zlib
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from .. import __version__
from ..experiment.frf import frf
from ..experiment.stimulus import MAX_CYCLES, lab_stimulus, peterka242_stimulus
from ..formats.angles_table import read_angles_table
from ..formats.eurobench import write_pi_vector
from ..formats.files import check_input_file, check_output_path
from ..formats.fits import write_fit_json
from ..formats.frf_table import write_response_frf
from ..formats.two_column import read_two_column_csv, write_two_column_csv
from ..model.analysis import fit_record
from ..model.fit_settings import MAX_STARTS
from ..model.variants import nesting_chain
from .config import load_yaml, settings
from .raw_tools import check_trial, trial_angles_file

__all__ = ["main"]


def _stimulus(states: int, pp_deg: float, cycles: int | None):
    if not 0 < pp_deg <= MAX_PP_DEG:
        raise ValueError(f"--pp-deg must be in (0, {MAX_PP_DEG:g}] deg, got {pp_deg:g}")
    if states == 80:
        st = lab_stimulus(pp_deg)
    elif states == 242:
        st = peterka242_stimulus(pp_deg)
    else:
        raise ValueError(f"--states must be 80 (the lab's) or 242 (Peterka's), got {states}")
    if cycles is not None:
        if not 1 <= cycles <= MAX_CYCLES:
            raise ValueError(f"--cycles must be 1-{MAX_CYCLES}, got {cycles}")
        st = replace(st, n_cycles=cycles)
    return st


def _cmd_prts(a: argparse.Namespace) -> None:

    st = _stimulus(a.states, a.pp_deg, a.cycles)
    if a.profile == "lab":
        y = st.commanded_profile()
        t0 = st.commanded_onset_s
        dur = y.size / st.command_fs_hz
    else:  # plain: the cycles only, from 0 back to 0
        y = st.profile()
        t0 = 0.0
        dur = (y.size - 1) / st.command_fs_hz + 1.0 / st.command_fs_hz
    fs = st.command_fs_hz if a.fs is None else a.fs
    _check_fs(fs)
    if fs != st.command_fs_hz:
        n = round(dur * fs)
        t = np.arange(n) / fs
        y = st.as_function(t0)(t)
    t = np.arange(y.size) / fs
    write_two_column_csv(a.output, t, y)


#: Sampling rates a profile or signal may have (Hz): at least two samples a PRTS state.
FS_RANGE_HZ = (10.0, 100_000.0)
#: Peak-to-peak tilt a platform can make (deg).
MAX_PP_DEG = 90.0
#: Largest segment angle an upright stance can show (deg).
MAX_ANGLE_DEG = 90.0


def _check_fs(fs: float) -> None:
    lo, hi = FS_RANGE_HZ
    if not lo <= fs <= hi:
        raise ValueError(f"--fs must be between {lo:g} and {hi:g} Hz, got {fs:g}")


def _read_signal(path: str, fs: float | None) -> tuple[np.ndarray, float]:

    try:
        t, v = read_two_column_csv(path)
    except _read_errors() as exc:
        raise ValueError(
            f"{path}: damaged or not a CSV ({type(exc).__name__}: {exc}){_raw_hint(path)}"
        ) from None
    except ValueError as exc:
        raise ValueError(f"{exc}{_raw_hint(path)}") from None
    if fs is not None:
        _check_fs(fs)
        return v, fs
    dt = np.diff(t)
    if dt.size == 0:
        raise ValueError(f"{path}: fewer than two samples")
    if np.any(dt <= 0) or np.ptp(dt) > 1e-6 * np.mean(dt):
        raise ValueError(f"{path}: time column is not uniform; give the rate with --fs")
    fs = 1.0 / float(np.mean(dt))
    try:
        _check_fs(fs)
    except ValueError as exc:
        raise ValueError(
            f"{path}: its time column gives a rate that is out of range: {exc}"
        ) from None
    return v, fs


def _raw_hint(path: str) -> str:
    """A hint where ``path`` is a raw trial (what ``headsway angles`` reads), else ""."""
    if path.lower().endswith(".c3d"):
        return f"; {path} is a raw trial (C3D): run 'headsway angles {path} -o ANGLES.tsv.gz' first"
    try:
        opener = gzip.open if path.endswith(".gz") else open
        with opener(path, "rt", encoding="utf-8", errors="replace") as f:
            head = [f.readline() for _ in range(60)]
    except (OSError, EOFError, zlib.error):
        return ""
    if any(ln.startswith("time_s") and "m1_x" in ln for ln in head):
        return (
            f"; {path} is a raw trial (markers and platform): run "
            f"'headsway angles {path} -o ANGLES.tsv.gz' first, then use the angles table"
        )
    return ""


def _cmd_check(a: argparse.Namespace) -> None:
    """Check every file; print each one's summary or its reason; refuse (exit 2) if any
    file fails, after all were checked."""
    cfg = settings(load_yaml(a.config) if a.config else {})
    failed = []
    for path in a.files:
        try:
            check_input_file(path)
            print("\n".join(check_trial(path, cfg, a.amplitude_deg).lines()), flush=True)
        except (ValueError, OSError) as exc:
            print(f"{path}: refused: {exc}", flush=True)
            failed.append(path)
        except _read_errors() as exc:
            print(f"{path}: refused: damaged or not a raw trial ({type(exc).__name__}: {exc})",
                  flush=True)  # fmt: skip
            failed.append(path)
    if failed:
        raise ValueError(f"{len(failed)} of {len(a.files)} file(s) refused: {', '.join(failed)}")


def _cmd_angles(a: argparse.Namespace) -> None:
    cfg = settings(load_yaml(a.config) if a.config else {})
    trial_angles_file(a.file, a.output, cfg, a.amplitude_deg)


def _cmd_frf(a: argparse.Namespace) -> None:

    x, fs_x = _read_signal(a.stimulus, a.fs)
    y, fs_y = _read_signal(a.response, a.fs)
    if abs(fs_x - fs_y) > 1e-6 * fs_x:
        raise ValueError(f"stimulus ({fs_x:g} Hz) and response ({fs_y:g} Hz) have different rates")
    st = _stimulus(a.states, 1.0, a.cycles)
    onset = a.onset_s
    if onset is not None:
        dur = x.size / fs_x
        if not (math.isfinite(onset) and 0 <= onset < dur):
            raise ValueError(
                f"--onset-s must be a finite time within the stimulus record (0 to {dur:g} s), "
                f"got {onset:g}"
            )
    if a.method == "onset" and onset is None:
        nz = np.flatnonzero(x != 0)
        if nz.size == 0:
            raise ValueError(f"{a.stimulus}: stimulus is zero everywhere; give --onset-s")
        onset = max(nz[0] - 1, 0) / fs_x
    r = frf(x, y, fs_x, st, method=a.method, onset_s=onset)
    if a.output:
        write_response_frf(a.output, r, bounds=a.bounds)
    if a.eurobench:
        write_pi_vector(a.eurobench, "FRF", r.H)


def _check_angles(path: str, tab) -> None:
    """Angles an upright stance can have, and a head that moves: a spike of 1e6 deg or a
    constant head would otherwise be fitted (and could even be called converged)."""
    t = tab.columns["time_s"]
    for name in ("legs_deg", "trunk_deg", "head_deg"):
        x = tab.columns[name]
        bad = np.flatnonzero(~(np.abs(x) <= MAX_ANGLE_DEG))
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"{path}: {name} is {x[i]:g} at {t[i]:.3f} s; an upright stance stays within "
                f"+-{MAX_ANGLE_DEG:g} deg"
            )
    if np.ptp(tab.columns["head_deg"]) == 0.0:
        raise ValueError(f"{path}: head_deg is constant: no head sway to fit")


def _cmd_fit(a: argparse.Namespace) -> None:
    """Fit one variant (and the variants it nests, first) with the settings of a config
    file, the workflow's by default: the same record as the workflow's ``fit`` rule."""
    cfg = settings(load_yaml(a.config) if a.config else {})
    variants = cfg.variants
    if a.variant not in variants:
        raise ValueError(f"unknown variant {a.variant!r}; available: {sorted(variants)}")
    fit = cfg.fit
    if a.seed is not None:
        if a.seed < 0:
            raise ValueError(f"--seed must be >= 0, got {a.seed}")
        fit = replace(fit, seed=a.seed)
    if a.starts is not None:
        if not 1 <= a.starts <= MAX_STARTS:
            raise ValueError(f"--starts must be 1-{MAX_STARTS}, got {a.starts}")
        fit = replace(fit, n_starts=a.starts)
    st = cfg.stimulus if a.states is None else _stimulus(a.states, 1.0, None)
    try:
        tab = read_angles_table(a.trial)
    except ValueError as exc:
        raise ValueError(f"{exc}{_raw_hint(a.trial)}") from None
    _check_angles(a.trial, tab)
    partners = [read_angles_table(p) for p in a.partner or ()]
    chain = nesting_chain(variants, a.variant)
    record = None
    for name in reversed(chain):
        try:
            record = fit_record(
                tab,
                name,
                variants,
                stimulus=st,
                frf=cfg.frf,
                settings=fit,
                anthro=cfg.anthropometrics,
                nested=record,
                partners=partners,
            )
        except ValueError as exc:  # the settings were checked: what is left is the table's
            raise ValueError(f"{a.trial}: {exc}") from None
    write_fit_json(a.output, record)


class _Parser(argparse.ArgumentParser):
    """argparse, but a wrong option is one line (and exit 2), like every other error."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="headsway", description="headsway: workflow stages and single-trial tools")
    p.add_argument("--version", action="version", version=f"headsway {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    # dispatched by headsway.adapters.cli before this parser; listed here for --help
    sub.add_parser("stage", help="run one workflow stage (see: headsway stage --help)")

    config_help = (
        "the workflow's config.yaml (or any with some of its sections): its raw_format, "
        "ingest and stimulus settings; without it, their defaults"
    )
    amp_help = "the trial's stimulus amplitude (deg); default: the file's amplitude_deg header key"
    q = sub.add_parser(
        "check",
        help="read raw trial files as the workflow would: markers, rate, duration, gaps, "
        "platform amplitude, body plausibility (exit 2 if any file is refused)",
    )
    q.add_argument("files", nargs="+", metavar="FILE", help="raw trial (TSV, TSV.gz or C3D)")
    q.add_argument("--config", default=None, help=config_help)
    q.add_argument("--amplitude-deg", type=float, default=None, help=amp_help)
    q.set_defaults(func=_cmd_check)

    q = sub.add_parser("angles", help="write a raw trial's angles table, as the workflow does")
    q.add_argument("file", metavar="FILE", help="raw trial (TSV, TSV.gz or C3D)")
    q.add_argument("--config", default=None, help=config_help)
    q.add_argument("--amplitude-deg", type=float, default=None, help=amp_help)
    q.add_argument("-o", "--output", required=True, help="the angles table (.tsv or .tsv.gz)")
    q.set_defaults(func=_cmd_angles)

    q = sub.add_parser("prts", help="write a PRTS stimulus profile as time_s,angle_deg CSV")
    q.add_argument(
        "--profile",
        choices=["lab", "plain"],
        default="lab",
        help="lab: the lab's commanded file (lead zeros, cycles, tail zeros); "
        "plain: the cycles only",
    )
    q.add_argument("--pp-deg", type=float, default=1.0, help="nominal peak-to-peak (deg)")
    q.add_argument("--states", type=int, default=80, help="80 (lab, 20 s) or 242 (60.5 s)")
    q.add_argument("--fs", type=float, default=None, help="sampling rate (default 100 Hz)")
    q.add_argument("--cycles", type=int, default=None, help="number of cycles")
    q.add_argument("-o", "--output", required=True, help="the profile (CSV)")
    q.set_defaults(func=_cmd_prts)

    q = sub.add_parser("frf", help="band-averaged FRF of a response against a stimulus")
    q.add_argument("--stimulus", required=True, help="CSV time,value of the stimulus")
    q.add_argument("--response", required=True, help="CSV time,value of the response")
    q.add_argument(
        "--fs", type=float, default=None, help="sampling rate; the time columns are then ignored"
    )
    q.add_argument(
        "--method",
        choices=["onset", "lab"],
        default="onset",
        help="onset: cycles cut from the stimulus onset (--onset-s); lab: the lab's fixed "
        "windows of its commanded profile and recording",
    )
    q.add_argument(
        "--onset-s",
        type=float,
        default=None,
        help="stimulus onset (onset method; default: the sample before the "
        "first non-zero stimulus sample)",
    )
    q.add_argument(
        "--states", type=int, default=80, help="PRTS states: 80 (lab, 20 s) or 242 (60.5 s)"
    )
    q.add_argument(
        "--cycles",
        type=int,
        default=None,
        help="stimulus cycles in the record (default: the stimulus' own)",
    )
    q.add_argument("--bounds", action="store_true", help="add the 95%% confidence bounds")
    q.add_argument("-o", "--output", help="the FRF table (TSV)")
    q.add_argument(
        "--eurobench",
        metavar="OUT.yaml",
        help="the FRF as a Eurobench performance indicator (the lab's pi_prts_frf.yaml layout)",
    )
    q.set_defaults(func=_cmd_frf)

    q = sub.add_parser("fit", help="fit a model variant to one trial's angles table")
    q.add_argument("--trial", required=True, help="angles table (TSV, optionally .gz)")
    q.add_argument("--variant", default="ii", help="i, ii, iii, ii_ht or one from --config")
    q.add_argument(
        "--config",
        default=None,
        help="the workflow's config.yaml (or any with some of its sections): its stimulus, "
        "frf, anthropometrics, fit and variants settings; without it, their defaults and "
        "the built-in variants",
    )
    q.add_argument(
        "--states",
        type=int,
        default=None,
        help="80 (the lab's) or 242 (Peterka's) instead of the config's stimulus",
    )
    q.add_argument("--seed", type=int, default=None, help="seed of the starts (default: config)")
    q.add_argument(
        "--starts", type=int, default=None, help="Nelder-Mead starts (default: config's fit)"
    )
    q.add_argument(
        "--partner",
        action="append",
        default=None,
        help="angles table of the same subject's trial at another amplitude (same vision): "
        "the fit predicts it, the workflow's cross-amplitude test (repeatable)",
    )
    q.add_argument("-o", "--output", required=True, help="the fit record (JSON)")
    q.set_defaults(func=_cmd_fit)
    return p


def _inputs(a: argparse.Namespace) -> list[str]:
    one = [getattr(a, k, None) for k in ("stimulus", "response", "trial", "file", "config")]
    return [x for x in [*one, *(getattr(a, "partner", None) or ())] if x]


def _check_files(a: argparse.Namespace) -> None:
    """The inputs are regular files (``/dev/zero`` would be read for ever) and ``-o`` is
    none of them, nor a link, a pipe or a device (:func:`headsway.formats.files.check_output_path`),
    in a folder that exists."""
    for i in _inputs(a):
        check_input_file(i)
    outputs = [(o, v) for o, v in (("-o", getattr(a, "output", None)),
               ("--eurobench", getattr(a, "eurobench", None))) if v]  # fmt: skip
    if a.command == "frf" and not outputs:
        raise ValueError("give -o OUT.tsv, --eurobench OUT.yaml or both")
    for option, path in outputs:
        check_output_path(path, _inputs(a), option)
        out = Path(path)
        if not out.parent.is_dir():
            raise ValueError(f"{option} {path}: folder {out.parent} does not exist")
    if len(outputs) == 2 and Path(outputs[0][1]).resolve() == Path(outputs[1][1]).resolve():
        raise ValueError("-o and --eurobench name the same file")


#: Errors of reading damaged input that Python raises as other types (named in one line).
def _read_errors() -> tuple[type[BaseException], ...]:

    return (EOFError, gzip.BadGzipFile, zlib.error, UnicodeDecodeError)


def main(argv: Sequence[str] | None = None) -> int:
    """Run a tool; 0 with a valid output, or 2 with one line naming the input."""
    args = _parser().parse_args(argv)
    try:
        _check_files(args)
        args.func(args)
    except (ValueError, KeyError, OSError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"headsway {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except _read_errors() as exc:
        names = ", ".join(_inputs(args))
        print(
            f"headsway {args.command}: error: {names}: damaged or not the expected file "
            f"({type(exc).__name__}: {exc})",
            file=sys.stderr,
        )
        return 2
    except MemoryError:
        print(f"headsway {args.command}: error: not enough memory for these options",
              file=sys.stderr)  # fmt: skip
        return 2
    except Exception as exc:  # a bug: one line, the traceback on request
        if os.environ.get("HEADSWAY_DEBUG"):
            raise
        print(
            f"headsway {args.command}: error: {type(exc).__name__}: {exc} (an internal "
            "error; HEADSWAY_DEBUG=1 shows where)",
            file=sys.stderr,
        )
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
