"""The rows of the recovery audit (``recovery.tsv``) and of the fits' intervals against a
synthetic cohort's truth (``intervals.tsv``: coverage, width, informative or not)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ..model.parameters import COMBINATIONS
from ..model.variants import Variant
from .recovery_audit import recovery
from .settings import RecoverySettings
from .trials import trial_key, with_combinations


def _recovery_rows(
    factor: float,
    noise_mm: float,
    variant: Variant,
    fitted: list[dict],
    truth: list[dict],
    settings: RecoverySettings,
    intervals: Sequence[Mapping] = (),
) -> list[dict]:
    reported, _ = variant.reported_parameters()
    cover = _coverage(intervals, truth, reported)
    out = []
    kw = {
        "max_median_rel_error": settings.max_median_rel_error,
        "min_correlation": settings.min_correlation,
    }
    for r in recovery(fitted, truth, reported, **kw):
        out.append(
            {
                "noise_factor": float(factor),
                "marker_noise_mm": float(noise_mm),
                "variant": variant.name,
                "parameter": r.parameter,
                "subset": r.subset,
                "n": r.n,
                "bias": r.bias,
                "rmse": r.rmse,
                "median_rel_error": r.median_rel_error,
                "correlation": r.correlation,
                "identifiable": r.identifiable,
                "coverage": cover.get((r.parameter, r.subset), math.nan),
                "message": r.message,
            }
        )
    return out


def _finite_interval(c: Mapping) -> bool:
    return c.get("ci_low") not in ("", None) and all(
        math.isfinite(float(c[k])) for k in ("ci_low", "ci_high")
    )


def _interval_rows(variant: Variant, rows: list[dict], intervals: Sequence[Mapping]) -> list[dict]:
    """Per quantity: the trials, those with a finite interval, the intervals' median
    width, the cohort's spread of the estimates (their central 95% range) and whether the
    intervals are informative: at least half of the trials have a finite one and its
    median width is below that spread (else the trial-to-trial differences are within
    what one fit can tell) and below half of the parameter's range between its bounds,
    where it has two (an interval across most of ``[0, 10]`` for K_G tells nothing, even
    if the estimates scatter over all of it)."""
    reported = variant.reported_parameters()[0]
    est = with_combinations(rows) if any(k in COMBINATIONS for k in reported) else rows
    out = []
    for k in reported:
        vals = sorted(float(r[k]) for r in est)
        widths = sorted(
            float(c["ci_high"]) - float(c["ci_low"])
            for c in intervals
            if c["parameter"] == k and _finite_interval(c)
        )
        rng = _central_range(vals)
        med = widths[len(widths) // 2] if widths else math.nan
        lo, hi = variant.reported_range(k)
        within_bounds = not math.isfinite(hi - lo) or med < 0.5 * (hi - lo)
        out.append(
            {
                "variant": variant.name,
                "parameter": k,
                "n_trials": len(vals),
                "n_intervals": len(widths),
                "median_width": med,
                "cohort_range": rng,
                "informative": bool(widths)
                and 2 * len(widths) >= len(vals)
                and math.isfinite(rng)
                and med < rng
                and within_bounds,
            }
        )
    return out


def _central_range(sorted_vals: Sequence[float]) -> float:
    """The central 95% range of values (2.5th to 97.5th percentile, linear)."""
    import numpy as np

    if len(sorted_vals) < 2:
        return math.nan
    lo, hi = np.percentile(np.asarray(sorted_vals), [2.5, 97.5])
    return float(hi - lo)


def _coverage(
    intervals: Sequence[Mapping], truth: Sequence[Mapping], parameters: Sequence[str]
) -> dict[tuple[str, str], float]:
    """(parameter, subset) -> share of the trials whose 95% interval holds the true
    value (subsets as in the recovery table: ``all`` and per amplitude)."""
    if not intervals:
        return {}
    true_by = {trial_key(r): r for r in with_combinations(truth)}
    hits: dict[tuple[str, str], list[bool]] = {}
    for c in intervals:
        k = c["parameter"]
        if k not in parameters or not _finite_interval(c):
            continue
        t = true_by.get(trial_key(c))
        if t is None:
            continue
        ok = float(c["ci_low"]) <= float(t[k]) <= float(c["ci_high"])
        for sub in ("all", f"{float(c['amplitude_deg']):g} deg"):
            hits.setdefault((k, sub), []).append(ok)
    return {key: sum(h) / len(h) for key, h in hits.items()}
