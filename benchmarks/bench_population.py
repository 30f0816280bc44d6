"""Validation harness of the population estimates (prints; ``--json`` writes every cell).

    python benchmarks/bench_population.py [--seeds 20] [--effects none] [--effect-scale 2]
        [--twin KEY=VALUE ...] [--first-seed 300] [--subjects 19] [--json FILE]
    python benchmarks/bench_population.py --summarise FILE   (a --json file's summary)

Each seed is a synthetic cohort of the default config (other seeds than the default
cohort's), made and fitted with variant ii through the workflow's chain in memory
(:func:`headsway.twin.recovery.refit_subject`), then pooled three ways:

* ``hierarchical``: :func:`headsway.statistics.hierarchical.hierarchical` on every trial's own
  weighted likelihood, started from its constrained fit;
* ``two-stage``: :func:`headsway.statistics.two_stage.two_stage`, the mean of the constrained fits
  (shifted log scale) with a subject bootstrap;
* ``anova``: the workflow's per-trial repeated-measures ANOVA on the log gains and the
  delay (:func:`headsway.statistics.tables.cohort_tables`, its ``anova_log`` table), for the
  contrasts it has (vision, amplitude, their interaction, amplitude within EC and EO).

It prints, per parameter: the coverage of the cohort's true condition values (the
means over its subjects of their true parameters on the estimates' scales: shifted
geometric means of the gains, the mean delay) by the 95% intervals and the bias of the
estimate (on those scales: log units, seconds for the delay) and the median interval
width; per contrast the rejection rate at ``statistics.alpha`` (after Holm across the
parameters), and for the two estimators how often the contrast's 95% interval held the
cohort's true ratio (the contrast's weights on the logs of the true condition values)
and the mean error of the log ratio: the size under
``--effects none``, the power under the Table 2 effects scaled by ``--effect-scale``
(1: the generator's Table-2-based condition differences).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections import defaultdict
from dataclasses import replace

import numpy as np
from bench_false_positives import config_and_twin

from headsway.model.time_domain import time_domain_kernel
from headsway.numerics.parallel import map_processes
from headsway.statistics.contrasts import contrast_weights
from headsway.statistics.coordinates import PopulationTrial, quantity_scale, true_condition_values
from headsway.statistics.hierarchical import hierarchical
from headsway.statistics.population import PopulationSettings, condition_rows, contrast_rows
from headsway.statistics.tables import cohort_tables
from headsway.statistics.two_stage import two_stage
from headsway.twin.recovery import refit_subject

# the ANOVA tests that are the population contrasts
ANOVA_TESTS = {
    "vision": "vision",
    "amplitude": "amplitude",
    "vision:amplitude": "vision:amplitude",
    "amplitude within EC": "amplitude within EC",
    "amplitude within EO": "amplitude within EO",
}


def _one(args):
    spec, s, cfg = args
    return refit_subject(
        spec,
        s,
        1.0,
        names=["ii"],
        **cfg.refit_settings(),
        prepared=True,
    )


def run_seed(spec, cfg, variant, alpha, pop_settings):
    jobs = [(spec, s, cfg) for s in range(spec.n_subjects)]
    rows = [
        r
        for part in map_processes(_one, jobs, 2, preload=time_domain_kernel)
        for r in part
        if "error" in r
    ]
    t0 = time.perf_counter()
    trials = [
        PopulationTrial(
            r["subject"],
            r["vision"],
            float(r["amplitude_deg"]),
            r["prepared"].objective(variant, cfg.anthropometrics),
            {k: r[k] for k in ("K_P", "K_D", "K_PP", "K_PD", "K_G", "delay_s", "theta_G_deg")},
        )
        for r in rows
    ]
    h = hierarchical(trials, variant, pop_settings)
    t_h = time.perf_counter() - t0
    fits = [{k: v for k, v in r.items() if k not in ("prepared", "truth")} for r in rows]
    ts = two_stage(fits, variant, pop_settings)
    cond = condition_rows(h, alpha) + condition_rows(ts, alpha)
    con = contrast_rows(h, alpha) + contrast_rows(ts, alpha)
    anova = cohort_tables({"ii": fits}, {"ii": variant}, statistics_settings=cfg.statistics)
    truth = true_condition_values(
        [(r["vision"], r["amplitude_deg"], r["truth"]) for r in rows], variant
    )
    return {
        "conditions": [
            {**r, "truth": truth.get((r["vision"], float(r["amplitude_deg"]), r["parameter"]))}
            for r in cond
        ],
        "contrasts": con,
        "anova": [r for r in anova["anova_log"] if r["variant"] == "ii"],
        "t_hierarchical_s": t_h,
        "relinearisations": h.n_relinearisations,
        "converged": h.converged,
        "n_evals": h.n_evals,
        "dispersion": h.dispersion,
    }


def true_contrasts(conditions: list[dict], variant) -> dict[tuple[str, str], float]:
    """The cohort's true log ratio of every contrast and quantity: the contrast's
    weights on the logs of its true condition values (the truths of ``conditions``,
    on each quantity's scale)."""
    truth = {}
    for r in conditions:
        if r["method"] == "hierarchical" and r["truth"] is not None:
            truth[(r["parameter"], r["vision"], float(r["amplitude_deg"]))] = r["truth"]
    conds = sorted({(v, a) for _, v, a in truth})
    out = {}
    for name, w in contrast_weights(conds).items():
        for q in {q for q, _, _ in truth}:
            x = [float(quantity_scale(variant, q).inv(truth[(q, *c)])) for c in conds]
            if all(v > 0 for v in x):
                out[(q, name)] = float(np.dot(w, np.log(x)))
    return out


def summarise(results: list[dict], variant, alpha: float, effects: str, title: str) -> None:
    """Print the coverage, bias and rejection rates of the seeds' ``results``."""
    cover = defaultdict(lambda: [0, 0])
    bias = defaultdict(list)
    width = defaultdict(list)
    reject = defaultdict(lambda: [0, 0])
    c_cover = defaultdict(lambda: [0, 0])
    c_bias = defaultdict(list)
    for res in results:
        for r in res["conditions"]:
            if r["truth"] is None:
                continue
            sc = quantity_scale(variant, r["parameter"])
            lo, hi, est = (float(sc.fwd(r[k])) for k in ("ci_low", "ci_high", "estimate"))
            key = (r["method"], r["parameter"])
            cover[key][0] += lo <= r["truth"] <= hi
            cover[key][1] += 1
            bias[key].append(est - r["truth"])
            width[key].append(hi - lo)
        truth = true_contrasts(res["conditions"], variant)
        for r in res["contrasts"]:
            key = (r["method"], r["parameter"], r["contrast"])
            reject[key][0] += r["p_holm"] < alpha
            reject[key][1] += 1
            t = truth.get((r["parameter"], r["contrast"]))
            if t is not None and all(
                math.isfinite(r[k]) and r[k] > 0 for k in ("ratio", "ci_low", "ci_high")
            ):
                c_cover[key][0] += math.log(r["ci_low"]) <= t <= math.log(r["ci_high"])
                c_cover[key][1] += 1
                c_bias[key].append(math.log(r["ratio"]) - t)
        for r in res["anova"]:
            if r["test"] in ANOVA_TESTS and math.isfinite(r["p_holm"]):
                key = ("anova", r["parameter"], ANOVA_TESTS[r["test"]])
                reject[key][0] += r["p_holm"] < alpha
                reject[key][1] += 1
    print(
        f"\ncoverage of the true condition values by the 95% intervals, bias (log units); {title}"
    )
    for key in sorted(cover):
        c, n = cover[key]
        b = np.array(bias[key])
        print(f"  {key[0]:12s} {key[1]:12s} {c:3d}/{n:3d} = {c / n:.2f}   bias {b.mean():+.3f}  "
              f"rmse {math.sqrt(float(np.mean(b**2))):.3f}  "
              f"median width {float(np.median(width[key])):.3f}")  # fmt: skip
    print(f"\nrejection rate per contrast (Holm across parameters, alpha = {alpha:g}); for the "
          "two estimators also the coverage of the cohorts' true ratio by the 95% interval "
          "and the mean error of the log ratio")  # fmt: skip
    for key in sorted(reject, key=lambda k: (k[2], k[1], k[0])):
        k, n = reject[key]
        se = math.sqrt(alpha * (1 - alpha) / n)
        flag = " ABOVE alpha + 2 SE" if effects == "none" and k / n > alpha + 2 * se else ""
        extra = ""
        if c_cover[key][1]:
            cc, cn = c_cover[key]
            extra = (
                f"   true ratio covered {cc:2d}/{cn:2d}, log-ratio bias {np.mean(c_bias[key]):+.3f}"
            )
        print(f"  {key[2]:20s} {key[1]:12s} {key[0]:12s} {k:3d}/{n:3d} = {k / n:.2f}{flag}{extra}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=300)
    ap.add_argument("--subjects", type=int, default=19)
    ap.add_argument("--effects", choices=("table2", "none"), default="table2")
    ap.add_argument("--effect-scale", type=float, default=1.0)
    ap.add_argument("--twin", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--json", help="write every seed's cells to this file (JSON lines)")
    ap.add_argument("--summarise", metavar="JSON", help="print the summary of a --json file")
    a = ap.parse_args()
    cfg, base = config_and_twin(a.twin)
    alpha = cfg.statistics.alpha
    variant = cfg.variants["ii"]
    title = (f"{a.seeds} seeds x 4 conditions, effects {a.effects} x{a.effect_scale:g}"
             + (f", twin {' '.join(a.twin)}" if a.twin else ""))  # fmt: skip
    if a.summarise:
        results = [json.loads(line) for line in open(a.summarise)]
        summarise(results, variant, alpha, a.effects, f"{len(results)} seeds from {a.summarise}")
        return
    out = open(a.json, "w") if a.json else None
    results = []
    t0 = time.perf_counter()
    for seed in range(a.first_seed, a.first_seed + a.seeds):
        spec = replace(
            base,
            seed=seed,
            n_subjects=a.subjects,
            effects=a.effects,
            effect_scale=a.effect_scale,
        )
        res = run_seed(spec, cfg, variant, alpha, PopulationSettings())
        results.append(res)
        if out:
            out.write(json.dumps({"seed": seed, **res}, default=float) + "\n")
            out.flush()
        print(
            f"seed {seed}: hierarchical {res['t_hierarchical_s']:.1f} s, "
            f"{res['relinearisations']} relinearisations, dispersion {res['dispersion']:.3g}"
            f"{'' if res['converged'] else ' (not converged)'}  "
            f"({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    summarise(results, variant, alpha, a.effects, title)


if __name__ == "__main__":
    main()
