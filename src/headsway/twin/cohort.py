"""Synthetic cohorts: raw marker trials from the digital twin, with their ground truth.

A cohort is N subjects x vision (EO, EC) x amplitude (0.5, 1 deg) x trials, all
deterministic from one seed (each trial has its own seed stream, so the output does not
depend on the order or the parallelism of generation).  Per trial:

* **neck parameters** drawn around the paper's Table 2 for that condition: log-normal
  with the printed mean and a true between-subject spread (``spread``: by default
  :data:`TWIN_SPREAD`, what remains of Table 2's spread once the estimation noise of a
  fit at the paper's error level is taken out), a share ``subject_share`` of the
  log-variance common to a subject across conditions (repeated measures);
  ``differences`` scale the means (a hypothesised patient group: a stiffer neck, a
  longer delay);
* **leg and trunk sway** from the whole-body model (:mod:`headsway.twin.synthetic`), with a
  subject's own sway gains and spontaneous sway;
* **head sway** from the neck model (variant ``ii`` by default), from rest, with the
  subject's own anthropometrics and an unmodelled neck torque (coloured noise acting
  through the closed loop, and optionally a slow 1/f sway drift, ``drift_nm``): the
  realistic twin, calibrated so that the fits' mean error is the paper's (README, "The
  digital twin");
* **markers** from each subject's own geometry (segment lengths and marker offsets
  around Table 1) at irregular time stamps, with Gaussian noise of the order of
  ultrasound systems and a few short dropouts;
* **the platform** follows its command through its own dynamics (a second-order
  low-pass) with a lag of a few tens of ms; the trial starts with 1-3 s of quiet stance.

``preset: clean`` (:data:`CLEAN`) is the twin without those imperfections: the model's
own body, no neck torque, an ideal platform.

The generator writes the raw trial files (format v1), the sample sheet and a
ground-truth table (true parameters, onset, lag, segment-angle RMS).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..experiment.stimulus import PRTSStimulus, lab_stimulus
from ..formats.names import subject_id, trial_id
from ..model.parameters import FITTED_PARAMS, Anthropometrics, NeckParams, Variant, builtin_variant
from ..model.parameters import PAPER_TABLE2 as TABLE2
from ..model.stability import is_stable
from .synthetic import (
    EYES_CLOSED,
    EYES_OPEN,
    body_sway,
    coloured_noise,
    drift_noise,
    head_sway,
    platform_motion,
)

__all__ = [
    "ESTIMATION_NOISE_CV",
    "SPREAD_FLOOR_CV",
    "TABLE2",
    "TWIN_SPREAD",
    "CohortSpec",
    "SyntheticRawTrial",
    "draw_parameters",
    "generate_cohort",
    "synthetic_raw_trial",
    "true_cv",
    "twin_spread",
]


#: Largest synthetic cohort and most repeats of a condition (each trial is a few jobs).
MAX_SUBJECTS = 100_000
MAX_TRIALS = 100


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
    visions: tuple[str, ...] = ("EC", "EO")
    amplitudes_deg: tuple[float, ...] = (0.5, 1.0)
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
            if (self.visions[0], float(a)) not in TABLE2:
                raise ValueError(f"synthetic amplitude {a} deg: Table 2 has only 0.5 and 1 deg")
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


def subject_anthropometrics(spec: CohortSpec, subject: int, geo: Geometry) -> Anthropometrics:
    """A synthetic subject's own body (Table 1 when ``spec.anthro_cv`` is 0): head mass,
    COM height and inertia log-normal around Table 1 (inertia scaling with ``m h^2``),
    leg and trunk lengths those of the marker geometry."""
    if spec.anthro_cv == 0:
        return Anthropometrics()
    t1 = Anthropometrics()
    z = np.random.default_rng([spec.seed, 6, subject]).standard_normal(3)
    cv = spec.anthro_cv
    m = t1.mass_kg * math.exp(cv * z[0])
    h = t1.com_height_m * math.exp(cv * z[1])
    J = t1.inertia_kg_m2 * (m / t1.mass_kg) * (h / t1.com_height_m) ** 2 * math.exp(0.5 * cv * z[2])
    return replace(
        t1,
        mass_kg=m,
        com_height_m=h,
        inertia_kg_m2=J,
        leg_length_m=geo.leg_m,
        trunk_length_m=geo.trunk_m,
    )


def _lognormal(mean: float, std: float) -> tuple[float, float]:
    s2 = math.log(1.0 + (std / mean) ** 2)
    return math.log(mean) - s2 / 2.0, math.sqrt(s2)


#: No parameter's true between-subject spread goes below this coefficient of variation:
#: people differ, even where a fit's estimation noise alone reaches the spread the paper
#: printed.
SPREAD_FLOOR_CV = 0.15

#: Coefficient of variation of the converged variant-ii fits of this twin with every
#: subject at its condition's Table 2 mean (``spread: none``): estimation noise alone,
#: per condition and parameter, over the six calibration cohorts (seeds 7-12, 456 fits;
#: ``python benchmarks/bench_twin.py --spread``).
ESTIMATION_NOISE_CV: dict[tuple[str, float], dict[str, float]] = {
    ("EC", 0.5): {
        "K_P": 0.814,
        "K_D": 1.106,
        "K_PP": 0.613,
        "K_PD": 0.596,
        "K_G": 1.103,
        "delay_s": 0.916,
    },
    ("EC", 1.0): {
        "K_P": 0.79,
        "K_D": 0.974,
        "K_PP": 0.634,
        "K_PD": 0.503,
        "K_G": 1.156,
        "delay_s": 0.751,
    },
    ("EO", 0.5): {
        "K_P": 0.886,
        "K_D": 1.056,
        "K_PP": 0.793,
        "K_PD": 0.738,
        "K_G": 1.023,
        "delay_s": 1.039,
    },
    ("EO", 1.0): {
        "K_P": 0.757,
        "K_D": 0.885,
        "K_PP": 0.855,
        "K_PD": 0.753,
        "K_G": 1.289,
        "delay_s": 0.931,
    },
}


def true_cv(paper_cv: float, noise_cv: float) -> float:
    """``cv_t`` from ``1 + cv_p^2 = (1 + cv_t^2) (1 + cv_n^2)`` (a fitted value as the
    truth times an independent estimation factor), never below the floor."""
    return max(math.sqrt(max((1 + paper_cv**2) / (1 + noise_cv**2) - 1.0, 0.0)), SPREAD_FLOOR_CV)


def twin_spread(
    noise_cv: Mapping[tuple[str, float], Mapping[str, float]],
) -> dict[tuple[str, float], dict[str, float]]:
    """The true spread per condition and parameter that leaves, with the estimation
    noise ``noise_cv``, Table 2's (:func:`true_cv` of each cell)."""
    return {
        c: {k: true_cv(s / m, noise_cv[c][k]) for k, (m, s) in TABLE2[c].items()} for c in TABLE2
    }


