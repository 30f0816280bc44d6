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
import zlib
from dataclasses import dataclass

import numpy as np

__all__ = [
    "COMPARISONS",
    "TYPICALITY_METHODS",
    "Band",
    "FRFStatisticsSettings",
    "GroupTooSmall",
    "TestResult",
    "confidence_band",
    "difference_band_unpaired",
    "gain_phase_confidence",
    "gain_phase_prediction",
    "generator",
    "paired_test",
    "permanova",
    "pir",
    "pir_grid",
    "prediction_band",
    "profile_null",
    "profile_statistic",
    "typicality",
    "typicality_method",
    "typicality_p",
    "unpaired_test",
]

#: What :class:`FRFStatisticsSettings.comparisons` may name: ``vision`` (EO - EC at
#: each amplitude, paired), ``amplitude`` (1 - 0.5 deg in each vision condition,
#: paired), ``conditions`` (PERMANOVA across a cohort's conditions, within subjects),
#: ``cohorts`` (each cohort against the reference cohort per condition, unpaired, and
#: a PERMANOVA across all cohorts per condition).
COMPARISONS: tuple[str, ...] = ("vision", "amplitude", "conditions", "cohorts")
_SEGMENTS: tuple[str, ...] = ("legs", "trunk", "head", "head_trunk")


#: Most resamples per band or test: the bootstrap holds (resamples x subjects x points)
#: numbers at once (about 1 GB at this limit for 19 subjects and four segments).
MAX_RESAMPLES = 100_000


@dataclass(frozen=True)
class FRFStatisticsSettings:
    """The ``frf_statistics`` section of the configuration (the level is
    ``statistics.alpha``).

    Attributes
    ----------
    resamples
        Bootstrap resamples and permutations per band or test (``B``).
    seed
        Seed of every resampling (each result mixes in its own name).
    segments
        Segments whose PIRs form the supervector of the tests, PERMANOVA and trial scores
        (bands are given for each of them).
    comparisons
        The tests to run (:data:`COMPARISONS`).
    min_subjects
        Fewest subjects for a band or test; a smaller group gets a message instead.
    """

    resamples: int = 2000
    seed: int = 0
    segments: tuple[str, ...] = _SEGMENTS
    comparisons: tuple[str, ...] = COMPARISONS
    min_subjects: int = 3

    def __post_init__(self) -> None:
        for name in ("resamples", "seed", "min_subjects"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int):
                raise ValueError(f"{name} must be an integer, got {v!r}")
        if self.resamples < 99:
            raise ValueError(f"resamples must be >= 99, got {self.resamples}")
        if self.resamples > MAX_RESAMPLES:
            raise ValueError(
                f"resamples must be at most {MAX_RESAMPLES}, got {self.resamples} (the "
                "resampled statistics are held in memory: more would exhaust it)"
            )
        if self.seed < 0:
            raise ValueError(f"seed must be >= 0, got {self.seed}")
        if self.min_subjects < 3:
            raise ValueError(f"min_subjects must be >= 3, got {self.min_subjects}")
        for key, allowed in (("segments", _SEGMENTS), ("comparisons", COMPARISONS)):
            vals = tuple(getattr(self, key))
            bad = [v for v in vals if v not in allowed]
            if bad or not vals or len(set(vals)) != len(vals):
                raise ValueError(
                    f"{key} must be distinct entries of {list(allowed)}, got {list(vals)}"
                )


class GroupTooSmall(ValueError):
    """A group has fewer units than a band or test needs (the message says how many)."""


def generator(seed: int, *names: str) -> np.random.Generator:
    """The generator of one result: ``seed`` and the result's name (CRC-32 of each part),
    so that a result's resamples do not depend on what else is computed."""
    return np.random.default_rng([seed, *(zlib.crc32(str(n).encode()) for n in names)])


# ------------------------------------------------------------------ PIR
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


# ------------------------------------------------------------------ helpers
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


# ------------------------------------------------------------------ bands
def _block_max(R: np.ndarray, blocks: int) -> np.ndarray:
    """Maximum over each of ``blocks`` equal column blocks: ``(rows, blocks)``."""
    return R.reshape(R.shape[0], blocks, -1).max(axis=2)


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
    (``C`` at ``1 - alpha``) covers too often with few subjects (measured: 97.9% for a
    nominal 95% with 19 subjects, 99.3% with 12; a sign-flip of the residuals 90-94%,
    too rarely under skewed gains), so the level is calibrated by a second
    bootstrap (Beran's prepivoting): ``inner`` resamples of each resample ``b`` give the
    rank ``r_b`` of ``T_b`` among its own resamples' maxima (for the first
    ``calibration`` resamples), and ``C`` is the quantile of ``T_b`` at the ``1 - alpha``
    quantile of ``r_b``.  Measured with 200 inner resamples of the first 125: 95.0-96.1%
    over three seeds of 800 groups of 19 (``tests/test_frfstats.py`` holds 93-97%).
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


def _log_gain_phase(Z: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Log gain and phase (radians, relative to ``ref``'s phase, wrapped to (-pi, pi])."""
    with np.errstate(divide="ignore"):
        return np.log(np.abs(Z)), np.angle(Z * np.conj(ref) / np.abs(ref))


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


def _welch(S1: np.ndarray, Q1: np.ndarray, n1: int, S2: np.ndarray, Q2: np.ndarray, n2: int):
    """Welch's ``|m1 - m2| / sqrt(v1/n1 + v2/n2)`` from group sums ``S`` and sums of
    squared moduli ``Q``."""
    m1, m2 = S1 / n1, S2 / n2
    v1 = np.maximum(Q1 - n1 * np.abs(m1) ** 2, 0.0) / (n1 - 1)
    v2 = np.maximum(Q2 - n2 * np.abs(m2) ** 2, 0.0) / (n2 - 1)
    return m1 - m2, np.sqrt(v1 / n1 + v2 / n2)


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
