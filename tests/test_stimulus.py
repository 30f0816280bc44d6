"""PRTS generator: the lab's exact profile, Peterka's 242-state sequence, odd harmonics."""

import numpy as np
import pytest

from headsway.experiment.stimulus import (
    PiecewiseLinear,
    PRTSStimulus,
    deadzone,
    lab_stimulus,
    peterka242_stimulus,
    prts_states,
)


def test_lab_profile_equals_the_lab_file(comtest):
    prof = lab_stimulus(1.0).commanded_profile()
    assert prof.size == 6389
    assert np.max(np.abs(prof - comtest["stimulus"])) < 1e-5


def test_lab_profile_scales_linearly_and_keeps_the_lab_peak_to_peak():
    for pp in (0.5, 1.0, 2.0):
        c = lab_stimulus(pp).cycle()
        assert np.ptp(c) == pytest.approx(1.0044642857 * pp, rel=1e-9)
        np.testing.assert_allclose(c, pp * lab_stimulus(1.0).cycle(), rtol=0, atol=1e-15)


def test_step_velocity_is_the_profile_slope():
    # docs/conventions.md section 3: v = 1.0045 / (9 states * 0.25 s) at nominal 1 deg
    assert lab_stimulus(1.0).step_velocity_deg_s() == pytest.approx(1.0044642857 / 2.25, rel=1e-9)


@pytest.mark.parametrize(
    "n,fb,init", [(4, (0, 0, -1, 1), (0, 0, 0, 1)), (5, (0, 0, 1, -1, -1), (2, 0, 2, 0, 2))]
)
def test_sequences_are_maximal_antisymmetric_ternary(n, fb, init):
    s = prts_states(n, fb, init)
    L = 3**n - 1
    assert s.size == L
    assert set(np.unique(s)) == {-1, 0, 1}
    np.testing.assert_array_equal(s[L // 2 :], -s[: L // 2])
    # maximal length: the register runs through all 3**n - 1 non-zero states, so the
    # sequence does not repeat within a cycle (no shorter period)
    for period in range(1, L):
        if L % period == 0 and np.array_equal(s, np.roll(s, period)):
            raise AssertionError(f"sequence repeats with period {period}")


def test_peterka_242_sequence():
    st = peterka242_stimulus()
    assert st.n_states == 242
    assert st.period_s == pytest.approx(60.5)
    s = st.states()
    # first states of the register (2,0,2,0,2) with feedback (0,0,1,-1,-1): x = (r2 - r3 - r4) mod 3
    r = [2, 0, 2, 0, 2]
    expect = []
    for _ in range(10):
        x = (r[2] - r[3] - r[4]) % 3
        r = [x, *r[:-1]]
        expect.append(-1 if x == 2 else x)
    np.testing.assert_array_equal(s[:10], expect)


@pytest.mark.parametrize("st", [lab_stimulus(1.0), peterka242_stimulus(1.0)])
def test_no_power_at_even_harmonics(st):
    c = st.cycle()
    X = np.abs(np.fft.rfft(c))
    odd, even = X[1::2], X[2::2]
    assert np.max(even) < 1e-12 * np.max(odd)


def test_band_centres_follow_the_stimulus():
    np.testing.assert_allclose(
        lab_stimulus().band_centres_hz(),
        [0.05, 0.15, 0.30, 0.40, 0.55, 0.70, 0.90, 1.10, 1.35, 1.75, 2.20],
        atol=1e-12,
    )
    # the same groups on the 242-state cycle give frequencies scaled by 20 / 60.5
    np.testing.assert_allclose(
        peterka242_stimulus().band_centres_hz(),
        lab_stimulus().band_centres_hz() * 20 / 60.5,
        rtol=1e-9,
    )


def test_invalid_feedback_is_rejected():
    with pytest.raises(ValueError, match="maximal length"):
        prts_states(4, (1, 0, 0, 0), (0, 0, 0, 1))
    with pytest.raises(ValueError, match="maximal length"):
        prts_states(4, (0, 0, 0, 1), (0, 0, 0, 1))
    with pytest.raises(ValueError, match="all zeros"):
        prts_states(4, (0, 0, -1, 1), (0, 0, 0, 0))
    with pytest.raises(ValueError, match="n_stages"):
        prts_states(4, (0, -1, 1), (0, 0, 0, 1))
    with pytest.raises(ValueError, match="band group"):
        PRTSStimulus(band_groups=((1, 30),), state_duration_s=0.2, command_fs_hz=5.0)


def test_tilt_deadzone_on_the_prts_is_a_gain():
    """docs/conventions.md section 3: a_hatFS = max(0, 1 - theta/v) a_FS for the ideal PRTS,
    also when the onset falls between samples."""
    st = lab_stimulus(1.0)
    v = st.step_velocity_deg_s()
    for theta in (0.0, 0.065, 0.2, 0.5):
        f = st.as_function(onset_s=1.2345)
        est = f.deadzone_integral(theta)
        t = np.linspace(0, 65, 20001)
        np.testing.assert_allclose(est(t), max(0.0, 1 - theta / v) * f(t), atol=1e-12)


def test_piecewise_linear_and_deadzone():
    pl = PiecewiseLinear(np.array([0.0, 1.0, 3.0]), np.array([0.0, 2.0, 0.0]))
    assert pl(np.array([-1.0, 0.5, 2.0, 9.0])).tolist() == [0.0, 1.0, 1.0, 0.0]
    np.testing.assert_allclose(
        deadzone(np.array([-3.0, -0.5, 0.0, 0.5, 3.0]), 1.0), [-2, 0, 0, 0, 2]
    )
    # slopes 2 and -1 through a dead zone of 0.5: 1.5 * 1 then -0.5 * 2
    np.testing.assert_allclose(pl.deadzone_integral(0.5).y, [0.0, 1.5, 0.5])
