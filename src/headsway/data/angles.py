"""From a uniformly sampled trial to its angles table (the data stage's product).

Aligns the ideal stimulus to the measured platform track (sub-sample onset), computes
the segment angles (:mod:`headsway.data.kinematics`), with the head's reference posture taken
from the quiet stance before the onset, checks that the body's sway answers the tilt in
the sagittal plane and in its direction (:func:`check_sagittal_response`), and returns
the angles table's header keys and columns (``time_s, stimulus_deg, legs_deg, trunk_deg,
head_deg, platform_deg``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..experiment.frf import FRFPlan
from ..experiment.stimulus import PRTSStimulus
from .alignment import Alignment, align_stimulus
from .ingest import QualityError, UniformTrial
from .kinematics import head_pitch_deg, legs_deg, legs_frontal_deg, trunk_deg
from .raw import MARKERS

__all__ = [
    "LOW_HARMONICS",
    "AnglesResult",
    "angles_file",
    "check_sagittal_response",
    "read_uniform_trial",
    "trial_angles",
]

#: How many of the lowest stimulated harmonics decide whether the legs follow the
#: platform's tilt: 0.05-0.35 Hz for the lab's 20 s PRTS (:func:`check_sagittal_response`)
LOW_HARMONICS = 4

_IDX = {k: i for i, k in enumerate(MARKERS)}


@dataclass(frozen=True)
class AnglesResult:
    """Header keys, columns and the alignment records of one trial."""

    meta: dict
    columns: dict[str, np.ndarray]
    alignment: Alignment
    command_alignment: Alignment | None

    @property
    def platform_lag_s(self) -> float | None:
        """How long the platform's motion lags its command (None without a command)."""
        if self.command_alignment is None:
            return None
        return self.alignment.onset_s - self.command_alignment.onset_s


def trial_angles(
    uni: UniformTrial,
    stimulus: PRTSStimulus,
    amplitude_deg: float,
    *,
    min_quiet_s: float = 0.5,
    quiet_margin_s: float = 0.1,
    extra_meta: dict | None = None,
) -> AnglesResult:
    """Angles table of a trial.

    Parameters
    ----------
    uni
        The ingested trial.
    stimulus
        The configured PRTS (its amplitude is replaced by ``amplitude_deg``).
    amplitude_deg
        The sample sheet's amplitude, checked against the platform track.
    min_quiet_s
        Least quiet stance before the onset for the head's reference posture.
    quiet_margin_s
        Quiet-stance samples closer than this to the onset are not used.
    extra_meta
        Keys added to the header (subject, cohort, vision, trial, ...).

    Raises
    ------
    QualityError
        Platform track not the PRTS, amplitude mismatch, too little quiet stance,
        collinear or duplicated head markers.
    """
    st = stimulus.with_amplitude(amplitude_deg)
    src = uni.source
    al = align_stimulus(uni.t_s, uni.platform_deg, st, source=src, what="platform")
    cmd = None
    if uni.command_deg is not None:
        cmd = align_stimulus(uni.t_s, uni.command_deg, st, source=src, what="command")
    t = uni.t_s
    quiet = t < al.onset_s - quiet_margin_s
    if t[quiet].size == 0 or t[quiet][-1] - t[0] < min_quiet_s:
        raise QualityError(
            f"{src}: only {max(al.onset_s - t[0], 0):.2f} s before the stimulus onset; the "
            f"head's reference posture needs at least {min_quiet_s} s of quiet stance"
        )
    m = uni.markers_mm
    head = m[:, [_IDX[k] for k in (1, 2, 3)], :]
    try:
        head_deg = head_pitch_deg(head, np.flatnonzero(quiet))
    except ValueError as exc:  # collinear or duplicated head markers: no pitch to measure
        raise QualityError(f"{src}: {exc} (markers 1-3)") from None
    hip = m[:, _IDX[7], :]
    chest = m[:, [_IDX[k] for k in (4, 5, 6)], :]
    stim_deg = st.as_function(al.onset_s)(t)
    legs = legs_deg(hip)
    try:
        plan = FRFPlan.onset(stim_deg, uni.fs_hz, al.onset_s - t[0], st)
    except ValueError:
        plan = None  # too few cycles for an FRF: the frf stage says so for this trial
    if plan is not None:
        check_sagittal_response(
            src,
            plan.pooled(legs, LOW_HARMONICS),
            plan.pooled(legs_frontal_deg(hip), LOW_HARMONICS),
        )
    cols = {
        "time_s": t,
        "stimulus_deg": stim_deg,
        "legs_deg": legs,
        "trunk_deg": trunk_deg(hip, chest),
        "head_deg": head_deg,
        "platform_deg": uni.platform_deg,
    }
    meta = {"fs_hz": uni.fs_hz, "amplitude_deg": float(amplitude_deg)}
    for k in ("subject", "cohort", "vision", "trial"):
        if k in uni.meta:
            meta[k] = uni.meta[k]
    meta.update(extra_meta or {})
    meta["onset_s"] = al.onset_s
    if cmd is not None:
        meta["platform_lag_s"] = al.onset_s - cmd.onset_s
    return AnglesResult(meta, cols, al, cmd)


