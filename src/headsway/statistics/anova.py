"""The paper's ANOVA: two-way repeated-measures ANOVA (vision x amplitude within subjects;
the balanced design's sums of squares, each effect against its subject-by-effect stratum:
statsmodels ``AnovaRM``'s test without its model fit, with partial eta squared), the
amplitude effect within one vision condition (F = t^2 of the paired t-test), and Holm's
step-down adjustment.  Degenerate input gives a result with a ``message``, not an
exception, so a report can say why a test is missing."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "RM_EFFECTS",
    "AnovaResult",
    "Effect",
    "amplitude_effect",
    "holm",
    "oneway_rm",
    "paired_effect",
    "rm_anova",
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
    """subject -> condition -> mean value (trials of a condition averaged; subjects and
    their conditions in the order they first appear)."""
    wanted = {(str(v), float(a)) for v, a in conditions}
    sums: dict[str, dict[tuple[str, float], list[float]]] = {}
    for r in rows:
        c = (str(r["vision"]), float(r["amplitude_deg"]))
        y = float(r[parameter])
        if c not in wanted or not math.isfinite(y):  # no value (a log of 0) is no cell
            continue
        acc = sums.setdefault(str(r["subject"]), {}).setdefault(c, [0.0, 0])
        acc[0] += y
        acc[1] += 1
    return {s: {c: t / n for c, (t, n) in d.items()} for s, d in sums.items()}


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


def _within(rows, parameter, conditions, what: str):
    """The subjects' values (subject x condition) of the subjects with every condition and
    those dropped, or the result that stands for the test (too few subjects, a constant)."""
    cells, keep, dropped, early = _complete(rows, parameter, conditions, what)
    if early is not None:
        return early
    y = np.array([[cells[s][c] for c in conditions] for s in keep])
    if np.ptp(y) == 0:
        return AnovaResult(
            parameter, len(keep), dropped, message=f"{parameter} is constant across trials: no test"
        )
    return y, dropped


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
    visions = list(dict.fromkeys(visions))
    amplitudes = list(dict.fromkeys(float(a) for a in amplitudes))
    conditions = [(v, a) for v in visions for a in amplitudes]
    what = "all four conditions" if len(conditions) == 4 else f"all {len(conditions)} conditions"
    got = _within(rows, parameter, conditions, what)
    if isinstance(got, AnovaResult):
        return got
    vals, dropped = got
    y = vals.reshape(len(vals), len(visions), len(amplitudes))
    effects = {
        name: _rm_effect(*ss) for name, ss in zip(RM_EFFECTS, _rm_sums_of_squares(y), strict=True)
    }
    return AnovaResult(parameter, len(vals), dropped, effects)


#: The effects of :func:`rm_anova`, in the order of statsmodels' ``AnovaRM`` table.
RM_EFFECTS = ("vision", "amplitude", "vision:amplitude")


def _rm_sums_of_squares(y: np.ndarray) -> list[tuple[float, float, float, float]]:
    """``(SS_effect, df_effect, SS_error, df_error)`` of a two-way within-subject design,
    ``y[subject, a, b]`` (one value per cell): each effect is tested against its own
    interaction with subjects, as ``AnovaRM`` does::

        SS_A  = n b sum_i (m_i.. - m)^2          SS_AS  = b sum_is (m_is - m_i - m_s + m)^2
        SS_AB = n sum_ij (m_ij - m_i - m_j + m)^2
        SS_ABS = sum_ijs (y_ijs - m_ij - m_is - m_js + m_i + m_j + m_s - m)^2
    """
    n, a, b = y.shape
    m = y.mean()
    m_s = y.mean(axis=(1, 2))[:, None, None]
    m_a = y.mean(axis=(0, 2))[None, :, None]
    m_b = y.mean(axis=(0, 1))[None, None, :]
    m_ab = y.mean(axis=0)[None, :, :]
    m_as = y.mean(axis=2)[:, :, None]
    m_bs = y.mean(axis=1)[:, None, :]
    ss_a = n * b * float(((m_a - m) ** 2).sum())
    ss_as = b * float(((m_as - m_a - m_s + m) ** 2).sum())
    ss_b = n * a * float(((m_b - m) ** 2).sum())
    ss_bs = a * float(((m_bs - m_b - m_s + m) ** 2).sum())
    ss_ab = n * float(((m_ab - m_a - m_b + m) ** 2).sum())
    ss_abs = float(((y - m_ab - m_as - m_bs + m_a + m_b + m_s - m) ** 2).sum())
    return [
        (ss_a, a - 1.0, ss_as, (a - 1.0) * (n - 1.0)),
        (ss_b, b - 1.0, ss_bs, (b - 1.0) * (n - 1.0)),
        (ss_ab, (a - 1.0) * (b - 1.0), ss_abs, (a - 1.0) * (b - 1.0) * (n - 1.0)),
    ]


def _rm_effect(ss: float, d1: float, ss_err: float, d2: float) -> Effect:
    """F test of one within-subject effect against its error stratum."""
    from scipy.stats import f as fdist

    if ss_err > 0:
        F = (ss / d1) / (ss_err / d2)
        p = float(fdist.sf(F, d1, d2))
    else:  # no scatter of the effect across subjects: an exact effect, or none
        F, p = (math.inf, 0.0) if ss > 0 else (math.nan, math.nan)
    eta = F * d1 / (F * d1 + d2) if math.isfinite(F) else math.nan
    return Effect(float(F), d1, d2, p, eta)


def amplitude_effect(
    rows: Sequence[Mapping], parameter: str, vision: str, amplitudes: Sequence[float] = (0.5, 1.0)
) -> AnovaResult:
    """Amplitude effect within one vision condition (paired, F = t^2)."""
    conditions = [(vision, float(a)) for a in amplitudes]
    return paired_effect(rows, parameter, conditions, "amplitude", "both amplitudes")


def paired_effect(
    rows: Sequence[Mapping],
    parameter: str,
    conditions: Sequence[tuple[str, float]],
    name: str,
    what: str,
) -> AnovaResult:
    """The effect ``name`` between two conditions within subjects (the paired t-test as
    F = t^2 with 1 and n - 1 degrees of freedom); ``what`` names the two conditions in a
    message."""
    conditions = [(str(v), float(a)) for v, a in conditions]
    cells, keep, dropped, early = _complete(rows, parameter, conditions, what)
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
        parameter, n, dropped, {name: Effect(F, 1.0, float(n - 1), p, F / (F + n - 1))}
    )


def oneway_rm(
    rows: Sequence[Mapping],
    parameter: str,
    conditions: Sequence[tuple[str, float]],
    name: str,
    what: str,
) -> AnovaResult:
    """One-way repeated-measures ANOVA of the effect ``name`` over ``conditions`` (k
    levels within subjects)::

        SS_A  = n sum_j (m_j - m)^2                df k - 1
        SS_AS = sum_sj (y_sj - m_j - m_s + m)^2    df (k - 1)(n - 1)

    (with two levels, F is the paired test's t^2)."""
    got = _within(rows, parameter, [(str(v), float(a)) for v, a in conditions], what)
    if isinstance(got, AnovaResult):
        return got
    y, dropped = got
    n, k = y.shape
    m, m_j, m_s = y.mean(), y.mean(axis=0)[None, :], y.mean(axis=1)[:, None]
    ss = n * float(((m_j - m) ** 2).sum())
    ss_err = float(((y - m_j - m_s + m) ** 2).sum())
    return AnovaResult(
        parameter, n, dropped, {name: _rm_effect(ss, k - 1.0, ss_err, (k - 1.0) * (n - 1.0))}
    )


def holm(p: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p values; NaN entries (tests that were not possible) are
    kept as NaN and not counted.

    With the ``m`` finite p values sorted, ``p_(1) <= ... <= p_(m)``, the adjusted value
    is ``max_{j <= i} min(1, (m - j + 1) p_(j))`` (Holm 1979; statsmodels'
    ``multipletests(method="holm")``, which this equals to rounding, but which runs the
    garbage collector on every call)."""
    p = np.asarray(p, dtype=float)
    out = np.full(p.size, np.nan)
    ok = np.flatnonzero(np.isfinite(p))
    if ok.size:
        order = ok[np.argsort(p[ok], kind="stable")]
        m = order.size
        adj = np.minimum(1.0, (m - np.arange(m)) * p[order])
        out[order] = np.maximum.accumulate(adj)
    return out.tolist()
