"""Repeated-measures ANOVA against a hand-computed example and a second implementation."""

import math

import numpy as np
import pytest

from headsway.statistics.anova import amplitude_effect, holm, rm_anova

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


@pytest.mark.parametrize("seed", [3, 4])
def test_two_way_rm_anova_matches_statsmodels_anovarm(seed):
    import pandas as pd
    from statsmodels.stats.anova import AnovaRM

    rng = np.random.default_rng(seed)
    n = 7
    y = rng.gamma(2.0, 3.0, (n, 1)) + rng.normal(0, 1.5, (n, 4)) + np.array([0, 1, 2, 4.0])
    rows = _rows(y)
    df = pd.DataFrame(
        {"subject": [r["subject"] for r in rows], "vision": [r["vision"] for r in rows],
         "amplitude": [f"{r['amplitude_deg']:g}" for r in rows], "y": [r["K_PP"] for r in rows]}
    )  # fmt: skip
    table = AnovaRM(df, "y", "subject", within=["vision", "amplitude"]).fit().anova_table
    r = rm_anova(rows, "K_PP")
    assert list(r.effects) == list(table.index)
    for name, row in table.iterrows():
        assert r.effects[name].F == pytest.approx(row["F Value"], rel=1e-9)
        assert r.effects[name].p == pytest.approx(row["Pr > F"], rel=1e-9)
        assert (r.effects[name].df_num, r.effects[name].df_den) == (row["Num DF"], row["Den DF"])


@pytest.mark.slow
def test_holm_against_statsmodels():
    from statsmodels.stats.multitest import multipletests

    p = [0.01, 0.04, 0.03, 0.005, 0.5]
    assert holm(p) == pytest.approx(list(multipletests(p, method="holm")[1]), rel=1e-12)
    assert holm([0.01, float("nan"), 0.02])[1] != holm([0.01, float("nan"), 0.02])[1]  # NaN stays
    rng = np.random.default_rng(5)
    for _ in range(50):  # ties, ones, tiny values
        q = np.round(rng.uniform(0, 0.2, rng.integers(1, 12)), 2)
        assert holm(q) == pytest.approx(list(multipletests(q, method="holm")[1]), rel=1e-12)
    q = [0.04, float("nan"), 0.01, 0.03]
    assert holm(q)[::2] + holm(q)[3:] == pytest.approx(
        list(multipletests([0.04, 0.01, 0.03], method="holm")[1]), rel=1e-12
    )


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

    from headsway.statistics.audit import aic, variant_audit

    # a Gaussian likelihood with known band variances: -2 ln L = chi^2 + const
    assert aic(17.5, 6) == pytest.approx(17.5 + 12, rel=1e-12)
    from headsway.statistics.audit import aicc

    assert aicc(17.5, 6) == pytest.approx(17.5 + 12 + 2 * 6 * 7 / 15, rel=1e-12)
    rng = np.random.default_rng(4)
    keys = [(f"S{i}", "EC", 1.0, 1) for i in range(12)]
    ii = {k: 2.0 + rng.normal(0, 0.3) for k in keys}
    lin = {k: ii[k] + 0.6 + rng.normal(0, 0.1) for k in keys}
    rows = {r.variant: r for r in variant_audit({"ii": ii, "i": lin}, {"ii": 6, "i": 6}, "ii")}
    d = np.array([lin[k] - ii[k] for k in keys])
    assert rows["i"].wilcoxon_p == pytest.approx(wilcoxon(d).pvalue)
    assert rows["i"].median_difference == pytest.approx(float(np.median(d)))
    assert rows["ii"].message == "reference" and rows["i"].mean_error > rows["ii"].mean_error
    # the same test on subjects' means: with one trial a subject, the trials' test
    assert rows["i"].subject_n == 12
    assert rows["i"].subject_wilcoxon_p == pytest.approx(wilcoxon(d).pvalue)
    # two trials a subject: the test counts the 6 subjects, not the 12 trials
    two = {(f"S{i // 2}", "EC", [0.5, 1.0][i % 2], 1): v for i, v in enumerate(lin.values())}
    ref2 = {(f"S{i // 2}", "EC", [0.5, 1.0][i % 2], 1): v for i, v in enumerate(ii.values())}
    r2 = {r.variant: r for r in variant_audit({"ii": ref2, "i": two}, {"ii": 6, "i": 6}, "ii")}
    assert r2["i"].wilcoxon_n == 12 and r2["i"].subject_n == 6


