"""The ``headsway`` command: single-trial work from a shell.

``headsway prts``  writes a PRTS stimulus profile (``time_s,angle_deg`` CSV)
``headsway frf``   computes the band-averaged FRF of a response against a stimulus
``headsway fit``   fits a model variant to one trial's angles table

Run ``headsway COMMAND --help`` for the options.  Errors print one line naming the
problem and exit with status 2.
"""

from __future__ import annotations

import argparse
import json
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
    from .io import atomic_write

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
    phase = np.degrees(r.phase_rad)
    cols = ["freq_hz", "re", "im", "gain", "phase_deg", "coherence"]
    if a.bounds:
        cols += ["gain_ci95", "phase_ci95_deg"]
    with atomic_write(a.output) as f:
        f.write("\t".join(cols) + "\n")
        for b in range(r.H.size):
            vals = [r.freq_hz[b], r.H[b].real, r.H[b].imag, r.gain[b], phase[b], r.coherence[b]]
            if a.bounds:
                vals += [r.gain_bound[b], np.degrees(r.phase_bound_rad[b])]
            f.write("\t".join(repr(float(v)) for v in vals) + "\n")


def _variants_from_config(path: str | None):
    from .model import BUILTIN_VARIANTS, Variant

    if path is None:
        return dict(BUILTIN_VARIANTS)
    import yaml

    with open(path, encoding="utf-8") as f:
        cfg = yaml.safe_load(f) or {}
    spec = cfg.get("variants")
    if not isinstance(spec, dict) or not spec:
        raise ValueError(f"{path}: no 'variants' mapping in the config")
    return {name: Variant.from_mapping(name, s or {}) for name, s in spec.items()}


def _cmd_fit(a: argparse.Namespace) -> None:
    from .analysis import fit_variants, prepare_table
    from .fitting import FitSettings
    from .io import atomic_write, read_angles_table

    variants = _variants_from_config(a.config)
    if a.variant not in variants:
        raise ValueError(f"unknown variant {a.variant!r}; available: {sorted(variants)}")
    tab = read_angles_table(a.trial)
    st = _stimulus(a.states, tab.amplitude_deg, None)
    trial = prepare_table(tab, st)
    settings = FitSettings(seed=a.seed, n_starts=a.starts)
    res = fit_variants(trial, variants, [a.variant], settings)[a.variant]
    out = res.to_json_dict()
    out["trial"] = {k: v for k, v in tab.meta.items()}
    out["freq_hz"] = [float(f) for f in trial.head.freq_hz]
    with atomic_write(a.output) as f:
        json.dump(out, f, indent=2, sort_keys=False)
        f.write("\n")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="headsway", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)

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
    q.add_argument("--config", default=None, help="YAML config with a 'variants' mapping")
    q.add_argument("--states", type=int, default=80)
    q.add_argument("--seed", type=int, default=0)
    q.add_argument("--starts", type=int, default=4)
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
