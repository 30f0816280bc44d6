"""Contrasts of population values: the within-subject contrast weights of a design
(vision, amplitude, their interaction, the amplitude within each vision condition), log
ratios with Student's t intervals and p-values (never 0), Holm within a contrast, the
subject bootstrap's percentile interval, and the rows of the condition and contrast
tables."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..model.variants import Variant
from .anova import holm
from .coordinates import (
    Scale,
    _quantities,
    quantity_scale,
)

__all__ = ["CONTRASTS", "contrast_weights"]


#: The within-subject contrasts, in table order.
CONTRASTS = (
    "vision",
    "amplitude",
    "vision:amplitude",
    "amplitude within EC",
    "amplitude within EO",
)


# the smallest p a table shows: Student's tail underflows far out
_P_FLOOR = 1e-300


def _log_ratio_cov(variant: Variant, v: np.ndarray, cov: np.ndarray):
    """``log x`` of the population values (from their scales; minus infinity for a value
    at 0) and the factors ``d log x / d u`` of the delta method."""
    scales = [quantity_scale(variant, q) for q in _quantities(variant)]
    lx = np.empty_like(v)
    D = np.empty_like(v)
    with np.errstate(divide="ignore"):
        for j, sc in enumerate(scales):
            lx[:, j] = np.log(sc.inv(v[:, j]))
            D[:, j] = sc.dlog_du(v[:, j])
    return lx.ravel(), D.ravel(), cov


def _log_ratio(L: np.ndarray, lx, D, cov, df: float, alpha: float):
    """Estimate, interval and two-sided p of the log ratio ``L . log x`` (the delta
    method on the scales' covariance ``cov``); all NaN where a value it needs is 0."""
    idx = np.flatnonzero(L)
    if not np.all(np.isfinite(lx[idx])):
        return (math.nan,) * 4
    g = L[idx] * D[idx]
    d = float(L[idx] @ lx[idx])
    se = math.sqrt(max(float(g @ cov[np.ix_(idx, idx)] @ g), 0.0))
    lo, hi = _ci(d, se, df, alpha)
    return d, lo, hi, (_t_two_sided(d / se, df) if se > 0 else 1.0)


def _t_quantile(p: float, df: float) -> float:
    from scipy.special import stdtrit

    return float(stdtrit(df, p))


def _t_two_sided(t: float, df: float) -> float:
    from scipy.special import stdtr

    return max(float(2.0 * stdtr(df, -abs(t))), _P_FLOOR)


def contrast_weights(conditions: Sequence[tuple[str, float]]) -> dict[str, np.ndarray]:
    """Weights over the conditions of each within-subject contrast of :data:`CONTRASTS`
    that the design has (the contrast is ``sum_c w_c log x_c`` of the condition values).

    ``vision`` is EO against EC averaged over the amplitudes both have, ``amplitude``
    the highest amplitude against the lowest averaged over the visions, ``vision:amplitude``
    the difference of the amplitude effects (EO's minus EC's)."""
    conds = [(v, float(a)) for v, a in conditions]
    idx = {c: i for i, c in enumerate(conds)}
    amps = sorted({a for _, a in conds})
    out: dict[str, np.ndarray] = {}
    both = [a for a in amps if ("EO", a) in idx and ("EC", a) in idx]
    if both:
        w = np.zeros(len(conds))
        for a in both:
            w[idx[("EO", a)]] += 1.0 / len(both)
            w[idx[("EC", a)]] -= 1.0 / len(both)
        out["vision"] = w
    within = {}
    if len(amps) >= 2:
        lo, hi = amps[0], amps[-1]
        for v in ("EC", "EO"):
            if (v, lo) in idx and (v, hi) in idx:
                w = np.zeros(len(conds))
                w[idx[(v, hi)]], w[idx[(v, lo)]] = 1.0, -1.0
                within[v] = w
    if within:
        out["amplitude"] = sum(within.values()) / len(within)
    if len(within) == 2:
        out["vision:amplitude"] = within["EO"] - within["EC"]
    for v, w in within.items():
        out[f"amplitude within {v}"] = w
    return {k: out[k] for k in CONTRASTS if k in out}


def _ci(est: float, se: float, df: float, alpha: float) -> tuple[float, float]:
    q = _t_quantile(1.0 - alpha / 2.0, df)
    return est - q * se, est + q * se


def _condition_row(q, vis, amp, u, lo, hi, n, method, scale: Scale) -> dict:
    """A condition value and its interval from its scale."""
    return {
        "parameter": q,
        "vision": vis,
        "amplitude_deg": float(amp),
        "estimate": float(scale.inv(u)),
        "ci_low": float(scale.inv(lo)),
        "ci_high": float(scale.inv(hi)),
        "n_subjects": int(n),
        "method": method,
    }


def _exp(x: float) -> float:
    """``exp`` that says infinity where a float cannot hold it (an interval of a cohort
    too small to bound it)."""
    return math.inf if x >= 709.0 else math.exp(x)  # NaN stays NaN


def _contrast_row(q, name, d, lo, hi, p, method) -> dict:
    """A contrast from its log ratio ``d``, interval ``(lo, hi)`` and p-value."""
    return {
        "parameter": q,
        "contrast": name,
        "ratio": _exp(d),
        "ci_low": _exp(lo),
        "ci_high": _exp(hi),
        "p": p,
        "p_holm": math.nan,
        "method": method,
    }


def _holm_per_contrast(
    rows: list[dict], keys: Sequence[str] = ("method", "contrast")
) -> list[dict]:
    """Holm's adjustment across the parameters of each contrast (as the ANOVA's)."""
    groups: dict[tuple, list[int]] = {}
    for i, r in enumerate(rows):
        groups.setdefault(tuple(r[k] for k in keys), []).append(i)
    for idx in groups.values():
        for i, pa in zip(idx, holm([rows[i]["p"] for i in idx]), strict=True):
            rows[i]["p_holm"] = pa
    return rows


def _boot_ci_p(bs: np.ndarray, alpha: float) -> tuple[float, float, float]:
    """Percentile interval of resampled contrasts and the p-value of 0 by inverting it
    (two-sided; at least ``2 / (resamples + 1)``: never 0).  A resample with a value at
    0 has an infinite log ratio and counts as such; one with two (NaN) is left out."""
    bs = bs[~np.isnan(bs)]
    lo, hi = np.quantile(bs, [alpha / 2.0, 1.0 - alpha / 2.0], method="inverted_cdf")
    n = bs.size
    below = (1 + int(np.sum(bs <= 0.0))) / (n + 1)
    above = (1 + int(np.sum(bs >= 0.0))) / (n + 1)
    return float(lo), float(hi), min(1.0, 2.0 * min(below, above))
