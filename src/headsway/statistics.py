"""Statistics of the fitted parameters: the paper's ANOVA and its within-vision contrasts.

* :func:`rm_anova` -- two-way repeated-measures ANOVA, vision x amplitude within subjects
  (statsmodels ``AnovaRM``), with partial eta squared.  Subjects lacking a condition are
  dropped from the test and named in the result.
* :func:`amplitude_effect` -- the amplitude effect within one vision condition (a one-way
  repeated-measures ANOVA with two levels, F = t^2 of the paired t-test), the paper's
  "K_PP larger at 0.5 deg with EC, p = 0.04; EO p = 0.24".
* :func:`holm` -- Holm's step-down adjustment across parameters.

Degenerate input (fewer than two complete subjects, a parameter constant across trials)
gives a result with a ``message`` and no statistics instead of an exception, so a report
can say why a test is missing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "AnovaResult",
    "AuditRow",
    "aic",
    "amplitude_effect",
    "holm",
    "rm_anova",
    "variant_audit",
]


@dataclass(frozen=True)
class Effect:
    """One F test: F, its degrees of freedom, p and partial eta squared."""

    F: float
    df_num: float
    df_den: float
    p: float
    partial_eta2: float


@dataclass(frozen=True)
class AnovaResult:
    """Result of a repeated-measures test on one parameter.

    ``effects`` maps the effect's name (``vision``, ``amplitude``, ``vision:amplitude``)
    to its :class:`Effect`; empty when ``message`` says why no test was possible.
    """

    parameter: str
    n_subjects: int
    dropped: tuple[str, ...] = ()
    effects: dict[str, Effect] = field(default_factory=dict)
    message: str = ""


def _cells(rows: Sequence[Mapping], parameter: str, conditions: Sequence[tuple[str, float]]):
    """subject -> condition -> mean value (trials of a condition averaged)."""
    by: dict[str, dict[tuple[str, float], list[float]]] = {}
    for r in rows:
        key = (str(r["vision"]), float(r["amplitude_deg"]))
        if key in conditions:
            by.setdefault(str(r["subject"]), {}).setdefault(key, []).append(float(r[parameter]))
    return {s: {c: float(np.mean(v)) for c, v in d.items()} for s, d in by.items()}


def _complete(rows, parameter, conditions, what: str):
    """Per-subject cell means of the subjects having every condition, those dropped, and
    a result standing for the test when fewer than two subjects remain."""
    cells = _cells(rows, parameter, conditions)
    keep = sorted(s for s, d in cells.items() if all(c in d for c in conditions))
    dropped = tuple(sorted(s for s in cells if s not in keep))
    early = None
    if len(keep) < 2:
        early = AnovaResult(
            parameter, len(keep), dropped, message=f"{len(keep)} subject(s) with {what}: no test"
        )
    return cells, keep, dropped, early


def rm_anova(
    rows: Sequence[Mapping],
    parameter: str,
    visions: Sequence[str] = ("EC", "EO"),
    amplitudes: Sequence[float] = (0.5, 1.0),
) -> AnovaResult:
    """Two-way repeated-measures ANOVA (vision x amplitude within subjects) of one parameter.

    Parameters
    ----------
    rows
        Fit-table rows with ``subject, vision, amplitude_deg`` and the parameter.
    parameter
        Column to test.
    """
    conditions = [(v, float(a)) for v in visions for a in amplitudes]
    cells, keep, dropped, early = _complete(rows, parameter, conditions, "all four conditions")
    if early is not None:
        return early
    vals = np.array([[cells[s][c] for c in conditions] for s in keep])
    if np.ptp(vals) == 0:
        return AnovaResult(
            parameter, len(keep), dropped, message=f"{parameter} is constant across trials: no test"
        )
    import pandas as pd
    from statsmodels.stats.anova import AnovaRM

    df = pd.DataFrame(
        [
            {"subject": s, "vision": c[0], "amplitude": f"{c[1]:g}", "y": cells[s][c]}
            for s in keep
            for c in conditions
        ]
    )
    try:
        table = AnovaRM(df, "y", "subject", within=["vision", "amplitude"]).fit().anova_table
    except (ValueError, np.linalg.LinAlgError) as exc:
        return AnovaResult(parameter, len(keep), dropped, message=f"AnovaRM failed: {exc}")
    effects = {}
    for name, row in table.iterrows():
        F, d1, d2 = float(row["F Value"]), float(row["Num DF"]), float(row["Den DF"])
        p = float(row["Pr > F"])
        eta = F * d1 / (F * d1 + d2) if math.isfinite(F) else math.nan
        effects[str(name)] = Effect(F, d1, d2, p, eta)
    return AnovaResult(parameter, len(keep), dropped, effects)


def amplitude_effect(
    rows: Sequence[Mapping], parameter: str, vision: str, amplitudes: Sequence[float] = (0.5, 1.0)
) -> AnovaResult:
    """Amplitude effect within one vision condition (paired, F = t^2)."""
    conditions = [(vision, float(a)) for a in amplitudes]
    cells, keep, dropped, early = _complete(rows, parameter, conditions, "both amplitudes")
    if early is not None:
        return early
    d = np.array([cells[s][conditions[0]] - cells[s][conditions[1]] for s in keep])
    n = d.size
    sd = float(np.std(d, ddof=1))
    if sd == 0:
        return AnovaResult(
            parameter,
            n,
            dropped,
            message=f"{parameter}: identical differences in every subject: no test",
        )
    t = float(np.mean(d)) / (sd / math.sqrt(n))
    from scipy.stats import f as fdist

    F = t * t
    p = float(fdist.sf(F, 1, n - 1))
    return AnovaResult(
        parameter, n, dropped, {"amplitude": Effect(F, 1.0, float(n - 1), p, F / (F + n - 1))}
    )


def holm(p: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p values (NaN entries kept as NaN, not counted)."""
    p = np.asarray(p, dtype=float)
    ok = np.flatnonzero(np.isfinite(p))
    out = np.full(p.size, np.nan)
    order = ok[np.argsort(p[ok], kind="stable")]
    m = order.size
    running = 0.0
    for k, i in enumerate(order):
        running = max(running, min(1.0, (m - k) * p[i]))
        out[i] = running
    return out.tolist()


