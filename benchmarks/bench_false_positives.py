"""False-positive rate of the ANOVA under the no-effect twin (prints).

    python benchmarks/bench_false_positives.py [--seeds 20] [--subjects 19]

Each seed is a synthetic cohort of the default config with ``effects: none`` (every
condition drawn from one pooled distribution per parameter: no vision or amplitude
effect on the neck), fitted with variant ii through the workflow's chain in memory
(:func:`headsway.twin.recovery.refit_subject` at the cohort's own noise), then the workflow's
statistics (:func:`headsway.statistics.tables.cohort_tables`: fits that did not converge left out,
Holm across the parameters per test).  With ``--lrt`` each seed also fits variant iii and
counts the rejections of its likelihood-ratio test against ii (the twin has theta_G = 0:
the test's size), the cross-amplitude comparison's (iii predicting the other amplitude
better than ii, Wilcoxon on the subjects' means) and the report's verdict "iii fits
better" (:func:`headsway.report.verdict.variant_verdict`).  A test "rejects" in a seed
when any parameter is significant after Holm at ``statistics.alpha``; the rate over seeds
must stay within alpha plus two binomial standard errors.  Per seed, for each way of
handling the unusable fits: ``*`` a test rejected, ``-`` it did not, ``.`` no test was
possible (too few complete subjects), in the order of ``headsway.statistics.tables.TESTS``.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace
from pathlib import Path

import yaml

from headsway.adapters.config import settings
from headsway.model.time_domain import time_domain_kernel
from headsway.numerics.parallel import map_processes
from headsway.report.verdict import variant_verdict
from headsway.statistics.tables import TESTS, cohort_tables
from headsway.twin.recovery import refit_subject
from headsway.twin.spec import CohortSpec

REPO = Path(__file__).resolve().parents[1]


def _one(args):
    spec, s, cfg, names = args
    return refit_subject(
        spec,
        s,
        1.0,
        names=names,
        **cfg.refit_settings(),
    )


def config_and_twin(overrides: list[str]):
    """The default config's settings and its synthetic cohort with ``KEY=VALUE``
    overrides (``--twin``) on top; the benchmarks that make twin cohorts share it."""
    raw = yaml.safe_load((REPO / "config.yaml").read_text())
    twin = dict(raw["cohorts"]["healthy"]["synthetic"])
    for kv in overrides:
        k, _, v = kv.partition("=")
        twin[k] = yaml.safe_load(v)
    return settings(raw), CohortSpec.from_mapping(twin)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--subjects", type=int, default=19)
    ap.add_argument("--first-seed", type=int, default=100)
    ap.add_argument(
        "--lrt",
        action="store_true",
        help="also fit iii: the size of its likelihood-ratio test against ii (the twin has "
        "no gravity dead zone, theta_G = 0)",
    )
    ap.add_argument(
        "--twin",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a setting of the synthetic cohort on top of the default config's (again for "
        "more), e.g. anthro_cv=0: each subject's body is the model's",
    )
    a = ap.parse_args()
    cfg, base = config_and_twin(a.twin)
    alpha = cfg.statistics.alpha
    if a.twin:
        print(f"twin: {', '.join(a.twin)} on the default config's", flush=True)
    modes = {
        "default (unconverged fits left out)": cfg.statistics,
        "every fit kept (include_unconverged)": replace(cfg.statistics, include_unconverged=True),
    }
    names = ["ii", "iii"] if a.lrt else ["ii"]
    lrt_reject = lrt_n = 0
    cross_reject = cross_n = better = 0
    lr_stats: list[float] = []  # each trial's (chi2_ii - chi2_iii) / (chi2_iii / dof)
    reject = {m: {t: 0 for t in TESTS} for m in modes}
    tested = {m: {t: 0 for t in TESTS} for m in modes}
    t0 = time.perf_counter()
    for seed in range(a.first_seed, a.first_seed + a.seeds):
        spec = replace(base, seed=seed, n_subjects=a.subjects, effects="none")
        jobs = [(spec, s, cfg, names) for s in range(spec.n_subjects)]
        every = [
            r
            for p in map_processes(_one, jobs, 2, preload=time_domain_kernel)
            for r in p
            if "error" in r
        ]
        rows = [r for r in every if r["variant"] == "ii"]
        line = []
        if a.lrt:
            both = {v: [r for r in every if r["variant"] == v] for v in names}
            audit = cohort_tables(both, {v: cfg.variants[v] for v in names})["audit"]
            row = {r["variant"]: r for r in audit}
            p = row["iii"]["lrt_p"]
            key = ("subject", "vision", "amplitude_deg", "trial")
            nested = {tuple(r[k] for k in key): r for r in both["ii"]}
            for r in both["iii"]:
                q = nested.get(tuple(r[k] for k in key))
                if q is not None and r["chi2"] > 0 and r["dof"] > 0:
                    lr_stats.append((q["chi2"] - r["chi2"]) / (r["chi2"] / r["dof"]))
            if math.isfinite(p):
                lrt_n += 1
                lrt_reject += p < alpha
            cp, cd = row["iii"]["cross_wilcoxon_p"], row["iii"]["cross_median_difference"]
            if math.isfinite(cp):
                cross_n += 1
                cross_reject += bool(cp < alpha and cd < 0)
            verdict = variant_verdict(
                {k: str(x) for k, x in row["iii"].items()},
                {k: str(x) for k, x in row["ii"].items()},
                alpha,
            ).values["verdict"]
            better += verdict == "better"
            line.append(
                f"iii vs ii LRT p = {p:.3g}, cross-amplitude p = {cp:.3g} "
                f"(median {cd:+.3g}), verdict {verdict}"
            )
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
    if lrt_n:
        se = math.sqrt(alpha * (1 - alpha) / lrt_n)
        rate = lrt_reject / lrt_n
        ok = "ok" if rate <= alpha + 2 * se else "ABOVE alpha + 2 SE"
        print("\niii vs ii likelihood-ratio test (chi-bar-square), theta_G = 0 in truth: "
              f"{lrt_reject} of {lrt_n} = {rate:.3f} (limit {alpha + 2 * se:.3f}) "
              f"{ok}")  # fmt: skip
        x = sorted(lr_stats)
        zero = sum(v <= 1e-6 for v in x) / len(x)
        print(f"  per-trial statistics ({len(x)} trials): mean {sum(x) / len(x):.3f} (the "
              f"chi-bar-square's 0.5), share at 0 {zero:.2f} (its 0.5), 95th percentile "
              f"{x[int(0.95 * len(x))]:.2f} (its 2.71)")  # fmt: skip
    if cross_n:
        se = math.sqrt(alpha * (1 - alpha) / cross_n)
        rate = cross_reject / cross_n
        ok = "ok" if rate <= alpha + 2 * se else "ABOVE alpha + 2 SE"
        print(
            "iii vs ii predicting the other amplitude better (Wilcoxon on subjects' means): "
            f"{cross_reject} of {cross_n} = {rate:.3f} (limit {alpha + 2 * se:.3f}) {ok}; "
            f"the report's verdict 'iii fits better' in {better} of {a.seeds} seeds"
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
