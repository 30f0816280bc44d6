"""The analysed cycles of a record: from the stimulus onset (the workflow's) or the lab's
own window (``LabWindows``), and the checks of a signal before its spectrum."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .stimulus import PRTSStimulus

__all__ = ["LabWindows", "cycle_windows_lab", "cycle_windows_onset"]


@dataclass(frozen=True)
class LabWindows:
    """The lab's fixed window positions (1-based sample indices in its code).

    ``hop`` = 80 * 25 - 3 = 1997 samples between cycles, windows of ``length`` = 2000,
    response windows start at ``start + (k-1) hop``, stimulus windows ``shift`` samples
    earlier (the platform lags its command by 40 ms at 100 Hz).
    """

    hop: int = 1997
    start: int = 200
    shift: int = -4
    length: int = 2000


def _check_signal(name: str, x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {x.shape}")
    bad = ~np.isfinite(x)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"{name} has {int(bad.sum())} NaN or infinite samples (first at index {i}); "
            "fill or exclude them before computing an FRF"
        )
    return x


def cycle_windows_onset(
    n_samples: int, fs_hz: float, onset_s: float, stimulus: PRTSStimulus, discard: int = 1
) -> np.ndarray:
    """Start indices of whole cycles cut from the stimulus onset (``onset`` mode).

    The first window starts at the first sample at or after ``onset_s``; stimulus and
    response share the windows, so a sub-sample onset is carried by the stimulus
    samples themselves.  At most ``stimulus.n_cycles`` cycles are used.

    Raises
    ------
    ValueError
        If the cycle is not a whole number of samples at ``fs_hz`` or fewer than two
        whole cycles (``discard + 1``) follow the onset.
    """
    if not np.isfinite(fs_hz) or fs_hz <= 0:
        raise ValueError(f"sampling rate must be positive, got fs_hz = {fs_hz}")
    n_per = stimulus.period_s * fs_hz
    if abs(n_per - round(n_per)) > 1e-6:
        raise ValueError(
            f"the stimulus cycle ({stimulus.period_s} s) is not a whole number of samples "
            f"at fs_hz = {fs_hz}"
        )
    n_per = round(n_per)
    i0 = int(np.ceil(onset_s * fs_hz - 1e-9))
    if i0 < 0:
        raise ValueError(f"onset_s = {onset_s} lies before the first sample")
    n_avail = min(stimulus.n_cycles, (n_samples - i0) // n_per)
    need = discard + 1
    if n_avail < need:
        raise ValueError(
            f"only {max(n_avail, 0)} whole stimulus cycle(s) of {stimulus.period_s} s follow "
            f"the onset at {onset_s:.4f} s in {n_samples} samples at {fs_hz} Hz; at least "
            f"{need} are needed ({discard} discarded)"
        )
    return i0 + n_per * np.arange(discard, n_avail)


def cycle_windows_lab(
    n_stimulus: int, n_response: int, lab: LabWindows = LabWindows(), discard: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """0-based start indices of the lab's stimulus and response windows (``lab`` mode).

    Cycles ``k = discard + 1 .. floor(n_stimulus / hop)`` as in the lab's code.

    Raises
    ------
    ValueError
        If the stimulus gives fewer than ``discard + 1`` cycles or either signal is too
        short for the windows.
    """
    n_cyc = n_stimulus // lab.hop
    if n_cyc < discard + 1:
        raise ValueError(
            f"lab windows need at least {(discard + 1) * lab.hop} stimulus samples for "
            f"{discard + 1} cycles of {lab.hop}, got {n_stimulus}"
        )
    k = np.arange(discard + 1, n_cyc + 1)
    resp0 = lab.start + (k - 1) * lab.hop - 1
    stim0 = resp0 + lab.shift
    for name, starts, n in (("stimulus", stim0, n_stimulus), ("response", resp0, n_response)):
        end = int(starts[-1]) + lab.length
        if starts[0] < 0 or end > n:
            raise ValueError(
                f"{name} has {n} samples but the lab's windows for {n_cyc} cycles need "
                f"samples {int(starts[0]) + 1}..{end} (1-based); the response is too short "
                "for the lab's fixed windows: use method 'onset'"
            )
    return stim0, resp0
