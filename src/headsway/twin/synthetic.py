"""Digital twin of the tilt experiment: whole-body sway and head sway with known truth.

Whole-body sway (docs/conventions.md section 8) comes from two linear DEC modules, each
computed exactly from rest in the frequency domain:

* **legs** -- a single inverted pendulum about the ankle (the body COM), DEC-controlled
  with the published whole-body sensory defaults (Asslaender et al. 2015): tilt velocity
  dead zone ``theta_FS`` with tilt-estimate gain ``k_tilt``, gravity gain ``k_grav``,
  delay 0.15-0.16 s, ``K_D = 0.3 m g h`` s; eyes open, vision removes part of the
  body-in-space error.  ``K_P = 1.3 m g h`` (the published ``m g h`` plus margin) and a
  passive ankle stiffness 0.15 m g h and damping 0.3 m g h s give a low-frequency EC
  gain near 1.2, a moderate peak near 0.5 Hz and a phase lag growing with frequency,
  as in tilt experiments.  For the ideal PRTS the dead zone is the gain
  ``1 - k_tilt max(0, 1 - theta_FS / v)`` on the tilt (docs/conventions.md section 3), so the
  smaller stimulus gets the larger sway gain and eyes closed more than eyes open.
  The body-in-space estimate uses the physical sign ``a_B - e_FS``.
* **trunk** -- the trunk (head-arms-trunk) as an inverted pendulum on the hip, carried
  by the legs (inertial coupling ``-m h l_L dd a_L`` as in the neck model) and held by a
  hip DEC module with a short delay.

Spontaneous sway is low-pass filtered white torque noise in both modules, started
well before the record so it is stationary at ``t = 0``; it keeps coherence below 1.
The head follows the neck model (:mod:`headsway.model.simulation`) from rest at ``t = 0``,
integrated with a fine time step, an independent computation from the fitting path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..experiment.stimulus import PiecewiseLinear, PRTSStimulus
from ..model.parameters import Anthropometrics, NeckParams
from ..model.simulation import prepare_inputs
from ..model.time_domain import simulate_td

__all__ = [
    "EYES_CLOSED",
    "EYES_OPEN",
    "BodySwayModel",
    "SyntheticTrial",
    "body_sway",
    "coloured_noise",
    "drift_noise",
    "head_sway",
    "platform_motion",
    "synthetic_trial",
]


@dataclass(frozen=True)
class BodySwayModel:
    """Whole-body DEC parameters for one visual condition (angles in deg at the edges).

    Attributes
    ----------
    theta_fs_deg_s, k_tilt, k_grav, delay_s
        Ankle module: tilt dead zone, tilt-estimate gain, gravity gain, delay.
    vision_weight
        Share of the body-in-space error removed by vision (0 with eyes closed).
    kp_rel, kd_rel, kpp_rel, kpd_rel
        Active and passive ankle gains as multiples of ``m g h`` (s for the D terms).
    body_mass_kg, com_height_m
        Body (without feet) and its COM height above the ankle.
    trunk_mass_kg, trunk_com_m, trunk_inertia_kg_m2
        Head-arms-trunk segment on the hip.
    hip_kp_rel, hip_kd_rel, hip_kg, hip_kpp_rel, hip_kpd_rel, hip_delay_s
        Hip module gains (multiples of the trunk's ``m g h``), gravity gain, delay.
    sway_torque_nm, hip_torque_nm
        RMS of the spontaneous-sway torque noise at the ankle and hip.
    noise_corner_hz
        Corner of the first-order low-pass that shapes the noise.
    """

    theta_fs_deg_s: float = 0.33
    k_tilt: float = 0.75
    k_grav: float = 0.55
    delay_s: float = 0.16
    vision_weight: float = 0.0
    kp_rel: float = 1.3
    kd_rel: float = 0.3
    kpp_rel: float = 0.15
    kpd_rel: float = 0.3
    body_mass_kg: float = 70.0
    com_height_m: float = 0.95
    trunk_mass_kg: float = 40.0
    trunk_com_m: float = 0.30
    trunk_inertia_kg_m2: float = 5.0
    hip_kp_rel: float = 1.2
    hip_kd_rel: float = 0.3
    hip_kg: float = 0.7
    hip_kpp_rel: float = 0.3
    hip_kpd_rel: float = 0.08
    hip_delay_s: float = 0.07
    sway_torque_nm: float = 2.0
    hip_torque_nm: float = 0.6
    noise_corner_hz: float = 0.4


#: Eyes closed (Asslaender et al. 2015 defaults): larger sway, follows the tilt more.
EYES_CLOSED = BodySwayModel()
#: Eyes open: lower dead zone, better tilt estimate, lower gravity gain.
EYES_OPEN = replace(
    EYES_CLOSED,
    theta_fs_deg_s=0.20,
    k_tilt=0.89,
    k_grav=0.46,
    delay_s=0.15,
    vision_weight=0.5,
    sway_torque_nm=1.5,
)


def _from_rest(fs_hz: float, n: int, inputs: list[np.ndarray], transfers) -> np.ndarray:
    """Linear response from rest of ``sum_i H_i(s) X_i`` (linear convolution via FFT).

    ``transfers(s)`` returns the list of ``H_i`` at complex frequencies ``s``; generous
    zero padding (the record again) and a mild exponential damping keep wrap-around
    below round-off for the stable modules used here.
    """
    nf = 1 << math.ceil(math.log2(3 * n))
    sigma = math.log(10.0) / (n / fs_hz)
    t = np.arange(nf) / fs_hz
    s = sigma + 2j * np.pi * np.fft.rfftfreq(nf, 1.0 / fs_hz)
    damp = np.exp(-sigma * t)
    acc = np.zeros(s.size, complex)
    for x, H in zip(inputs, transfers(s), strict=True):
        ext = np.zeros(nf)
        ext[: x.size] = x
        acc += H * np.fft.rfft(ext * damp)
    return np.fft.irfft(acc, nf)[:n] / damp[:n]


def coloured_noise(
    rng: np.random.Generator, n: int, fs_hz: float, rms: float, corner_hz: float
) -> np.ndarray:
    """Stationary first-order low-pass (Ornstein-Uhlenbeck) noise of RMS ``rms`` and corner
    ``corner_hz`` at ``n`` samples: ``x[k+1] = a x[k] + sqrt(1 - a^2) rms w[k]``,
    ``a = exp(-2 pi f_c / fs)``, started from its stationary distribution."""
    if rms == 0:
        return np.zeros(n)
    a = math.exp(-2 * math.pi * corner_hz / fs_hz)
    w = rng.standard_normal(n)
    x = np.empty(n)
    acc = rms * w[0]
    x[0] = acc
    b = math.sqrt(1.0 - a * a) * rms
    for k in range(1, n):
        acc = a * acc + b * w[k]
        x[k] = acc
    return x


def drift_noise(
    rng: np.random.Generator, n: int, fs_hz: float, rms: float, corner_hz: float
) -> np.ndarray:
    """Slow 1/f drift of RMS ``rms`` at ``n`` samples: Gaussian noise whose power spectral
    density is ``1/f`` from the record's lowest frequency ``fs / n`` to ``corner_hz`` and
    ``f_c^2 / f^3`` above (a first-order roll-off on the 1/f), no mean (synthesised in
    the frequency domain: random complex amplitudes on the record's DFT grid)."""
    if rms == 0:
        return np.zeros(n)
    f = np.fft.rfftfreq(n, 1.0 / fs_hz)
    psd = np.zeros_like(f)
    psd[1:] = 1.0 / f[1:] / (1.0 + (f[1:] / corner_hz) ** 2)
    spec = np.sqrt(psd) * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
    x = np.fft.irfft(spec, n)
    return x * (rms / np.sqrt(np.mean(x * x)))


def platform_motion(
    command_deg: PiecewiseLinear,
    duration_s: float,
    corner_hz: float,
    damping: float = 0.7,
    fs_hz: float = 1000.0,
) -> PiecewiseLinear:
    """The platform's own dynamics: the tilt a real actuator makes of its command, a
    second-order low-pass (natural frequency ``corner_hz``, ``damping``), from rest; as a
    fine piecewise-linear signal (``fs_hz`` knots) so that the dead zones integrate it
    exactly.  Its low-frequency group delay is ``2 damping / (2 pi corner_hz)``."""
    n = math.ceil(duration_s * fs_hz) + 1
    t = np.arange(n) / fs_hz
    wn = 2 * math.pi * corner_hz

    def lowpass(s):
        return [wn * wn / (s * s + 2 * damping * wn * s + wn * wn)]

    y = _from_rest(fs_hz, n, [command_deg(t)], lowpass)
    return PiecewiseLinear(t, y)


def body_sway(
    stimulus_deg: PiecewiseLinear,
    fs_hz: float,
    n: int,
    model: BodySwayModel,
    rng: np.random.Generator,
    pp_deg: float,
    step_velocity_deg_s: float,
    warmup_s: float = 30.0,
    anthro: Anthropometrics = Anthropometrics(),
) -> tuple[np.ndarray, np.ndarray]:
    """Leg and trunk sway (deg) over ``n`` samples for a tilt stimulus.

    Parameters
    ----------
    stimulus_deg
        Ideal tilt as a function of time since the first sample (deg).
    fs_hz, n
        Sampling rate and number of samples.
    model
        Whole-body parameters (:data:`EYES_CLOSED`, :data:`EYES_OPEN`, or custom).
    rng
        Random generator for the spontaneous sway (the only random input).
    pp_deg, step_velocity_deg_s
        Stimulus amplitude and its PRTS step velocity ``v`` (for the dead-zone gain).
    warmup_s
        Spontaneous sway runs this long before the record so it is stationary.

    Returns
    -------
    legs_deg, trunk_deg
        Absolute sway angles from the vertical (deg), zero-mean posture.
    """
    del pp_deg  # the dead zone acts through v; kept for the caller's bookkeeping
    nw = round(warmup_s * fs_hz)
    ntot = n + nw
    t = (np.arange(ntot) - nw) / fs_hz
    u = np.radians(stimulus_deg(t)) * (t >= stimulus_deg.t_s[0])
    c_tilt = 1.0 - model.k_tilt * max(0.0, 1.0 - model.theta_fs_deg_s / step_velocity_deg_s)
    e_b = (1.0 - model.vision_weight) * c_tilt * u

    def shaped_noise(rms: float) -> np.ndarray:
        w = rng.standard_normal(ntot)
        a = math.exp(-2 * math.pi * model.noise_corner_hz / fs_hz)
        x = np.empty(ntot)  # first-order low-pass y[k] = a y[k-1] + (1 - a) w[k]
        acc = 0.0
        for k in range(ntot):
            acc = a * acc + (1.0 - a) * w[k]
            x[k] = acc
        return x * (rms / np.std(x))

    g = anthro.gravity_m_s2
    mgh = model.body_mass_kg * g * model.com_height_m
    Jb = model.body_mass_kg * model.com_height_m**2
    tau_noise = shaped_noise(model.sway_torque_nm)

    def ankle(s):
        D = np.exp(-s * model.delay_s) * mgh * (model.kp_rel + model.kd_rel * s)
        P = mgh * (model.kpp_rel + model.kpd_rel * s)
        den = Jb * s * s - mgh + D + model.k_grav * mgh * np.exp(-s * model.delay_s) + P
        return [D / den, P / den, 1.0 / den]

    legs = _from_rest(fs_hz, ntot, [e_b, u, tau_noise], ankle)

    mT, hT, JT = model.trunk_mass_kg, model.trunk_com_m, model.trunk_inertia_kg_m2
    mghT = mT * g * hT
    lL = anthro.leg_length_m
    hip_noise = shaped_noise(model.hip_torque_nm)

    def hip(s):
        D = np.exp(-s * model.hip_delay_s) * mghT * (model.hip_kp_rel + model.hip_kd_rel * s)
        P = mghT * (model.hip_kpp_rel + model.hip_kpd_rel * s)
        den = JT * s * s - mghT + D * (1.0 + model.hip_kg) + P
        # trunk-in-space estimate a_T - e_b (physical sign), passive torque on a_T - a_L,
        # the hip carried forward by the legs' acceleration
        return [(P - mT * hT * lL * s * s) / den, D / den, 1.0 / den]

    trunk = _from_rest(fs_hz, ntot, [legs, e_b, hip_noise], hip)
    return np.degrees(legs[nw:]), np.degrees(trunk[nw:])


def head_sway(
    stimulus_deg: PiecewiseLinear,
    fs_hz: float,
    legs_deg: np.ndarray,
    trunk_deg: np.ndarray,
    params: NeckParams,
    theta_fs_deg_s: float,
    controlled: str = "head_space",
    substeps: int = 16,
    anthro: Anthropometrics = Anthropometrics(),
    torque_nm: np.ndarray | None = None,
) -> np.ndarray:
    """True head-in-space sway (deg) from rest at the first sample, by the neck model.

    Integrated in the time domain with ``substeps`` RK4 steps per sample (converged far
    below the fitting path's error) and no input low-pass: the exact model response.
    ``anthro`` is the subject's own body, ``torque_nm`` an unmodelled torque on the head
    (N m at the samples), acting through the closed loop.
    """
    inputs = prepare_inputs(fs_hz, stimulus_deg, legs_deg, trunk_deg, lowpass_hz=None)
    y, diverged = simulate_td(
        inputs,
        params,
        math.radians(theta_fs_deg_s),
        controlled,
        anthro,
        substeps=substeps,
        torque_nm=torque_nm,
    )
    if diverged:
        raise ValueError(f"neck parameters {params.to_edge()} give a diverging head")
    return np.degrees(y)


@dataclass(frozen=True)
class SyntheticTrial:
    """One synthetic trial: true angles at the samples and the truth behind them."""

    fs_hz: float
    onset_s: float
    amplitude_deg: float
    stimulus: PiecewiseLinear
    stimulus_deg: np.ndarray
    legs_deg: np.ndarray
    trunk_deg: np.ndarray
    head_deg: np.ndarray
    params: NeckParams

    @property
    def t_s(self) -> np.ndarray:
        return np.arange(self.legs_deg.size) / self.fs_hz


def synthetic_trial(
    params: NeckParams,
    stimulus: PRTSStimulus,
    *,
    vision: str = "EC",
    theta_fs_deg_s: float = 0.065,
    controlled: str = "head_space",
    fs_hz: float = 100.0,
    onset_s: float = 2.0,
    tail_s: float = 2.0,
    seed: int = 0,
    body: BodySwayModel | None = None,
) -> SyntheticTrial:
    """A noiseless synthetic trial: body sway for the condition and the model's head.

    Parameters
    ----------
    params
        True neck parameters.
    stimulus
        The PRTS (its ``pp_deg`` is the trial's amplitude).
    vision
        ``"EC"`` or ``"EO"`` (selects :data:`EYES_CLOSED` / :data:`EYES_OPEN`).
    onset_s
        Stimulus onset after the first sample (quiet stance before it), may be any real.
    seed
        Seed of the spontaneous sway.
    """
    if vision not in ("EC", "EO"):
        raise ValueError(f"vision must be 'EC' or 'EO', got {vision!r}")
    model = body if body is not None else (EYES_CLOSED if vision == "EC" else EYES_OPEN)
    n = math.ceil((onset_s + stimulus.n_cycles * stimulus.period_s + tail_s) * fs_hz)
    stim = stimulus.as_function(onset_s)
    t = np.arange(n) / fs_hz
    rng = np.random.default_rng(seed)
    legs, trunk = body_sway(
        stim, fs_hz, n, model, rng, stimulus.pp_deg, stimulus.step_velocity_deg_s()
    )
    head = head_sway(stim, fs_hz, legs, trunk, params, theta_fs_deg_s, controlled)
    return SyntheticTrial(fs_hz, onset_s, stimulus.pp_deg, stim, stim(t), legs, trunk, head, params)
