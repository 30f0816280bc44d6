"""How well the fits recover a synthetic cohort's true parameters (bias, correlation,
identifiability at the cohort's own noise), the fits' spread against the paper's Table 2
(coefficients of variation) and the dispersion of the fits' weighted chi-square."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..model.parameters import COMBINATIONS, CONDITIONS
from .settings import RecoverySettings, StatisticsSettings
from .trials import trial_key, with_combinations

__all__ = ["Dispersion", "Recovery", "Table2Cell", "dispersion", "recovery", "table2_check"]


@dataclass(frozen=True)
class Dispersion:
    """Spread of one parameter in one condition: mean, std (n - 1), CV = std / |mean|."""

    vision: str
    amplitude_deg: float
    parameter: str
    n: int
    mean: float
    std: float
    cv: float


def dispersion(
    rows: Sequence[Mapping],
    parameters: Sequence[str],
    conditions: Sequence[tuple[str, float]] = CONDITIONS,
) -> list[Dispersion]:
    """Coefficient of variation of each parameter per condition (NaN below two trials or
    at a zero mean: nothing to divide by)."""
    out = []
    for vis, amp in conditions:
        sel = [r for r in rows if r["vision"] == vis and float(r["amplitude_deg"]) == amp]
        for k in parameters:
            x = np.array([float(r[k]) for r in sel])
            m = float(np.mean(x)) if x.size else math.nan
            sd = float(np.std(x, ddof=1)) if x.size > 1 else math.nan
            cv = sd / abs(m) if x.size > 1 and m != 0 else math.nan
            out.append(Dispersion(vis, float(amp), k, int(x.size), m, sd, cv))
    return out


@dataclass(frozen=True)
class Recovery:
    """Fitted against true values of one parameter over a set of trials.

    ``bias`` and ``rmse`` are in the parameter's unit; ``median_rel_error`` is the median
    of ``|fit - true| / |true|``; ``correlation`` is Pearson's r between fitted and true.
    """

    parameter: str
    subset: str
    n: int
    bias: float
    rmse: float
    median_rel_error: float
    correlation: float
    identifiable: bool
    message: str = ""


def recovery(
    fitted: Sequence[Mapping],
    truth: Sequence[Mapping],
    parameters: Sequence[str],
    *,
    max_median_rel_error: float = RecoverySettings.max_median_rel_error,
    min_correlation: float = RecoverySettings.min_correlation,
) -> list[Recovery]:
    """Bias, RMSE, median relative error and correlation of fitted against true values,
    over all trials and per amplitude.

    A parameter counts as *identifiable* by the design (in that subset) when its median
    relative error is at most ``max_median_rel_error`` and the fits follow the true
    between-trial variation (``correlation >= min_correlation``, i.e. the truth explains
    about half the variance of the fits or more).  Combination columns
    (:data:`COMBINATIONS`) are computed on both sides when asked for.

    Raises
    ------
    ValueError
        If a fitted trial has no true values (names the trial).
    """
    need_comb = any(k in COMBINATIONS for k in parameters)
    if need_comb:
        fitted, truth = with_combinations(fitted), with_combinations(truth)
    true_by = {trial_key(r): r for r in truth}
    pairs = []
    for r in fitted:
        k = trial_key(r)
        if k not in true_by:
            raise ValueError(f"recovery: fitted trial {k} is not in the truth table")
        pairs.append((k, r, true_by[k]))
    subsets = [("all", lambda k: True)]
    for a in sorted({k[2] for k, _, _ in pairs}):
        subsets.append((f"{a:g} deg", lambda k, a=a: k[2] == a))
    out = []
    for name, sel in subsets:
        chosen = [(r, t) for k, r, t in pairs if sel(k)]
        for p in parameters:
            f = np.array([float(r[p]) for r, _ in chosen])
            t = np.array([float(tt[p]) for _, tt in chosen])
            n = int(f.size)
            if n < 3:
                out.append(
                    Recovery(
                        p,
                        name,
                        n,
                        math.nan,
                        math.nan,
                        math.nan,
                        math.nan,
                        False,
                        f"{n} trial(s): too few to judge",
                    )
                )
                continue
            err = f - t
            nz = t != 0
            rel = float(np.median(np.abs(err[nz]) / np.abs(t[nz]))) if nz.any() else math.nan
            msg = ""
            if np.ptp(t) == 0 or np.ptp(f) == 0:
                r_ = math.nan
                msg = "the same true or fitted value in every trial: no correlation"
            else:
                r_ = float(np.corrcoef(f, t)[0, 1])
            ident = bool(
                math.isfinite(rel)
                and rel <= max_median_rel_error
                and math.isfinite(r_)
                and r_ >= min_correlation
            )
            out.append(
                Recovery(
                    p,
                    name,
                    n,
                    float(np.mean(err)),
                    float(np.sqrt(np.mean(err**2))),
                    rel,
                    r_,
                    ident,
                    msg,
                )
            )
    return out


@dataclass(frozen=True)
class Table2Cell:
    """One cell mean of a fitted Table 2 against the paper's."""

    vision: str
    amplitude_deg: float
    parameter: str
    n: int
    mean: float
    se: float
    paper_mean: float
    z: float
    within: bool
    identifiable: bool


def table2_check(
    rows: Sequence[Mapping],
    paper: Mapping[tuple[str, float], Mapping[str, tuple[float, float]]],
    identifiable: Callable[[str, float], bool],
    n_se: float = StatisticsSettings.table2_n_se,
) -> tuple[list[Table2Cell], float]:
    """Cell means against the paper's: ``|mean - paper| <= n_se * std / sqrt(n)``.

    Parameters
    ----------
    rows
        Fit-table rows.
    paper
        condition -> parameter -> (mean, std), e.g. :data:`headsway.model.parameters.PAPER_TABLE2`.
    identifiable
        ``(parameter, amplitude_deg) -> bool`` from the recovery audit.

    Returns
    -------
    cells, share
        Every cell, and the share within ``n_se`` standard errors among the identifiable
        cells (NaN if none is identifiable).
    """
    cells = []
    for (vis, amp), params in paper.items():
        sel = [r for r in rows if r["vision"] == vis and float(r["amplitude_deg"]) == amp]
        for k, (pm, _) in params.items():
            x = np.array([float(r[k]) for r in sel])
            n = int(x.size)
            m = float(np.mean(x)) if n else math.nan
            se = float(np.std(x, ddof=1)) / math.sqrt(n) if n > 1 else math.nan
            z = (m - pm) / se if n > 1 and se > 0 else math.nan
            cells.append(
                Table2Cell(
                    vis,
                    amp,
                    k,
                    n,
                    m,
                    se,
                    pm,
                    z,
                    bool(math.isfinite(z) and abs(z) <= n_se),
                    bool(identifiable(k, amp)),
                )
            )
    chosen = [c for c in cells if c.identifiable]
    share = sum(c.within for c in chosen) / len(chosen) if chosen else math.nan
    return cells, share