def test_the_out_of_sample_comparison_is_paired_on_subjects():
    """The cross-amplitude errors (each fit predicting the same subject's trial at the
    other amplitude) are compared on the subjects' means: n = subjects, their median
    difference, the count of subjects lower, Wilcoxon on the subject means."""
    from scipy.stats import wilcoxon

    from headsway.statistics.audit import variant_audit

    rng = np.random.default_rng(8)
    keys = [(f"S{i}", vis, amp, 1) for i in range(7) for vis in ("EC", "EO") for amp in (0.5, 1.0)]
    ii = {k: 2.0 + rng.normal(0, 0.2) for k in keys}
    shift = {f"S{i}": (-0.3 if i < 5 else 0.2) for i in range(7)}  # 5 of 7 subjects better
    i_ = {k: ii[k] + shift[k[0]] + rng.normal(0, 0.05) for k in keys}
    both = {"ii": ii, "i": i_}
    rows = {r.variant: r for r in variant_audit(both, {"ii": 6, "i": 6}, "ii", cross=both)}
    subj = sorted(shift)
    d = np.array(
        [np.mean([i_[k] for k in keys if k[0] == s]) - np.mean([ii[k] for k in keys if k[0] == s])
         for s in subj]
    )  # fmt: skip
    r = rows["i"]
    assert r.cross_n == 7 and r.cross_n_lower == 5
    assert r.cross_median_difference == pytest.approx(float(np.median(d)), rel=1e-12)
    assert r.cross_wilcoxon_p == pytest.approx(wilcoxon(d).pvalue, rel=1e-12)
    assert r.cross_amplitude_error == pytest.approx(np.mean(list(i_.values())), rel=1e-12)
    assert math.isnan(rows["ii"].cross_wilcoxon_p)


def test_the_boundary_likelihood_ratio_test_keeps_its_size():
    """Chi-bar-square (Self and Liang): each trial's statistic is 0 or chi^2_1 with
    probability 1/2 under the null; the cohort's p is uniform, so it rejects at its level;
    with a real effect in every trial it rejects."""
    from scipy.stats import chi2

    from headsway.statistics.audit import chi_bar_square_p

    rng = np.random.default_rng(3)
    ps = []
    for _ in range(2000):
        lr = np.where(rng.random(19) < 0.5, 0.0, chi2.rvs(1, size=19, random_state=rng))
        ps.append(chi_bar_square_p(lr))
    rate = np.mean(np.array(ps) < 0.05)
    assert abs(rate - 0.05) <= 2 * math.sqrt(0.05 * 0.95 / 2000) + 0.005, rate
    assert chi_bar_square_p(np.full(19, 6.0)) < 1e-6
    assert math.isnan(chi_bar_square_p([]))


def test_numerical_ties_are_not_a_finding():
    from headsway.statistics.audit import variant_audit

    keys = [(f"S{i}", "EO", 0.5, 1) for i in range(20)]
    ii = {k: 0.1 + 0.01 * i for i, k in enumerate(keys)}
    iii = {k: v - 2e-6 for k, v in ii.items()}  # the simulators' disagreement, nothing more
    rows = {r.variant: r for r in variant_audit({"ii": ii, "iii": iii}, {"ii": 6, "iii": 7}, "ii")}
    assert math.isnan(rows["iii"].wilcoxon_p) and "no paired differences" in rows["iii"].message


# ------------------------------------------------------------ dispersion, recovery
def test_dispersion_is_the_coefficient_of_variation_per_condition():
    from headsway.statistics.recovery_audit import dispersion

    y = np.array([[1.0, 2.0, 4.0, 8.0], [3.0, 2.0, 4.0, 8.0], [5.0, 2.0, 4.0, 8.0]])
    d = {(x.vision, x.amplitude_deg): x for x in dispersion(_rows(y), ["K_PP"])}
    # EC 0.5: 1, 3, 5 -> mean 3, sd 2, CV 2/3; EC 1: constant -> CV 0
    assert d[("EC", 0.5)].cv == pytest.approx(2 / 3, rel=1e-12)
    assert d[("EC", 1.0)].cv == 0.0 and d[("EC", 1.0)].n == 3


