"""95% intervals of every fitted parameter of a trial, calibrated on the realistic twin.

At the paper's error level most fits stop at a bound of some parameter (docs/workflow.md,
"The digital twin"), where a local linearisation (the Jacobian's covariance) says nothing:
its errors there are tiny while the estimates are far off.  The interval used here is
an error band measured on the twin instead.  On calibration cohorts of the realistic
twin (other seeds than the default cohort's; ``benchmarks/bench_twin.py``) the error of
each parameter, on the scale ``u = log(x + s_k)`` (``s_k`` a small per-parameter shift,
:meth:`headsway.model.variants.Variant.zero_step`, so that a gain at 0 has a place), divided by
the fit's own error ``E`` (the noise of the trial shows in it), has a 95% quantile
``q_k`` (:data:`BAND`).  A trial's interval is then

    exp(u(x_hat) -+ q_k E) - s_k          clipped to the variant's bounds

and holds the true value in 95% of the calibration trials by construction; its coverage
on the default cohort is a test of it (``tests/test_report.py``).  It assumes data whose
errors behave as the twin's.  Bands are measured per built-in variant (:data:`BAND`); a
variant of the user's borrows, per parameter, a built-in variant's band (the reference
variant's first), and its method says whose.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from .parameters import COMBINATIONS
from .variants import Variant

__all__ = [
    "BAND",
    "BAND_SHIFT",
    "CALIBRATION_SEEDS",
    "CI_COLUMNS",
    "band_error",
    "log_shift",
    "trial_intervals",
]

#: The seeds of the calibration cohorts (the default cohort's is 2024).
CALIBRATION_SEEDS: tuple[int, ...] = (7, 8, 9, 10, 11, 12)

#: Shift of the log scale of the combinations (those of the parameters are their
#: variant's ``zero_step``).
BAND_SHIFT: dict[str, float] = {"K_P(1+K_G)": 1.0, "K_D(1+K_G)": 0.2}

#: 95% quantile of ``|log(x_hat + s) - log(x + s)| / E`` per variant and parameter on the
#: calibration cohorts (``python benchmarks/bench_twin.py --calibrate``: the default
#: cohort's settings with the seeds :data:`CALIBRATION_SEEDS`, every fit of every variant:
#: 456 fits per variant and parameter; the weighted fits with the bounded polish, K_G <= 10;
#: the re-calibrated twin, its true spread ``cohort.TWIN_SPREAD``).
#: The truth is made by variant ii; another variant's band measures its error against
#: that truth, misspecification included.
BAND: dict[str, dict[str, float]] = {
    "i": {
        "K_PP": 1.254,
        "K_PD": 1.143,
        "delay_s": 1.111,
        "K_P(1+K_G)": 0.3502,
        "K_D(1+K_G)": 0.8798,
    },
    "ii": {
        "K_P": 0.9026,
        "K_D": 1.073,
        "K_PP": 0.8826,
        "K_PD": 1.32,
        "K_G": 1.911,
        "delay_s": 1.264,
        "K_P(1+K_G)": 0.3789,
        "K_D(1+K_G)": 1.139,
    },
    "iii": {
        "K_P": 0.9428,
        "K_D": 1.122,
        "K_PP": 0.9144,
        "K_PD": 1.303,
        "K_G": 1.936,
        "delay_s": 1.263,
        "theta_G_deg": 2.665,
        "K_P(1+K_G)": 1.083,
        "K_D(1+K_G)": 1.442,
    },
    "ii_ht": {
        "K_P": 0.8787,
        "K_D": 1.079,
        "K_PP": 1.77,
        "K_PD": 1.36,
        "K_G": 1.649,
        "delay_s": 1.21,
        "K_P(1+K_G)": 0.5436,
        "K_D(1+K_G)": 0.8841,
    },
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


def log_shift(name: str, variant: Variant) -> float:
    """The shift ``s`` of a quantity's scale ``log(x + s)``: a combination's
    :data:`BAND_SHIFT`, a parameter's zero step."""
    return BAND_SHIFT[name] if name in BAND_SHIFT else variant.zero_step(name)


def band_error(name: str, estimate: float, true: float, error: float, variant: Variant) -> float:
    """The calibration statistic of one fit: ``|u(x_hat) - u(x)| / E``."""
    s = log_shift(name, variant)
    return abs(math.log(estimate + s) - math.log(true + s)) / error


def _estimates(params: Mapping[str, float], variant: Variant) -> dict[str, float]:
    out = {k: float(params[k]) for k in variant.free}
    reported = variant.reported_parameters()[0]
    for name, (g, kg) in COMBINATIONS.items():
        if name in reported:
            out[name] = float(params[g]) * (1.0 + float(params[kg]))
    return out


def trial_intervals(
    record: Mapping, variant: Variant, band: Mapping[str, Mapping[str, float]] | None = None
) -> list[dict]:
    """The intervals of one fit (a fit record, :func:`headsway.model.analysis.fit_record`): a
    row per free parameter, and per identifiable combination of a structurally
    degenerate variant, with ``estimate, ci_low, ci_high, method``.  A structurally
    non-identifiable parameter gets no interval."""
    error = float(record["error"])
    bad = set(variant.reported_parameters()[1])
    bands = BAND if band is None else band
    how = "twin-calibrated 95% band, scaled by the fit error"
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
        source = _band_of(bands, variant.name, k)
        if source is None:
            why = "no band measured for this parameter: no interval"
            rows.append({"parameter": k, "estimate": est, "method": why})
            continue
        s = log_shift(k, variant)
        w = min(bands[source][k] * error, 700.0)
        lo, hi = variant.reported_range(k)
        a = max(math.exp(math.log(est + s) - w) - s, lo)
        b = min(math.exp(math.log(est + s) + w) - s, hi)
        m = how if source == variant.name else f"{how} (the band of variant {source})"
        rows.append({"parameter": k, "estimate": est, "ci_low": a, "ci_high": b, "method": m})
    return rows


def _band_of(bands: Mapping[str, Mapping[str, float]], variant: str, k: str) -> str | None:
    """The variant whose band a parameter uses: its own, else (a variant of the user's)
    the first built-in one that has it, the reference variant first."""
    if k in bands.get(variant, {}):
        return variant
    if variant in bands:
        return None
    for v in ("ii", "iii", "i", "ii_ht"):
        if k in bands.get(v, {}):
            return v
    return None
