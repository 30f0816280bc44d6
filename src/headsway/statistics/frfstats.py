"""Group statistics of measured FRFs, without a model: bands, tests and trial scores.

The methods of the posturography lab's FRF-statistics library (Lippi 2025-2026:
"Bootstrap Prediction and Confidence Bands for Frequency Response Functions in
Posturography", *Experimental Techniques*; "Unpaired Test for the Comparison of Frequency
Response Functions Groups", arXiv 2505.23778; PERMANOVA on FRF supervectors), written from
the papers in numpy, with these changes:

* **Repeated measures.**  The unit of resampling is the subject, never the trial (a
  subject's trials in one condition are averaged first).  Within-subject comparisons
  (vision, amplitude) are paired sign-flip tests of each subject's difference; between
  cohorts, subjects' labels are permuted; PERMANOVA across conditions permutes labels
  within subjects only.
* **Valid p values.**  ``p = (b + 1) / (B + 1)`` (never 0) for Monte-Carlo tests; an exact
  enumeration where it is smaller than the resamples asked for.
* **Simultaneous bands.**  Every band and every band-wise significance uses the maximum
  of a studentised statistic over the curve (``max_t |x - m| / se``), so it holds jointly
  over all its points at level ``alpha``; a test's significant points are the
  single-step max-T adjusted ones (Westfall & Young), consistent with its global p.
* **Studentised resamples.**  Confidence and difference bands are bootstrap-t: each
  resample is standardised by its own standard error (the published inner bootstrap
  for the standard deviation, in closed form).
* **Seeded.**  Each result draws from its own generator, seeded by the configured seed
  and its own name (:func:`generator`), so results do not depend on which other
  results are computed, or in which order.

Notation.  A trial's band FRF values ``H_k`` at the band centres ``f_k`` (all multiples
of a fundamental ``f_0``) become its *pseudo impulse response* (PIR) over one period
``1 / f_0``:

    x(t) = sum_k Re(H_k) cos(2 pi f_k t) - Im(H_k) sin(2 pi f_k t) = Re sum_k H_k e^{2 pi i f_k t},

sampled at ``N = 2 k_max + 2`` points (``k_max = max f_k / f_0``), enough to hold every
component.  Several segments' PIRs side by side are a *supervector*.  ``X`` below is
``(units, points)``, real (PIR) or complex (FRF: a point is a band, and its statistic
uses the modulus of the complex deviation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .pir import (
    GroupTooSmall,
    _check_units,
    _log_gain_phase,
    _ratio,
    _welch,
)

__all__ = [
    "TYPICALITY_METHODS",
    "TestResult",
    "paired_test",
    "permanova",
    "profile_null",
    "profile_statistic",
    "typicality",
    "typicality_method",
    "typicality_p",
    "unpaired_test",
]


# ------------------------------------------------------------------ PIR


# ------------------------------------------------------------------ helpers


# ------------------------------------------------------------------ bands


#: How a trial's typicality p is computed (:func:`typicality`).
TYPICALITY_METHODS = ("conformal", "log-t tail")


def typicality_method(n_reference: int, alpha: float) -> str:
    """The typicality method for a reference of ``n_reference`` units at level ``alpha``:
    ``"conformal"`` where its smallest p, ``1 / (n + 1)``, reaches ``alpha`` (at least
    ``1 / alpha - 1`` units: 19 at 0.05), else ``"log-t tail"``, which can."""
    return "conformal" if 1.0 / (n_reference + 1.0) <= alpha else "log-t tail"


def typicality(
    x: np.ndarray,
    centre: np.ndarray,
    sd: np.ndarray,
    null: np.ndarray,
    method: str = "conformal",
) -> tuple[float, float]:
    """How typical one curve is of a reference group (Lippi's single-trial evaluation).

    Returns ``(s, p)``: ``s = max_t |x - m| / sd`` against the reference's mean and
    spread, and ``p`` against the reference units' leave-one-out statistics ``s_i``
    (``Band.null`` of :func:`prediction_band`, one block):

    * ``"conformal"``: ``p = (1 + #{s_i >= s}) / (n + 1)``.  The curve lies outside the
      reference's ``1 - alpha`` prediction band exactly when ``p <= alpha``; ``1 - p`` is
      the level of the smallest such band that holds it.  No assumption on the curves'
      distribution, but ``p >= 1 / (n + 1)``: fewer than ``1 / alpha - 1`` units can
      flag nothing.
    * ``"log-t tail"``: ``log s_i`` taken as a normal sample (mean ``l``, sd ``w``) and
      ``p = 1 - T_{n-1}((log s - l) / (w sqrt(1 + 1/n)))``, Student's predictive tail
      for one new draw.  It can fall below ``1 / (n + 1)``; the share of typical curves
      it calls atypical at 0.05 is measured 0.044-0.065 with 18 units, 0.038-0.058 with
      10 and 0.020-0.032 with 6 (three populations of curves, ``tests/test_frfstats.py``).
    """
    s = float(_ratio(np.abs(np.asarray(x, float) - centre), sd).max())
    return s, typicality_p(s, null, method)


def typicality_p(s: float, null: np.ndarray, method: str = "conformal") -> float:
    """The typicality p of a statistic ``s`` against the reference units'
    leave-one-out statistics ``null`` (:func:`typicality`'s two methods)."""
    if method not in TYPICALITY_METHODS:
        raise ValueError(f"typicality method must be one of {TYPICALITY_METHODS}, got {method!r}")
    null = np.asarray(null, dtype=float)
    if method == "conformal":
        return float((1.0 + np.count_nonzero(null >= s)) / (null.size + 1.0))
    from scipy.special import stdtr

    n = null.size
    if n < 3:
        raise ValueError(f"log-t tail: needs at least 3 reference statistics, got {n}")
    if s <= 0.0:  # the reference's mean itself
        return 1.0
    lg = np.log(null) if np.all(null > 0) else None
    w = float(lg.std(ddof=1)) if lg is not None else 0.0
    if w == 0.0:  # a statistic of 0 or none spread: no log-normal tail to put on them
        return typicality_p(s, null, "conformal")
    z = (math.log(s) - float(lg.mean())) / (w * math.sqrt(1.0 + 1.0 / n))
    return max(float(stdtr(n - 1, -z)), 1e-300)


# ------------------------------------------------------------------ FRF profile scores
def _profile_basis(freq_hz: np.ndarray) -> np.ndarray:
    """Least-squares projector ``(2, bands)`` onto a level and a tilt over log frequency
    (``1`` and ``x``, ``x`` the log frequency scaled to [-1, 1])."""
    x = np.log(np.asarray(freq_hz, dtype=float))
    span = x.max() - x.min()
    x = 2.0 * (x - x.min()) / span - 1.0 if span > 0 else np.zeros_like(x)
    return np.linalg.pinv(np.vstack([np.ones_like(x), x]).T)


def _gain_phase_curves(Z: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``(units, 2 * segments, bands)``: :func:`_log_gain_phase` of each segment, the
    log gains first."""
    return np.concatenate(_log_gain_phase(Z, ref), axis=1)


def _circular_centre(Z: np.ndarray) -> np.ndarray:
    """The units' circular mean phase as unit phasors (1 where they cancel)."""
    u = np.mean(Z / np.abs(Z), axis=0)
    a = np.abs(u)
    return np.where(a > 0, u / np.where(a > 0, a, 1.0), 1.0)


def _profile_coefficients(V: np.ndarray, R: np.ndarray, proj: np.ndarray) -> np.ndarray:
    """Level and tilt of each curve of ``V`` standardised against reference curves ``R``
    (per band: ``(v - mean_R) / sd_R``), flattened ``(units, curves * 2)``."""
    m, sd = R.mean(axis=0), R.std(axis=0, ddof=1)
    z = _ratio(V - m, sd)
    z = np.where(np.isfinite(z), z, 0.0)  # a band without spread tells nothing
    return np.einsum("kb,ucb->uck", proj, z).reshape(V.shape[0], -1)


def profile_statistic(Z: np.ndarray, reference: np.ndarray, freq_hz: np.ndarray) -> np.ndarray:
    """How far FRFs lie from a reference group's, by the shape of their deviation.

    For each unit of ``Z`` (``(units, segments, bands)`` complex) and each segment's log
    gain and phase (relative to the reference's circular mean phase): the deviation from
    the reference's mean in each band, in units of the reference's spread there (``z_b``),
    summarised by its level and its tilt over log frequency (least squares); each of
    these coefficients standardised by the spread of the reference units' own
    coefficients; the statistic is their largest absolute value.  A neck stiffer in
    every band shifts the level of the head-to-trunk gain; a noisy band moves a
    coefficient by a share of its own noise only.

    Returns
    -------
    ndarray
        ``(units,)`` statistics.
    """
    reference = np.asarray(reference, dtype=complex)
    Z = np.asarray(Z, dtype=complex)
    if reference.shape[0] < 3:
        raise GroupTooSmall(
            f"profile statistic: {reference.shape[0]} reference units, at least 3 needed"
        )
    proj = _profile_basis(freq_hz)
    c = _circular_centre(reference)
    R = _gain_phase_curves(reference, c)
    own = _profile_coefficients(R, R, proj)
    cm, cs = own.mean(axis=0), own.std(axis=0, ddof=1)
    d = _ratio(np.abs(_profile_coefficients(_gain_phase_curves(Z, c), R, proj) - cm), cs)
    return np.where(np.isfinite(d), d, 0.0).max(axis=1) if d.size else np.zeros(Z.shape[0])


def profile_null(reference: np.ndarray, freq_hz: np.ndarray) -> np.ndarray:
    """Each reference unit's :func:`profile_statistic` against the others (``(units,)``):
    the draws of what a new unit's statistic is, for :func:`typicality`."""
    reference = np.asarray(reference, dtype=complex)
    n = reference.shape[0]
    if n < 4:
        raise GroupTooSmall(f"profile null: {n} reference units, at least 4 needed")
    keep = np.ones(n, dtype=bool)
    out = np.empty(n)
    for i in range(n):
        keep[i] = False
        out[i] = profile_statistic(reference[i : i + 1], reference[keep], freq_hz)[0]
        keep[i] = True
    return out


# ------------------------------------------------------------------ tests
@dataclass(frozen=True)
class TestResult:
    """A max-statistic test over the points of a curve or supervector.

    Attributes
    ----------
    statistic
        ``max_t |t(t)|`` of the observed data.
    p
        Global p value.
    t
        The studentised statistic per point.
    p_adjusted
        Single-step max-T adjusted p value per point (the share of the null's maxima at
        least as large as that point's ``|t|``).
    n_units
        Subjects (paired) or ``(n_1, n_2)`` summed (unpaired).
    n_resamples
        Size of the null distribution (the observed labelling included).
    exact
        The null is the complete enumeration (paired, ``2^n <= resamples``).
    """

    __test__ = False  # not a pytest class

    statistic: float
    p: float
    t: np.ndarray
    p_adjusted: np.ndarray
    n_units: int
    n_resamples: int
    exact: bool

    def significant(self, alpha: float) -> np.ndarray:
        """Points significant at ``alpha`` jointly over the curve."""
        return self.p_adjusted <= alpha


def _from_null(t: np.ndarray, null: np.ndarray, n_units: int, exact: bool) -> TestResult:
    """``null`` holds the observed maximum too (Monte Carlo: once, as ``(b + 1)/(B + 1)``;
    exact: as one of the enumerated labellings)."""
    s = np.sort(null)
    ge = s.size - np.searchsorted(s, np.abs(t), side="left")
    stat = float(np.abs(t).max())
    p = float((s.size - np.searchsorted(s, stat, side="left")) / s.size)
    return TestResult(stat, p, t, ge / s.size, n_units, int(s.size), exact)


def paired_test(
    D: np.ndarray, resamples: int, rng: np.random.Generator, min_units: int = 3
) -> TestResult:
    """Paired sign-flip permutation test that the subjects' mean difference is zero.

    ``D`` holds each subject's difference (``(subjects, points)``, real or complex).  Per
    point ``t = |mean D| / (sd(D) / sqrt(n))``; the statistic is its maximum.  Under the
    null each subject's difference is as likely as its negative, so the null
    distribution flips signs: all ``2^n`` flips when that is at most ``resamples``
    (exact), else ``resamples`` random flips plus the observed one.
    """
    D = _check_units(np.asarray(D), min_units, "paired test")
    n = D.shape[0]
    exact = 2**n <= resamples
    if exact:
        S = 1.0 - 2.0 * ((np.arange(2**n)[:, None] >> np.arange(n)) & 1)
    else:
        S = np.vstack([np.ones((1, n)), rng.choice([-1.0, 1.0], size=(resamples, n))])
    ss = np.sum(np.abs(D) ** 2, axis=0)

    def tstat(S: np.ndarray) -> np.ndarray:
        m = S @ D / n
        var = np.maximum(ss - n * np.abs(m) ** 2, 0.0) / (n - 1)
        return _ratio(np.abs(m), np.sqrt(var / n))

    T = tstat(S)  # row 0 is the observed labelling (no flip), in the same product
    return _from_null(T[0], T.max(axis=1), n, exact)


def unpaired_test(
    X1: np.ndarray,
    X2: np.ndarray,
    resamples: int,
    rng: np.random.Generator,
    min_units: int = 3,
) -> TestResult:
    """Unpaired permutation test that two groups' mean curves are equal.

    Per point Welch's ``t = |m_1 - m_2| / sqrt(v_1/n_1 + v_2/n_2)``; the statistic is
    its maximum and its null distribution comes from ``resamples`` random reassignments
    of the subjects to the groups (plus the observed one).  A studentised statistic
    keeps the permutation test valid, asymptotically, when the groups' spreads differ.
    """
    X1 = _check_units(np.asarray(X1), min_units, "unpaired test, first group")
    X2 = _check_units(np.asarray(X2), min_units, "unpaired test, second group")
    n1, n2 = X1.shape[0], X2.shape[0]
    X = np.vstack([X1, X2])
    N = n1 + n2
    Q = np.abs(X) ** 2
    G = np.zeros((resamples + 1, N))
    G[0, :n1] = 1.0
    idx = rng.permuted(np.tile(np.arange(N), (resamples, 1)), axis=1)[:, :n1]
    np.put_along_axis(G[1:], idx, 1.0, axis=1)
    S1, Q1 = G @ X, G @ Q
    St, Qt = X.sum(axis=0), Q.sum(axis=0)
    d, se = _welch(S1, Q1, n1, St - S1, Qt - Q1, n2)
    T = _ratio(np.abs(d), se)
    return _from_null(T[0], T.max(axis=1), N, False)


def permanova(
    X: np.ndarray,
    groups: np.ndarray,
    resamples: int,
    rng: np.random.Generator,
    strata: np.ndarray | None = None,
    min_units: int = 3,
) -> tuple[float, float, int, int]:
    """PERMANOVA (Anderson 2001) of standardised supervectors across groups.

    Each column of ``X`` is standardised (pooled mean and sd; constant columns dropped),
    distances are Euclidean, and

        F = (SS_A / (g - 1)) / (SS_W / df_W),   SS_W = sum_g sum_{i in g} |x_i - xbar_g|^2,

    ``SS_A = SS_T - SS_W``.  With ``strata`` (subjects, for conditions measured within
    subjects) each stratum's mean is removed first, labels are permuted within strata
    only, and ``df_W = N - g - (S - 1)``; without, ``df_W = N - g`` and labels are
    permuted freely.  ``p = (b + 1) / (B + 1)``.

    Returns
    -------
    (F, p, df_between, df_within)
    """
    X = _check_units(np.asarray(X, float), min_units, "PERMANOVA")
    labels, g_idx = np.unique(np.asarray(groups), return_inverse=True)
    g, N = labels.size, X.shape[0]
    if g < 2:
        raise GroupTooSmall(f"PERMANOVA: {g} group(s), at least 2 needed")
    sd = X.std(axis=0)
    Z = (X[:, sd > 0] - X[:, sd > 0].mean(axis=0)) / sd[sd > 0]
    if strata is None:
        df_w = N - g
        perm = rng.permuted(np.tile(g_idx, (resamples, 1)), axis=1)
    else:
        s_lab, s_idx = np.unique(np.asarray(strata), return_inverse=True)
        for s in range(s_lab.size):
            Z[s_idx == s] -= Z[s_idx == s].mean(axis=0)
        df_w = N - g - (s_lab.size - 1)
        # a random order within each stratum: sort by (stratum, random key)
        keys = rng.random((resamples, N)) + s_idx[None, :]
        order = np.argsort(keys, axis=1, kind="stable")
        base = np.argsort(s_idx, kind="stable")
        perm = np.empty((resamples, N), dtype=int)
        perm[:, base] = g_idx[order]
    if df_w < 1:
        raise GroupTooSmall(f"PERMANOVA: {N} units in {g} groups leave no residual degrees")
    P = np.vstack([g_idx[None, :], perm])
    ss_t = float(np.sum(Z**2))
    ss_w = np.full(P.shape[0], ss_t)
    for k in range(g):
        M = (P == k).astype(float)
        nk = M.sum(axis=1)
        S = M @ Z
        ss_w -= np.sum(S**2, axis=1) / np.where(nk > 0, nk, 1.0)
    ss_w = np.maximum(ss_w, 0.0)
    F = _ratio((ss_t - ss_w) / (g - 1), ss_w / df_w)
    p = float(np.count_nonzero(F >= F[0] * (1 - 1e-12)) / F.size)
    return float(F[0]), p, g - 1, df_w