def test_recovery_metrics_by_hand():
    from headsway.statistics.recovery_audit import recovery

    truth = [
        {"subject": f"S{i}", "vision": "EC", "amplitude_deg": a, "trial": 1, "K_PP": t}
        for i, (a, t) in enumerate(
            [(0.5, 1.0), (0.5, 2.0), (0.5, 3.0), (1.0, 4.0), (1.0, 5.0), (1.0, 6.0)]
        )
    ]
    fitted = [dict(r, K_PP=r["K_PP"] * 1.1) for r in truth]  # +10% everywhere
    res = {r.subset: r for r in recovery(fitted, truth, ["K_PP"])}
    allr = res["all"]
    t = np.array([1.0, 2, 3, 4, 5, 6])
    assert allr.n == 6
    assert allr.bias == pytest.approx(0.1 * t.mean(), rel=1e-12)
    assert allr.rmse == pytest.approx(math.sqrt(np.mean((0.1 * t) ** 2)), rel=1e-12)
    assert allr.median_rel_error == pytest.approx(0.1, rel=1e-12)
    assert allr.correlation == pytest.approx(1.0, abs=1e-12) and allr.identifiable
    assert res["0.5 deg"].n == 3 and res["1 deg"].n == 3
    # fits unrelated to the truth are not identifiable, however small the bias
    noise = [dict(r, K_PP=3.5 + 0.01 * (-1) ** i) for i, r in enumerate(truth)]
    assert not {r.subset: r for r in recovery(noise, truth, ["K_PP"])}["all"].identifiable
    with pytest.raises(ValueError, match="not in the truth table"):
        recovery([dict(truth[0], subject="S99")], truth, ["K_PP"])


def test_recovery_of_identifiable_combinations():
    from headsway.statistics.recovery_audit import recovery

    rng = np.random.default_rng(3)
    truth, fitted = [], []
    for i in range(12):
        kp, kd, kg = rng.uniform(3, 12), rng.uniform(0.5, 2), rng.uniform(0.3, 1.5)
        row = {"subject": f"S{i}", "vision": "EO", "amplitude_deg": 1.0, "trial": 1}
        truth.append({**row, "K_P": kp, "K_D": kd, "K_G": kg})
        # a degenerate fit: K_G anywhere, K_P and K_D such that the combinations hold
        g = rng.uniform(0.0, 3.0)
        fitted.append(
            {**row, "K_P": kp * (1 + kg) / (1 + g), "K_D": kd * (1 + kg) / (1 + g), "K_G": g}
        )
    res = {r.parameter: r for r in recovery(fitted, truth, ["K_P", "K_P(1+K_G)", "K_D(1+K_G)"])}
    assert res["K_P(1+K_G)"].median_rel_error < 1e-12 and res["K_P(1+K_G)"].identifiable
    assert res["K_D(1+K_G)"].identifiable
    assert not res["K_P"].identifiable


def test_table2_check_counts_cells_within_three_standard_errors():
    from headsway.statistics.recovery_audit import table2_check

    paper = {("EC", 0.5): {"K_PP": (10.0, 4.0), "K_G": (1.0, 0.5)}}
    x = np.array([9.0, 10.0, 11.0, 12.0])  # mean 10.5, sd 1.29, se 0.645: z = 0.77
    rows = [
        {"vision": "EC", "amplitude_deg": 0.5, "K_PP": v, "K_G": 5.0 + 0.1 * i}
        for i, v in enumerate(x)
    ]
    cells, share = table2_check(rows, paper, lambda k, a: k == "K_PP")
    c = {c.parameter: c for c in cells}
    se = np.std(x, ddof=1) / 2
    assert c["K_PP"].z == pytest.approx((10.5 - 10.0) / se, rel=1e-12) and c["K_PP"].within
    assert not c["K_G"].within and not c["K_G"].identifiable
    assert share == 1.0  # only K_PP is identifiable


# ------------------------------------------------------------ between cohorts
def _cohort_rows(seed, shift, n=8):
    rng = np.random.default_rng(seed)
    rows = []
    for c, d in (("healthy", 0.0), ("psp", shift)):
        for s in range(n):
            u = rng.normal(0, 1.0)
            for v, a in CONDS:
                rows.append(
                    {
                        "cohort": c,
                        "subject": f"S{s:02d}",  # the same ids in both cohorts: kept apart
                        "vision": v,
                        "amplitude_deg": a,
                        "K_PP": 10 + d + u + (0.8 if v == "EC" else 0) + rng.normal(0, 0.5),
                    }
                )
    return rows