def check_sagittal_response(
    src: str, sagittal: tuple[complex, float], frontal: tuple[complex, float] | None
) -> None:
    """Check that the legs sway with the platform's tilt: forward, in the sagittal plane.

    At the stimulus' lowest frequencies a person on a tilting platform follows it (the
    proprioceptive reference dominates there): the legs-in-space FRF ``a_LS / a_FS`` has
    a phase near zero in the conventions of docs/conventions.md section 1 (both positive forward,
    toes down).  Each argument is ``(H, r)``, that FRF pooled over the
    :data:`LOW_HARMONICS` lowest stimulated harmonics and the radius of its 95%
    confidence disc (:func:`headsway.experiment.frf.pooled_frf`).  The margins on the
    twin and on the lab's trial are in docs/reliability.md.

    Two mistakes in a raw export keep every height, length and lean plausible (the
    checks of :func:`headsway.data.ingest.ingest`) and are seen only here:

    * **the sagittal and frontal axes swapped** (x and y): the legs' sideways lean
      (:func:`headsway.data.kinematics.legs_frontal_deg`) answers the tilt significantly
      (``|H_f| > r_f``) and more than the sagittal lean does (``|H_f| > |H_s|``);
    * **the anterior axis reversed** (the sign of x, or of the platform): the sagittal
      FRF's confidence disc lies wholly in the left half-plane, ``Re H_s + r_s < 0``.

    Both ask for significance, so that a subject who barely answers the tilt (low gain,
    noisy phase) is never excluded by chance: no decision is made then.

    Raises
    ------
    QualityError
        Naming the file, what looks wrong, the numbers and the setting to check.
    """
    H, r = sagittal
    if frontal is not None:
        Hf, rf = frontal
        if abs(Hf) > rf and abs(Hf) > abs(H):
            raise QualityError(
                f"{src}: the legs answer the tilt sideways more than forward (pooled gain "
                f"{abs(Hf):.2f} frontal vs {abs(H):.2f} sagittal at {_low_hz()}): the x "
                "and y axes look swapped (check raw_format.axes: x forward, y to the left)"
            )
    if H.real + r < 0:
        raise QualityError(
            f"{src}: the legs sway against the platform's tilt at {_low_hz()} (phase "
            f"{np.degrees(np.angle(H)):+.0f} deg, gain {abs(H):.2f} +- {r:.2f}): the "
            "anterior axis or the platform's sign is reversed (check raw_format.axes: x "
            "forward; a toes-down tilt is positive)"
        )


def _low_hz() -> str:
    return f"the {LOW_HARMONICS} lowest stimulated frequencies"


def read_uniform_trial(path: str) -> UniformTrial:
    """Read an ingested trial (format v1 on a uniform grid, header key ``fs_hz``)."""
    from .raw import read_raw_trial

    raw = read_raw_trial(path)
    if "fs_hz" not in raw.meta:
        raise ValueError(f"{path}: not an ingested trial (no '# fs_hz:' header key)")
    meta = dict(raw.meta)
    meta["fs_hz"] = float(meta["fs_hz"])
    if np.any(np.isnan(raw.markers_mm)) or np.any(np.isnan(raw.platform_deg)):
        raise ValueError(f"{path}: an ingested trial must be gap-free")
    return UniformTrial(raw.t_s, raw.platform_deg, raw.markers_mm, raw.command_deg, meta, path)


def angles_file(
    uniform_path: str,
    out_angles: str,
    stimulus: PRTSStimulus,
    amplitude_deg: float,
    extra_meta: dict | None = None,
) -> AnglesResult:
    """Angles table of an ingested trial, written atomically and only on success."""
    from ..formats.angles_table import write_angles_table

    res = trial_angles(
        read_uniform_trial(uniform_path), stimulus, amplitude_deg, extra_meta=extra_meta
    )
    write_angles_table(out_angles, res.meta, res.columns)
    return res
