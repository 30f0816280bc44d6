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
  realistic twin, calibrated so that the fits' mean error is the paper's
  (docs/workflow.md, "The digital twin");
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
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..experiment.stimulus import PRTSStimulus, lab_stimulus
from ..formats.names import subject_id, trial_id
from ..model.parameters import FITTED_PARAMS, Anthropometrics, NeckParams
from ..model.parameters import PAPER_TABLE2 as TABLE2
from ..model.stability import is_stable
from ..model.variants import Variant, builtin_variant
from .markers import Geometry, markers_from_angles
from .spec import CohortSpec
from .spread import _cell, _lognormal, _pooled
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
    "TABLE2",
    "SyntheticRawTrial",
    "draw_parameters",
    "generate_cohort",
    "synthetic_raw_trial",
]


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
    from ..model.time_domain import time_domain_kernel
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
