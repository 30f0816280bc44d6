"""The realistic twin against the paper, and the calibration of the fit intervals (prints).

    python benchmarks/bench_twin.py [--subjects N] [--calibrate]

1. The default cohort (config.yaml's, the workflow's trials without the text round trip:
   :func:`headsway.twin.recovery.refit_subject` at the cohort's own noise): mean fit error of
   every variant against the paper's (2.7 linear, 2.1 variant ii).
2. With ``--calibrate``: the calibration cohorts (``headsway.model.intervals.CALIBRATION_SEEDS``,
   the default cohort's settings with other seeds): the 95% quantile per parameter of the
   band statistic (:func:`headsway.model.intervals.band_error`), the values of
   ``headsway.model.intervals.BAND``.
3. The default cohort's coverage of the true values by the intervals with ``BAND``, per
   parameter (target 90-97%).
4. With ``--spread`` (variant ii): the re-calibration of the twin's true between-subject
   spread (``headsway.twin.spread.TWIN_SPREAD``).  The calibration cohorts with every subject
   at its condition's Table 2 mean (``spread: none``): the coefficient of variation
   ``cv_n`` of the converged fits per condition and parameter is estimation noise
   alone; the true spread is ``cv_t^2 = (1 + cv_p^2) / (1 + cv_n^2) - 1`` (``cv_p``
   Table 2's), floored at ``headsway.twin.spread.SPREAD_FLOOR_CV``.  Then the same cohorts
   with the twin's spread (``spread: calibrated``): the fitted coefficients of
   variation against the paper's, and the mean variant-ii error.
5. With ``--laplace`` (variant ii): the alternative the intervals were measured against,
   a Laplace interval from each fit's own local covariance (the Jacobian of the weighted
   residuals, :class:`headsway.model.identifiability.Identifiability`) on the scale ``log(x + s)``,
   with a multiplier per parameter calibrated on the calibration cohorts (95% quantile
   of ``|u_hat - u| / sd_u``); its coverage and median widths on this cohort.  Run it
   with ``--noise 3 --corner-hz 0.3`` to see whether the multipliers carry over.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

from headsway.adapters.config import settings
from headsway.model.intervals import CALIBRATION_SEEDS, band_error, trial_intervals
from headsway.model.time_domain import time_domain_kernel
from headsway.numerics.parallel import map_processes
from headsway.statistics.trials import with_combinations
from headsway.twin.cohort import TABLE2, synthetic_raw_trial
from headsway.twin.recovery import refit_subject
from headsway.twin.spec import CohortSpec
from headsway.twin.spread import ESTIMATION_NOISE_CV, TWIN_SPREAD, twin_spread

REPO = Path(__file__).resolve().parents[1]
PAPER = {"i": 2.7, "ii": 2.1}


def _one(args):
    spec, s, cfg, names = args
    return refit_subject(
        spec,
        s,
        1.0,
        names=names,
        **cfg.refit_settings(),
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


_LAPLACE = ("K_P", "K_D", "K_PP", "K_PD", "K_G", "delay_s", "K_P(1+K_G)", "K_D(1+K_G)")


def laplace(record: dict, variant) -> dict[str, tuple[float, float, float]] | None:
    """Per quantity ``(estimate, sd of u = log(x + s), s)`` from a fit's local
    covariance (log-parameters, or the parameter itself where it sits at 0); None
    without a finite covariance."""
    from headsway.model.intervals import BAND_SHIFT
    from headsway.model.parameters import COMBINATIONS

    idf = record.get("identifiability") or {}
    if "covariance" not in idf:
        return None
    names, logs = idf["names"], idf["log_scale"]
    C = np.array([[np.nan if x is None else x for x in row] for row in idf["covariance"]])
    if not np.all(np.isfinite(C)):
        return None
    p = record["params"]
    out = {}
    for k in _LAPLACE:
        g = np.zeros(len(names))
        if k in COMBINATIONS:
            a, kg = COMBINATIONS[k]
            ia, ig = names.index(a), names.index(kg)
            q, sh = p[a] * (1 + p[kg]), BAND_SHIFT[k]
            g[ia] = (q if logs[ia] else 1 + p[kg]) / (q + sh)
            g[ig] = (p[a] * p[kg] if logs[ig] else p[a]) / (q + sh)
        else:
            i = names.index(k)
            q, sh = p[k], variant.zero_step(k)
            g[i] = (q if logs[i] else 1.0) / (q + sh)
        out[k] = (float(q), float(np.sqrt(max(g @ C @ g, 0.0))), float(sh))
    return out


def _laplace_rows(spec, rows, cfg):
    """``(quantity, estimate, sd_u, shift, true value)`` of every variant-ii fit with a
    finite local covariance."""
    v = cfg.variants["ii"]
    for r in rows:
        if r["variant"] != "ii" or "record" not in r:
            continue
        q = laplace(r["record"], v)
        if q is None:
            continue
        t = truth_of(spec, r, cfg.stimulus)
        for k, (est, sd, sh) in q.items():
            yield k, est, sd, sh, float(t[k])


def laplace_statistics(spec, rows, cfg) -> dict[str, list[float]]:
    """``|u_hat - u| / sd_u`` per quantity over a cohort's variant-ii fits."""
    out: dict[str, list[float]] = {}
    for k, est, sd, sh, true in _laplace_rows(spec, rows, cfg):
        d = abs(np.log(est + sh) - np.log(true + sh))
        out.setdefault(k, []).append(d / sd if sd > 0 else (0.0 if d == 0 else 1e300))
    return out


