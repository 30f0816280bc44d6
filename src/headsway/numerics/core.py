"""Small numerical tools on numpy alone.

Each workflow job is a new Python process, and importing SciPy's submodules costs more
than most per-trial stages compute (``benchmarks/bench_workflow.py``,
docs/performance.md); these few tools keep the per-trial stages on numpy, and a workflow
test checks that no per-trial job imports SciPy, pandas or matplotlib.  Each is tested against SciPy
(``tests/test_numerics.py``).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "CHI2_MEDIAN_3",
    "correlate_valid",
    "cubic_interp",
    "f_quantile_dfn2",
    "golden_minimize",
    "lowpass_zero_phase",
    "median",
    "nanmedian",
    "next_fast_len",
    "pchip_interp",
]

#: Median of the chi-square distribution with 3 degrees of freedom.
CHI2_MEDIAN_3 = 2.3659738843753377


def median(x: np.ndarray, axis: int | None = None) -> np.ndarray | float:
    """Median along ``axis`` (all elements when None), equal to :func:`numpy.median`
    bit for bit (NaN where a NaN is among the values).

    ``numpy.median`` (and ``nanmedian``, ``quantile``) imports ``numpy.ma`` on its first
    call, a noticeable share of a per-trial job's start-up; this partitions the same way
    without it.
    """
    a = np.asarray(x, dtype=float)
    if axis is None:
        a, axis = a.ravel(), 0
    a = np.moveaxis(a, axis, 0)
    n = a.shape[0]
    if n == 0:
        raise ValueError("median of an empty array")
    k = n // 2
    if n % 2:
        m = np.partition(a, k, axis=0)[k]
    else:
        part = np.partition(a, (k - 1, k), axis=0)
        m = (part[k - 1] + part[k]) / 2.0
    m = np.where(np.isnan(a).any(axis=0), np.nan, m)
    return float(m) if m.ndim == 0 else m


def nanmedian(x: np.ndarray, axis: int = 0) -> np.ndarray:
    """Median along ``axis`` of the values that are not NaN (NaN where all are), as
    :func:`numpy.nanmedian`, without importing ``numpy.ma`` (see :func:`median`)."""
    a = np.moveaxis(np.asarray(x, dtype=float), axis, 0)
    flat = a.reshape(a.shape[0], -1)
    out = np.full(flat.shape[1], np.nan)
    for j in range(flat.shape[1]):
        v = flat[:, j]
        v = v[~np.isnan(v)]
        if v.size:
            out[j] = median(v)
    return out.reshape(a.shape[1:])


def next_fast_len(n: int) -> int:
    """Smallest ``2^a 3^b 5^c >= n`` (fast FFT lengths)."""
    best = 1 << max(n - 1, 0).bit_length()
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            q = p35
            while q < n:
                q *= 2
            best = min(best, q)
            p35 *= 3
        p5 *= 5
    return best


def f_quantile_dfn2(p: float, dfd: np.ndarray) -> np.ndarray:
    """Quantile of the F distribution with 2 and ``dfd`` degrees of freedom.

    Closed form: ``P(F <= x) = 1 - (1 + 2 x / d)^(-d/2)``, so
    ``x = (d / 2) ((1 - p)^(-2 / d) - 1)``.
    """
    d = np.asarray(dfd, dtype=float)
    return (d / 2.0) * ((1.0 - p) ** (-2.0 / d) - 1.0)


def lowpass_zero_phase(x: np.ndarray, fs_hz: float, cutoff_hz: float, order: int = 4) -> np.ndarray:
    """Zero-phase low-pass with the magnitude of a forward-backward Butterworth filter.

    Applies ``|H|^2 = 1 / (1 + (f / fc)^(2 order))`` in the frequency domain to the
    signal extended by odd reflection at both ends (as ``filtfilt`` pads), so the ends
    are not pulled towards each other.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    pad = min(n - 1, max(3 * int(fs_hz / cutoff_hz), 64))
    ext = np.concatenate([2 * x[0] - x[pad:0:-1], x, 2 * x[-1] - x[-2 : -pad - 2 : -1]])
    m = next_fast_len(ext.size)
    f = np.fft.rfftfreq(m, 1.0 / fs_hz)
    h = 1.0 / (1.0 + (f / cutoff_hz) ** (2 * order))
    y = np.fft.irfft(np.fft.rfft(ext, m) * h, m)[: ext.size]
    return y[pad : pad + n]


