"""The twin's true between-subject spread per parameter and condition: what remains of
the paper's Table 2 variance after the estimation noise the fits add (never below a
stated floor), and the log-normal draws from it."""

from __future__ import annotations

import math
from collections.abc import Mapping

from ..model.parameters import PAPER_TABLE2 as TABLE2

__all__ = [
    "ESTIMATION_NOISE_CV",
    "SPREADS",
    "SPREAD_FLOOR_CV",
    "TWIN_SPREAD",
    "true_cv",
    "twin_spread",
]


def _lognormal(mean: float, std: float) -> tuple[float, float]:
    s2 = math.log(1.0 + (std / mean) ** 2)
    return math.log(mean) - s2 / 2.0, math.sqrt(s2)


#: No parameter's true between-subject spread goes below this coefficient of variation:
#: people differ, even where a fit's estimation noise alone reaches the spread the paper
#: printed.
SPREAD_FLOOR_CV = 0.15


#: Coefficient of variation of the converged variant-ii fits of this twin with every
#: subject at its condition's Table 2 mean (``spread: none``): estimation noise alone,
#: per condition and parameter, over the six calibration cohorts (seeds 7-12, 456 fits;
#: ``python benchmarks/bench_twin.py --spread``).
ESTIMATION_NOISE_CV: dict[tuple[str, float], dict[str, float]] = {
    ("EC", 0.5): {
        "K_P": 0.814,
        "K_D": 1.106,
        "K_PP": 0.613,
        "K_PD": 0.596,
        "K_G": 1.103,
        "delay_s": 0.916,
    },
    ("EC", 1.0): {
        "K_P": 0.79,
        "K_D": 0.974,
        "K_PP": 0.634,
        "K_PD": 0.503,
        "K_G": 1.156,
        "delay_s": 0.751,
    },
    ("EO", 0.5): {
        "K_P": 0.886,
        "K_D": 1.056,
        "K_PP": 0.793,
        "K_PD": 0.738,
        "K_G": 1.023,
        "delay_s": 1.039,
    },
    ("EO", 1.0): {
        "K_P": 0.757,
        "K_D": 0.885,
        "K_PP": 0.855,
        "K_PD": 0.753,
        "K_G": 1.289,
        "delay_s": 0.931,
    },
}


def true_cv(paper_cv: float, noise_cv: float) -> float:
    """``cv_t`` from ``1 + cv_p^2 = (1 + cv_t^2) (1 + cv_n^2)`` (a fitted value as the
    truth times an independent estimation factor), never below the floor."""
    return max(math.sqrt(max((1 + paper_cv**2) / (1 + noise_cv**2) - 1.0, 0.0)), SPREAD_FLOOR_CV)


def twin_spread(
    noise_cv: Mapping[tuple[str, float], Mapping[str, float]],
) -> dict[tuple[str, float], dict[str, float]]:
    """The true spread per condition and parameter that leaves, with the estimation
    noise ``noise_cv``, Table 2's (:func:`true_cv` of each cell)."""
    return {
        c: {k: true_cv(s / m, noise_cv[c][k]) for k, (m, s) in TABLE2[c].items()} for c in TABLE2
    }


#: The twin's true between-subject spread, coefficient of variation per condition and
#: parameter: what remains of Table 2's once the estimation noise
#: (:data:`ESTIMATION_NOISE_CV`) is taken out, never below :data:`SPREAD_FLOOR_CV`.
TWIN_SPREAD: dict[tuple[str, float], dict[str, float]] = twin_spread(ESTIMATION_NOISE_CV)


#: The ``spread`` settings: condition -> parameter -> true coefficient of variation.
SPREADS: dict[str, dict[tuple[str, float], dict[str, float]]] = {
    "calibrated": TWIN_SPREAD,
    "table2": {c: {k: s / m for k, (m, s) in TABLE2[c].items()} for c in TABLE2},
    "none": {c: dict.fromkeys(TABLE2[c], 0.0) for c in TABLE2},
}


def _cell(spread: str, condition: tuple[str, float], parameter: str) -> tuple[float, float]:
    """Table 2's mean of a parameter in a condition and the twin's true std there.

    At an amplitude Table 2 does not have, the mean continues the paper's trend from 0.5
    to 1 deg in the same vision (log-linear in log amplitude: ``m(a) = m(0.5) (m(1) /
    m(0.5))^log2(a / 0.5)``) and the spread is the nearest amplitude's (its coefficient of
    variation): a twin's assumption, not the paper's data."""
    if condition in TABLE2:
        m = TABLE2[condition][parameter][0]
        return m, m * SPREADS[spread][condition][parameter]
    vision, amp = condition[0], float(condition[1])
    lo, hi = (vision, 0.5), (vision, 1.0)
    m_lo, m_hi = TABLE2[lo][parameter][0], TABLE2[hi][parameter][0]
    m = m_lo * (m_hi / m_lo) ** math.log2(amp / 0.5)
    nearest = min((lo, hi), key=lambda c: abs(math.log(amp / c[1])))
    return m, m * SPREADS[spread][nearest][parameter]


def _pooled(parameter: str, spread: str) -> tuple[float, float]:
    """Table 2's mean of a parameter pooled over its four conditions and the std of the
    mixture of the conditions (mean variance plus the variance of the means)."""
    cells = [_cell(spread, c, parameter) for c in TABLE2]
    m = sum(mu for mu, _ in cells) / len(cells)
    var = sum(s * s for _, s in cells) / len(cells) + sum((mu - m) ** 2 for mu, _ in cells) / len(
        cells
    )
    return m, math.sqrt(var)