#: The twin's true between-subject spread, coefficient of variation per condition and
#: parameter: what remains of Table 2's once the estimation noise
#: (:data:`ESTIMATION_NOISE_CV`) is taken out, never below :data:`SPREAD_FLOOR_CV`.
TWIN_SPREAD: dict[tuple[str, float], dict[str, float]] = twin_spread(ESTIMATION_NOISE_CV)

#: The ``spread`` settings: condition -> parameter -> true coefficient of variation.
SPREADS: dict[str, dict[tuple[str, float], dict[str, float]]] = {
    "calibrated": TWIN_SPREAD,
    "table2": {c: {k: s / m for k, (m, s) in TABLE2[c].items()} for c in TABLE2},
    "none": {c: dict.fromkeys(TABLE2[c], 0.0) for c in TABLE2},
}


def _cell(spread: str, condition: tuple[str, float], parameter: str) -> tuple[float, float]:
    """Table 2's mean of a parameter in a condition and the twin's true std there."""
    m = TABLE2[condition][parameter][0]
    return m, m * SPREADS[spread][condition][parameter]


def _pooled(parameter: str, spread: str) -> tuple[float, float]:
    """Table 2's mean of a parameter pooled over its four conditions and the std of the
    mixture of the conditions (mean variance plus the variance of the means)."""
    cells = [_cell(spread, c, parameter) for c in TABLE2]
    m = sum(mu for mu, _ in cells) / len(cells)
    var = sum(s * s for _, s in cells) / len(cells) + sum((mu - m) ** 2 for mu, _ in cells) / len(
        cells
    )
    return m, math.sqrt(var)


