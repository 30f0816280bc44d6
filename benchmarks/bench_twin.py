"""The realistic twin against the paper, and the calibration of the fit intervals (prints).

    python benchmarks/bench_twin.py [--subjects 19] [--calibration-seed 7]

1. The default cohort (config.yaml's, the workflow's trials without the text round trip:
   :func:`headsway.recovery.refit_subject` at the cohort's own noise): mean fit error of
   every variant against the paper's (2.7 linear, 2.1 variant ii).
2. A calibration cohort (another seed): the factor per parameter that makes 95% of the
   local intervals cover the true value (the values of ``headsway.intervals.CALIBRATION``).
3. The default cohort's coverage with ``CALIBRATION``, per parameter (target 90-97%).
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

from headsway.cohort import CohortSpec, synthetic_raw_trial
from headsway.config import settings
from headsway.intervals import CALIBRATION, Z95, trial_intervals
from headsway.parallel import map_processes
from headsway.recovery import refit_subject
from headsway.simulation import time_domain_kernel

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


def _truth(spec, r, stimulus):
    s = int(r["subject"][1:]) - 1
    return synthetic_raw_trial(
        spec, s, r["vision"], r["amplitude_deg"], r["trial"], stimulus=stimulus
    ).truth


def standardised_errors(spec, rows, cfg, variant="ii") -> dict[str, list[float]]:
    """Per parameter |error| / local SE (log space where the interval is)."""
    v = cfg.variants[variant]
    out: dict[str, list[float]] = {}
    for r in rows:
        if r["variant"] != variant or "record" not in r:
            continue
        ident = r["record"].get("identifiability") or {}
        # the fits that get intervals: converged, no parameter at a bound
        if "covariance" not in ident or not r["converged"] or r["at_bound"]:
            continue
        t = _truth(spec, r, cfg.stimulus)
        C = np.array(ident["covariance"])
        for i, k in enumerate(ident["names"]):
            sd = math.sqrt(max(C[i, i], 0.0))
            if not (sd > 0 and math.isfinite(sd)) or k in v.reported_parameters()[1]:
                continue
            est, tru = float(r[k]), float(t[k])
            if ident["log_scale"][i] and tru > 0:
                out.setdefault(k, []).append(abs(math.log(est / tru)) / sd)
            else:
                out.setdefault(k, []).append(abs(est - tru) / sd)
    return out


def coverage(spec, rows, cfg, variant="ii") -> dict[str, tuple[float, int]]:
    v = cfg.variants[variant]
    hit: dict[str, list[bool]] = {}
    for r in rows:
        if r["variant"] != variant or "record" not in r:
            continue
        t = _truth(spec, r, cfg.stimulus)
        for c in trial_intervals(r["record"], v):
            if "ci_low" in c and c["parameter"] in t:
                hit.setdefault(c["parameter"], []).append(
                    c["ci_low"] <= float(t[c["parameter"]]) <= c["ci_high"]
                )
    return {k: (float(np.mean(h)), len(h)) for k, h in hit.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--subjects", type=int, default=None)
    ap.add_argument("--calibration-seed", type=int, default=7)
    a = ap.parse_args()
    raw = yaml.safe_load((REPO / "config.yaml").read_text())
    cfg = settings(raw)
    spec = CohortSpec.from_mapping(raw["cohorts"]["healthy"]["synthetic"])
    if a.subjects:
        spec = replace(spec, n_subjects=a.subjects)
    t0 = time.perf_counter()
    rows = fits(spec, cfg, list(cfg.variants))
    print(f"default cohort ({spec.n_subjects} subjects, {time.perf_counter() - t0:.0f} s):")
    for v in cfg.variants:
        e = [r["error"] for r in rows if r["variant"] == v and "error" in r]
        paper = f" (paper {PAPER[v]})" if v in PAPER else ""
        print(f"  variant {v:6s} mean error {np.mean(e):.3f}, median {np.median(e):.3f}{paper}")
    cal_spec = replace(spec, seed=a.calibration_seed)
    cal = fits(cal_spec, cfg, ["ii"])
    print(f"calibration cohort (seed {a.calibration_seed}): factors for 95% coverage")
    for k, z in standardised_errors(cal_spec, cal, cfg).items():
        c = float(np.quantile(z, 0.95)) / Z95
        raw_cov = float(np.mean(np.array(z) <= Z95))
        print(f"  {k:12s} {c:.3f}   (n = {len(z)}; uncalibrated coverage {raw_cov:.2f})")
    print("default cohort coverage with headsway.intervals.CALIBRATION (target 0.90-0.97):")
    for k, (cov, n) in coverage(spec, rows, cfg).items():
        print(f"  {k:12s} {cov:.3f} (n = {n}, factor {CALIBRATION.get(k, 1.0):g})")


if __name__ == "__main__":
    main()
