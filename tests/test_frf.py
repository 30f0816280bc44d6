"""FRF: the lab's reference output, onset windows, confidence bounds, bad input."""

import numpy as np
import pytest

from headsway.experiment.frf import FRFPlan, frf
from headsway.experiment.stimulus import lab_stimulus

ST = lab_stimulus(1.0)


def test_lab_method_reproduces_the_lab_frf_from_its_csv(comtest):
    r = frf(comtest["stimulus"], comtest["response"], 100.0, ST, method="lab")
    assert r.n_cycles == 2
    assert np.max(np.abs(r.H - comtest["H"])) < 1e-5


def test_lab_method_reproduces_all_printed_digits_from_the_exact_profile(comtest):
    r = frf(ST.commanded_profile(), comtest["response"], 100.0, ST, method="lab")
    # the yaml prints 6 significant digits: about 5e-7 here
    assert np.max(np.abs(r.H - comtest["H"])) < 1e-6


def test_onset_method_agrees_with_lab_method_within_the_fixture_noise(comtest):
    """Whole cycles from the platform's onset (the command delayed by the lab's 40 ms)
    give the lab's FRF within the lab's own 95% confidence bound at every band."""
    x = np.concatenate([np.zeros(4), comtest["stimulus"]])[: comtest["response"].size]
    onset = ST.commanded_onset_s + 0.04
    r_on = frf(x, comtest["response"], 100.0, ST, method="onset", onset_s=onset)
    r_lab = frf(comtest["stimulus"], comtest["response"], 100.0, ST, method="lab")
    bound = np.maximum(r_on.gain_bound, r_lab.gain_bound)
    assert np.all(np.abs(r_on.H - r_lab.H) < bound)
    # (the lab's windows hop 1997 samples, 3 fewer than the cycle, so they drift
    # against the stimulus; at coherence > 0.75 the two still agree within 11%)
    good = r_lab.coherence > 0.75
    assert np.all(np.abs(r_on.H - r_lab.H)[good] < 0.11 * np.abs(r_lab.H)[good])


def test_linear_system_gives_its_transfer_function_at_each_harmonic():
    """A gain and a whole-sample delay of the periodic stimulus: H = g exp(-i w tau) at
    every stimulated harmonic, coherence 1."""
    fs, g, lag = 100.0, 0.7, 7
    onset = 3.0
    t = np.arange(7000) / fs
    x = ST.as_function(onset)(t)
    y = g * ST.as_function(onset + lag / fs)(t)
    r = frf(x, y, fs, ST, onset_s=onset)
    w = 2 * np.pi * r.harmonic_freq_hz
    np.testing.assert_allclose(r.harmonic_H, g * np.exp(-1j * w * lag / fs), rtol=1e-9)
    # a pure gain: coherence 1 and a zero confidence bound in every band
    r = frf(x, g * x, fs, ST, onset_s=onset)
    np.testing.assert_allclose(r.H, g, rtol=1e-12)
    np.testing.assert_allclose(r.coherence, 1.0, atol=1e-12)
    np.testing.assert_allclose(r.gain_bound, 0.0, atol=1e-6)


def test_confidence_bound_against_scipy_f_distribution():
    from scipy.stats import f as fdist

    rng = np.random.default_rng(0)
    t = np.arange(7000) / 100.0
    x = ST.as_function(2.0)(t)
    y = 0.5 * x + 0.05 * rng.standard_normal(t.size)
    r = frf(x, y, 100.0, ST, onset_s=2.0)
    sizes = np.array([1, 1, 2, 2, 3, 4, 4, 4, 5, 5, 6])
    dof = r.n_cycles * 2 * sizes
    expect = np.sqrt(
        2 * (1 - r.coherence) * fdist.ppf(0.95, 2, dof - 2) / (dof - 2) * r.gyy / r.gxx
    )
    np.testing.assert_allclose(r.gain_bound, expect, rtol=1e-10)
    np.testing.assert_allclose(r.phase_bound_rad, np.arcsin(expect / np.abs(r.H)), rtol=1e-10)
    assert np.all((r.coherence > 0) & (r.coherence < 1))