def laplace_coverage(spec, rows, cfg, mult: dict[str, float]) -> None:
    v = cfg.variants["ii"]
    hit: dict[str, list[bool]] = {}
    width: dict[str, list[float]] = {}
    for k, est, sd, sh, true in _laplace_rows(spec, rows, cfg):
        lo, hi = v.reported_range(k)
        w = min(mult[k] * sd, 700.0)
        a = max(np.exp(np.log(est + sh) - w) - sh, lo)
        b = min(np.exp(np.log(est + sh) + w) - sh, hi)
        hit.setdefault(k, []).append(a <= true <= b)
        width.setdefault(k, []).append(b - a)
    for k in hit:
        print(
            f"  ii {k:11s} coverage {np.mean(hit[k]):.3f} (n = {len(hit[k])}), "
            f"median width {np.median(width[k]):.4g}, multiplier {mult[k]:.4g}"
        )


def fitted_cv(spec: CohortSpec, cfg) -> tuple[dict, list[float]]:
    """Coefficient of variation of the converged variant-ii fits per condition and
    parameter over the calibration cohorts (``spec`` with their seeds), and the fits'
    errors."""
    vals: dict[tuple, list[float]] = {}
    errors = []
    for seed in CALIBRATION_SEEDS:
        for r in fits(replace(spec, seed=seed), cfg, ["ii"]):
            if r["variant"] != "ii" or "error" not in r:
                continue
            errors.append(float(r["error"]))
            if str(r["converged"]).lower() != "true":
                continue
            for k in TABLE2[(r["vision"], float(r["amplitude_deg"]))]:
                vals.setdefault((r["vision"], float(r["amplitude_deg"]), k), []).append(r[k])
    return {c: float(np.std(x) / np.mean(x)) for c, x in vals.items()}, errors


def spread_calibration(spec: CohortSpec, cfg) -> None:
    t0 = time.perf_counter()
    noise, _ = fitted_cv(replace(spec, spread="none"), cfg)
    took = time.perf_counter() - t0
    print(f"estimation noise alone (spread: none, cohorts {CALIBRATION_SEEDS}, {took:.0f} s):")
    print("headsway.twin.spread.ESTIMATION_NOISE_CV = {")
    for cond in TABLE2:
        cv_n = {k: round(noise[(*cond, k)], 3) for k in TABLE2[cond]}
        print(f"    {cond!r}: {{{', '.join(f'{k!r}: {v}' for k, v in cv_n.items())}}},")
        ESTIMATION_NOISE_CV[cond].update(cv_n)
    # the forked workers of the next pass see the new spread
    TWIN_SPREAD.update(twin_spread(ESTIMATION_NOISE_CV))
    print("}\ntrue spread (headsway.twin.spread.TWIN_SPREAD), paper, noise alone:")
    for cond in TABLE2:
        print(f"  {cond[0]} {cond[1]:g} deg: " + ", ".join(
            f"{k} {TWIN_SPREAD[cond][k]:.2f}/{sd / m:.2f}/{ESTIMATION_NOISE_CV[cond][k]:.2f}"
            for k, (m, sd) in TABLE2[cond].items()))  # fmt: skip
    got, errors = fitted_cv(replace(spec, spread="calibrated"), cfg)
    print(f"with the twin's spread (spread: calibrated): mean variant-ii error "
          f"{np.mean(errors):.3f} (paper 2.1); fitted CV against the paper's:")  # fmt: skip
    for cond in TABLE2:
        cells = [f"{k} {got[(*cond, k)]:.2f}/{sd / m:.2f}" for k, (m, sd) in TABLE2[cond].items()]
        print(f"  {cond[0]} {cond[1]:g} deg: " + ", ".join(cells))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--subjects", type=int, default=None)
    ap.add_argument("--calibrate", action="store_true")
    ap.add_argument("--noise", type=float, default=1.0, help="marker noise and neck torque x")
    ap.add_argument("--corner-hz", type=float, default=None, help="the neck torque's corner")
    ap.add_argument("--laplace", action="store_true", help="the calibrated Laplace intervals")
    ap.add_argument("--spread", action="store_true", help="re-calibrate the true spread")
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
    if a.spread:
        spread_calibration(spec, cfg)
        return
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
        print(f"calibration cohorts {CALIBRATION_SEEDS}: headsway.model.intervals.BAND = {{")
        for v, by in stats.items():
            print(f'    "{v}": {{')
            for k, z in by.items():
                print(f'        "{k}": {float(np.quantile(z, 0.95)):.4g},  # n = {len(z)}')
            print("    },")
        print("}")
    if a.laplace:
        base = CohortSpec.from_mapping(raw["cohorts"]["healthy"]["synthetic"])
        z: dict[str, list[float]] = {}
        for seed in CALIBRATION_SEEDS:
            cs = replace(base, seed=seed)
            for k, x in laplace_statistics(cs, fits(cs, cfg, ["ii"]), cfg).items():
                z.setdefault(k, []).extend(x)
        mult = {k: float(np.quantile(x, 0.95)) for k, x in z.items()}
        print(f"Laplace intervals, multipliers from the calibration cohorts {CALIBRATION_SEEDS}:")
        laplace_coverage(spec, rows, cfg, mult)
    print("default cohort coverage with headsway.model.intervals.BAND (target 0.90-0.97):")
    for v in cfg.variants:
        for k, (cov, n) in coverage(spec, rows, cfg, v).items():
            print(f"  {v:6s} {k:12s} {cov:.3f} (n = {n})")


if __name__ == "__main__":
    main()
