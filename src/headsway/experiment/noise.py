"""Each FRF band's noise from the record alone: the PRTS has no power at the even
harmonics, so the response there is noise, and the analysed cycles repeat the same
stimulus, so their differences are noise (complex Gaussian band noise assumed)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .stimulus import PRTSStimulus

__all__ = ["NOISE_REACH", "band_noise_var"]


#: How far (in harmonic numbers) on each side of a band its noise samples reach: the
#: even harmonics and cycle deviations from ``2 lo - 1 - NOISE_REACH`` to
#: ``2 hi - 1 + NOISE_REACH`` (``lo, hi`` the band's odd-harmonic indices).  Wider
#: averages more samples; narrower follows the noise's spectrum and the regression's
#: frequency dependence closer (tests/test_frf.py measures both against the twin).
NOISE_REACH = 4


def band_noise_var(
    Y: np.ndarray,
    regressors: Sequence[np.ndarray],
    stimulus_power: np.ndarray,
    stimulus: PRTSStimulus,
    reach: int = NOISE_REACH,
) -> np.ndarray:
    """Complex variance of each band's FRF value from the response's own noise.

    Parameters
    ----------
    Y
        Per-cycle spectra of the response at harmonics ``1 .. M`` (cycles x M, scaled as
        :func:`harmonic_spectra`; ``M >= 2 n_odd - 1 + reach``).
    regressors
        Spectra of the same shape of recorded signals whose effect on the response is not
        noise (for the head: the legs' and trunk's angles); regressed out per band, each
        with one complex coefficient, from the noise samples.
    stimulus_power
        ``sum_{c, j in b} |X_cj|^2`` per band: the stimulus' power the band value is
        normalised by.
    stimulus
        The PRTS (its band groups).

    Returns
    -------
    numpy.ndarray
        ``sigma_b^2 / stimulus_power_b`` per band: ``sigma_b^2`` the mean squared residual
        of the band's noise samples (even harmonics in every cycle; the cycles'
        deviations from their mean at the odd harmonics, ``cycles - 1`` orthonormal
        contrasts each) after the regression, divided by their number less the
        regressors'.  NaN where fewer than two samples remain.
    """
    C, M = Y.shape
    Q = np.linalg.svd(np.eye(C) - 1.0 / C)[0][:, : C - 1] if C > 1 else np.zeros((1, 0))
    out = np.full(len(stimulus.band_groups), np.nan)
    for b, (lo, hi) in enumerate(stimulus.band_groups):
        h = np.arange(max(1, 2 * lo - 1 - reach), min(M, 2 * hi - 1 + reach) + 1)
        even, odd = h[h % 2 == 0] - 1, h[h % 2 == 1] - 1  # column indices

        y = _noise_samples(Y, even, odd, Q)
        n = y.size
        A = (
            np.column_stack([_noise_samples(R, even, odd, Q) for R in regressors])
            if regressors
            else None
        )
        k = 0 if A is None else A.shape[1]
        if A is not None and n - k >= 2:
            coef, *_ = np.linalg.lstsq(A, y, rcond=None)
            y = y - A @ coef
        else:
            k = 0
        if n - k >= 2 and stimulus_power[b] > 0:
            out[b] = float(np.sum(np.abs(y) ** 2)) / (n - k) / stimulus_power[b]
    return out


def _noise_samples(S: np.ndarray, even: np.ndarray, odd: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """A spectrum's noise samples: its values at the even harmonics (every cycle) and the
    cycles' orthonormal deviations from their mean at the odd ones."""
    return np.concatenate([S[:, even].ravel(), (Q.T @ S[:, odd]).ravel()])
