"""Stimulus alignment: where in the recording the PRTS starts, to a fraction of a sample.

The measured platform track is cross-correlated with the ideal profile for the integer
lag, then the onset (and the amplitude) are refined by least squares against the exact
piecewise-linear profile shifted by a continuous onset.  Half a sample of misalignment
moves the fitted delay, K_D and K_G by 10-20% (docs/conventions.md section 3,
"Identifiability"), so the onset is never rounded to the sample grid.  The fit also
checks that the track really is the configured PRTS at the sheet's amplitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..experiment.stimulus import PRTSStimulus
from .ingest import QualityError

__all__ = ["Alignment", "align_stimulus"]


@dataclass(frozen=True)
class Alignment:
    """Result of aligning the ideal stimulus to a measured track.

    Attributes
    ----------
    onset_s
        Time (on the recording's time axis) of the profile's first sample.
    amplitude_ratio
        Least-squares scale of the ideal profile onto the track (1 = the sheet's amplitude).
    measured_pp_deg
        Peak-to-peak of the fitted profile (``amplitude_ratio`` x the ideal's).
    residual_rms_deg, relative_residual
        RMS misfit, absolute and relative to the profile's RMS.
    """

    onset_s: float
    amplitude_ratio: float
    measured_pp_deg: float
    residual_rms_deg: float
    relative_residual: float


def align_stimulus(
    t_s: np.ndarray,
    track_deg: np.ndarray,
    stimulus: PRTSStimulus,
    *,
    source: str = "trial",
    what: str = "platform",
    amplitude_tolerance: float = 0.1,
    max_relative_residual: float = 0.25,
) -> Alignment:
    """Find the onset of ``stimulus`` (at its amplitude) in a uniformly sampled track.

    Raises
    ------
    QualityError
        If the track is not the configured PRTS (relative residual above
        ``max_relative_residual``) or its amplitude differs from the stimulus' by more
        than ``amplitude_tolerance`` (both numbers in the message).
    """
    from ..numerics.core import correlate_valid, golden_minimize, median

    t = np.asarray(t_s, dtype=float)
    y = np.asarray(track_deg, dtype=float)
    fs = 1.0 / float(np.mean(np.diff(t)))
    prof = stimulus.as_function(0.0)
    n_prof = math.ceil(stimulus.n_cycles * stimulus.period_s * fs) + 1
    ideal = prof(np.arange(n_prof) / fs)
    if y.size < n_prof:
        raise QualityError(
            f"{source}: the {what} track ({y.size / fs:.2f} s) is shorter than the "
            f"stimulus ({n_prof / fs:.2f} s)"
        )
    # coarse: integer lag maximising the correlation with the (zero-mean) profile
    yc = y - median(y)
    corr = correlate_valid(yc, ideal)
    k = int(np.argmax(corr))

    n = float(y.size)
    sy = float(y.sum())

    def misfit(onset: float) -> tuple[float, float, float]:
        """Least squares of y ~ a * profile(t - onset) + b (b: a sensor offset)."""
        m = stimulus.as_function(onset)(t)
        sm, smm, smy = float(m.sum()), float(m @ m), float(m @ y)
        det = n * smm - sm * sm
        a = (n * smy - sm * sy) / det if det > 0 else 0.0
        b = (sy - a * sm) / n
        r = y - a * m - b
        return float(r @ r), a, b

    t0 = t[0] + k / fs
    onset = golden_minimize(lambda o: misfit(o)[0], t0 - 1.5 / fs, t0 + 1.5 / fs, xtol=1e-8)
    sse, a, _ = misfit(onset)
    model = a * stimulus.as_function(onset)(t)
    prms = float(np.sqrt(np.mean(model[(t >= onset) & (t <= onset + n_prof / fs)] ** 2)))
    rrms = math.sqrt(sse / y.size)
    rel = rrms / prms if prms > 0 else math.inf
    pp_ideal = float(np.ptp(ideal))
    if not rel <= max_relative_residual:
        raise QualityError(
            f"{source}: the {what} track is not the configured PRTS: the best-aligned "
            f"profile leaves {100 * rel:.0f}% of its RMS unexplained"
        )
    if not abs(a - 1.0) <= amplitude_tolerance:
        raise QualityError(
            f"{source}: the {what} moves {a * stimulus.pp_deg:.3g} deg peak-to-peak (nominal), "
            f"but the sample sheet says amplitude_deg = {stimulus.pp_deg:g}"
        )
    return Alignment(onset, a, a * pp_ideal, rrms, rel)
