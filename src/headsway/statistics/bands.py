"""Bands around FRFs, model-free: simultaneous confidence bands of a group's mean PIR
(studentised maximum over a bootstrap), prediction bands of a new trial (leave-one-out),
the same on gain and phase, and the difference band of two unpaired groups."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .pir import (
    _block_max,
    _bootstrap_weights,
    _check_units,
    _counts,
    _log_gain_phase,
    _ratio,
    _upper,
    _welch,
)

__all__ = [
    "Band",
    "confidence_band",
    "difference_band_unpaired",
    "gain_phase_confidence",
    "gain_phase_prediction",
    "prediction_band",
]


@dataclass(frozen=True)
class Band:
    """A simultaneous band: ``lower <= . <= upper`` at every point jointly.

    Attributes
    ----------
    centre, lower, upper
        Per point.
    critical
        The max-statistic's critical value ``C`` per block (band = centre +- C se);
        ``inf`` where no band reaches the level.
    n_units, n_resamples
        Subjects and resamples behind it.
    null
        The resampled max statistics (for :func:`typicality`).
    """

    centre: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    critical: np.ndarray
    n_units: int
    n_resamples: int
    null: np.ndarray | None = None

    def part(self, k: int, blocks: int) -> Band:
        """Block ``k`` of ``blocks`` equal blocks, as a band of its own."""
        n = self.centre.size // blocks
        cut = slice(k * n, (k + 1) * n)
        return Band(self.centre[cut], self.lower[cut], self.upper[cut],
                    self.critical[k : k + 1], self.n_units, self.n_resamples)  # fmt: skip

    def scaled(self, factor: float) -> Band:
        """The band in other units (``factor`` x every value)."""
        return Band(self.centre * factor, self.lower * factor, self.upper * factor,
                    self.critical, self.n_units, self.n_resamples, self.null)  # fmt: skip

    @property
    def finite(self) -> bool:
        """Every block reaches the level."""
        return bool(np.all(np.isfinite(self.critical)))


def _studentised_max(
    W: np.ndarray, X: np.ndarray, centre: np.ndarray, blocks: int, X2: np.ndarray | None = None
) -> np.ndarray:
    """Per resample (rows of ``W``) and block: ``max |m_b - centre| / se_b`` (real ``X``;
    ``X2 = X**2`` if at hand).  Squared and in place: this is the bands' inner loop."""
    n = X.shape[0]
    m = W @ X
    m /= n
    se2 = W @ (X * X if X2 is None else X2)
    se2 /= n
    dev2 = m - centre
    dev2 *= dev2
    m *= m
    se2 -= m
    np.maximum(se2, 0.0, out=se2)
    se2 /= n - 1  # (n / (n - 1)) * var / n
    flat = se2 <= 0
    np.divide(dev2, se2, out=dev2, where=~flat)
    dev2[flat & (dev2 > 0)] = np.inf  # a deviation without spread: 0 / 0 stays 0
    return np.sqrt(_block_max(dev2, blocks))