def draw_parameters(
    spec: CohortSpec, subject: int, vision: str, amp: float, trial: int, attempt: int = 0
) -> NeckParams:
    """True neck parameters of one trial (deterministic in its arguments)."""
    zs = np.random.default_rng([spec.seed, 1, subject]).standard_normal(len(FITTED_PARAMS))
    ze = np.random.default_rng(
        [spec.seed, 2, subject, spec.visions.index(vision), round(amp * 1000), trial, attempt]
    ).standard_normal(len(FITTED_PARAMS))
    rho = spec.subject_share
    vals = {}
    for i, k in enumerate(FITTED_PARAMS):
        m, s = (
            _cell(spec.spread, (vision, amp), k)
            if spec.effects == "table2"
            else _pooled(k, spec.spread)
        )
        if spec.effects == "table2" and spec.effect_scale != 1.0:
            pm = _pooled(k, spec.spread)[0]  # (the means do not depend on the spread)
            m, s = pm * (m / pm) ** spec.effect_scale, s / m * pm * (m / pm) ** spec.effect_scale
        f = spec.differences.get(k, 1.0)
        mu, sg = _lognormal(m * f, s * f) if s > 0 else (math.log(m * f), 0.0)
        z = math.sqrt(rho) * zs[i] + math.sqrt(1 - rho) * ze[i] if attempt == 0 else ze[i]
        vals[k] = math.exp(mu + sg * z)
    vals["delay_s"] = min(vals["delay_s"], 0.29)
    vals["theta_G_deg"] = spec.theta_G_deg
    return NeckParams.from_edge(vals)


@dataclass(frozen=True)
class Geometry:
    """A subject's body and marker geometry (m, lab frame at upright posture)."""

    leg_m: float
    trunk_m: float
    chest_offsets: np.ndarray  # (3, 3) in the trunk frame, from the hip
    head_offsets: np.ndarray  # (3, 3) in the head frame, from the neck pivot
    knee_offsets: np.ndarray  # (2, 3) in the leg frame, from the ankle
    posture_deg: tuple[float, float, float]  # legs, trunk, head mean angles

    @classmethod
    def draw(cls, rng: np.random.Generator) -> Geometry:
        leg = 0.8543 * (1 + 0.05 * rng.standard_normal())
        trunk = 0.5011 * (1 + 0.06 * rng.standard_normal())
        chest = np.array([[0.12, 0.0, 0.70], [0.10, 0.09, 0.62], [0.10, -0.09, 0.62]])
        chest[:, 2] *= trunk
        chest += 0.01 * rng.standard_normal((3, 3))
        # a headband: forehead and the two sides of the back of the head (~20 cm apart)
        head = np.array([[0.10, 0.0, 0.15], [-0.10, 0.07, 0.15], [-0.10, -0.07, 0.15]])
        head += 0.01 * rng.standard_normal((3, 3))
        knee = np.array([[0.05, 0.05, 0.55], [0.05, -0.05, 0.55]])
        knee[:, 2] *= leg
        posture = (
            2.0 + rng.standard_normal(),
            -3.0 + 2 * rng.standard_normal(),
            8.0 + 3 * rng.standard_normal(),
        )
        return cls(leg, trunk, chest, head, knee, posture)


def _ry(a: np.ndarray) -> np.ndarray:
    """Rotations about +y by angles a (rad): (n, 3, 3)."""
    c, s = np.cos(a), np.sin(a)
    R = np.zeros((a.size, 3, 3))
    R[:, 0, 0] = c
    R[:, 0, 2] = s
    R[:, 1, 1] = 1.0
    R[:, 2, 0] = -s
    R[:, 2, 2] = c
    return R


def markers_from_angles(geo: Geometry, legs_deg, trunk_deg, head_deg) -> np.ndarray:
    """Marker positions (n, 9, 3) in mm from absolute segment angles (deg)."""
    aL, aT, aH = (np.radians(np.asarray(x)) for x in (legs_deg, trunk_deg, head_deg))
    RL, RT, RH = _ry(aL), _ry(aT), _ry(aH)
    hip = geo.leg_m * np.stack([np.sin(aL), np.zeros_like(aL), np.cos(aL)], axis=1)
    neck = hip + geo.trunk_m * np.stack([np.sin(aT), np.zeros_like(aT), np.cos(aT)], axis=1)
    out = np.empty((aL.size, 9, 3))
    out[:, 0:3] = neck[:, None, :] + np.einsum("nij,kj->nki", RH, geo.head_offsets)
    out[:, 3:6] = hip[:, None, :] + np.einsum("nij,kj->nki", RT, geo.chest_offsets)
    out[:, 6] = hip
    out[:, 7:9] = np.einsum("nij,kj->nki", RL, geo.knee_offsets)
    return out * 1000.0


