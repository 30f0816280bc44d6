"""The ``headsway`` command's tools: single-trial work from a shell.

``headsway prts``  writes a PRTS stimulus profile (``time_s,angle_deg`` CSV)
``headsway frf``   computes the band-averaged FRF of a response against a stimulus
``headsway fit``   fits a model variant to one trial's angles table

Run ``headsway COMMAND --help`` for the options.  Errors print one line naming the
problem and exit with status 2.  (``headsway stage`` runs a workflow stage:
:mod:`headsway.runner`; :mod:`headsway.cli` dispatches.)
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

__all__ = ["main"]


def _stimulus(states: int, pp_deg: float, cycles: int | None):
    from .stimulus import lab_stimulus, peterka242_stimulus

    if states == 80:
        st = lab_stimulus(pp_deg)
    elif states == 242:
        st = peterka242_stimulus(pp_deg)
    else:
        raise ValueError(f"--states must be 80 (the lab's) or 242 (Peterka's), got {states}")
    if cycles is not None:
        if cycles < 1:
            raise ValueError(f"--cycles must be >= 1, got {cycles}")
        from dataclasses import replace

        st = replace(st, n_cycles=cycles)
    return st


def _cmd_prts(a: argparse.Namespace) -> None:
    from .io import write_two_column_csv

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
    if not fs > 0:
        raise ValueError(f"--fs must be positive, got {fs}")
    if fs != st.command_fs_hz:
        n = round(dur * fs)
        t = np.arange(n) / fs
        y = st.as_function(t0)(t)
    t = np.arange(y.size) / fs
    write_two_column_csv(a.output, t, y)


def _read_signal(path: str, fs: float | None) -> tuple[np.ndarray, float]:
    from .io import read_two_column_csv

    t, v = read_two_column_csv(path)
    if fs is not None:
        if not fs > 0:
            raise ValueError(f"--fs must be positive, got {fs}")
        return v, fs
    dt = np.diff(t)
    if np.any(dt <= 0) or np.ptp(dt) > 1e-6 * np.mean(dt):
        raise ValueError(f"{path}: time column is not uniform; give the rate with --fs")
    return v, 1.0 / float(np.mean(dt))


def _cmd_frf(a: argparse.Namespace) -> None:
    from .frf import frf
    from .io import write_response_frf

    x, fs_x = _read_signal(a.stimulus, a.fs)
    y, fs_y = _read_signal(a.response, a.fs)
    if abs(fs_x - fs_y) > 1e-6 * fs_x:
        raise ValueError(f"stimulus ({fs_x:g} Hz) and response ({fs_y:g} Hz) have different rates")
    st = _stimulus(a.states, 1.0, a.cycles)
    onset = a.onset_s
    if a.method == "onset" and onset is None:
        nz = np.flatnonzero(x != 0)
        if nz.size == 0:
            raise ValueError(f"{a.stimulus}: stimulus is zero everywhere; give --onset-s")
        onset = max(nz[0] - 1, 0) / fs_x
    r = frf(x, y, fs_x, st, method=a.method, onset_s=onset)
    write_response_frf(a.output, r, bounds=a.bounds)


def _cmd_fit(a: argparse.Namespace) -> None:
    """Fit one variant (and the variants it nests, first) with the settings of a config
    file, the workflow's by default: the same record as the workflow's ``fit`` rule."""
    from dataclasses import replace

    from .analysis import fit_record
    from .config import load_yaml, settings
    from .io import read_angles_table, write_fit_json

    cfg = settings(load_yaml(a.config) if a.config else {})
    variants = cfg.variants
    if a.variant not in variants:
        raise ValueError(f"unknown variant {a.variant!r}; available: {sorted(variants)}")
    fit = cfg.fit
    if a.seed is not None:
        fit = replace(fit, seed=a.seed)
    if a.starts is not None:
        if a.starts < 1:
            raise ValueError(f"--starts must be >= 1, got {a.starts}")
        fit = replace(fit, n_starts=a.starts)
    st = cfg.stimulus if a.states is None else _stimulus(a.states, 1.0, None)
    tab = read_angles_table(a.trial)
    chain = [a.variant]
    while variants[chain[-1]].nests is not None:
        chain.append(variants[chain[-1]].nests)
    record = None
    for name in reversed(chain):
        record = fit_record(
            tab,
            name,
            variants,
            stimulus=st,
            frf=cfg.frf,
            settings=fit,
            anthro=cfg.anthropometrics,
            nested=record,
        )
    write_fit_json(a.output, record)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="headsway", description="headsway: workflow stages and single-trial tools"
    )
    sub = p.add_subparsers(dest="command", required=True)

    # dispatched by headsway.cli before this parser; listed here for --help
    sub.add_parser("stage", help="run one workflow stage (see: headsway stage --help)")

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
    q.add_argument("-o", "--output", required=True)
    q.set_defaults(func=_cmd_prts)

    q = sub.add_parser("frf", help="band-averaged FRF of a response against a stimulus")
    q.add_argument("--stimulus", required=True, help="CSV time,value of the stimulus")
    q.add_argument("--response", required=True, help="CSV time,value of the response")
    q.add_argument(
        "--fs", type=float, default=None, help="sampling rate; the time columns are then ignored"
    )
    q.add_argument("--method", choices=["onset", "lab"], default="onset")
    q.add_argument(
        "--onset-s",
        type=float,
        default=None,
        help="stimulus onset (onset method; default: the sample before the "
        "first non-zero stimulus sample)",
    )
    q.add_argument("--states", type=int, default=80)
    q.add_argument("--cycles", type=int, default=None)
    q.add_argument("--bounds", action="store_true", help="add the 95%% confidence bounds")
    q.add_argument("-o", "--output", required=True)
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
    q.add_argument("-o", "--output", required=True)
    q.set_defaults(func=_cmd_fit)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        args.func(args)
    except (ValueError, KeyError, FileNotFoundError, OSError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"headsway {args.command}: error: {msg}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
