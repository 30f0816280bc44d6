"""95% confidence intervals of every fitted parameter of a trial: calibrated local errors.

At the optimum the fit's Jacobian ``J`` of the 22 real FRF residuals with respect to the
log-parameters gives the local covariance ``C = s^2 V diag(1 / sigma^2) V^T`` (``s^2`` the
residual variance, directions along which the model is flat left out:
:func:`headsway.fitting.identifiability`).  The interval of a parameter ``k`` is

    k * exp(+- z_0.975 * c_k * sqrt(C_kk))        (k > 0, in log space)
    k +- z_0.975 * c_k * sqrt(C_kk)               (k at a zero bound, in its unit)

clipped to the variant's bounds.  A linearisation of a badly conditioned model with
structured (not white) residuals does not cover at its nominal level by itself; the
factors ``c_k`` (:data:`CALIBRATION`) are to be measured on a calibration cohort of the
realistic twin (``benchmarks/bench_twin.py``, another seed than the default cohort's)
so that 95% of the intervals cover the true value there; their coverage on the default
cohort is then a test of the calibration, not a fit of it.  At the realistic noise too
few fits are usable for that today (see :data:`CALIBRATION`): the intervals are the
local ones, uncalibrated, and the recovery table's ``coverage`` column shows how they
do.  Only fits that converged with no parameter at a bound get intervals.  The identifiable
combinations ``K_P(1+K_G)`` and ``K_D(1+K_G)`` of a variant without the tilt term get
intervals from the gradient of their logarithm (their calibration is K_P's and K_D's).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from .model import COMBINATIONS, Variant

__all__ = ["CALIBRATION", "CI_COLUMNS", "Z95", "trial_intervals"]

#: z of a two-sided 95% normal interval.
Z95 = 1.959963984540054

#: Inflation of the local standard error per parameter.  Not calibrated (all 1): on the
#: realistic twin only 7 of 76 variant-ii fits of a calibration cohort converge with no
#: parameter at a bound (``benchmarks/bench_twin.py``), too few to measure a factor; the
#: intervals are the plain local ones, and their method says so.
CALIBRATION: dict[str, float] = {
    "K_P": 1.0,
    "K_D": 1.0,
    "K_PP": 1.0,
    "K_PD": 1.0,
    "K_G": 1.0,
    "delay_s": 1.0,
    "theta_G_deg": 1.0,
}

#: Columns of ``results/fits/{cohort}/{variant}.ci.tsv``.
CI_COLUMNS = (
    "subject",
    "vision",
    "amplitude_deg",
    "trial",
    "parameter",
    "estimate",
    "ci_low",
    "ci_high",
    "method",
)


def _interval(est: float, sd: float, log: bool, c: float, lo: float, hi: float):
    w = Z95 * c * sd
    if log:
        w = min(w, 700.0)  # beyond, the interval is the whole range anyway
        a, b = est * math.exp(-w), est * math.exp(w)
    else:
        a, b = est - w, est + w
    return max(a, lo), min(b, hi)


def trial_intervals(
    record: Mapping,
    variant: Variant,
    calibration: Mapping[str, float] = CALIBRATION,
    may_sit_at_bound: tuple[str, ...] = (),
) -> list[dict]:
    """The intervals of one fit (a fit record, :func:`headsway.analysis.fit_record`): a
    row per free parameter, and per identifiable combination of a structurally
    degenerate variant, with ``estimate, ci_low, ci_high, method``.

    A fit that did not converge, or with a parameter at a bound (other than
    ``may_sit_at_bound``: theta_G of a nesting variant at the nested optimum), gets no
    intervals: the linearisation does not hold there, and the method says why."""
    params = record["params"]
    ident = record.get("identifiability")
    rows = []
    calibrated = any(calibration.get(k, 1.0) != 1.0 for k in variant.free)
    base = "local standard error" + (" x calibration" if calibrated else ", not calibrated")
    bound = [k for k in record.get("at_bound", ()) if k not in may_sit_at_bound]
    why = None
    if not record.get("converged", False):
        why = "fit not converged: no interval"
    elif bound:
        why = f"fit at a bound ({', '.join(bound)}): local error not valid, no interval"
    elif not ident or "covariance" not in ident:
        why = "no local error: no interval"
    if why is not None:
        names = list(variant.free) + [
            c for c in COMBINATIONS if c in variant.reported_parameters()[0]
        ]
        for k in names:
            est = (
                float(params[k])
                if k in params
                else float(params[COMBINATIONS[k][0]]) * (1 + float(params["K_G"]))
            )
            rows.append({"parameter": k, "estimate": est, "method": why})
        return rows
    names = list(ident["names"])
    log = list(ident["log_scale"])
    C = np.array(
        [[math.nan if x is None else x for x in row] for row in ident["covariance"]], dtype=float
    )
    structural = set(ident.get("structural", ()))
    reported, bad = variant.reported_parameters()
    for i, k in enumerate(names):
        est = float(params[k])
        sd = math.sqrt(max(C[i, i], 0.0)) if math.isfinite(C[i, i]) else math.inf
        if k in structural or k in bad:
            rows.append(
                {
                    "parameter": k,
                    "estimate": est,
                    "method": "structurally not identifiable: no interval",
                }
            )
            continue
        if not math.isfinite(sd):
            rows.append({"parameter": k, "estimate": est, "method": "no local error"})
            continue
        lo, hi = variant.bound(k)
        a, b = _interval(est, sd, log[i], calibration.get(k, 1.0), lo, hi)
        m = base + ("" if log[i] else ", at a zero bound: in its unit")
        rows.append({"parameter": k, "estimate": est, "ci_low": a, "ci_high": b, "method": m})
    for name, (g, kg) in COMBINATIONS.items():
        if name not in reported or g not in names or kg not in names:
            continue
        i, j = names.index(g), names.index(kg)
        if not (log[i] and log[j]):
            rows.append(
                {
                    "parameter": name,
                    "estimate": float(params[g]) * (1 + float(params[kg])),
                    "method": "a gain at a zero bound: no interval",
                }
            )
            continue
        kgv = float(params[kg])
        grad = np.zeros(len(names))
        grad[i], grad[j] = 1.0, kgv / (1.0 + kgv)  # d log(g (1 + K_G)) / d log(.)
        sd = math.sqrt(max(float(grad @ C @ grad), 0.0))
        est = float(params[g]) * (1.0 + kgv)
        a, b = _interval(est, sd, True, calibration.get(g, 1.0), 0.0, math.inf)
        rows.append({"parameter": name, "estimate": est, "ci_low": a, "ci_high": b, "method": base})
    return rows