@dataclass(frozen=True)
class SyntheticRawTrial:
    """A synthetic raw trial and its truth."""

    t_raw_s: np.ndarray
    platform_deg: np.ndarray
    command_deg: np.ndarray
    markers_mm: np.ndarray
    meta: dict
    truth: dict
    fs_hz: float
    true_angles: dict[str, np.ndarray]  # on the uniform grid k / fs: legs, trunk, head (deg)
    stimulus: PRTSStimulus


def synthetic_raw_trial(
    spec: CohortSpec,
    subject: int,
    vision: str,
    amp: float,
    trial: int = 1,
    *,
    noise: bool = True,
    stimulus: PRTSStimulus | None = None,
    variant: Variant | None = None,
    noise_seed: int | None = None,
) -> SyntheticRawTrial:
    """One raw trial of a cohort (``noise=False``: no marker or platform noise, no
    dropouts, no time jitter, no neck-torque noise: the geometry and the subject's body
    alone).  ``noise_seed`` draws the noise sources (neck torque, markers, platform,
    dropouts, time jitter) from a stream of their own, the trial (its parameters, body
    sway, onset) unchanged: realisations of one trial's noise."""
    st = (stimulus or lab_stimulus()).with_amplitude(amp)
    var = variant or builtin_variant(spec.head_variant)
    ss = np.random.SeedSequence(
        [spec.seed, 3, subject, spec.visions.index(vision), round(amp * 1000), trial]
    )
    r_geo, r_trial, r_body, r_noise = (
        np.random.default_rng(s)
        for s in [np.random.SeedSequence([spec.seed, 4, subject]), *ss.spawn(3)]
    )
    if noise_seed is not None:
        r_noise = np.random.default_rng([spec.seed, 8, noise_seed])
    geo = Geometry.draw(r_geo)
    anthro = subject_anthropometrics(spec, subject, geo)
    p = None
    for attempt in range(50):
        p = draw_parameters(spec, subject, vision, amp, trial, attempt)
        # stable with the subject's own body, and with Table 1's (what the fit assumes)
        if is_stable(replace(p, theta_G_rad=0.0), anthro) and is_stable(
            replace(p, theta_G_rad=0.0)
        ):
            break
    else:  # pragma: no cover - Table 2 draws are nearly always stable
        raise ValueError(f"no stable parameter draw for subject {subject} {vision} {amp}")
    fs = spec.raw_fs_hz
    onset = float(r_trial.uniform(*spec.quiet_stance_s))
    lag = float(r_trial.uniform(*spec.platform_lag_s))
    dur = onset + st.n_cycles * st.period_s + spec.tail_s
    n = math.ceil(dur * fs)
    t = np.arange(n) / fs
    stim_fn = st.as_function(onset)
    if spec.platform_corner_hz > 0:
        # the actuator's tilt: the command low-passed, its low frequencies at ``onset``
        gd = 2 * 0.7 / (2 * math.pi * spec.platform_corner_hz)
        stim_fn = platform_motion(st.as_function(onset - gd), dur + 1.0, spec.platform_corner_hz)
    # a subject's own whole-body gains and spontaneous sway
    base = EYES_CLOSED if vision == "EC" else EYES_OPEN
    r_sub = np.random.default_rng([spec.seed, 5, subject])
    gain = float(np.exp(0.15 * r_sub.standard_normal()))
    body = replace(
        base,
        kp_rel=base.kp_rel * gain,
        sway_torque_nm=base.sway_torque_nm * float(np.exp(0.3 * r_sub.standard_normal())),
    )
    legs, trunk = body_sway(
        stim_fn, fs, n, body, r_body, amp, st.step_velocity_deg_s(), anthro=anthro
    )

    def stream(own: int, shared: int) -> np.random.Generator:
        # a noise source's own seed stream: the trial's, or that of a noise realisation
        key = [subject, spec.visions.index(vision), round(amp * 1000), trial]
        return np.random.default_rng(
            [spec.seed, own, *key] if noise_seed is None else [spec.seed, shared, noise_seed]
        )

    torque = None
    if noise and spec.neck_noise_nm > 0:
        r_neck = stream(7, 9)
        torque = coloured_noise(r_neck, n, fs, spec.neck_noise_nm, spec.neck_noise_corner_hz)
    if noise and spec.drift_nm > 0:
        drift = drift_noise(stream(10, 11), n, fs, spec.drift_nm, spec.drift_corner_hz)
        torque = drift if torque is None else torque + drift
    head = head_sway(
        stim_fn,
        fs,
        legs,
        trunk,
        p,
        var.theta_fs_deg_s,
        var.controlled,
        anthro=anthro,
        torque_nm=torque,
    )
    pL, pT, pH = geo.posture_deg
    true = {"legs": legs + pL, "trunk": trunk + pT, "head": head + pH}
    # raw time stamps and the angles there (cubic interpolation of the smooth truth)
    from ..numerics.core import cubic_interp

    jit = spec.time_jitter_s if noise else 0.0
    t_raw = t + (r_noise.uniform(-jit, jit, n) if jit > 0 else 0.0)
    t_raw[0] = max(t_raw[0], 0.0)
    ang = {k: cubic_interp(t, v, t_raw) for k, v in true.items()}
    mk = markers_from_angles(geo, ang["legs"], ang["trunk"], ang["head"])
    platform = stim_fn(t_raw)
    command = st.as_function(onset - lag)(t_raw)
    if noise:
        mk = mk + spec.marker_noise_mm * r_noise.standard_normal(mk.shape)
        platform = platform + spec.platform_noise_deg * r_noise.standard_normal(n)
        for _ in range(spec.dropouts):
            mi = int(r_noise.integers(0, 9))
            ln = int(r_noise.integers(spec.dropout_samples[0], spec.dropout_samples[1] + 1))
            s0 = int(r_noise.integers(10, n - ln - 10))
            mk[s0 : s0 + ln, mi, :] = np.nan
    sid = subject_id(subject)
    meta = {"subject": sid, "vision": vision, "amplitude_deg": f"{amp:g}", "units": "mm"}
    truth = {
        "subject": sid,
        "vision": vision,
        "amplitude_deg": amp,
        "trial": trial,
        **{k: v for k, v in p.to_edge().items()},
        "onset_s": onset,
        "platform_lag_s": lag,
        "legs_rms_deg": float(np.std(legs)),
        "trunk_rms_deg": float(np.std(trunk)),
        "head_rms_deg": float(np.std(head)),
    }
    return SyntheticRawTrial(t_raw, platform, command, mk, meta, truth, fs, true, st)