@dataclass(frozen=True)
class AuditRow:
    """A variant's fit quality over a cohort."""

    variant: str
    n: int
    mean_error: float
    median_error: float
    mean_aic: float
    wilcoxon_vs: str
    wilcoxon_n: int
    wilcoxon_p: float
    median_difference: float
    message: str = ""


def aic(error: float, n_free: int, n_values: int = 22) -> float:
    """Akaike's criterion of one fit from its residual norm.

    The objective's error is the 2-norm of the ``n_values`` real residuals (11 complex
    band values), so ``RSS = error^2`` and ``AIC = n ln(RSS / n) + 2 k``.
    """
    rss = max(float(error) ** 2, 1e-300)
    return n_values * math.log(rss / n_values) + 2 * n_free


def variant_audit(
    errors: Mapping[str, Mapping[tuple, float]],
    n_free: Mapping[str, int],
    reference: str,
    tie_tolerance: float = 1e-5,
) -> list[AuditRow]:
    """Mean and median error, mean AIC, and the paired Wilcoxon signed-rank test of each
    variant's per-trial errors against ``reference``'s.

    Parameters
    ----------
    errors
        variant -> trial key -> error.
    n_free
        variant -> number of free parameters.
    reference
        Variant the others are compared with (the paper's: ``ii``).
    tie_tolerance
        Paired differences smaller than this count as ties (dropped by the signed-rank
        test): the two simulators agree to ~1e-6 in the error, so a nesting variant that
        only reproduces its nested optimum differs by numerics, not by fit.
    """
    from scipy.stats import wilcoxon

    out = []
    ref = errors.get(reference, {})
    for v, e in errors.items():
        vals = np.array(list(e.values()), dtype=float)
        if vals.size == 0:
            out.append(
                AuditRow(
                    v,
                    0,
                    math.nan,
                    math.nan,
                    math.nan,
                    reference,
                    0,
                    math.nan,
                    math.nan,
                    "no fitted trials",
                )
            )
            continue
        a = float(np.mean([aic(x, n_free[v]) for x in vals]))
        keys = sorted(set(e) & set(ref))
        d = np.array([e[k] - ref[k] for k in keys])
        d[np.abs(d) < tie_tolerance] = 0.0
        p, med, msg = math.nan, math.nan, ""
        if v == reference:
            msg = "reference"
        elif np.count_nonzero(d) < 2:
            msg = f"no paired differences above {tie_tolerance:g} (n = {len(keys)})"
        else:
            p = float(wilcoxon(d, zero_method="wilcox").pvalue)
            med = float(np.median(d))
        out.append(
            AuditRow(
                v,
                int(vals.size),
                float(np.mean(vals)),
                float(np.median(vals)),
                a,
                reference,
                len(keys),
                p,
                med,
                msg,
            )
        )
    return out
