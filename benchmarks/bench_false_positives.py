"""False-positive rate of the ANOVA under the no-effect twin (prints).

    python benchmarks/bench_false_positives.py [--seeds 20] [--subjects 19]

Each seed is a synthetic cohort of the default config with ``effects: none`` (every
condition drawn from one pooled distribution per parameter: no vision or amplitude
effect on the neck), fitted with variant ii through the workflow's chain in memory
(:func:`headsway.recovery.refit_subject` at the cohort's own noise), then the workflow's
statistics (:func:`headsway.tables.cohort_tables`: fits that did not converge or stopped
at a bound left out, Holm across the parameters per test).  A test "rejects" in a seed
when any parameter is significant after Holm at ``statistics.alpha``; the rate over seeds
must stay within alpha plus two binomial standard errors.  Per seed, for each way of
handling the unusable fits: ``*`` a test rejected, ``-`` it did not, ``.`` no test was
possible (too few complete subjects), in the order of ``headsway.tables.TESTS``.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace
from pathlib import Path

import yaml

from headsway.cohort import CohortSpec
from headsway.config import settings
from headsway.parallel import map_processes
from headsway.recovery import refit_subject
from headsway.simulation import time_domain_kernel
from headsway.tables import TESTS, cohort_tables

REPO = Path(__file__).resolve().parents[1]


def _one(args):
    spec, s, cfg = args
    return refit_subject(
        spec,
        s,
        1.0,
        stimulus=cfg.stimulus,
        variants=cfg.variants,
        names=["ii"],
        settings=cfg.fit,
        anthro=cfg.anthropometrics,
        ingest_settings=cfg.ingest,
        frf=cfg.frf,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--subjects", type=int, default=19)
    ap.add_argument("--first-seed", type=int, default=100)
    a = ap.parse_args()
    raw = yaml.safe_load((REPO / "config.yaml").read_text())
    cfg = settings(raw)
    alpha = cfg.statistics.alpha
    base = CohortSpec.from_mapping(raw["cohorts"]["healthy"]["synthetic"])
    modes = {
        "default (unconverged and at-bound fits left out)": cfg.statistics,
        "every fit kept (include_unconverged)": replace(cfg.statistics, include_unconverged=True),
    }
    reject = {m: {t: 0 for t in TESTS} for m in modes}
    tested = {m: {t: 0 for t in TESTS} for m in modes}
    t0 = time.perf_counter()
    for seed in range(a.first_seed, a.first_seed + a.seeds):
        spec = replace(base, seed=seed, n_subjects=a.subjects, effects="none")
        jobs = [(spec, s, cfg) for s in range(spec.n_subjects)]
        rows = [
            r
            for p in map_processes(_one, jobs, 2, preload=time_domain_kernel)
            for r in p
            if "error" in r
        ]
        line = []
        for m, st in modes.items():
            tabs = cohort_tables({"ii": rows}, {"ii": cfg.variants["ii"]}, statistics_settings=st)
            hit = {}
            for t in TESTS:
                sel = [r for r in tabs["anova"] if r["test"] == t and math.isfinite(r["p_holm"])]
                if sel:
                    tested[m][t] += 1
                    hit[t] = any(r["p_holm"] < alpha for r in sel)
                    reject[m][t] += hit[t]
            used = len(rows) - len(tabs["left_out"])
            marks = "".join("*" if hit.get(t) else ("-" if t in hit else ".") for t in TESTS)
            line.append(f"{used}/{len(rows)} fits used, tests {marks}")
        print(
            f"seed {seed}: " + "; ".join(line) + f"  ({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    for m in modes:
        print(f"\n{m}: false-positive rate per test (any parameter, Holm, alpha = {alpha:g})")
        for t in TESTS:
            n = tested[m][t]
            if not n:
                print(f"  {t:22s} no test possible in any seed")
                continue
            se = math.sqrt(alpha * (1 - alpha) / n)
            rate = reject[m][t] / n
            ok = "ok" if rate <= alpha + 2 * se else "ABOVE alpha + 2 SE"
            print(
                f"  {t:22s} {reject[m][t]:2d} of {n:2d} = {rate:.3f} "
                f"(limit {alpha + 2 * se:.3f}) {ok}"
            )


if __name__ == "__main__":
    main()
