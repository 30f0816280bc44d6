"""The model-free FRF statistics' common ground: the population impulse response (PIR:
an FRF's bands turned into a short impulse response on a common grid, so that FRFs of
different trials compare as vectors), the resampling generator and weights, and the
checks and ratios every test shares."""

from __future__ import annotations

import math
import zlib

import numpy as np

__all__ = ["GroupTooSmall", "generator", "pir", "pir_grid"]


class GroupTooSmall(ValueError):
    """A group has fewer units than a band or test needs (the message says how many)."""


def generator(seed: int, *names: str) -> np.random.Generator:
    """The generator of one result: ``seed`` and the result's name (CRC-32 of each part),
    so that a result's resamples do not depend on what else is computed."""
    return np.random.default_rng([seed, *(zlib.crc32(str(n).encode()) for n in names)])


def pir_grid(freq_hz: np.ndarray) -> tuple[float, np.ndarray]:
    """Fundamental ``f_0`` of the band centres and the PIR's time points over ``1 / f_0``.

    Raises
    ------
    ValueError
        If the frequencies are not positive multiples of one fundamental (each within
        1e-6 of an integer multiple, the lowest at most 1000 ``f_0`` and the highest at
        most 10000 ``f_0``: the grid would be too long).
    """
    f = np.asarray(freq_hz, dtype=float)
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ValueError(f"band centre frequencies must be positive and finite, got {f}")
    for m in range(1, 1001):
        f0 = f.min() / m
        k = f / f0
        if k.max() > 10000:
            break
        if np.all(np.abs(k - np.round(k)) < 1e-6):
            n = 2 * int(np.round(k.max())) + 2
            return f0, np.arange(n) / (n * f0)
    raise ValueError(f"band centre frequencies {f} are not multiples of one fundamental")


def pir(H: np.ndarray, freq_hz: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """Pseudo impulse response ``x(t) = Re sum_k H_k exp(2 pi i f_k t)``.

    Parameters
    ----------
    H
        Complex band FRF values, ``(..., K)``.
    freq_hz
        Band centres ``f_k`` (``K``).
    t_s
        Time points.

    Returns
    -------
    ndarray
        ``(..., len(t_s))``, real.
    """
    E = np.exp(2j * np.pi * np.outer(np.asarray(freq_hz, float), np.asarray(t_s, float)))
    return np.real(np.asarray(H) @ E)


def _check_units(X: np.ndarray, min_units: int, what: str) -> np.ndarray:
    X = np.asarray(X)
    if X.ndim != 2:
        raise ValueError(f"{what}: expected (units, points), got shape {X.shape}")
    if X.shape[0] < min_units:
        raise GroupTooSmall(f"{what}: {X.shape[0]} subject(s), at least {min_units} needed")
    if not np.all(np.isfinite(X)):
        raise ValueError(f"{what}: non-finite values")
    return X


def _ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """``num / den`` with 0 / 0 = 0 (a point without spread and without deviation) and
    x / 0 = inf."""
    with np.errstate(divide="ignore", invalid="ignore"):
        r = num / den
    r = np.where(den > 0, r, np.where(num > 0, np.inf, 0.0))
    return r


def _upper(null: np.ndarray, alpha: float) -> float:
    """The critical value of a bootstrap max statistic: its order statistic
    ``ceil((B + 1)(1 - alpha))`` (at most ``B``)."""
    s = np.sort(null)
    k = min(s.size, math.ceil((s.size + 1) * (1 - alpha)))
    return float(s[k - 1])


def _counts(idx: np.ndarray, n: int) -> np.ndarray:
    """Multiplicities (rows x units) of the unit indices drawn in each row of ``idx``."""
    rows = idx.shape[0]
    flat = (np.arange(rows)[:, None] * n + idx).ravel()
    return np.bincount(flat, minlength=rows * n).reshape(rows, n).astype(float)


def _bootstrap_weights(rng: np.random.Generator, B: int, n: int) -> np.ndarray:
    return rng.multinomial(n, np.full(n, 1.0 / n), size=B).astype(float)


def _block_max(R: np.ndarray, blocks: int) -> np.ndarray:
    """Maximum over each of ``blocks`` equal column blocks: ``(rows, blocks)``."""
    return R.reshape(R.shape[0], blocks, -1).max(axis=2)


def _log_gain_phase(Z: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Log gain and phase (radians, relative to ``ref``'s phase, wrapped to (-pi, pi])."""
    with np.errstate(divide="ignore"):
        return np.log(np.abs(Z)), np.angle(Z * np.conj(ref) / np.abs(ref))


def _welch(S1: np.ndarray, Q1: np.ndarray, n1: int, S2: np.ndarray, Q2: np.ndarray, n2: int):
    """Welch's ``|m1 - m2| / sqrt(v1/n1 + v2/n2)`` from group sums ``S`` and sums of
    squared moduli ``Q``."""
    m1, m2 = S1 / n1, S2 / n2
    v1 = np.maximum(Q1 - n1 * np.abs(m1) ** 2, 0.0) / (n1 - 1)
    v2 = np.maximum(Q2 - n2 * np.abs(m2) ** 2, 0.0) / (n2 - 1)
    return m1 - m2, np.sqrt(v1 / n1 + v2 / n2)
