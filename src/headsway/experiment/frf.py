"""Frequency response functions against a PRTS stimulus (paper eq. 8, Peterka 2002).

Per cycle, the DFT of stimulus ``x`` and response ``y`` is taken at the harmonics
``n = 1 .. 2 N_odd`` of ``1 / T_cycle`` and scaled by ``2 / N``; only the odd harmonics
(where the PRTS has power) are kept.  Spectra are accumulated over cycles
(``Gxy = sum conj(X) Y``, ``Gxx = sum |X|^2``, ``Gyy = sum |Y|^2``, the first cycle
discarded), averaged over the stimulus' band groups and combined into

    H = <Gxy> / <Gxx>,     coherence = |<Gxy>|^2 / (<Gxx> <Gyy>).

Two ways of cutting cycles: ``onset`` (default: whole cycles from a given stimulus
onset, as on any real recording) and ``lab`` (the lab's fixed sample indices for its
commanded file).  Any segment's FRF comes from :func:`frf`.

**Each band's noise, from the record alone** (:func:`band_noise_var`).  The PRTS has no
power at the even harmonics, so a response's values there hold no stimulus-locked part;
and every analysed cycle repeats the same stimulus, so the deviations of the cycles'
values from their mean at an odd harmonic hold none either.  Both are samples of the
noise near the band (complex, variance ``sigma_b^2``), after the part of the response
that other recorded signals explain is regressed out (the head's response to the legs'
and trunk's own sway, which a model driven by them reproduces).  The band value
``H_b = sum conj(X) Y / sum |X|^2`` then has the complex variance
``sigma_b^2 / sum_{c, j in b} |X_cj|^2``: a likelihood for the fit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .noise import NOISE_REACH, band_noise_var
from .stimulus import PRTSStimulus
from .windows import LabWindows, _check_signal, cycle_windows_lab, cycle_windows_onset

_rfft = np.fft.rfft

__all__ = [
    "FRFPlan",
    "FRFResult",
    "FRFSettings",
    "band_matrix",
    "band_power",
    "frf",
    "harmonic_spectra",
    "pooled_frf",
]


@dataclass(frozen=True)
class FRFSettings:
    """The FRF section of the configuration.

    Attributes
    ----------
    discard_cycles
        Leading stimulus cycles left out of the spectra (the transient).
    lowpass_hz
        Zero-phase low-pass of the recorded leg and trunk sway before the model
        differentiates it (docs/conventions.md section 3); above the stimulated band, so it does
        not change the FRF there.
    """

    discard_cycles: int = 1
    lowpass_hz: float = 10.0

    def __post_init__(self) -> None:
        if isinstance(self.discard_cycles, bool) or not isinstance(self.discard_cycles, int):
            raise ValueError(f"discard_cycles must be an integer, got {self.discard_cycles!r}")
        if self.discard_cycles < 0:
            raise ValueError(f"discard_cycles must be >= 0, got {self.discard_cycles}")
        if not (isinstance(self.lowpass_hz, int | float) and self.lowpass_hz > 0):
            raise ValueError(f"lowpass_hz must be a positive number, got {self.lowpass_hz!r}")


@dataclass(frozen=True)
class FRFResult:
    """Band-averaged FRF of one response against the stimulus.

    Attributes
    ----------
    freq_hz
        Band centres.
    H
        Complex FRF per band.
    coherence
        Coherence per band, in [0, 1].
    gxx, gyy
        Band-averaged auto spectra accumulated over the used cycles.
    n_cycles
        Number of cycles accumulated.
    gain_bound, phase_bound_rad
        95% confidence bounds of gain (``r``) and phase (``asin(r / |H|)``, pi/2 where
        ``r >= |H|``: the phase is then undetermined), from the F distribution with
        ``2 x cycles x harmonics`` degrees of freedom of the cycles actually accumulated
        (two of three with the first discarded).  The lab's script counts every cycle
        of the record, so its bounds are narrower: these are not the lab's numbers.
    harmonic_freq_hz, harmonic_H
        The raw empirical transfer function ``Gxy / Gxx`` at every stimulated harmonic.
    noise_var
        Complex variance ``E|H_b - E H_b|^2`` of each band value from the record's own
        noise (:func:`band_noise_var`); NaN where the record cannot tell.
    """

    freq_hz: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    gxx: np.ndarray
    gyy: np.ndarray
    n_cycles: int
    gain_bound: np.ndarray
    phase_bound_rad: np.ndarray
    harmonic_freq_hz: np.ndarray
    harmonic_H: np.ndarray
    noise_var: np.ndarray | None = None

    @property
    def noise_sd(self) -> np.ndarray:
        """Standard deviation of each complex band value (the square root of
        :attr:`noise_var`; each of its real and imaginary parts has ``1/sqrt(2)`` of it)."""
        if self.noise_var is None:
            return np.full(self.H.size, np.nan)
        return np.sqrt(self.noise_var)

    @property
    def gain(self) -> np.ndarray:
        return np.abs(self.H)

    @property
    def phase_rad(self) -> np.ndarray:
        """Phase unwrapped from low to high frequency."""
        return np.unwrap(np.angle(self.H))


def harmonic_spectra(
    x: np.ndarray, starts: np.ndarray, n_per: int, harmonics: np.ndarray
) -> np.ndarray:
    """``X[c, j] = 2/N sum_t x[s_c + t] exp(-2 pi i h_j t / N)`` for each window ``c``."""
    starts = np.asarray(starts)
    if starts.size > 1 and np.all(np.diff(starts) == n_per):
        # consecutive windows: a reshaped view, no copy
        seg = x[starts[0] : starts[0] + starts.size * n_per].reshape(starts.size, n_per)
    else:
        seg = x[starts[:, None] + np.arange(n_per)[None, :]]
    spec = _rfft(seg, axis=1)
    return spec[:, harmonics] * (2.0 / n_per)


def band_matrix(stimulus: PRTSStimulus) -> np.ndarray:
    """Averaging matrix (bands x odd harmonics): row ``b`` is the mean over group ``b``."""
    m = np.zeros((len(stimulus.band_groups), stimulus.n_odd_harmonics))
    for b, (lo, hi) in enumerate(stimulus.band_groups):
        m[b, lo - 1 : hi] = 1.0 / (hi - lo + 1)
    return m


def _confidence(
    coh: np.ndarray, gxx: np.ndarray, gyy: np.ndarray, H: np.ndarray, dof: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    from ..numerics.core import f_quantile_dfn2

    f95 = f_quantile_dfn2(0.95, dof - 2.0)
    r = np.sqrt(2.0 * np.clip(1.0 - coh, 0.0, None) * f95 / (dof - 2.0) * gyy / gxx)
    ratio = np.divide(r, np.abs(H), out=np.full_like(r, np.inf), where=np.abs(H) > 0)
    phase = np.where(ratio < 1.0, np.arcsin(np.minimum(ratio, 1.0)), np.pi / 2)
    return r, phase


def pooled_frf(X: np.ndarray, Y: np.ndarray, n_harmonics: int) -> tuple[complex, float]:
    """FRF pooled over the lowest ``n_harmonics`` stimulated harmonics, with its 95% bound.

    ``H = sum conj(X) Y / sum |X|^2`` over the cycles and those harmonics (weighted by the
    stimulus' power, so the lowest dominate), and the radius ``r`` of its 95% confidence
    disc from the same F distribution as the bands' (:class:`FRFResult`), with
    ``2 x cycles x n_harmonics`` degrees of freedom.  One decision about the lowest
    frequencies, firmer than any single band's.

    Parameters
    ----------
    X, Y
        Per-cycle harmonic spectra (cycles x harmonics) of stimulus and response.
    n_harmonics
        How many of the lowest harmonics to pool (>= 1).
    """
    if n_harmonics < 1 or n_harmonics > X.shape[1]:
        raise ValueError(f"n_harmonics must be 1..{X.shape[1]}, got {n_harmonics}")
    x, y = X[:, :n_harmonics], Y[:, :n_harmonics]
    sxy = np.sum(np.conj(x) * y)
    sxx = np.sum(np.abs(x) ** 2)
    syy = np.sum(np.abs(y) ** 2)
    if not sxx > 0:
        raise ValueError("the stimulus has no power at its lowest harmonics")
    H = sxy / sxx
    coh = abs(sxy) ** 2 / (sxx * syy) if syy > 0 else 0.0
    r, _ = _confidence(
        np.array([coh]), np.array([sxx]), np.array([syy]), np.array([H]), np.array([2.0 * x.size])
    )
    return complex(H), float(r[0])


def frf_from_spectra(
    X: np.ndarray,
    Y: np.ndarray,
    stimulus: PRTSStimulus,
    noise_var: np.ndarray | None = None,
) -> FRFResult:
    """Band-averaged FRF from per-cycle harmonic spectra ``X``, ``Y`` (cycles x harmonics),
    with each band's noise variance if given (:func:`band_noise_var`)."""
    gxy = np.sum(np.conj(X) * Y, axis=0)
    gxx = np.sum(np.abs(X) ** 2, axis=0)
    gyy = np.sum(np.abs(Y) ** 2, axis=0)
    if np.any(gxx <= 0):
        raise ValueError(
            "the stimulus has no power at some stimulated harmonics: is it the configured PRTS?"
        )
    B = band_matrix(stimulus)
    bxy, bxx, byy = B @ gxy, B @ gxx, B @ gyy
    H = bxy / bxx
    with np.errstate(invalid="ignore", divide="ignore"):
        coh = np.where(byy > 0, np.abs(bxy) ** 2 / (bxx * byy), 0.0)
    sizes = np.array([hi - lo + 1 for lo, hi in stimulus.band_groups], dtype=float)
    n_cyc = X.shape[0]
    dof = n_cyc * 2.0 * sizes
    r, ph = _confidence(coh, bxx, byy, H, dof)
    return FRFResult(
        freq_hz=stimulus.band_centres_hz(),
        H=H,
        coherence=coh,
        gxx=bxx,
        gyy=byy,
        n_cycles=n_cyc,
        gain_bound=r,
        phase_bound_rad=ph,
        harmonic_freq_hz=stimulus.harmonic_freqs_hz(),
        harmonic_H=gxy / gxx,
        noise_var=noise_var,
    )


def band_power(X: np.ndarray, stimulus: PRTSStimulus) -> np.ndarray:
    """``sum_{c, j in b} |X_cj|^2`` per band of per-cycle stimulus spectra ``X``."""
    return (band_matrix(stimulus) > 0) @ np.sum(np.abs(X) ** 2, axis=0)


def frf(
    stimulus_deg: np.ndarray,
    response_deg: np.ndarray,
    fs_hz: float,
    stimulus: PRTSStimulus,
    *,
    method: str = "onset",
    onset_s: float | None = None,
    discard_cycles: int = FRFSettings.discard_cycles,
    lab: LabWindows = LabWindows(),
) -> FRFResult:
    """FRF of ``response_deg`` against ``stimulus_deg`` at the stimulus' bands.

    Parameters
    ----------
    stimulus_deg, response_deg
        Samples on one time base (``onset``) or the lab's commanded profile and
        recording (``lab``); any unit, the FRF is their ratio.
    fs_hz
        Sampling rate of both signals.
    stimulus
        The configured PRTS; gives the cycle length, harmonics and band groups.
    method
        ``"onset"`` (cycles cut from ``onset_s``) or ``"lab"`` (fixed lab windows).
    onset_s
        Time of the stimulus profile's first sample, relative to the first sample
        (required for ``onset``).
    discard_cycles
        Leading cycles not accumulated (default 1, the transient).

    Returns
    -------
    FRFResult
    """
    x = _check_signal("stimulus", stimulus_deg)
    y = _check_signal("response", response_deg)
    if not np.isfinite(fs_hz) or fs_hz <= 0:
        raise ValueError(f"sampling rate must be positive, got fs_hz = {fs_hz}")
    if discard_cycles < 0:
        raise ValueError(f"discard_cycles must be >= 0, got {discard_cycles}")
    harmonics = stimulus.odd_harmonics()
    if method == "onset":
        if onset_s is None:
            raise ValueError("method 'onset' needs the stimulus onset time onset_s")
        if x.size != y.size:
            raise ValueError(
                f"stimulus ({x.size} samples) and response ({y.size} samples) are not on one "
                "time base; resample them to the same length and rate"
            )
        return FRFPlan.onset(x, fs_hz, onset_s, stimulus, discard_cycles).frf(y)
    if method == "lab":
        stim0, resp0 = cycle_windows_lab(x.size, y.size, lab, discard_cycles)
        X = harmonic_spectra(x, stim0, lab.length, harmonics)
        Yall = harmonic_spectra(y, resp0, lab.length, _all_harmonics(stimulus))
        noise = band_noise_var(Yall, (), band_power(X, stimulus), stimulus)
        return frf_from_spectra(X, Yall[:, harmonics - 1], stimulus, noise)
    raise ValueError(f"unknown FRF method {method!r}; expected 'onset' or 'lab'")


@dataclass(frozen=True)
class FRFPlan:
    """Precomputed windows and stimulus spectra for many FRFs against one stimulus.

    The model-fitting loop computes the FRF of thousands of simulated responses against
    the same stimulus; the plan computes the stimulus part once.  ``plan.frf(y)`` equals
    ``frf(stimulus_samples, y, ...)`` with the same settings.
    """

    stimulus: PRTSStimulus
    starts: np.ndarray
    n_per: int
    X: np.ndarray
    n_samples: int

    def __post_init__(self) -> None:
        B = band_matrix(self.stimulus)
        # H_band = B (sum_c conj(X_c) Y_c) / (B sum_c |X_c|^2): fold B and the
        # denominator into one (bands x cycles x harmonics) weight array.
        den = B @ np.sum(np.abs(self.X) ** 2, axis=0)
        w = B[:, None, :] * np.conj(self.X)[None, :, :] / den[:, None, None]
        object.__setattr__(self, "_weights", w.reshape(B.shape[0], -1))
        object.__setattr__(self, "_harmonics", self.stimulus.odd_harmonics())

    @classmethod
    def of_table(
        cls, table, stimulus: PRTSStimulus, discard_cycles: int = FRFSettings.discard_cycles
    ) -> FRFPlan:
        """The plan of an angles table (:class:`headsway.formats.angles_table.AnglesTable`):
        its ``stimulus_deg`` column from its onset, against the configured PRTS at the
        table's amplitude."""
        return cls.onset(
            table["stimulus_deg"],
            table.fs_hz,
            table.onset_s(),
            stimulus.with_amplitude(table.amplitude_deg),
            discard_cycles,
        )

    @classmethod
    def onset(
        cls,
        stimulus_samples: np.ndarray,
        fs_hz: float,
        onset_s: float,
        stimulus: PRTSStimulus,
        discard_cycles: int = FRFSettings.discard_cycles,
    ) -> FRFPlan:
        x = _check_signal("stimulus", stimulus_samples)
        starts = cycle_windows_onset(x.size, fs_hz, onset_s, stimulus, discard_cycles)
        n_per = round(stimulus.period_s * fs_hz)
        harmonics = stimulus.odd_harmonics()
        if harmonics[-1] >= n_per // 2:
            raise ValueError(
                f"fs_hz = {fs_hz} is too low for harmonic {harmonics[-1]} of the stimulus"
            )
        return cls(stimulus, starts, n_per, harmonic_spectra(x, starts, n_per, harmonics), x.size)

    @property
    def n_needed(self) -> int:
        """Samples of a response that the windows read (the last window's end)."""
        return int(self.starts[-1]) + self.n_per

    def band_H(self, y: np.ndarray) -> np.ndarray:
        """Band-averaged complex FRF of response ``y`` (no checks, for inner loops)."""
        Y = harmonic_spectra(y, self.starts, self.n_per, self._harmonics)
        return self._weights @ Y.ravel()

    def _spectra(self, y: np.ndarray, harmonics: np.ndarray | None = None) -> np.ndarray:
        """Checked per-cycle spectra of response ``y`` in the plan's windows (at the
        stimulated harmonics, or at ``harmonics``)."""
        y = _check_signal("response", y)
        if y.size < self.n_needed:
            raise ValueError(
                f"response has {y.size} samples; the stimulus windows need {self.n_needed}"
            )
        h = self._harmonics if harmonics is None else harmonics
        return harmonic_spectra(y, self.starts, self.n_per, h)

    def pooled(self, y: np.ndarray, n_harmonics: int) -> tuple[complex, float]:
        """:func:`pooled_frf` of response ``y`` over the lowest ``n_harmonics``."""
        return pooled_frf(self.X, self._spectra(y), n_harmonics)

    def noise_var(self, y: np.ndarray, regressors: Sequence[np.ndarray] = ()) -> np.ndarray:
        """:func:`band_noise_var` of response ``y`` with ``regressors`` (signals on the
        same samples) regressed out."""
        h = _all_harmonics(self.stimulus)
        Y = self._spectra(y, h)
        R = [self._spectra(r, h) for r in regressors]
        return band_noise_var(Y, R, band_power(self.X, self.stimulus), self.stimulus)

    def frf(self, y: np.ndarray, regressors: Sequence[np.ndarray] = ()) -> FRFResult:
        """Full FRF result of response ``y`` against the plan's stimulus, with each band's
        noise variance (``regressors``: what of ``y`` is not noise, see
        :func:`band_noise_var`)."""
        h = _all_harmonics(self.stimulus)
        Yall = self._spectra(y, h)
        R = [self._spectra(r, h) for r in regressors]
        noise = band_noise_var(Yall, R, band_power(self.X, self.stimulus), self.stimulus)
        return frf_from_spectra(self.X, Yall[:, self._harmonics - 1], self.stimulus, noise)


def _all_harmonics(stimulus: PRTSStimulus, reach: int = NOISE_REACH) -> np.ndarray:
    """Harmonic numbers 1 .. (the highest stimulated one + ``reach``): what the noise
    estimate of every band reads."""
    return np.arange(1, 2 * stimulus.n_odd_harmonics + reach)
