"""Simulators of the DEC neck model: frequency domain (theta_G = 0) and time domain (any).

Both compute the head-in-space response ``a_HS`` of one trial *from rest*, driven by the
trial's leg and trunk sway (deviations from their first low-passed sample) and the tilt
estimate error ``e_FS`` of the ideal stimulus (eq. 6, integrated exactly on the
piecewise-linear profile).

Frequency domain.  With ``theta_G = 0`` the model is linear (docs/conventions.md section 3)::

    den  = J s^2 + D (1 + K_G) + P - m g h,   D = e^{-s dt}(K_P + K_D s),  P = K_PP + K_PD s
    A_HS = (N_e E_FS + N_T A_TS - m h s^2 (l_L A_LS + l_T A_TS)) / den
    head_space: N_e = -D, N_T = P;    head_trunk: N_e = 0, N_T = D + P

The exact linear response from rest is this transfer function applied to the whole
record (linear, not circular, convolution).  It is evaluated on the line
``s = sigma + i omega`` (an exponentially damped FFT, the numerical Laplace transform),
which suppresses the wrap-around of the response tail by ``exp(-sigma T_fft)`` without
needing the impulse response to die out inside the padding.  Stability is checked
analytically (:mod:`headsway.model.stability`); an unstable parameter set has no steady response.

Time domain.  The substitution ``q = a_HS + (m h / J)(l_L a_LS + l_T a_TS)`` and
``w = J a_HS' + K_D z(t - dt) + K_PD a_HT + m h (l_L a_LS' + l_T a_TS')`` with
``z = x + K_G dz(a_HS, theta_G)`` turns eq. (7) into::

    q' = (w - K_D z(t - dt) - K_PD a_HT) / J
    w' = -K_P z(t - dt) - K_PP a_HT + m g h a_HS

which needs no derivative of any input, so marker noise is never amplified.  It is
integrated by classical RK4 (``substeps`` steps per sample), the inputs interpolated
between samples by cubic convolution, the delayed ``z`` by cubic Hermite (Catmull-Rom)
interpolation of its history, which keeps the cost continuously differentiable in the
delay.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass

import numpy as np

from ..experiment.frf import FRFPlan, FRFSettings
from ..experiment.stimulus import PiecewiseLinear
from .parameters import Anthropometrics, NeckParams

__all__ = ["FrequencyDomainModel", "TrialInputs", "prepare_inputs", "simulate_fd"]


@dataclass(frozen=True)
class TrialInputs:
    """Model inputs of one trial on a uniform time base starting at 0 (SI units).

    Attributes
    ----------
    fs_hz
        Sampling rate.
    stimulus_rad
        Ideal stimulus ``a_FS`` as a continuous function of time (rad).
    legs_rad, trunk_rad
        Leg and trunk sway deviations (rad), low-passed, starting at 0.
    """

    fs_hz: float
    stimulus_rad: PiecewiseLinear
    legs_rad: np.ndarray
    trunk_rad: np.ndarray

    @property
    def n(self) -> int:
        return self.legs_rad.size

    @property
    def t_s(self) -> np.ndarray:
        return np.arange(self.n) / self.fs_hz

    def stimulus_samples_rad(self) -> np.ndarray:
        return self.stimulus_rad(self.t_s)

    def tilt_error_rad(self, theta_fs_rad_s: float) -> np.ndarray:
        """``e_FS = a_FS - integral dz(d a_FS/dt, theta_FS) dt`` at the samples (eq. 6)."""
        s = self.stimulus_rad
        return s.minus(s.deadzone_integral(theta_fs_rad_s))(self.t_s)


def prepare_inputs(
    fs_hz: float,
    stimulus_deg: PiecewiseLinear,
    legs_deg: np.ndarray,
    trunk_deg: np.ndarray,
    lowpass_hz: float | None = FRFSettings.lowpass_hz,
) -> TrialInputs:
    """Convert a trial's angles (deg) to model inputs (rad, deviations from rest).

    Parameters
    ----------
    fs_hz
        Sampling rate of ``legs_deg`` and ``trunk_deg``.
    stimulus_deg
        Ideal stimulus (deg) as a function of time since the first sample.
    legs_deg, trunk_deg
        Recorded sway (deg).
    lowpass_hz
        Zero-phase low-pass (4th-order Butterworth, forward-backward) applied to the
        sway before use (the magnitude of a forward-backward Butterworth, applied
        spectrally); ``None`` to skip.  At 10 Hz it changes the response below 2.5 Hz
        by less than 2e-5 and keeps marker noise out of the simulated head.
    """
    if not np.isfinite(fs_hz) or fs_hz <= 0:
        raise ValueError(f"sampling rate must be positive, got fs_hz = {fs_hz}")
    legs = np.asarray(legs_deg, dtype=float)
    trunk = np.asarray(trunk_deg, dtype=float)
    if legs.shape != trunk.shape or legs.ndim != 1:
        raise ValueError(
            f"legs ({legs.shape}) and trunk ({trunk.shape}) sway must be 1-D of one length"
        )
    for name, x in (("legs", legs), ("trunk", trunk)):
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{name} sway has NaN or infinite samples")
    if lowpass_hz is not None:
        if not 0 < lowpass_hz < fs_hz / 2:
            raise ValueError(f"lowpass_hz must be in (0, fs/2 = {fs_hz / 2}), got {lowpass_hz}")
        from ..numerics.core import lowpass_zero_phase

        legs = lowpass_zero_phase(legs, fs_hz, lowpass_hz)
        trunk = lowpass_zero_phase(trunk, fs_hz, lowpass_hz)
    d2r = math.pi / 180.0
    stim = PiecewiseLinear(stimulus_deg.t_s, stimulus_deg.y * d2r)
    return TrialInputs(fs_hz, stim, (legs - legs[0]) * d2r, (trunk - trunk[0]) * d2r)


# ------------------------------------------------------------------ frequency domain
class FrequencyDomainModel:
    """Fast model FRF for ``theta_G = 0`` on one trial (precomputes the input spectra).

    Parameters
    ----------
    inputs
        The trial's model inputs.
    plan
        FRF plan of the data (windows and stimulus spectra).
    theta_fs_rad_s
        Tilt dead zone of the variant.
    controlled
        ``"head_space"`` or ``"head_trunk"``.
    anthro
        Anthropometrics.
    """

    def __init__(
        self,
        inputs: TrialInputs,
        plan: FRFPlan,
        theta_fs_rad_s: float,
        controlled: str = "head_space",
        anthro: Anthropometrics = Anthropometrics(),
    ) -> None:
        from ..numerics.core import next_fast_len

        self.inputs, self.plan, self.anthro, self.controlled = inputs, plan, anthro, controlled
        n = plan.n_needed
        if inputs.n < n:
            raise ValueError(f"trial has {inputs.n} samples; the FRF windows need {n}")
        fs = inputs.fs_hz
        taper = min(n, round(2.0 * fs))  # smooth (C1) return to 0 after the record
        self.n_fft = nf = next_fast_len(int(1.3 * n) + taper)
        # The damping may amplify what wraps around (acausal band-limited ringing of the
        # profile's kinks, decaying only algebraically) by exp(sigma T_rec): keep that
        # below 10x.  The padding (0.3 T_rec + 2 s) lets the causal tail die out.
        self.sigma = sigma = math.log(10.0) / (n / fs)
        t = np.arange(nf) / fs
        damp = np.exp(-sigma * t)
        omega = 2 * np.pi * np.fft.rfftfreq(nf, 1.0 / fs)
        self.s = s = sigma + 1j * omega
        self._d_omega = omega[1]
        self._grow = np.exp(sigma * t[:n])
        ramp = 0.5 * (1.0 + np.cos(np.pi * np.arange(1, taper + 1) / taper))

        def spectrum(x: np.ndarray) -> np.ndarray:
            ext = np.zeros(nf)
            ext[:n] = x[:n]
            ext[n : n + taper] = x[n - 1] * ramp
            return np.fft.rfft(ext * damp)

        a = anthro
        T = spectrum(inputs.trunk_rad)
        body = a.leg_length_m * inputs.legs_rad + a.trunk_length_m * inputs.trunk_rad
        acc = -a.mh * s * s * spectrum(body)
        ones = np.ones(s.size, complex)
        # A = (N0 + ph N1) / (D0 + ph D1), ph = e^{-s dt}; each of N0, N1, D0, D1 is a
        # fixed combination of these rows with real coefficients: one BLAS product each
        self._num0 = np.array([acc, T, s * T])  # coefficients 1, K_PP, K_PD
        if controlled == "head_space":
            E = spectrum(inputs.tilt_error_rad(theta_fs_rad_s))
            self._num1 = np.array([E, s * E])  # coefficients -K_P, -K_D
            self._num1_sign = -1.0
        else:
            self._num1 = np.array([T, s * T])  # coefficients K_P, K_D
            self._num1_sign = 1.0
        self._den0 = np.array([a.inertia_kg_m2 * s * s - a.mgh, ones, s])  # 1, K_PP, K_PD
        self._den1 = np.array([ones, s])  # (1 + K_G) K_P, (1 + K_G) K_D
        self._views = [m.view(np.float64) for m in (self._num0, self._num1, self._den0, self._den1)]
        self._R = self._band_operator()
        self.n_evals = 0

    def _band_operator(self) -> np.ndarray:
        """Real matrix R with ``[Re H; Im H] = R @ A.view(float)`` for the rfft-domain
        response ``A``: irfft, the exp(sigma t) growth, the deg conversion, the windows'
        harmonic DFTs and the band averaging folded into one linear map."""
        plan, nf, n = self.plan, self.n_fft, self.plan.n_needed
        harm = plan.stimulus.odd_harmonics()
        n_per = plan.n_per
        # K[b, t]: H_b = sum_t K[b, t] y_deg[t] (see FRFPlan.band_H)
        w = plan._weights.reshape(-1, plan.starts.size, harm.size)
        K = np.zeros((w.shape[0], n), complex)
        ker = (2.0 / n_per) * np.exp(-2j * np.pi * np.outer(harm, np.arange(n_per)) / n_per)
        for c, s0 in enumerate(plan.starts):
            K[:, s0 : s0 + n_per] = w[:, c, :] @ ker
        K *= self._grow * (180.0 / np.pi)
        F = np.fft.fft(K, nf, axis=1)[:, : nf // 2 + 1]  # sum_t K e^{-i theta}
        G = np.fft.ifft(K, nf, axis=1)[:, : nf // 2 + 1] * nf  # sum_t K e^{+i theta}
        C = (F + G) / 2.0  # sum_t K cos(theta_kt)
        S = (G - F) / 2j  # sum_t K sin(theta_kt)
        ck = np.full(nf // 2 + 1, 2.0 / nf)
        ck[0] = 1.0 / nf
        if nf % 2 == 0:
            ck[-1] = 1.0 / nf
        Mr = C * ck  # coefficient of Re A_k (irfft: y = sum c_k (Ar cos - Ai sin))
        Mi = -S * ck  # coefficient of Im A_k
        Mi[:, 0] = 0.0  # irfft ignores the imaginary part of the DC ...
        if nf % 2 == 0:
            Mi[:, -1] = 0.0  # ... and Nyquist bins
        R = np.empty((2 * K.shape[0], 2 * ck.size))
        R[: K.shape[0], 0::2], R[: K.shape[0], 1::2] = Mr.real, Mi.real
        R[K.shape[0] :, 0::2], R[K.shape[0] :, 1::2] = Mr.imag, Mi.imag
        return R

    def _phasor(self, delay_s: float) -> np.ndarray:
        """``e^{-i omega_k dt}`` for all bins as powers of one phasor, by a cumulative
        product: relative error ~ k eps (< 1e-12), several times cheaper than ``exp``."""
        ph = np.full(self.s.size, cmath.exp(-1j * self._d_omega * delay_s))
        ph[0] = 1.0
        return np.cumprod(ph, out=ph)

    def _transfer(self, p: NeckParams) -> np.ndarray:
        """rfft-domain head response A_HS(sigma + i omega) of the damped inputs."""
        n0v, n1v, d0v, d1v = self._views
        g = 1.0 + p.K_G
        e = math.exp(-self.sigma * p.delay_s)  # |e^{-s dt}| on the damped line
        sg = self._num1_sign * e
        N0 = np.array([1.0, p.K_PP, p.K_PD]) @ n0v
        N1 = np.array([sg * p.K_P, sg * p.K_D]) @ n1v
        D0 = np.array([1.0, p.K_PP, p.K_PD]) @ d0v
        D1 = np.array([e * g * p.K_P, e * g * p.K_D]) @ d1v
        ph = self._phasor(p.delay_s)
        num = ph * N1.view(np.complex128)
        num += N0.view(np.complex128)
        den = ph * D1.view(np.complex128)
        den += D0.view(np.complex128)
        num /= den
        return num

    def response(self, p: NeckParams) -> np.ndarray:
        """Head-in-space response ``a_HS`` (rad) at the samples the FRF windows read."""
        y = np.fft.irfft(self._transfer(p), self.n_fft)[: self.plan.n_needed]
        return y * self._grow

    def band_H(self, p: NeckParams) -> np.ndarray:
        """Model FRF (bands) of the head against the stimulus, same windows as the data."""
        self.n_evals += 1
        h = self._R @ self._transfer(p).view(np.float64)
        nb = h.size // 2
        return h[:nb] + 1j * h[nb:]


def simulate_fd(
    inputs: TrialInputs,
    p: NeckParams,
    theta_fs_rad_s: float,
    controlled: str = "head_space",
    anthro: Anthropometrics = Anthropometrics(),
) -> np.ndarray:
    """Head-in-space response (rad) of the whole record by the frequency-domain path.

    Convenience wrapper for one evaluation (fitting uses :class:`FrequencyDomainModel`).
    Raises ``ValueError`` for a parameter set with ``theta_G != 0`` or an unstable loop.
    """
    if p.theta_G_rad != 0:
        raise ValueError("the frequency-domain path needs theta_G = 0; use simulate_td")
    from .stability import is_stable

    if not is_stable(p, anthro):
        raise ValueError(f"parameter set {p.to_edge()} gives an unstable closed loop")
    from ..experiment.stimulus import lab_stimulus

    # a plan whose window covers the whole record: only its length is used here
    dummy = FRFPlan(lab_stimulus(), np.array([0]), inputs.n, np.ones((1, 25), complex), inputs.n)
    m = FrequencyDomainModel(inputs, dummy, theta_fs_rad_s, controlled, anthro)
    return m.response(p)


# ----------------------------------------------------------------------- time domain
