"""Population values per condition, their contrasts within and between cohorts, as rows.

The estimators are :mod:`headsway.statistics.hierarchical` (partial pooling of every
trial's own likelihood) and :mod:`headsway.statistics.two_stage` (the mean of the
per-trial fits, subjects resampled); their scales are :mod:`headsway.statistics.coordinates`
and their contrasts :mod:`headsway.statistics.contrasts`.  Here: the columns of the
population tables (``results/population/{cohort}/{variant}*.tsv`` and the between-cohorts
table), the twin's measured coverage of each quantity (:data:`TWIN_COVERAGE`, which the
report shows beside every value) and the rows of conditions, contrasts, subjects and the
comparison between cohorts.  Validated on linear-Gaussian trials
(``tests/test_population.py``) and on twin cohorts by ``benchmarks/bench_population.py``
(docs/workflow.md, "Population values").
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from .contrasts import (
    _boot_ci_p,
    _ci,
    _condition_row,
    _contrast_row,
    _holm_per_contrast,
    _log_ratio,
    _log_ratio_cov,
    _t_two_sided,
    contrast_weights,
)
from .coordinates import (
    _quantities,
    quantity_scale,
)
from .hierarchical import Hierarchical, _value_cov
from .settings import PopulationSettings
from .two_stage import TwoStage

__all__ = [
    "BETWEEN_COLUMNS",
    "CONTRAST_COLUMNS",
    "COVERAGE_TARGET",
    "POPULATION_COLUMNS",
    "SUBJECT_COLUMNS",
    "TWIN_COVERAGE",
    "TWIN_WIDTH",
    "UNDEFINED_RATIO",
    "UNINFORMATIVE_WIDTH",
    "PopulationSettings",
    "between_cohort_rows",
    "condition_rows",
    "contrast_rows",
    "subject_rows",
]

#: Columns of ``results/population/{cohort}/{variant}.tsv``.
POPULATION_COLUMNS = (
    "parameter",
    "vision",
    "amplitude_deg",
    "estimate",
    "ci_low",
    "ci_high",
    "n_subjects",
    "method",
)
#: Columns of ``{variant}.contrasts.tsv`` (``between_cohorts.tsv`` adds ``variant`` and
#: ``cohort`` in front).
CONTRAST_COLUMNS = ("parameter", "contrast", "ratio", "ci_low", "ci_high", "p", "p_holm", "method")
#: Columns of ``{variant}.subjects.tsv``: the shrunken estimate of every subject in every
#: condition it was recorded in.
SUBJECT_COLUMNS = (
    "subject",
    "vision",
    "amplitude_deg",
    "trial",
    "parameter",
    "estimate",
    "ci_low",
    "ci_high",
)

#: Columns of ``results/population/between_cohorts.tsv``.
BETWEEN_COLUMNS = ("variant", "cohort", *CONTRAST_COLUMNS)

#: Coverage of the true condition values by the 95% intervals on the realistic twin, per
#: method and quantity of variant ii: ``python benchmarks/bench_population.py --seeds 20``
#: (seeds 300-319, the default cohort's settings otherwise, its true spread the
#: calibrated one, 80 condition cells each).
#: Where it is below 0.9 the estimate is biased on the twin or its interval too narrow;
#: the report shows it beside every population value.
TWIN_COVERAGE: dict[str, dict[str, float]] = {
    "hierarchical": {
        "K_P": 0.85,
        "K_D": 0.86,
        "K_PP": 0.74,
        "K_PD": 0.86,
        "K_G": 0.96,
        "delay_s": 0.70,
        "K_P(1+K_G)": 0.95,
        "K_D(1+K_G)": 0.93,
    },
    "two-stage": {
        "K_P": 0.65,
        "K_D": 0.74,
        "K_PP": 0.78,
        "K_PD": 0.91,
        "K_G": 0.94,
        "delay_s": 0.76,
        "K_P(1+K_G)": 0.91,
        "K_D(1+K_G)": 0.85,
    },
}

#: The share of the twin's true condition values a quantity's 95% intervals must hold
#: for its population values to be read as the population's (the report marks the rest).
COVERAGE_TARGET = 0.9

#: Median width of the hierarchical 95% intervals on the twin (same runs), on each
#: quantity's scale (log units of ``x + s``, seconds for the delay): an interval that
#: spans more than a factor of 10 (:data:`UNINFORMATIVE_WIDTH`) holds the truth because
#: it holds almost anything.
TWIN_WIDTH: dict[str, float] = {
    "K_P": 1.62,
    "K_D": 1.68,
    "K_PP": 0.77,
    "K_PD": 0.63,
    "K_G": 4.43,
    "delay_s": 0.056,
    "K_P(1+K_G)": 0.33,
    "K_D(1+K_G)": 0.47,
}
UNINFORMATIVE_WIDTH = math.log(10.0)


# ------------------------------------------------------------------ coordinates


# ------------------------------------------------------------------ the trials


# ------------------------------------------------------------------ the estimator


# ------------------------------------------------------------------ what is reported


#: Note of a contrast table whose ratio is undefined somewhere.
UNDEFINED_RATIO = "nan: a ratio with a condition value at 0 (its bound) is not defined"


def condition_rows(est: Hierarchical | TwoStage, alpha: float = 0.05) -> list[dict]:
    """Rows of :data:`POPULATION_COLUMNS`: every condition's population value of every
    reported quantity with its ``1 - alpha`` interval (Student's t on its scale)."""
    if isinstance(est, TwoStage):
        return est.condition_rows(alpha)
    v, cov = _value_cov(est)
    variant = est.coords.variant
    se = np.sqrt(np.maximum(np.diag(cov), 0.0)).reshape(v.shape)
    rows = []
    for j, q in enumerate(_quantities(variant)):
        sc = quantity_scale(variant, q)
        for c, (vis, amp) in enumerate(est.conditions):
            lo, hi = _ci(v[c, j], se[c, j], est.df, alpha)
            n = est.n_subjects(c)
            rows.append(_condition_row(q, vis, amp, v[c, j], lo, hi, n, "hierarchical", sc))
    return rows


def contrast_rows(est: Hierarchical | TwoStage, alpha: float = 0.05) -> list[dict]:
    """Rows of :data:`CONTRAST_COLUMNS`: each within-subject contrast of each quantity as
    a ratio of condition values, its ``1 - alpha`` interval, its p-value (two-sided,
    never 0) and Holm's across the parameters of the contrast."""
    if isinstance(est, TwoStage):
        return _holm_per_contrast(est.contrast_rows(alpha))
    variant = est.coords.variant
    lx, D, cov = _log_ratio_cov(variant, *_value_cov(est))
    names = _quantities(variant)
    rows = []
    for cname, w in contrast_weights(est.conditions).items():
        for j, q in enumerate(names):
            L = np.zeros(lx.size)
            L[np.arange(len(w)) * len(names) + j] = w
            d, lo, hi, p = _log_ratio(L, lx, D, cov, est.df, alpha)
            rows.append(_contrast_row(q, cname, d, lo, hi, p, "hierarchical"))
    return _holm_per_contrast(rows)


def subject_rows(h: Hierarchical, alpha: float = 0.05) -> list[dict]:
    """Rows of :data:`SUBJECT_COLUMNS`: every trial's shrunken estimate of each
    coordinate (its posterior under the population model) with the ``1 - alpha``
    posterior interval (normal on the coordinate's scale)."""
    from scipy.special import ndtri

    z = float(ndtri(1.0 - alpha / 2.0))
    rows = []
    for k in range(h.trial_mean.shape[0]):
        vis, amp = h.conditions[h.trial_condition[k]]
        for j, q in enumerate(h.coords.names):
            m, sd = h.trial_mean[k, j], math.sqrt(max(h.trial_cov[k, j, j], 0.0))
            sc = h.coords.scales[j]
            rows.append(
                {
                    "subject": h.subjects[h.trial_subject[k]],
                    "vision": vis,
                    "amplitude_deg": float(amp),
                    "trial": int(h.trial_number[k]),
                    "parameter": q,
                    "estimate": float(sc.inv(m)),
                    "ci_low": float(sc.inv(m - z * sd)),
                    "ci_high": float(sc.inv(m + z * sd)),
                }
            )
    return rows


# ------------------------------------------------------------------ the two-stage reference


# ------------------------------------------------------------------ between cohorts
def between_cohort_rows(
    estimates: Mapping[str, Hierarchical | TwoStage], reference: str, alpha: float = 0.05
) -> list[dict]:
    """Rows of ``cohort`` + :data:`CONTRAST_COLUMNS`: each cohort's population values
    against the reference cohort's (contrast ``cohort``: the log ratio averaged over the
    conditions both have).  Hierarchical: Wald with Welch-Satterthwaite degrees of
    freedom (independent cohorts); two-stage: each cohort's subjects resampled on their
    own.  Holm across the parameters per cohort and method."""
    ref = estimates[reference]
    rows = []
    for name, est in estimates.items():
        if name == reference:
            continue
        shared = [c for c in ref.conditions if c in est.conditions]
        if not shared:
            continue
        ia = [est.conditions.index(c) for c in shared]
        ib = [ref.conditions.index(c) for c in shared]
        if isinstance(est, TwoStage):
            la, lb = est.log_values(est.means()), ref.log_values(ref.means())
            ba = np.stack([est.log_values(m) for m in est.resampled_means])
            bb = np.stack([ref.log_values(m) for m in ref.resampled_means])
            n = min(ba.shape[0], bb.shape[0])
            for q in (q for q in est.names if q in ref.names):
                a, b = est.names.index(q), ref.names.index(q)
                d = float(np.mean(la[ia, a]) - np.mean(lb[ib, b]))
                if not math.isfinite(d):  # a condition value at 0
                    rows.append(
                        {
                            "cohort": name,
                            **_contrast_row(q, "cohort", *(math.nan,) * 4, "two-stage"),
                        }
                    )
                    continue
                with np.errstate(invalid="ignore"):
                    bs = ba[:n][:, ia, a].mean(axis=1) - bb[:n][:, ib, b].mean(axis=1)
                rows.append(
                    {
                        "cohort": name,
                        **_contrast_row(q, "cohort", d, *_boot_ci_p(bs, alpha), "two-stage"),
                    }
                )
            continue
        la, da, ca = _log_ratio_cov(est.coords.variant, *_value_cov(est))
        lb, db, cb = _log_ratio_cov(ref.coords.variant, *_value_cov(ref))
        qa, qb = _quantities(est.coords.variant), _quantities(ref.coords.variant)
        for q in (q for q in qa if q in qb):
            xa = np.array(ia) * len(qa) + qa.index(q)
            xb = np.array(ib) * len(qb) + qb.index(q)
            if not (np.all(np.isfinite(la[xa])) and np.all(np.isfinite(lb[xb]))):
                rows.append(
                    {"cohort": name, **_contrast_row(q, "cohort", *(math.nan,) * 4, "hierarchical")}
                )
                continue
            ga, gb = da[xa] / len(shared), db[xb] / len(shared)
            v1 = float(ga @ ca[np.ix_(xa, xa)] @ ga)
            v2 = float(gb @ cb[np.ix_(xb, xb)] @ gb)
            df = (v1 + v2) ** 2 / (v1**2 / est.df + v2**2 / ref.df) if v1 + v2 > 0 else 1.0
            d = float(np.mean(la[xa]) - np.mean(lb[xb]))
            se = math.sqrt(max(v1 + v2, 0.0))
            lo, hi = _ci(d, se, df, alpha)
            p = _t_two_sided(d / se, df) if se > 0 else 1.0
            rows.append(
                {"cohort": name, **_contrast_row(q, "cohort", d, lo, hi, p, "hierarchical")}
            )
    return _holm_per_contrast(rows, ("cohort", "method"))
