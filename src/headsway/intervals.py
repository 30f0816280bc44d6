"""95% intervals of every fitted parameter of a trial, calibrated on the realistic twin.

At the paper's error level most fits stop at a bound of some parameter (README, "The
digital twin"), where a local linearisation (the Jacobian's covariance) says nothing:
its errors there are tiny while the estimates are far off.  The interval used here is
an error band measured on the twin instead.  On calibration cohorts of the realistic
twin (other seeds than the default cohort's; ``benchmarks/bench_twin.py``) the error of
each parameter, on the scale ``u = log(x + s_k)`` (``s_k`` a small per-parameter shift,
:meth:`headsway.model.Variant.zero_step`, so that a gain at 0 has a place), divided by
the fit's own error ``E`` (the noise of the trial shows in it), has a 95% quantile
``q_k`` (:data:`BAND`).  A trial's interval is then

    exp(u(x_hat) -+ q_k E) - s_k          clipped to the variant's bounds

and holds the true value in 95% of the calibration trials by construction; its coverage
on the default cohort is a test of it (``tests/test_report.py``).  It assumes data whose
errors behave as the twin's, and it is measured for variant ii (the twin's own model);
other variants use the same bands (their method says so).  A parameter with no measured
band (theta_G of iii, the combinations of variant i) gets no interval.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from .model import COMBINATIONS, Variant

__all__ = ["BAND", "BAND_SHIFT", "CALIBRATION_SEEDS", "CI_COLUMNS", "band_error", "trial_intervals"]

#: The seeds of the calibration cohorts (the default cohort's is 2024).
CALIBRATION_SEEDS: tuple[int, ...] = (7, 8, 9, 10)

#: Shift of the log scale of the combinations (those of the parameters are their
#: variant's ``zero_step``).
BAND_SHIFT: dict[str, float] = {"K_P(1+K_G)": 1.0, "K_D(1+K_G)": 0.2}

#: 95% quantile of ``|log(x_hat + s) - log(x + s)| / E`` per parameter on the
#: calibration cohorts (``python benchmarks/bench_twin.py --calibrate``: 4 cohorts of
#: 19 subjects, 304 variant-ii fits of the realistic twin).
BAND: dict[str, float] = {
    "K_P": 1.259,
    "K_D": 1.295,
    "K_PP": 1.036,
    "K_PD": 1.4,
    "K_G": 3.066,
    "delay_s": 1.193,
    # theta_G (variant iii) and the combinations (variant i) are not fitted in variant ii:
    # no band measured, no interval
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


def _shift(name: str, variant: Variant) -> float:
    return BAND_SHIFT[name] if name in BAND_SHIFT else variant.zero_step(name)


def band_error(name: str, estimate: float, true: float, error: float, variant: Variant) -> float:
    """The calibration statistic of one fit: ``|u(x_hat) - u(x)| / E``."""
    s = _shift(name, variant)
    return abs(math.log(estimate + s) - math.log(true + s)) / error


def _estimates(params: Mapping[str, float], variant: Variant) -> dict[str, float]:
    out = {k: float(params[k]) for k in variant.free}
    reported = variant.reported_parameters()[0]
    for name, (g, kg) in COMBINATIONS.items():
        if name in reported:
            out[name] = float(params[g]) * (1.0 + float(params[kg]))
    return out


def trial_intervals(
    record: Mapping, variant: Variant, band: Mapping[str, float] = BAND
) -> list[dict]:
    """The intervals of one fit (a fit record, :func:`headsway.analysis.fit_record`): a
    row per free parameter, and per identifiable combination of a structurally
    degenerate variant, with ``estimate, ci_low, ci_high, method``.  A structurally
    non-identifiable parameter gets no interval."""
    error = float(record["error"])
    bad = set(variant.reported_parameters()[1])
    own = variant.name == "ii"
    how = "twin-calibrated 95% band, scaled by the fit error" + (
        "" if own else " (calibrated for variant ii)"
    )
    rows = []
    for k, est in _estimates(record["params"], variant).items():
        if k in bad:
            rows.append(
                {
                    "parameter": k,
                    "estimate": est,
                    "method": "structurally not identifiable: no interval",
                }
            )
            continue
        if k not in band:
            rows.append(
                {"parameter": k, "estimate": est, "method": "no band measured: no interval"}
            )
            continue
        s = _shift(k, variant)
        w = min(band[k] * error, 700.0)
        lo, hi = variant.bound(k) if k in variant.free else (0.0, math.inf)
        a = max(math.exp(math.log(est + s) - w) - s, lo)
        b = min(math.exp(math.log(est + s) + w) - s, hi)
        rows.append({"parameter": k, "estimate": est, "ci_low": a, "ci_high": b, "method": how})
    return rows
