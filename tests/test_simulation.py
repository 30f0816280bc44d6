"""Simulators: the physical sign, stability, agreement of the time- and frequency-domain
paths across Table 2, and agreement with an independent SciPy integrator."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from headsway.experiment.frf import FRFPlan
from headsway.experiment.stimulus import PiecewiseLinear, lab_stimulus
from headsway.model.parameters import Anthropometrics, NeckParams
from headsway.model.simulation import FrequencyDomainModel, TrialInputs, prepare_inputs, simulate_fd
from headsway.model.stability import _crossings, _families, _unstable_since, instability, is_stable
from headsway.model.time_domain import simulate_td
from headsway.twin.synthetic import synthetic_trial
from reference_solver import simulate_reference
from table2 import condition, spanning_sets

TH_FS = math.radians(0.065)
MEAN_EC1 = NeckParams(7.1597, 1.1701, 6.9293, 3.7765, 0.8516, 0.085444)


def _zero_stimulus(n, fs):
    return PiecewiseLinear(np.array([0.0, n / fs]), np.zeros(2))


def test_forward_trunk_acceleration_tilts_the_passive_head_backward():
    """docs/conventions.md section 3: all gains zero, the trunk accelerating forward: the head
    tilts backward in space, exactly as J a'' = m g h a - m h l_T dd a_TS predicts."""
    fs, n = 100.0, 51
    t = np.arange(n) / fs
    alpha = 0.1  # rad/s^2 forward
    trunk_deg = np.degrees(0.5 * alpha * t**2)
    inputs = prepare_inputs(fs, _zero_stimulus(n, fs), np.zeros(n), trunk_deg, lowpass_hz=None)
    p = NeckParams(0, 0, 0, 0, 0, 0)
    y, diverged = simulate_td(inputs, p, 0.0, substeps=8)
    assert not diverged
    assert np.all(y[1:] < 0)  # backward
    a = Anthropometrics()
    w = math.sqrt(a.mgh / a.inertia_kg_m2)
    k = a.mh * a.trunk_length_m * alpha / a.inertia_kg_m2
    exact = -(k / w**2) * (np.cosh(w * t) - 1.0)
    np.testing.assert_allclose(y, exact, rtol=1e-6, atol=1e-12)


def _winding_unstable(p: NeckParams, anthro=Anthropometrics()) -> bool:
    """Independent check: argument principle on f(i w) / (J (i w + 1)^2)."""
    J, mgh = anthro.inertia_kg_m2, anthro.mgh
    w = np.concatenate([np.linspace(0, 200, 100001), np.geomspace(200, 1e6, 5001)[1:]])
    s = 1j * w
    f = (
        J * s**2
        + p.K_PD * s
        + p.K_PP
        - mgh
        + np.exp(-s * p.delay_s) * (1 + p.K_G) * (p.K_P + p.K_D * s)
    )
    g = f / (J * (s + 1) ** 2)
    if np.min(np.abs(g)) < 1e-9:
        return True  # a root on the axis: not asymptotically stable
    dphase = np.unwrap(np.angle(g))
    z = -2 * (dphase[-1] - dphase[0]) / (2 * np.pi)  # RHP zeros (symmetric in w)
    return round(z) > 0


def test_stability_test_agrees_with_the_argument_principle():
    rng = np.random.default_rng(3)
    n_unstable = 0
    for _ in range(100):
        p = NeckParams(
            K_P=rng.uniform(0, 40),
            K_D=rng.uniform(0, 8),
            K_PP=rng.uniform(0, 40),
            K_PD=rng.uniform(0, 10),
            K_G=rng.uniform(0, 3),
            delay_s=rng.uniform(0, 0.3),
        )
        unstable = _winding_unstable(p)
        n_unstable += unstable
        assert is_stable(p) == (not unstable), p
    assert 10 < n_unstable < 90  # both kinds were exercised


def _listed(J, a, b, c, d, tau):
    """Root count and last destabilising delay by walking the listed crossings (the
    definition :func:`instability` uses for few crossings)."""
    n, since = 0, 0.0
    for tk, direction in _crossings(J, a, b, c, d, tau):
        before = n
        n += 2 * direction
        if before <= 0 < n:
            since = tk
    return n, since


@settings(max_examples=300, deadline=None)
@given(
    st.floats(0.0, 9.0),  # log10 of the gain scale: up to 10^9
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
    st.floats(0.0, 3.0),
    st.floats(0.0, 3.0),
    st.floats(0.001, 0.4),
)
def test_counted_crossings_equal_the_listed_ones(scale, la, lb, lc, ld, tau):
    J = 0.4797
    g = 10.0**scale
    a, b = g * 10.0**la, g**0.5 * 10.0**lb  # b ~ sqrt(a J): crossings at high frequency
    c, d = 10.0**lc - 1.0, 10.0**ld
    fams = _families(J, a, b, c, d)
    listed = _crossings(J, a, b, c, d, tau) if len(fams) else []
    if len(listed) > 20000:
        return  # the reference itself would be slow
    n_ref, since_ref = _listed(J, a, b, c, d, tau)
    n, since = _unstable_since(fams, tau)
    assert n == n_ref
    if n > 0:
        assert since == since_ref


def test_absurd_gains_from_a_search_step_are_graded_quickly():
    """A Levenberg-Marquardt trial step once reached K_P (1 + K_G) = 3e11 (recovery audit,
    76 subjects): listing its crossings below the delay took 24 GB and the refit's worker
    was killed.  Counted in closed form, it is graded at once."""
    import time

    t0 = time.perf_counter()
    for a_gain, b_gain in [(333787828370.2, 94516272.7), (1e150, 1e140), (1e300, 1e150)]:
        p = NeckParams(a_gain, b_gain, 1886.96 + 4.5 * 9.81 * 0.2053, 3832.5, 0.0, 0.0872)
        m = instability(p)
        assert 0.0 <= m <= 2.0 and math.isfinite(m)
    assert time.perf_counter() - t0 < 0.5


@pytest.fixture(scope="module")
def realistic_trials():
    """One synthetic trial per condition: body sway with spontaneous sway, sub-sample
    onsets, the head from the model."""
    out = {}
    for c in range(4):
        vis, amp = condition(c)
        st = lab_stimulus(amp)
        tr = synthetic_trial(MEAN_EC1, st, vision=vis, seed=40 + c, onset_s=1.1 + 0.53 * c + 0.0037)
        plan = FRFPlan.onset(tr.stimulus_deg, tr.fs_hz, tr.onset_s, st)
        inp = prepare_inputs(tr.fs_hz, tr.stimulus, tr.legs_deg, tr.trunk_deg)
        out[c] = (plan, inp)
    return out


def test_time_and_frequency_domain_agree_across_table2(realistic_trials):
    """Same head FRF within 0.2% (relative 2-norm over the 11 bands) at the time-domain
    simulator's default settings, for parameter sets spanning Table 2 (mean +- 2 std,
    clipped positive) on realistic trials.  Measured: below 4e-5."""
    worst, n = 0.0, 0
    for c, d in spanning_sets():
        plan, inp = realistic_trials[c]
        p = NeckParams(**d)
        if not is_stable(p):
            y, diverged = simulate_td(inp, p, TH_FS)
            assert diverged or np.max(np.abs(y[-500:])) > 10 * np.max(np.abs(y[:2000]))
            continue
        H_fd = FrequencyDomainModel(inp, plan, TH_FS).band_H(p)
        y, diverged = simulate_td(inp, p, TH_FS)
        assert not diverged
        H_td = plan.band_H(np.degrees(y))
        err = np.linalg.norm(H_td - H_fd) / np.linalg.norm(H_fd)
        worst = max(worst, err)
        n += 1
    assert n >= 60
    assert worst < 2e-3
    assert worst < 1e-4  # what the simulators actually achieve


def test_head_trunk_variant_agrees_too(realistic_trials):
    plan, inp = realistic_trials[1]
    H_fd = FrequencyDomainModel(inp, plan, TH_FS, "head_trunk").band_H(MEAN_EC1)
    y, _ = simulate_td(inp, MEAN_EC1, TH_FS, "head_trunk")
    H_td = plan.band_H(np.degrees(y))
    assert np.linalg.norm(H_td - H_fd) / np.linalg.norm(H_fd) < 1e-4


def test_fd_response_matches_td_samples(realistic_trials):
    _, inp = realistic_trials[0]
    y_fd = simulate_fd(inp, MEAN_EC1, TH_FS)
    y_td, _ = simulate_td(inp, MEAN_EC1, TH_FS)
    n = y_fd.size
    assert np.max(np.abs(y_fd - y_td[:n])) < 1e-4 * np.max(np.abs(y_td))


@pytest.mark.parametrize(
    "theta_G_deg,controlled", [(0.0, "head_space"), (0.15, "head_space"), (0.0, "head_trunk")]
)
def test_time_domain_agrees_with_an_independent_scipy_integrator(
    realistic_trials, theta_G_deg, controlled
):
    """The original second-order form, spline derivatives of the inputs, solve_ivp with
    the method of steps: the first 5 s agree sample by sample."""
    _, inp = realistic_trials[2]
    n = 500
    short = TrialInputs(inp.fs_hz, inp.stimulus_rad, inp.legs_rad[:n], inp.trunk_rad[:n])
    p = NeckParams(8.48, 1.5, 13.6, 2.4, 0.9, 0.036, math.radians(theta_G_deg))
    e = short.tilt_error_rad(TH_FS)
    ref = simulate_reference(
        short.t_s, short.legs_rad, short.trunk_rad, e, p, head_space=controlled == "head_space"
    )
    y, _ = simulate_td(short, p, TH_FS, controlled)
    assert np.max(np.abs(y - ref)) < 2e-4 * np.max(np.abs(ref))


def test_unstable_parameters_diverge_and_the_fd_path_refuses(realistic_trials):
    _, inp = realistic_trials[0]
    p = NeckParams(0.5, 0.1, 1.0, 0.1, 0.2, 0.05)  # far below the gravity stiffness
    assert not is_stable(p)
    _, diverged = simulate_td(inp, p, TH_FS)
    assert diverged
    with pytest.raises(ValueError, match="unstable"):
        simulate_fd(inp, p, TH_FS)


def test_cost_is_smooth_in_the_delay(realistic_trials):
    """Crossing a multiple of the time step, the time-domain FRF's slope in the delay is
    continuous (Catmull-Rom history interpolation)."""
    plan, inp = realistic_trials[0]
    p = NeckParams(8.07, 1.43, 10.76, 3.0, 0.94, 0.05, math.radians(0.05))

    def H(d):
        q = NeckParams(p.K_P, p.K_D, p.K_PP, p.K_PD, p.K_G, d, p.theta_G_rad)
        return plan.band_H(np.degrees(simulate_td(inp, q, TH_FS)[0]))

    h = 1e-6
    knot = 0.05  # 5 time steps of 10 ms
    left = (H(knot) - H(knot - h)) / h
    right = (H(knot + h) - H(knot)) / h
    assert np.linalg.norm(left - right) < 1e-3 * np.linalg.norm(left)


def test_prepare_inputs_rejects_bad_input():
    stim = _zero_stimulus(10, 100.0)
    with pytest.raises(ValueError, match="NaN"):
        prepare_inputs(100.0, stim, np.array([0, np.nan, 1.0]), np.zeros(3), lowpass_hz=None)
    with pytest.raises(ValueError, match="positive"):
        prepare_inputs(0.0, stim, np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="one length"):
        prepare_inputs(100.0, stim, np.zeros(3), np.zeros(4))


def test_the_scipy_hook_still_matters_and_still_works():
    """``simulation._NoSciPy`` relies on a numba internal: its first dispatch imports
    SciPy (``numba.np.arraymath`` asks ``scipy.linalg`` whether ``np.dot`` works).  If a
    numba release stops doing that, the hook is dead code (remove it); if numba stops
    tolerating the refused import, the kernel breaks.  Both fail here, loudly."""
    import subprocess
    import sys

    plain = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys\nfrom numba import njit\nnjit(lambda x: x + 1)(1.0)\n"
            "print('scipy' in sys.modules)",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert plain.stdout.strip() == "True", (
        "numba's first dispatch no longer imports SciPy: headsway.model.time_domain._NoSciPy is "
        "no longer needed; remove it"
    )
    hooked = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys, numpy as np\nfrom headsway.model.time_domain import time_domain_kernel\n"
            "k = time_domain_kernel()\nout = np.zeros(4)\n"
            "k(out, out, out, out, True, 1.0, 0.0, 0, 0, 0, 0, 0, 0, 0, 0.01, 1, 1.0, out)\n"
            "print('scipy' in sys.modules)",
        ],
        capture_output=True,
        text=True,
    )
    assert hooked.returncode == 0, f"the kernel failed behind the hook:\n{hooked.stderr}"
    assert hooked.stdout.strip() == "False", "the hook let SciPy in"