def test_plan_equals_the_function():
    rng = np.random.default_rng(1)
    t = np.arange(6500) / 100.0
    x = ST.as_function(1.234)(t)
    y = np.convolve(x, [0.2, 0.5, 0.3])[: t.size] + 0.01 * rng.standard_normal(t.size)
    plan = FRFPlan.onset(x, 100.0, 1.234, ST)
    r = frf(x, y, 100.0, ST, onset_s=1.234)
    np.testing.assert_allclose(plan.band_H(y), r.H, rtol=1e-12)
    np.testing.assert_allclose(plan.frf(y).coherence, r.coherence, rtol=1e-12)


def test_phase_is_unwrapped_from_low_to_high():
    t = np.arange(7000) / 100.0
    x = ST.as_function(2.0)(t)
    y = ST.as_function(2.5)(t)  # 0.5 s delay: phase falls by 396 deg over the bands
    r = frf(x, y, 100.0, ST, onset_s=2.0)
    ph = np.degrees(r.phase_rad)
    assert np.all(np.diff(ph) < 0) and np.all(np.abs(np.diff(ph)) < 180)
    assert ph[-1] < -360  # unwrapped past one turn
    # band averaging over a phase ramp: within a few degrees of the delay line
    np.testing.assert_allclose(ph, -360 * r.freq_hz * 0.5, atol=12)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"response": np.zeros(6000)}, "one time base"),
        ({"fs_hz": 0.0}, "positive"),
        ({"fs_hz": -100.0}, "positive"),
        ({"onset_s": 30.0}, "whole stimulus cycle"),
        ({"method": "fast"}, "unknown FRF method"),
        ({"onset_s": None}, "onset_s"),
    ],
)
def test_bad_input_is_named(kwargs, match):
    t = np.arange(6500) / 100.0
    args = {
        "stimulus_deg": ST.as_function(2.0)(t),
        "response": t * 0,
        "fs_hz": 100.0,
        "onset_s": 2.0,
    }
    args.update(kwargs)
    resp = args.pop("response")
    with pytest.raises(ValueError, match=match):
        frf(args.pop("stimulus_deg"), resp, args.pop("fs_hz"), ST, **args)


def test_nan_and_inf_samples_are_rejected():
    t = np.arange(6500) / 100.0
    x = ST.as_function(2.0)(t)
    for bad in (np.nan, np.inf):
        y = x.copy()
        y[100] = bad
        with pytest.raises(ValueError, match="NaN or infinite samples"):
            frf(x, y, 100.0, ST, onset_s=2.0)


def test_lab_method_needs_its_windows(comtest):
    # the fixture's 6370 response samples against 6389 stimulus samples are fine ...
    frf(comtest["stimulus"], comtest["response"], 100.0, ST, method="lab")
    # ... a response shorter than the last lab window is not
    with pytest.raises(ValueError, match="too short"):
        frf(comtest["stimulus"], comtest["response"][:6100], 100.0, ST, method="lab")
    with pytest.raises(ValueError, match="at least"):
        frf(comtest["stimulus"][:3000], comtest["response"], 100.0, ST, method="lab")