def confidence_band(
    X: np.ndarray,
    alpha: float,
    resamples: int,
    rng: np.random.Generator,
    min_units: int = 3,
    blocks: int = 1,
    inner: int = 200,
    calibration: int = 125,
) -> Band:
    """Simultaneous ``1 - alpha`` confidence band of a group's mean curve (calibrated
    bootstrap-t).

    Resample ``b`` of the ``n`` units gives ``T_b = max_t |m_b(t) - m(t)| / se_b(t)``
    with ``se_b = sd_b / sqrt(n)`` its own standard error, and the band is
    ``m +- C sd / sqrt(n)`` with ``C`` a quantile of ``T_b``.  The plain bootstrap-t
    (``C`` at ``1 - alpha``) covers too often with few subjects (its coverage and this
    one's are in docs/workflow.md, "Statistics, audits and the report"), so the level is
    calibrated by a second
    bootstrap (Beran's prepivoting): ``inner`` resamples of each resample ``b`` give the
    rank ``r_b`` of ``T_b`` among its own resamples' maxima (for the first
    ``calibration`` resamples), and ``C`` is the quantile of ``T_b`` at the ``1 - alpha``
    quantile of ``r_b`` (``tests/test_frfstats.py`` holds its coverage within 93-97%).
    ``X`` may hold ``blocks`` curves
    side by side (equal lengths, for example segments); each gets its own ``C`` from the
    same resamples.
    """
    X = _check_units(np.asarray(X, dtype=float), min_units, "confidence band")
    n, d = X.shape
    if d % blocks:
        raise ValueError(f"confidence band: {d} points do not make {blocks} equal blocks")
    m = X.mean(axis=0)
    se = X.std(axis=0, ddof=1) / math.sqrt(n)
    idx = rng.integers(0, n, size=(resamples, n))  # resample b's units
    W = _counts(idx, n)
    X2 = X * X
    T = _studentised_max(W, X, m, blocks, X2)  # (B, blocks)
    n_cal = min(resamples, calibration)
    rank = np.empty((n_cal, blocks))
    step = max(1, 4000 // inner)
    for lo in range(0, n_cal, step):
        hi = min(lo + step, n_cal)
        k = hi - lo
        # inner resamples of resample b: units drawn from b's own draws
        pick = rng.integers(0, n, size=(k, inner, n))
        inner_idx = np.take_along_axis(idx[lo:hi, None, :], pick, axis=2).reshape(-1, n)
        mb = np.repeat(W[lo:hi] @ X / n, inner, axis=0)
        Ti = _studentised_max(_counts(inner_idx, n), X, mb, blocks, X2)
        Ti = Ti.reshape(k, inner, blocks)
        below = (Ti < T[lo:hi, None, :]).sum(axis=1)
        rank[lo:hi] = (below + 0.5) / (inner + 1)  # mid-rank: no rounding up
    level = np.quantile(rank, 1 - alpha, axis=0)
    c = np.array([np.quantile(T[:, k], level[k]) for k in range(blocks)])
    half = np.repeat(c, d // blocks) * se
    return Band(m, m - half, m + half, c, n, resamples, T)


def _loo_statistics(X: np.ndarray, blocks: int) -> np.ndarray:
    """Each unit's max standardised deviation from the others' mean and sd, per block:
    ``s_i = max_t |x_i(t) - m_{-i}(t)| / sd_{-i}(t)``, ``(units, blocks)``."""
    n = X.shape[0]
    S, Q = X.sum(axis=0), (X**2).sum(axis=0)
    m = (S - X) / (n - 1)
    v = np.maximum(Q - X**2 - (n - 1) * m**2, 0.0) / (n - 2)
    return _block_max(_ratio(np.abs(X - m), np.sqrt(v)), blocks)


def prediction_band(X: np.ndarray, alpha: float, min_units: int = 3, blocks: int = 1) -> Band:
    """Simultaneous ``1 - alpha`` prediction band for one new unit's curve
    (leave-one-subject-out, conformal).

    Each unit's ``s_i = max_t |x_i - m_{-i}| / sd_{-i}`` against the other units is a
    draw of what a new unit's statistic will be; ``C`` is the
    ``ceil((n + 1)(1 - alpha))``-th smallest ``s_i`` and the band ``m +- C sd``.  Its
    coverage is ``1 - alpha`` without assumptions on the curves' distribution
    (exchangeable units; measured 95.2% with 19 subjects).  The published bootstrap
    version (a left-out unit against each resample's mean and spread) covered 99.2%
    for a nominal 95%: a resample's spread is too small.  With fewer than
    ``1 / alpha - 1`` units no band reaches ``1 - alpha``: the band is infinite
    (``critical = inf``, :attr:`Band.finite` false) and the caller says so.
    """
    X = _check_units(np.asarray(X, dtype=float), max(min_units, 3), "prediction band")
    n, d = X.shape
    if d % blocks:
        raise ValueError(f"prediction band: {d} points do not make {blocks} equal blocks")
    s = _loo_statistics(X, blocks)
    k = math.ceil((n + 1) * (1 - alpha))
    c = np.sort(s, axis=0)[k - 1] if k <= n else np.full(blocks, np.inf)
    m, sd = X.mean(axis=0), X.std(axis=0, ddof=1)
    half = np.repeat(c, d // blocks) * sd
    return Band(m, m - half, m + half, np.asarray(c, float), n, 0, s)


def gain_phase_confidence(
    Z: np.ndarray, alpha: float, resamples: int, rng: np.random.Generator, min_units: int = 3
) -> tuple[Band, Band]:
    """Simultaneous confidence bands of the gain and the phase of a group's mean FRF.

    The mean ``m = mean_i Z_i`` is complex; its log gain and phase have standard errors
    (delta method) ``sd_par / (sqrt(n) |m|)`` and ``sd_perp / (sqrt(n) |m|)``, from the
    spread of the ``Z_i`` along and across ``m``.  Bootstrap-t over the units as in
    :func:`confidence_band`, one band over the frequencies for each quantity.

    Returns
    -------
    (Band, Band)
        Gain (linear, from the log-gain band: positive, asymmetric) and phase (radians,
        unwrapped along frequency).
    """
    Z = _check_units(np.asarray(Z, dtype=complex), min_units, "gain and phase band")
    n = Z.shape[0]

    def se(W: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m = W @ Z / n
        e2 = W @ (np.abs(Z) ** 2) / n
        z2 = W @ (Z**2) / n
        a = np.abs(m)
        rot = np.real(np.conj(m / np.where(a > 0, a, 1.0)) ** 2 * z2)
        k = n / (n - 1)
        var_par = np.maximum((e2 + rot) / 2 - a**2, 0.0) * k
        var_perp = np.maximum((e2 - rot) / 2, 0.0) * k
        den = math.sqrt(n) * a
        return m, _ratio(np.sqrt(var_par), den), _ratio(np.sqrt(var_perp), den)

    m, se_g, se_p = se(np.ones((1, n)))
    m, se_g, se_p = m[0], se_g[0], se_p[0]
    if np.any(m == 0):
        raise ValueError("gain and phase band: the mean FRF is zero at some band")
    mb, se_gb, se_pb = se(_bootstrap_weights(rng, resamples, n))
    lg, ph = _log_gain_phase(mb, m)
    Tg = _ratio(np.abs(lg - np.log(np.abs(m))), se_gb).max(axis=1)
    Tp = _ratio(np.abs(ph), se_pb).max(axis=1)
    cg, cp = _upper(Tg, alpha), _upper(Tp, alpha)
    g, phase = np.abs(m), np.unwrap(np.angle(m))
    gain = Band(g, g * np.exp(-cg * se_g), g * np.exp(cg * se_g), np.array([cg]), n, resamples)
    phs = Band(phase, phase - cp * se_p, phase + cp * se_p, np.array([cp]), n, resamples)
    return gain, phs


def gain_phase_prediction(Z: np.ndarray, alpha: float, min_units: int = 3) -> tuple[Band, Band]:
    """Simultaneous prediction bands of one new unit's gain and phase: :func:`prediction_band`
    of the units' log gains and of their phases relative to the mean FRF's (the centres
    are the mean log gain, as a gain, and the mean phase)."""
    Z = _check_units(np.asarray(Z, dtype=complex), min_units, "gain and phase band")
    m = Z.mean(axis=0)
    if np.any(Z == 0) or np.any(m == 0):
        raise ValueError("gain and phase band: an FRF is zero at some band")
    lg, ph = _log_gain_phase(Z, m)
    bg = prediction_band(lg, alpha, min_units)
    bp = prediction_band(ph, alpha, min_units)
    base = np.unwrap(np.angle(m))
    gain = Band(np.exp(bg.centre), np.exp(bg.lower), np.exp(bg.upper), bg.critical, bg.n_units,
                bg.n_resamples)  # fmt: skip
    phs = Band(base + bp.centre, base + bp.lower, base + bp.upper, bp.critical, bp.n_units,
               bp.n_resamples)  # fmt: skip
    return gain, phs


def difference_band_unpaired(
    X1: np.ndarray,
    X2: np.ndarray,
    alpha: float,
    resamples: int,
    rng: np.random.Generator,
    min_units: int = 3,
    blocks: int = 1,
) -> Band:
    """Simultaneous confidence band of ``mean(X1) - mean(X2)`` (real curves): each group
    resampled on its own, bootstrap-t with Welch's standard error per resample, one
    critical value per block (as :func:`confidence_band`)."""
    X1 = _check_units(np.asarray(X1, float), min_units, "difference band, first group")
    X2 = _check_units(np.asarray(X2, float), min_units, "difference band, second group")
    n1, n2 = X1.shape[0], X2.shape[0]
    d0, se0 = _welch(X1.sum(0), (X1**2).sum(0), n1, X2.sum(0), (X2**2).sum(0), n2)
    W1, W2 = _bootstrap_weights(rng, resamples, n1), _bootstrap_weights(rng, resamples, n2)
    d, se = _welch(W1 @ X1, W1 @ X1**2, n1, W2 @ X2, W2 @ X2**2, n2)
    T = _block_max(_ratio(np.abs(d - d0), se), blocks)
    c = np.array([_upper(T[:, k], alpha) for k in range(blocks)])
    half = np.repeat(c, d0.size // blocks) * se0
    return Band(d0, d0 - half, d0 + half, c, n1 + n2, resamples, T)
