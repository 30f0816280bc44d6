"""The numpy-only tools against SciPy, their independent truth."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.fft import next_fast_len as _scipy_next_fast_len

from headsway.numerics.core import (
    CHI2_MEDIAN_3,
    correlate_valid,
    cubic_interp,
    f_quantile_dfn2,
    golden_minimize,
    lowpass_zero_phase,
    median,
    nanmedian,
    next_fast_len,
    pchip_interp,
)
from headsway.numerics.optimize import bounded_levenberg_marquardt, levenberg_marquardt, nelder_mead


@given(st.integers(1, 100000))
def test_next_fast_len_matches_scipy(n):
    # imported before the first example: SciPy's import (0.3 s) is not the function's
    # time, and counted in it broke hypothesis' 200 ms deadline when this file ran alone
    ref = _scipy_next_fast_len
    assert next_fast_len(n) == ref(n, real=True) or next_fast_len(n) == ref(n)


def test_f_quantile_and_chi2_median_match_scipy():
    from scipy.stats import chi2, f

    d = np.array([2.5, 4, 8, 16, 30, 60, 120])
    np.testing.assert_allclose(f_quantile_dfn2(0.95, d), f.ppf(0.95, 2, d), rtol=1e-12)
    assert CHI2_MEDIAN_3 == pytest.approx(chi2.median(3), rel=1e-14)


def test_lowpass_matches_filtfilt_in_the_passband():
    from scipy.signal import butter, sosfiltfilt

    rng = np.random.default_rng(0)
    fs = 100.0
    t = np.arange(6000) / fs
    x = (
        np.sin(2 * np.pi * 0.7 * t)
        + 0.3 * np.sin(2 * np.pi * 2.2 * t)
        + 0.05 * rng.standard_normal(t.size)
    )
    ours = lowpass_zero_phase(x, fs, 10.0)
    ref = sosfiltfilt(butter(4, 10.0, fs=fs, output="sos"), x)
    mid = slice(500, -500)
    # same magnitude response: away from the ends they agree to the noise's HF residue
    assert np.max(np.abs(ours[mid] - ref[mid])) < 0.01
    X, Y = np.fft.rfft(x[mid]), np.fft.rfft(ours[mid])
    k = [round(0.7 * 50), round(2.2 * 50)]  # 0.7 and 2.2 Hz bins of the 50 s segment
    np.testing.assert_allclose(np.abs(Y[k] / X[k]), 1.0, atol=1e-4)


def test_correlate_and_golden():
    from scipy.signal import correlate

    rng = np.random.default_rng(1)
    x, k = rng.standard_normal(500), rng.standard_normal(60)
    np.testing.assert_allclose(correlate_valid(x, k), correlate(x, k, mode="valid"), atol=1e-10)
    assert golden_minimize(lambda v: (v - 0.3) ** 2, -2, 5, xtol=1e-10) == pytest.approx(
        0.3, abs=1e-9
    )


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_interpolators_match_scipy(seed):
    from scipy.interpolate import PchipInterpolator

    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.005, 0.015, 40))
    y = rng.standard_normal(40)
    tq = rng.uniform(t[0], t[-1], 100)
    np.testing.assert_allclose(pchip_interp(t, y, tq), PchipInterpolator(t, y)(tq), atol=1e-10)
    # a cubic is reproduced exactly by the local cubic interpolation
    c = 0.3 - 2 * t + 5 * t**2 - 7 * t**3
    cq = 0.3 - 2 * tq + 5 * tq**2 - 7 * tq**3
    np.testing.assert_allclose(cubic_interp(t, c, tq), cq, atol=1e-9)


def test_cubic_interp_accuracy_at_the_stimulated_frequencies():
    rng = np.random.default_rng(2)
    t = np.arange(2000) / 100.0 + rng.uniform(-0.002, 0.002, 2000)
    tq = np.arange(100, 1900) / 100.0
    y = cubic_interp(t, np.sin(2 * np.pi * 2.45 * t), tq)
    assert np.max(np.abs(y - np.sin(2 * np.pi * 2.45 * tq))) < 2e-5


def _rosen(x):
    return float(np.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1 - x[:-1]) ** 2))


@pytest.mark.parametrize("adaptive,n", [(False, 2), (False, 4), (True, 7)])
def test_nelder_mead_takes_scipys_steps(adaptive, n):
    from scipy.optimize import minimize

    x0 = np.linspace(-1.2, 1.0, n)
    ref = minimize(
        _rosen,
        x0,
        method="Nelder-Mead",
        options={"xatol": 1e-8, "fatol": 1e-10, "maxfev": 3000, "adaptive": adaptive},
    )
    ours = nelder_mead(_rosen, x0, xatol=1e-8, fatol=1e-10, max_evals=3000, adaptive=adaptive)
    np.testing.assert_allclose(ours.x, ref.x, rtol=0, atol=1e-12)
    assert ours.nfev == ref.nfev or abs(ours.nfev - ref.nfev) <= 1
    assert ours.success == ref.success


def _decay_fit():
    """Residuals and Jacobian of a decaying exponential with an offset (a small misfit)."""
    t = np.linspace(0, 4, 50)
    y = 2.5 * np.exp(-1.3 * t) + 0.5 + 0.01 * np.sin(7 * t)

    def res(p):
        return p[0] * np.exp(-p[1] * t) + p[2] - y

    def jac(p):
        e = np.exp(-p[1] * t)
        return np.column_stack([e, -p[0] * t * e, np.ones_like(t)])

    return res, jac


def test_levenberg_marquardt_finds_the_least_squares_solution():
    from scipy.optimize import least_squares

    res, jac = _decay_fit()
    ours = levenberg_marquardt(res, jac, np.array([1.0, 0.5, 0.0]))
    ref = least_squares(res, [1.0, 0.5, 0.0], jac=jac, method="lm", xtol=1e-14, ftol=1e-14)
    assert ours.success
    np.testing.assert_allclose(ours.x, ref.x, rtol=1e-8)


@pytest.mark.parametrize(
    "lo,hi,n_active",
    [
        ([0.0, 0.0, 0.0], [np.inf, np.inf, np.inf], 0),  # the unbounded optimum is inside
        ([0.0, 1.5, 0.6], [np.inf, np.inf, np.inf], 2),  # lower bounds active
        ([0.0, 0.0, -np.inf], [2.0, 1.0, 0.3], 2),  # upper bounds active
    ],
)
def test_bounded_levenberg_marquardt_meets_the_bounded_optimum(lo, hi, n_active):
    """Against SciPy's bounded trust-region solver (an independent implementation), and
    the first-order conditions: zero gradient in the free variables, outward in the
    active ones."""
    from scipy.optimize import least_squares

    res, jac = _decay_fit()
    lo, hi = np.array(lo), np.array(hi)
    x0 = np.clip(np.array([1.0, 2.0, 0.7]), lo, hi)
    ours = bounded_levenberg_marquardt(res, jac, x0, lo, hi, max_iter=200)
    ref = least_squares(
        res, x0, jac=jac, bounds=(lo, hi), method="trf", xtol=1e-15, ftol=1e-15, gtol=1e-15
    )
    assert ours.success
    assert np.all(ours.x >= lo) and np.all(ours.x <= hi)
    np.testing.assert_allclose(ours.x, ref.x, rtol=1e-6, atol=1e-9)
    g = jac(ours.x).T @ res(ours.x)
    at_lo, at_hi = ours.x <= lo, ours.x >= hi
    assert np.all(g[at_lo] >= 0) and np.all(g[at_hi] <= 0)
    np.testing.assert_allclose(g[~(at_lo | at_hi)], 0.0, atol=1e-6)
    assert np.count_nonzero(at_lo | at_hi) == n_active


@settings(max_examples=200, deadline=None)
@given(
    st.integers(1, 9),
    st.integers(1, 4),
    st.integers(0, 1),
    st.integers(0, 2**32 - 1),
    st.floats(0.0, 0.5),
)
def test_median_equals_numpys_bit_for_bit(n, m, axis, seed, p_nan):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, m)) * 10.0 ** rng.integers(-3, 4)
    x[rng.random(x.shape) < p_nan] = np.nan
    x[rng.random(x.shape) < 0.2] = 1.5  # ties
    got, want = median(x, axis=axis), np.median(x, axis=axis)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(median(x), np.median(x))
    with np.errstate(all="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns
            ref = np.nanmedian(x, axis=axis)
    np.testing.assert_array_equal(nanmedian(x, axis=axis), ref)


def test_median_does_not_import_numpy_ma():
    import subprocess
    import sys

    code = (
        "import sys, numpy as np; from headsway.numerics.core import median, nanmedian; "
        "median(np.arange(6.0).reshape(3, 2), axis=0); nanmedian(np.ones((3, 2))); "
        "print('numpy.ma' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    with pytest.raises(ValueError, match="empty"):
        median(np.array([]))
