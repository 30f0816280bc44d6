"""Repeated-measures ANOVA against a hand-computed example and a second implementation."""

import math

import numpy as np
import pytest

from headsway.statistics import amplitude_effect, holm, rm_anova

CONDS = [("EC", 0.5), ("EC", 1.0), ("EO", 0.5), ("EO", 1.0)]


def _rows(y):
    """y[s, c] -> fit-table rows."""
    return [
        {"subject": f"S{s}", "vision": v, "amplitude_deg": a, "K_PP": y[s, c]}
        for s in range(y.shape[0])
        for c, (v, a) in enumerate(CONDS)
    ]


def test_paired_amplitude_effect_by_hand():
    # differences 0.5 deg - 1 deg of 1, 2, 3: mean 2, sd 1, t = 2 sqrt(3), F = 12 on (1, 2)
    y = np.array([[5.0, 4.0, 0, 0], [7.0, 5.0, 0, 0], [9.0, 6.0, 0, 0]])
    r = amplitude_effect(_rows(y), "K_PP", "EC")
    e = r.effects["amplitude"]
    assert e.F == pytest.approx(12.0, rel=1e-12)
    assert (e.df_num, e.df_den) == (1.0, 2.0)
    # p = P(F(1, 2) > 12) = 1 - sqrt(12 / 14) (closed form for 1 and 2 dof)
    assert e.p == pytest.approx(1 - math.sqrt(12 / 14), rel=1e-10)


def _second_implementation(y):
    """Balanced 2 x 2 within-subject ANOVA from its sums of squares."""
    from scipy.stats import f

    n = y.shape[0]
    Y = y.reshape(n, 2, 2)  # subject, vision, amplitude
    g = Y.mean()
    mA, mB, mS = Y.mean(axis=(0, 2)), Y.mean(axis=(0, 1)), Y.mean(axis=(1, 2))
    mAS, mBS, mAB = Y.mean(axis=2), Y.mean(axis=1), Y.mean(axis=0)
    ssA = n * 2 * np.sum((mA - g) ** 2)
    ssB = n * 2 * np.sum((mB - g) ** 2)
    ssAB = n * np.sum((mAB - mA[:, None] - mB[None, :] + g) ** 2)
    ssAS = 2 * np.sum((mAS - mA[None, :] - mS[:, None] + g) ** 2)
    ssBS = 2 * np.sum((mBS - mB[None, :] - mS[:, None] + g) ** 2)
    res = (
        Y
        - mAB[None]
        - mAS[:, :, None]
        - mBS[:, None, :]
        + mA[None, :, None]
        + mB[None, None, :]
        + mS[:, None, None]
        - g
    )
    ssABS = np.sum(res**2)
    out = {}
    for name, ss, sse in (
        ("vision", ssA, ssAS),
        ("amplitude", ssB, ssBS),
        ("vision:amplitude", ssAB, ssABS),
    ):
        F = ss / (sse / (n - 1))
        out[name] = (F, f.sf(F, 1, n - 1))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_two_way_rm_anova_matches_a_second_implementation(seed):
    rng = np.random.default_rng(seed)
    n = 6
    y = 10 + rng.normal(0, 2, (n, 1)) + np.array([1.5, 0.0, 0.5, -0.3]) + rng.normal(0, 1, (n, 4))
    r = rm_anova(_rows(y), "K_PP")
    ref = _second_implementation(y)
    assert r.n_subjects == n and not r.message
    for name, (F, p) in ref.items():
        assert r.effects[name].F == pytest.approx(F, rel=1e-9)
        assert r.effects[name].p == pytest.approx(p, rel=1e-9)
        assert r.effects[name].df_num == 1 and r.effects[name].df_den == n - 1


def test_holm_against_statsmodels():
    from statsmodels.stats.multitest import multipletests

    p = [0.01, 0.04, 0.03, 0.005, 0.5]
    assert holm(p) == pytest.approx(list(multipletests(p, method="holm")[1]), rel=1e-12)
    assert holm([0.01, float("nan"), 0.02])[1] != holm([0.01, float("nan"), 0.02])[1]  # NaN stays


def test_degenerate_input_gives_a_message():
    y = np.array([[1.0, 2, 3, 4]])
    assert "no test" in rm_anova(_rows(y), "K_PP").message  # one subject
    y = np.full((5, 4), 3.0)
    assert "constant" in rm_anova(_rows(y), "K_PP").message
    rows = _rows(np.arange(20.0).reshape(5, 4) + np.random.default_rng(0).normal(0, 1, (5, 4)))
    rows = [r for r in rows if not (r["subject"] == "S2" and r["vision"] == "EO")]
    r = rm_anova(rows, "K_PP")
    assert r.dropped == ("S2",) and r.n_subjects == 4 and r.effects


def test_aic_and_variant_audit():
    from scipy.stats import wilcoxon

    from headsway.statistics import aic, variant_audit

    # 22 residuals of RMS 0.1: RSS = 22 * 0.01, error = sqrt(RSS)
    e = math.sqrt(22 * 0.01)
    assert aic(e, 6) == pytest.approx(22 * math.log(0.01) + 12, rel=1e-12)
    rng = np.random.default_rng(4)
    keys = [(f"S{i}", "EC", 1.0, 1) for i in range(12)]
    ii = {k: 2.0 + rng.normal(0, 0.3) for k in keys}
    lin = {k: ii[k] + 0.6 + rng.normal(0, 0.1) for k in keys}
    rows = {r.variant: r for r in variant_audit({"ii": ii, "i": lin}, {"ii": 6, "i": 6}, "ii")}
    d = np.array([lin[k] - ii[k] for k in keys])
    assert rows["i"].wilcoxon_p == pytest.approx(wilcoxon(d).pvalue)
    assert rows["i"].median_difference == pytest.approx(float(np.median(d)))
    assert rows["ii"].message == "reference" and rows["i"].mean_error > rows["ii"].mean_error


def test_numerical_ties_are_not_a_finding():
    from headsway.statistics import variant_audit

    keys = [(f"S{i}", "EO", 0.5, 1) for i in range(20)]
    ii = {k: 0.1 + 0.01 * i for i, k in enumerate(keys)}
    iii = {k: v - 2e-6 for k, v in ii.items()}  # the simulators' disagreement, nothing more
    rows = {r.variant: r for r in variant_audit({"ii": ii, "iii": iii}, {"ii": 6, "iii": 7}, "ii")}
    assert math.isnan(rows["iii"].wilcoxon_p) and "no paired differences" in rows["iii"].message