# ------------------------------------------------------------------ each band's noise
def _noise_realisations(spec, subject, vision, amp, k_max):
    """The band FRF and its noise estimate of one twin trial under ``k_max`` draws of its
    noise sources alone (neck torque, markers, platform: ``noise_seed``)."""
    from headsway.data.angles import trial_angles
    from headsway.data.ingest import ingest
    from headsway.data.raw import RawTrial
    from headsway.experiment.frf import FRFPlan
    from headsway.twin.cohort import synthetic_raw_trial

    H, V = [], []
    for k in range(k_max):
        rt = synthetic_raw_trial(spec, subject, vision, amp, noise_seed=k)
        raw = RawTrial(rt.t_raw_s, rt.platform_deg, rt.markers_mm, rt.command_deg,
                       dict(rt.meta), "twin")  # fmt: skip
        uni, _ = ingest(raw)
        res = trial_angles(uni, lab_stimulus(), amp)
        c = res.columns
        plan = FRFPlan.onset(c["stimulus_deg"], 100.0, res.meta["onset_s"] - c["time_s"][0],
                             lab_stimulus(amp))  # fmt: skip
        r = plan.frf(c["head_deg"], (c["legs_deg"], c["trunk_deg"]))
        H.append(r.H)
        V.append(r.noise_var)
    H = np.array(H)
    return np.sum(np.abs(H - H.mean(axis=0)) ** 2, axis=0) / (k_max - 1), np.array(V)


@pytest.mark.slow
@pytest.mark.parametrize("factor", [1.0, 3.0])
@pytest.mark.parametrize("corner_hz", [1.0, 0.3])
def test_each_bands_noise_estimate_against_the_twins_known_noise(factor, corner_hz):
    """The head FRF's per-band noise variance from the record alone (even harmonics and
    cycle deviations, the body's sway regressed out) against its true variance over 24
    draws of the twin's noise for the same trial (same body sway and parameters): at two
    noise levels (x1, x3: marker noise and neck torque) and two shapes of the neck
    torque (corner 1 Hz, 0.3 Hz), averaged over the draws it is within a factor 3.5 in
    every band and within 1.4 in the bands' geometric mean (measured: 0.53-3.31 and
    1.08-1.36; the largest near 0.55 Hz, where the head's own transient decays slowly,
    and in the top band)."""
    from dataclasses import replace

    from headsway.twin.spec import CohortSpec

    spec = replace(CohortSpec(n_subjects=19, seed=2024).scaled_noise(factor),
                   neck_noise_corner_hz=corner_hz)  # fmt: skip
    for subject, vision, amp in ((0, "EC", 1.0), (3, "EO", 0.5)):
        true, est = _noise_realisations(spec, subject, vision, amp, 24)
        ratio = est.mean(axis=0) / true
        assert np.all((ratio > 1 / 3.5) & (ratio < 3.5)), ratio
        assert 1 / 1.4 < np.exp(np.mean(np.log(ratio))) < 1.4, ratio
        assert np.all(np.isfinite(est)) and np.all(est > 0)


def test_band_noise_var_of_known_gaussian_noise_with_a_regressor_removed():
    """Closed form: complex Gaussian noise of variance s2 at every harmonic and cycle,
    plus a regressor's effect (not noise) and a stimulus-locked part at the odd harmonics
    (the same in every cycle): the estimate is s2 / the band's stimulus power."""
    from headsway.experiment.noise import band_noise_var

    rng = np.random.default_rng(4)
    n_cyc, m = 3, 2 * ST.n_odd_harmonics + 3
    s2 = 0.37
    est = []
    for _ in range(400):
        noise = np.sqrt(s2 / 2) * (
            rng.standard_normal((n_cyc, m)) + 1j * rng.standard_normal((n_cyc, m))
        )
        legs = rng.standard_normal((n_cyc, m)) + 1j * rng.standard_normal((n_cyc, m))
        locked = np.zeros((n_cyc, m), complex)
        locked[:, 0::2] = 5.0 + 2j  # odd harmonics: the same in every cycle
        Y = locked + (0.8 - 0.3j) * legs + noise
        power = np.full(len(ST.band_groups), 2.0)
        est.append(band_noise_var(Y, [legs], power, ST))
    np.testing.assert_allclose(np.mean(est, axis=0), s2 / 2.0, rtol=0.05)
    # without the regressor its effect counts as noise
    plain = band_noise_var(Y, [], power, ST)
    assert np.all(plain > 1.5 * s2 / 2.0)