def test_mixed_model_contrast_equals_the_difference_of_cohort_means_when_balanced():
    from headsway.statistics.mixed import mixed_model

    rows = _cohort_rows(1, 2.0)
    r = mixed_model(rows, "K_PP", "healthy")
    assert r.n_subjects == 16 and r.n_trials == 64
    (c,) = r.contrasts
    m = {k: np.mean([x["K_PP"] for x in rows if x["cohort"] == k]) for k in ("healthy", "psp")}
    # balanced design, sum-coded conditions: the GLS estimate is the difference of means
    assert c.cohort == "psp" and c.estimate == pytest.approx(m["psp"] - m["healthy"], rel=1e-6)
    assert c.p < 0.01 and c.se > 0
    # no difference: the estimate's confidence interval covers 0 (seeded, deterministic)
    c0 = mixed_model(_cohort_rows(2, 0.0), "K_PP", "healthy").contrasts[0]
    assert abs(c0.estimate) < 2.5 * c0.se


def test_mixed_model_degenerate_input_gives_a_message():
    from headsway.statistics.mixed import mixed_model

    rows = _cohort_rows(1, 2.0)
    one = [r for r in rows if r["cohort"] == "healthy"]
    assert "one cohort" in mixed_model(one, "K_PP", "healthy").message
    assert "reference cohort" in mixed_model(rows, "K_PP", "nobody").message
    few = [r for r in rows if r["cohort"] == "healthy" or r["subject"] == "S00"]
    assert "fewer than 2 subjects" in mixed_model(few, "K_PP", "healthy").message
    flat = [dict(r, K_PP=1.0) for r in rows]
    assert "constant" in mixed_model(flat, "K_PP", "healthy").message


def test_an_interval_is_informative_only_when_narrower_than_the_cohorts_spread():
    from headsway.model.variants import builtin_variant
    from headsway.statistics.recovery_rows import _interval_rows

    v = builtin_variant("ii")
    rng = np.random.default_rng(1)
    rows = [
        {"subject": f"S{i}", "vision": "EC", "amplitude_deg": 1.0, "trial": 1,
         **{k: float(rng.uniform(0.0, min(v.bound(k)[1], 20.0)) * 0.4) for k in v.free}}
        for i in range(40)
    ]  # fmt: skip
    spread = {}
    for k in v.free:
        lo, hi = np.percentile([r[k] for r in rows], [2.5, 97.5])
        spread[k] = hi - lo

    def cis(width_of, finite=40):
        return [
            {"parameter": k, "ci_low": r[k] - width_of(k) / 2 if i < finite else "",
             "ci_high": r[k] + width_of(k) / 2 if i < finite else ""}
            for k in v.free
            for i, r in enumerate(rows)
        ]  # fmt: skip

    def informative(c):
        return {r["parameter"]: r["informative"] for r in _interval_rows(v, rows, c)}

    narrow = informative(cis(lambda k: 0.9 * spread[k]))
    wide = informative(cis(lambda k: 1.1 * spread[k]))
    few = informative(cis(lambda k: 0.1 * spread[k], finite=19))
    for k in v.free:
        assert narrow[k] is True and wide[k] is False and few[k] is False
    # K_G's estimates over most of [0, 10], its intervals as wide: narrower than the
    # spread, yet across more than half of the range between its bounds: not informative
    lo, hi = v.bound("K_G")
    for r in rows:
        r["K_G"] = float(rng.uniform(lo, hi))
    spread["K_G"] = float(np.subtract(*np.percentile([r["K_G"] for r in rows], [97.5, 2.5])))
    assert spread["K_G"] > 0.9 * (hi - lo)
    assert (
        informative(cis(lambda k: 0.6 * (hi - lo) if k == "K_G" else 0.9 * spread[k]))["K_G"]
        is False
    )
    assert (
        informative(cis(lambda k: 0.4 * (hi - lo) if k == "K_G" else 0.9 * spread[k]))["K_G"]
        is True
    )
    got = {r["parameter"]: r for r in _interval_rows(v, rows, cis(lambda k: 0.5 * spread[k]))}
    assert got["K_P"]["cohort_range"] == pytest.approx(spread["K_P"], rel=1e-12)
    assert got["K_P"]["median_width"] == pytest.approx(0.5 * spread["K_P"], rel=1e-9)
