"""A synthetic cohort's settings (``CohortSpec``: subjects, trials, seed, noise, effects,
the realistic twin and its ``clean`` preset), validated with messages that name the key."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

from ..experiment.design import PAPER_DESIGN
from ..model.parameters import FITTED_PARAMS
from .spread import SPREADS

__all__ = ["CLEAN", "MAX_SUBJECTS", "MAX_TRIALS", "PRESETS", "CohortSpec"]


#: Largest synthetic cohort and most repeats of a condition (each trial is a few jobs).
MAX_SUBJECTS = 100_000


MAX_TRIALS = 100
#: The largest stimulus amplitude a synthetic cohort is made at (deg, peak to peak).
MAX_AMPLITUDE_DEG = 4.0


@dataclass(frozen=True)
class CohortSpec:
    """Settings of a synthetic cohort (the config's ``synthetic:`` block).

    Attributes
    ----------
    n_subjects, seed, visions, amplitudes_deg, trials
        Design.
    subject_share
        Share of each parameter's log-variance common to a subject across conditions.
    differences
        Parameter -> factor on the Table 2 means (coefficient of variation kept).
    head_variant, theta_G_deg
        Variant that makes the head sway (its theta_FS and controlled variable) and the
        gravity dead zone of the truth (0 unless the variant frees it).
    effects
        ``"table2"``: each condition drawn around its own Table 2 mean (the paper's
        vision and amplitude differences are built in); ``"none"``: every condition from
        one distribution per parameter, Table 2 pooled over the conditions (no effect to
        find: for false-positive rates).
    effect_scale
        With ``effects: table2``, each condition's mean is Table 2's pooled mean times
        (its Table 2 mean / the pooled mean) to this power, its coefficient of variation
        kept: 1 is the paper's condition differences, 2 twice them on the log scale, 0
        none (for the population estimator's power).
    spread
        The true between-subject spread (coefficient of variation per parameter and
        condition): ``"calibrated"`` (:data:`TWIN_SPREAD`, Table 2's spread less the
        estimation noise of a fit on this twin), ``"table2"`` (Table 2's printed spread
        as true spread: the estimation noise counted twice, the twin before its
        re-calibration), ``"none"`` (every subject at the condition's mean: what the
        fits' spread is from estimation noise alone).
    marker_noise_mm, platform_noise_deg
        Gaussian measurement noise per coordinate and of the platform sensor.
    neck_noise_nm, neck_noise_corner_hz
        Unmodelled head motion: an aperiodic neck torque (first-order low-pass noise of
        this RMS and corner) acting on the head through the closed loop, in quiet stance
        too.
    drift_nm
        A slow sway drift: a neck torque of this RMS with a 1/f power spectrum from
        the record's lowest frequency (1 / its length) to ``drift_corner_hz`` and 1/f^3
        above, acting like the neck torque noise (0: none, the default).
    drift_corner_hz
        Upper end of the drift's 1/f range.
    anthro_cv
        Per-subject spread (coefficient of variation) of head mass, COM height and
        inertia around Table 1; the model of the truth also takes the subject's own
        leg and trunk lengths (the marker geometry's).  The fit keeps Table 1, as a real
        analysis must.  0: every subject is Table 1.
    platform_corner_hz
        The platform's own dynamics: its tilt is its command through a second-order
        low-pass of this natural frequency (damping 0.7); 0: an ideal platform.
    time_jitter_s
        Half-width of the uniform jitter of the raw time stamps around the raw rate.
    dropouts, dropout_samples
        Dropouts per trial (random markers) and their length range in samples.
    platform_lag_s, quiet_stance_s
        Ranges (uniform) of the platform's lag behind its command and of the quiet stance.
    raw_fs_hz, tail_s
        Nominal raw rate; recording after the stimulus.
    """

    n_subjects: int = 19
    seed: int = 2024
    visions: tuple[str, ...] = PAPER_DESIGN.visions
    amplitudes_deg: tuple[float, ...] = PAPER_DESIGN.amplitudes_deg
    trials: int = 1
    subject_share: float = 0.5
    differences: Mapping[str, float] = field(default_factory=dict)
    head_variant: str = "ii"
    theta_G_deg: float = 0.0
    effects: str = "table2"
    effect_scale: float = 1.0
    spread: str = "calibrated"
    marker_noise_mm: float = 0.1
    platform_noise_deg: float = 0.002
    neck_noise_nm: float = 0.08
    neck_noise_corner_hz: float = 1.0
    drift_nm: float = 0.0
    drift_corner_hz: float = 0.5
    anthro_cv: float = 0.1
    platform_corner_hz: float = 5.0
    time_jitter_s: float = 0.002
    dropouts: int = 3
    dropout_samples: tuple[int, int] = (2, 6)
    platform_lag_s: tuple[float, float] = (0.03, 0.05)
    quiet_stance_s: tuple[float, float] = (1.0, 3.0)
    raw_fs_hz: float = 100.0
    tail_s: float = 2.0

    def __post_init__(self) -> None:
        if self.n_subjects < 1:
            raise ValueError(f"synthetic n_subjects must be >= 1, got {self.n_subjects}")
        for k, hi in (("n_subjects", MAX_SUBJECTS), ("trials", MAX_TRIALS)):
            if getattr(self, k) > hi:
                raise ValueError(f"synthetic {k} must be at most {hi}, got {getattr(self, k)}")
        if not 0 < self.raw_fs_hz <= 10_000:
            raise ValueError(
                f"synthetic raw_fs_hz must be in (0, 10000] Hz, got {self.raw_fs_hz:g}"
            )
        bad = sorted(set(self.differences) - set(FITTED_PARAMS))
        if bad:
            raise ValueError(f"synthetic differences: unknown parameter(s) {bad}")
        for k, f in self.differences.items():
            if not (math.isfinite(f) and f > 0):
                raise ValueError(f"synthetic differences: factor of {k} must be positive, got {f}")
        for v in self.visions:
            if v not in ("EO", "EC"):
                raise ValueError(f"synthetic visions must be EO or EC, got {v!r}")
        for a in self.amplitudes_deg:
            if not 0 < float(a) <= MAX_AMPLITUDE_DEG:
                raise ValueError(
                    f"synthetic amplitude {a} deg: must be in (0, {MAX_AMPLITUDE_DEG:g}] deg "
                    "(Table 2 has 0.5 and 1 deg; the twin continues its trend to others)"
                )
        if not 0 <= self.subject_share < 1:
            raise ValueError("synthetic subject_share must be in [0, 1)")
        if self.time_jitter_s >= 0.5 / self.raw_fs_hz:
            raise ValueError("synthetic time_jitter_s must be below half a raw sample")
        if self.effects not in ("table2", "none"):
            raise ValueError(f"synthetic effects must be 'table2' or 'none', got {self.effects!r}")
        if self.spread not in SPREADS:
            raise ValueError(
                f"synthetic spread must be one of {list(SPREADS)}, got {self.spread!r}"
            )
        for k in (
            "marker_noise_mm",
            "neck_noise_nm",
            "drift_nm",
            "anthro_cv",
            "platform_corner_hz",
            "effect_scale",
        ):
            v = getattr(self, k)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"synthetic {k} must be >= 0, got {v}")
        for k in ("neck_noise_corner_hz", "drift_corner_hz"):
            if not getattr(self, k) > 0:
                raise ValueError(f"synthetic {k} must be positive, got {getattr(self, k)}")
        if 0 < self.platform_corner_hz < 1.0:
            raise ValueError("synthetic platform_corner_hz must be 0 (ideal) or >= 1 Hz")

    def as_clean(self) -> CohortSpec:
        """The same cohort (same truth, same body sway) from the ``clean`` twin."""
        return replace(self, **CLEAN)

    def scaled_noise(self, factor: float) -> CohortSpec:
        """The same cohort with its marker and neck-torque noise scaled by ``factor``."""
        return replace(
            self,
            marker_noise_mm=self.marker_noise_mm * factor,
            neck_noise_nm=self.neck_noise_nm * factor,
        )

    @classmethod
    def from_mapping(cls, spec: Mapping) -> CohortSpec:
        """From the config's ``synthetic:`` block; ``preset: clean`` starts from
        :data:`CLEAN` instead of the realistic defaults (keys given override it)."""
        kw = dict(spec)
        preset = kw.pop("preset", "realistic")
        if preset not in PRESETS:
            raise ValueError(f"synthetic preset must be one of {sorted(PRESETS)}, got {preset!r}")
        kw = {**PRESETS[preset], **kw}
        for k in (
            "visions",
            "amplitudes_deg",
            "dropout_samples",
            "platform_lag_s",
            "quiet_stance_s",
        ):
            if k in kw:
                kw[k] = tuple(kw[k])
        if "amplitudes_deg" in kw:
            kw["amplitudes_deg"] = tuple(float(a) for a in kw["amplitudes_deg"])
        allowed = set(cls.__dataclass_fields__)
        unknown = sorted(set(kw) - allowed)
        if unknown:
            raise ValueError(f"synthetic: unknown key(s) {unknown}; allowed {sorted(allowed)}")
        return cls(**kw)

    def conditions(self) -> list[tuple[str, float]]:
        return [(v, float(a)) for v in self.visions for a in self.amplitudes_deg]


#: The ``clean`` twin: the model's own anthropometrics, no unmodelled head motion, an
#: ideal platform and light marker noise (the twin before calibration; for tests and for
#: the noiseless level of the recovery audit).
CLEAN: dict = {
    "marker_noise_mm": 0.05,
    "neck_noise_nm": 0.0,
    "anthro_cv": 0.0,
    "platform_corner_hz": 0.0,
}


#: Named starting points of a synthetic cohort's settings.
PRESETS: dict[str, dict] = {"realistic": {}, "clean": CLEAN}