def correlate_valid(x: np.ndarray, k: np.ndarray) -> np.ndarray:
    """``c[j] = sum_i x[j + i] k[i]`` for ``j = 0 .. len(x) - len(k)`` (via FFT)."""
    n = x.size + k.size - 1
    m = next_fast_len(n)
    c = np.fft.irfft(np.fft.rfft(x, m) * np.conj(np.fft.rfft(k, m)), m)
    return c[: x.size - k.size + 1]


def golden_minimize(f, lo: float, hi: float, xtol: float = 1e-9, max_iter: int = 200) -> float:
    """Minimiser of a unimodal ``f`` on ``[lo, hi]`` by golden-section search."""
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(max_iter):
        if b - a <= xtol:
            break
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    return c if fc < fd else d


def cubic_interp(t: np.ndarray, y: np.ndarray, tq: np.ndarray) -> np.ndarray:
    """Local cubic (4-point Lagrange) interpolation on an irregular grid.

    ``y`` may have trailing channel dimensions.  Fourth-order accurate; for a signal
    sampled at 100 Hz the error at 2.5 Hz is ~1e-6 of its amplitude.  Queries outside
    ``[t[0], t[-1]]`` use the end intervals' cubics.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    n = t.size
    if n < 4:
        raise ValueError("cubic interpolation needs at least 4 samples")
    j = np.clip(np.searchsorted(t, tq, side="right") - 2, 0, n - 4)
    nodes = j[:, None] + np.arange(4)[None, :]
    tn = t[nodes]  # (q, 4)
    w = np.ones_like(tn)
    for a in range(4):
        for b in range(4):
            if a != b:
                w[:, a] *= (tq - tn[:, b]) / (tn[:, a] - tn[:, b])
    yn = y[nodes]  # (q, 4, ...)
    return np.einsum("qa,qa...->q...", w, yn)


def pchip_interp(t: np.ndarray, y: np.ndarray, tq: np.ndarray) -> np.ndarray:
    """Shape-preserving piecewise cubic Hermite interpolation (Fritsch-Carlson).

    The slopes are those of SciPy's ``PchipInterpolator`` (weighted harmonic means of
    the neighbouring secants, zero at local extrema, one-sided three-point ends).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    h = np.diff(t)
    delta = np.diff(y) / h
    d = np.zeros_like(y)
    if y.size == 2:
        d[:] = delta[0]
    else:
        w1 = 2 * h[1:] + h[:-1]
        w2 = h[1:] + 2 * h[:-1]
        same = (np.sign(delta[:-1]) * np.sign(delta[1:])) > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            hm = (w1 + w2) / (w1 / delta[:-1] + w2 / delta[1:])
        d[1:-1] = np.where(same, hm, 0.0)
        d[0] = _pchip_end(h[0], h[1], delta[0], delta[1])
        d[-1] = _pchip_end(h[-1], h[-2], delta[-1], delta[-2])
    j = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, t.size - 2)
    s = (tq - t[j]) / h[j]
    h00 = (1 + 2 * s) * (1 - s) ** 2
    h10 = s * (1 - s) ** 2
    h01 = s**2 * (3 - 2 * s)
    h11 = s**2 * (s - 1)
    return h00 * y[j] + h10 * h[j] * d[j] + h01 * y[j + 1] + h11 * h[j] * d[j + 1]


def _pchip_end(h0: float, h1: float, m0: float, m1: float) -> float:
    d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    if np.sign(d) != np.sign(m0):
        return 0.0
    if np.sign(m0) != np.sign(m1) and abs(d) > abs(3 * m0):
        return 3 * m0
    return d