def _write_one(args) -> dict:
    """Generate and write one raw trial; returns its truth (a worker of generate_cohort)."""
    from ..data.raw import write_raw_trial

    spec, stimulus, s, vis, amp, tr, path = args
    rt = synthetic_raw_trial(spec, s, vis, amp, tr, stimulus=stimulus)
    write_raw_trial(
        path, rt.t_raw_s, rt.platform_deg, rt.markers_mm, rt.meta, command_deg=rt.command_deg
    )
    return rt.truth


def generate_cohort(
    spec: CohortSpec,
    out_dir: str | Path,
    *,
    stimulus: PRTSStimulus | None = None,
    threads: int = 1,
) -> Path:
    """Write a cohort's raw trials (``raw/``), ``trials.tsv`` and ``truth.tsv`` under
    ``out_dir``; returns the sample sheet's path.

    Trials are independent (each has its own seed stream), so ``threads`` worker
    processes write byte-identical files in any order.
    """
    from ..formats.sheets import write_sample_sheet, write_truth_table
    from ..model.simulation import time_domain_kernel
    from ..numerics.parallel import map_processes

    out = Path(out_dir)
    (out / "raw").mkdir(parents=True, exist_ok=True)
    jobs, rows = [], []
    for s in range(spec.n_subjects):
        for vis, amp in spec.conditions():
            for tr in range(1, spec.trials + 1):
                name = trial_id(subject_id(s), vis, amp, tr) + ".tsv.gz"
                jobs.append((spec, stimulus, s, vis, amp, tr, str(out / "raw" / name)))
                rows.append(
                    {
                        "subject": subject_id(s),
                        "vision": vis,
                        "amplitude_deg": f"{amp:g}",
                        "trial": str(tr),
                        "path": f"raw/{name}",
                    }
                )
    truth = map_processes(_write_one, jobs, threads, preload=time_domain_kernel)
    write_truth_table(out / "truth.tsv", truth)
    sheet = out / "trials.tsv"
    write_sample_sheet(sheet, rows)
    return sheet
