"""The realistic twin against the paper, and the calibration of the fit intervals (prints).

    python benchmarks/bench_twin.py [--subjects N] [--calibrate]

1. The default cohort (config.yaml's, the workflow's trials without the text round trip:
   :func:`headsway.recovery.refit_subject` at the cohort's own noise): mean fit error of
   every variant against the paper's (2.7 linear, 2.1 variant ii).
2. With ``--calibrate``: the calibration cohorts (``headsway.intervals.CALIBRATION_SEEDS``,
   the default cohort's settings with other seeds): the 95% quantile per parameter of the
   band statistic (:func:`headsway.intervals.band_error`), the values of
   ``headsway.intervals.BAND``.
3. The default cohort's coverage of the true values by the intervals with ``BAND``, per
   parameter (target 90-97%).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

from headsway.cohort import CohortSpec, synthetic_raw_trial
from headsway.config import settings
from headsway.intervals import CALIBRATION_SEEDS, band_error, trial_intervals
from headsway.parallel import map_processes
from headsway.recovery import refit_subject
from headsway.simulation import time_domain_kernel
from headsway.statistics import with_combinations

REPO = Path(__file__).resolve().parents[1]
PAPER = {"i": 2.7, "ii": 2.1}


def _one(args):
    spec, s, cfg, names = args
    return refit_subject(
        spec,
        s,
        1.0,
        stimulus=cfg.stimulus,
        variants=cfg.variants,
        names=names,
        settings=cfg.fit,
        anthro=cfg.anthropometrics,
        ingest_settings=cfg.ingest,
        frf=cfg.frf,
        records=True,
    )


def fits(spec: CohortSpec, cfg, names, threads: int = 2) -> list[dict]:
    jobs = [(spec, s, cfg, names) for s in range(spec.n_subjects)]
    return [r for p in map_processes(_one, jobs, threads, preload=time_domain_kernel) for r in p]


def truth_of(spec: CohortSpec, r: dict, stimulus) -> dict:
    s = int(r["subject"][1:]) - 1
    t = synthetic_raw_trial(spec, s, r["vision"], r["amplitude_deg"], r["trial"], stimulus=stimulus)
    return with_combinations([t.truth])[0]


def band_statistics(spec, rows, cfg, variant) -> dict[str, list[float]]:
    v = cfg.variants[variant]
    out: dict[str, list[float]] = {}
    calibrating = {variant: dict.fromkeys(v.free + tuple(v.reported_parameters()[0]), 1.0)}
    for r in rows:
        if r["variant"] != variant or "error" not in r:
            continue
        t = truth_of(spec, r, cfg.stimulus)
        for c in trial_intervals(r["record"], v, calibrating):
            k = c["parameter"]
            if "ci_low" in c:
                out.setdefault(k, []).append(
                    band_error(k, c["estimate"], float(t[k]), float(r["error"]), v)
                )
    return out


def coverage(spec, rows, cfg, variant) -> dict[str, tuple[float, int]]:
    v = cfg.variants[variant]
    hit: dict[str, list[bool]] = {}
    for r in rows:
        if r["variant"] != variant or "record" not in r:
            continue
        t = truth_of(spec, r, cfg.stimulus)
        for c in trial_intervals(r["record"], v):
            if "ci_low" in c:
                k = c["parameter"]
                hit.setdefault(k, []).append(c["ci_low"] <= float(t[k]) <= c["ci_high"])
    return {k: (float(np.mean(h)), len(h)) for k, h in hit.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--subjects", type=int, default=None)
    ap.add_argument("--calibrate", action="store_true")
    ap.add_argument("--noise", type=float, default=1.0, help="marker noise and neck torque x")
    ap.add_argument("--corner-hz", type=float, default=None, help="the neck torque's corner")
    a = ap.parse_args()
    raw = yaml.safe_load((REPO / "config.yaml").read_text())
    cfg = settings(raw)
    spec = CohortSpec.from_mapping(raw["cohorts"]["healthy"]["synthetic"])
    if a.subjects:
        spec = replace(spec, n_subjects=a.subjects)
    if a.noise != 1.0:
        spec = spec.scaled_noise(a.noise)
    if a.corner_hz is not None:
        spec = replace(spec, neck_noise_corner_hz=a.corner_hz)
    t0 = time.perf_counter()
    rows = fits(spec, cfg, list(cfg.variants))
    print(f"default cohort ({spec.n_subjects} subjects, {time.perf_counter() - t0:.0f} s):")
    for v in cfg.variants:
        e = [r["error"] for r in rows if r["variant"] == v and "error" in r]
        paper = f" (paper {PAPER[v]})" if v in PAPER else ""
        print(f"  variant {v:6s} mean error {np.mean(e):.3f}, median {np.median(e):.3f}{paper}")
    if a.calibrate:
        stats: dict[str, dict[str, list[float]]] = {}
        for seed in CALIBRATION_SEEDS:
            cs = replace(spec, seed=seed)
            cal = fits(cs, cfg, list(cfg.variants))
            for v in cfg.variants:
                for k, z in band_statistics(cs, cal, cfg, v).items():
                    stats.setdefault(v, {}).setdefault(k, []).extend(z)
        print(f"calibration cohorts {CALIBRATION_SEEDS}: headsway.intervals.BAND = {{")
        for v, by in stats.items():
            print(f'    "{v}": {{')
            for k, z in by.items():
                print(f'        "{k}": {float(np.quantile(z, 0.95)):.4g},  # n = {len(z)}')
            print("    },")
        print("}")
    print("default cohort coverage with headsway.intervals.BAND (target 0.90-0.97):")
    for v in cfg.variants:
        for k, (cov, n) in coverage(spec, rows, cfg, v).items():
            print(f"  {v:6s} {k:12s} {cov:.3f} (n = {n})")


if __name__ == "__main__":
    main()
