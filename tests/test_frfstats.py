"""Model-free FRF statistics (headsway.statistics: frfstats, bands, pir, frftables): against closed
forms, exact enumerations and a generator whose population mean is known."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from headsway.experiment.stimulus import PRTSStimulus
from headsway.model.parameters import CONDITIONS
from headsway.statistics.bands import confidence_band, prediction_band
from headsway.statistics.frfbetween import between_frf_tables, final_tests
from headsway.statistics.frfstats import paired_test, permanova, typicality, unpaired_test
from headsway.statistics.frftables import cohort_frf_tables
from headsway.statistics.frftrials import assemble
from headsway.statistics.pir import GroupTooSmall, generator, pir, pir_grid
from headsway.statistics.settings import FRFStatisticsSettings

FREQ = PRTSStimulus().band_centres_hz()
SEGS = ("legs", "trunk", "head", "head_trunk")


# ------------------------------------------------------------------ a known population
class Population:
    """FRFs ``H = H0 exp(a + i b) + e`` with ``a``, ``b`` smooth Gaussian processes over
    log frequency (skewed gains, jittered phases) and white complex noise ``e``:
    ``E[H] = H0 exp(s_a^2 / 2 - s_b^2 / 2)``, so the population mean PIR is known."""

    def __init__(self, sa: float = 0.35, sb: float = 0.4, noise: float = 0.05):
        self.sa, self.sb, self.noise = sa, sb, noise
        f = FREQ
        self.H0 = 1 / (1 + 1j * f / 0.8) * np.exp(-2j * np.pi * f * 0.15)
        corr = np.exp(-np.abs(np.subtract.outer(np.log(f), np.log(f))))
        self.L = np.linalg.cholesky(corr + 1e-9 * np.eye(f.size))
        self.mean_H = self.H0 * math.exp(sa**2 / 2 - sb**2 / 2)

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        k = FREQ.size
        a = rng.standard_normal((n, k)) @ self.L.T * self.sa
        b = rng.standard_normal((n, k)) @ self.L.T * self.sb
        e = rng.standard_normal((n, k)) + 1j * rng.standard_normal((n, k))
        return self.H0 * np.exp(a + 1j * b) + self.noise * e


# ------------------------------------------------------------------ PIR
def test_the_pir_of_a_single_sinusoid_is_that_sinusoid():
    f0, t = pir_grid(FREQ)
    assert f0 == pytest.approx(0.05)
    assert t.size == 2 * 44 + 2 and t[-1] < 1 / f0
    H = np.zeros(FREQ.size, complex)
    H[3] = 0.7 * np.exp(0.4j)  # 0.4 Hz
    x = pir(H, FREQ, t)
    np.testing.assert_allclose(x, 0.7 * np.cos(2 * np.pi * 0.4 * t + 0.4), atol=1e-12)


def test_the_pir_grid_holds_every_component():
    """The N samples determine the K complex values: the PIR is invertible on them."""
    _, t = pir_grid(FREQ)
    E = np.exp(2j * np.pi * np.outer(FREQ, t))
    A = np.vstack([E.real, -E.imag])  # x = Re(H) @ cos - Im(H) @ sin
    assert np.linalg.matrix_rank(A.T) == 2 * FREQ.size


def test_incommensurate_frequencies_are_refused():
    with pytest.raises(ValueError, match="multiples of one fundamental"):
        pir_grid(np.array([0.05, 0.05 * math.pi]))


@pytest.mark.slow
# ------------------------------------------------------------------ coverage
def test_the_confidence_band_covers_the_population_mean_95_percent():
    """93-97% of 500 groups of 19 subjects: 95 and 90 are 5 standard errors apart."""
    pop = Population()
    _, t = pir_grid(FREQ)
    truth = pir(pop.mean_H, FREQ, t)
    rng = np.random.default_rng(11)
    reps, hits = 500, 0
    for _ in range(reps):
        X = pir(pop.draw(rng, 19), FREQ, t)
        b = confidence_band(X, 0.05, 999, rng)
        hits += bool(np.all((truth >= b.lower) & (truth <= b.upper)))
    assert 0.93 <= hits / reps <= 0.97, hits / reps


def test_the_prediction_band_covers_new_subjects_95_percent():
    pop = Population()
    _, t = pir_grid(FREQ)
    rng = np.random.default_rng(12)
    reps, hits = 2000, 0
    for _ in range(reps):
        X = pir(pop.draw(rng, 19), FREQ, t)
        new = pir(pop.draw(rng, 1), FREQ, t)[0]
        b = prediction_band(X, 0.05)
        hits += bool(np.all((new >= b.lower) & (new <= b.upper)))
    assert 0.93 <= hits / reps <= 0.97, hits / reps


def test_a_trial_is_atypical_exactly_when_it_lies_outside_the_prediction_band():
    pop = Population()
    _, t = pir_grid(FREQ)
    rng = np.random.default_rng(13)
    X = pir(pop.draw(rng, 19), FREQ, t)
    b = prediction_band(X, 0.05)
    m, sd = X.mean(axis=0), X.std(axis=0, ddof=1)
    outside = 0
    for x in pir(pop.draw(rng, 300), FREQ, t):
        _, p = typicality(x, m, sd, b.null[:, 0])
        inside = bool(np.all((x >= b.lower) & (x <= b.upper)))
        assert inside == (p > 0.05)
        assert 1 / 20 <= p <= 1
        outside += not inside
    assert 0 < outside < 300


def test_too_few_subjects_for_the_level_give_no_prediction_band():
    X = np.random.default_rng(0).standard_normal((12, 5))
    b = prediction_band(X, 0.05)
    assert not b.finite  # 12 < 1/0.05 - 1: no 95% band from 12 subjects
    assert prediction_band(X, 0.1).finite


# ------------------------------------------------------------------ tests by hand
def _brute_force_paired_p(D: np.ndarray) -> tuple[float, np.ndarray]:
    """Every sign vector, the studentised max statistic computed plainly."""
    n = D.shape[0]

    def stat(Y):
        return np.abs(Y.mean(axis=0)) / (Y.std(axis=0, ddof=1) / math.sqrt(n))

    t_obs = stat(D)
    null = np.array(
        [stat(np.array(s)[:, None] * D).max() for s in itertools.product((1, -1), repeat=n)]
    )
    p = np.mean(null >= t_obs.max() - 1e-12)
    p_adj = np.array([np.mean(null >= v - 1e-12) for v in t_obs])
    return float(p), p_adj


def test_the_paired_sign_flip_test_is_the_exact_enumeration_for_small_n():
    rng = np.random.default_rng(3)
    D = rng.standard_normal((7, 6)) + np.array([0.9, 0, 0, 0.4, 0, 0])
    res = paired_test(D, 2000, rng)
    assert res.exact and res.n_resamples == 2**7
    p, p_adj = _brute_force_paired_p(D)
    assert res.p == pytest.approx(p, abs=1e-12)
    np.testing.assert_allclose(res.p_adjusted, p_adj, atol=1e-12)


def test_the_monte_carlo_sign_flip_test_approximates_the_exact_one():
    rng = np.random.default_rng(4)
    D = rng.standard_normal((11, 4)) + 0.5
    exact = paired_test(D, 2**11, rng)
    mc = paired_test(D, 2000, generator(0, "mc"))
    assert exact.exact and not mc.exact and mc.n_resamples == 2001
    se = math.sqrt(exact.p * (1 - exact.p) / 2000)
    assert abs(mc.p - exact.p) < 4 * se + 1e-3
    assert mc.p >= 1 / 2001  # never 0


def test_permanova_pseudo_f_is_the_distance_based_formula():
    """Anderson (2001): SS_T = sum_{i<j} d_ij^2 / N, SS_W = sum_g sum_{i<j in g} d_ij^2 / n_g."""
    rng = np.random.default_rng(5)
    X = rng.standard_normal((14, 8)) * rng.uniform(0.5, 3, 8)
    g = np.array([0] * 5 + [1] * 4 + [2] * 5)
    X[g == 1] += 0.8
    F, p, df1, df2 = permanova(X, g, 999, rng)
    Z = (X - X.mean(0)) / X.std(0)
    d2 = ((Z[:, None, :] - Z[None, :, :]) ** 2).sum(-1)
    iu = np.triu_indices(14, 1)
    ss_t = d2[iu].sum() / 14
    ss_w = sum(d2[np.ix_(g == k, g == k)][np.triu_indices((g == k).sum(), 1)].sum()
               / (g == k).sum() for k in range(3))  # fmt: skip
    assert (df1, df2) == (2, 11)
    assert F == pytest.approx(((ss_t - ss_w) / 2) / (ss_w / 11), rel=1e-10)
    assert 1 / 1000 <= p <= 1


def test_permanova_within_subjects_removes_the_subjects_and_permutes_within_them():
    rng = np.random.default_rng(6)
    n, g = 8, 3
    subj = rng.standard_normal((n, 5)) * 5  # large subject differences
    X = np.vstack([subj + rng.standard_normal((n, 5)) * 0.3 + 0.4 * k for k in range(g)])
    labels = np.repeat(np.arange(g), n)
    strata = np.tile(np.arange(n), g)
    _, p_s, _, df_w = permanova(X, labels, 999, rng, strata=strata)
    _, p_free, _, _ = permanova(X, labels, 999, rng)
    assert df_w == (g - 1) * (n - 1)
    assert p_s < 0.01 < p_free  # the within-subject design sees what the free one cannot


def test_the_tests_keep_their_size_under_no_effect():
    """Paired and unpaired tests on groups with no difference: at most alpha plus two
    binomial standard errors of rejections over 1000 data sets."""
    pop = Population()
    _, t = pir_grid(FREQ)
    rng = np.random.default_rng(7)
    reps = 1000
    rej_p = rej_u = 0
    for _ in range(reps):
        base = pop.draw(rng, 12)
        a = pir(base * np.exp(0.1j * rng.standard_normal(base.shape)), FREQ, t)
        b = pir(base * np.exp(0.1j * rng.standard_normal(base.shape)), FREQ, t)
        rej_p += paired_test(a - b, 99, rng).p <= 0.05
        rej_u += unpaired_test(pir(pop.draw(rng, 10), FREQ, t),
                               pir(pop.draw(rng, 14), FREQ, t), 99, rng).p <= 0.05  # fmt: skip
    bound = 0.05 + 2 * math.sqrt(0.05 * 0.95 / reps)
    assert rej_p / reps <= bound and rej_u / reps <= bound, (rej_p, rej_u)


def test_too_small_groups_raise_an_error_that_says_so():
    with pytest.raises(GroupTooSmall, match="2 subject"):
        paired_test(np.ones((2, 3)), 99, generator(0))
    with pytest.raises(GroupTooSmall, match="2 subject"):
        confidence_band(np.ones((2, 3)), 0.05, 99, generator(0))


def test_results_are_seeded_and_independent_of_order():
    rng = np.random.default_rng(8)
    X = rng.standard_normal((15, 6))
    a = confidence_band(X, 0.05, 500, generator(3, "c", "x"))
    paired_test(X, 500, generator(3, "c", "other"))  # something else drawn in between
    b = confidence_band(X, 0.05, 500, generator(3, "c", "x"))
    np.testing.assert_array_equal(a.lower, b.lower)
    c = confidence_band(X, 0.05, 500, generator(4, "c", "x"))
    assert not np.array_equal(a.lower, c.lower)


@pytest.mark.parametrize(
    "bad",
    [{"resamples": 10}, {"segments": ["neck"]}, {"comparisons": []}, {"seed": -1},
     {"min_subjects": 2}, {"segments": ["head", "head"]}],
)  # fmt: skip
def test_settings_refuse_nonsense(bad):
    with pytest.raises(ValueError):
        FRFStatisticsSettings(**bad)


# ------------------------------------------------------------------ tables
def _records(pop, rng, n, prefix="S", shift=1.0, eo_segments=SEGS):
    """Trials of ``n`` subjects, EO gains 30% above EC in ``eo_segments``."""
    out = []
    for s in range(n):
        base = pop.draw(rng, 1)[0]
        for vis, amp in CONDITIONS:
            H = {g: base * shift * (1.3 if vis == "EO" and g in eo_segments else 1.0)
                 * np.exp(0.05 * rng.standard_normal(FREQ.size)) for g in SEGS}  # fmt: skip
            out.append(dict(trial=f"{prefix}{s}{vis}{amp}", subject=f"{prefix}{s:02d}",
                            vision=vis, amplitude_deg=amp, freq_hz=FREQ, H=H))  # fmt: skip
    return out


def test_bad_trials_are_left_out_with_their_reason_and_small_groups_get_a_message():
    pop = Population()
    rng = np.random.default_rng(9)
    recs = _records(pop, rng, 19)
    recs[0]["H"] = {**recs[0]["H"], "head": np.full(FREQ.size, np.nan + 0j)}
    recs[1] = {**recs[1], "freq_hz": FREQ * 1.01}
    recs[2] = {k: recs[2][k] for k in ("trial", "subject", "vision", "amplitude_deg")}
    recs[2]["excluded"] = "marker 3 missing at 12.0 s"
    tr = assemble(recs, SEGS)
    reasons = [r for _, r in tr.problems]
    assert reasons[0] == "non-finite FRF values"
    assert "frequency grid" in reasons[1] and "excluded: marker 3" in reasons[2]
    st = FRFStatisticsSettings(resamples=199)
    tabs = cohort_frf_tables(tr, "h", tr, "h", st, 0.05)
    scores = {(r["trial"], r["role"]): r for r in tabs["trial_scores"]}
    assert scores[(recs[0]["trial"], "head")]["status"] == "non-finite FRF values"
    assert len(scores) == 2 * len(recs)  # every trial has a row per role
    vision = [r for r in tabs["frf_cohort_tests"] if r["comparison"].startswith("EO - EC")]
    assert all(r["p"] <= 0.05 for r in vision)  # the built-in 30% gain difference
    small = assemble(_records(pop, rng, 2), SEGS)
    tabs = cohort_frf_tables(small, "s", small, "s", st, 0.05)
    assert all("2 subject(s), at least 3 needed" in r["status"] for r in tabs["frf_bands"])
    assert all(r["status"] for r in tabs["frf_cohort_tests"])
    assert all("p" not in r for r in tabs["frf_cohort_tests"])  # no number without a reason


def test_between_cohorts_finds_a_built_in_difference_and_holm_covers_every_test():
    pop = Population()
    rng = np.random.default_rng(10)
    st = FRFStatisticsSettings(resamples=199)
    h = assemble(_records(pop, rng, 15), SEGS)
    p = assemble(_records(pop, rng, 10, "P", shift=1.8), SEGS)
    q = assemble(_records(pop, rng, 10, "Q"), SEGS)
    tests, diffs = between_frf_tables({"h": h, "p": p, "q": q}, "h", st, 0.05)
    by = {(r["comparison"], r["domain"]): r for r in tests}
    assert by[("p - h in EC 0.5 deg", "pir")]["p"] <= 0.05
    assert by[("q - h in EC 0.5 deg", "pir")]["p"] > 0.05  # no difference built in
    assert any(r["design"] == "permanova" for r in tests)
    final = final_tests(tests, 0.05)
    ph = [r["p_holm"] for r in final]
    assert all(a >= r["p"] for a, r in zip(ph, final, strict=True))
    assert all(r["significant"] == (r["p_holm"] <= 0.05) for r in final)
    assert {r["comparison"] for r in diffs} >= {"p - h in EC 0.5 deg"}


def test_each_role_is_tested_apart_so_the_body_cannot_make_a_head_finding():
    """EO differs from EC in the legs and trunk only: every test of the body role finds
    it after Holm's correction, no test of the head role does, and each row names its role
    and its segments."""
    pop = Population()
    rng = np.random.default_rng(14)
    tr = assemble(_records(pop, rng, 12, eo_segments=("legs", "trunk")), SEGS)
    st = FRFStatisticsSettings(resamples=999)  # 18 tests under Holm
    tabs = cohort_frf_tables(tr, "h", tr, "h", st, 0.05)
    final = final_tests(tabs["frf_cohort_tests"], 0.05)
    assert not any(r["significant"] for r in final if r["role"] == "head")
    vision = [r for r in final if r["comparison"].startswith("EO - EC")]
    assert {(r["role"], r["segments"]) for r in vision} == {
        ("head", "head head_trunk"),
        ("body", "legs trunk"),
    }
    assert all(r["significant"] for r in vision if r["role"] == "body")
    perm = [r for r in tabs["frf_cohort_tests"] if r["design"] == "permanova"]
    assert {r["role"] for r in perm} == {"head", "body"}
    diffs = tabs["frf_differences"]
    assert {(r["role"], r["segment"]) for r in diffs} == {
        ("head", "head"), ("head", "head_trunk"), ("body", "legs"), ("body", "trunk")
    }  # fmt: skip


# ------------------------------------------------------------------ the report's words
def test_the_reports_words_follow_the_test_rows():
    from headsway.report.format import _peq
    from headsway.report.sentences import frf_test_sentence, trial_score_sentence

    pop = Population()
    rng = np.random.default_rng(14)
    st = FRFStatisticsSettings(resamples=499)  # 18 tests under Holm: p down to 1/500
    tr = assemble(_records(pop, rng, 19), SEGS)
    small = assemble(_records(pop, rng, 2, "T"), SEGS)
    tabs = cohort_frf_tables(tr, "h", tr, "h", st, 0.05)
    rows = [*tabs["frf_cohort_tests"], *cohort_frf_tables(small, "t", tr, "h", st, 0.05)[
        "frf_cohort_tests"]]  # fmt: skip
    final = final_tests(rows, 0.05)
    kinds = set()
    for r in final:
        s = frf_test_sentence(r, 0.05)
        kinds.add(s.kind)
        if r.get("status"):
            assert s.kind == "frf_none" and r["status"] in s.text
        elif r["p_holm"] <= 0.05:
            assert s.kind == "frf_significant" and "differ" in s.text
            assert _peq(r["p"]) in s.text and "Holm " + _peq(r["p_holm"]) in s.text
        else:
            assert s.kind == "frf_not_significant" and "no difference shown" in s.text
            assert "not significant" in s.text and _peq(r["p"]) in s.text
    assert kinds == {"frf_none", "frf_significant", "frf_not_significant"}
    scores = tabs["trial_scores"]
    s = trial_score_sentence(scores, "h", 0.05)
    for role in ("head", "body"):
        rr = [r for r in scores if r["role"] == role]
        n_out = sum(1 for r in rr if r.get("typical") is False)
        assert s.values[role]["n_outside"] == n_out
        assert f"{n_out} of {len(rr)} trials are atypical" in s.text
        # 18 other subjects: 1/19 > 0.05, the conformal p cannot reach alpha: the log-t tail
        assert s.values[role]["n_tail"] == len(rr)
    assert s.text.index("by the head") < s.text.index("by the body segments")
    assert "fewer than 19 subjects" in s.text and "log-t tail" in s.text


def test_a_cohort_without_a_condition_gets_messages_not_a_crash():
    """An external cohort may lack a condition (here every EO trial): the tests that
    need it say so."""
    pop = Population()
    rng = np.random.default_rng(15)
    tr = assemble([r for r in _records(pop, rng, 4) if r["vision"] != "EO"], SEGS)
    st = FRFStatisticsSettings(resamples=199)
    tabs = cohort_frf_tables(tr, "lab", tr, "lab", st, 0.05)
    vision = [r for r in tabs["frf_cohort_tests"] if r["comparison"].startswith("EO")]
    assert vision and all("0 subject(s)" in r["status"] for r in vision)
    tests, _ = between_frf_tables({"lab": tr, "x": tr}, "lab", st, 0.05)
    assert any("0 subject(s)" in r.get("status", "") for r in tests)


# ------------------------------------------------------------------ trial scores that can flag
def test_the_log_t_tail_is_calibrated_where_the_conformal_p_cannot_reach_alpha():
    """18 reference units (a cohort's trial against its 18 other subjects): the conformal
    p is at least 1/19 > 0.05 and flags nothing; the log-t tail flags about alpha of the
    typical curves."""
    from headsway.statistics.frfstats import typicality_method

    pop = Population()
    _, t = pir_grid(FREQ)
    rng = np.random.default_rng(21)
    assert typicality_method(18, 0.05) == "log-t tail"
    assert typicality_method(19, 0.05) == "conformal"
    reps, flagged, conformal_min = 1500, 0, 1.0
    for _ in range(reps):
        X = pir(pop.draw(rng, 18), FREQ, t)
        x = pir(pop.draw(rng, 1), FREQ, t)[0]
        b = prediction_band(X, 0.05)
        m, sd = X.mean(axis=0), X.std(axis=0, ddof=1)
        conformal_min = min(conformal_min, typicality(x, m, sd, b.null[:, 0])[1])
        flagged += typicality(x, m, sd, b.null[:, 0], "log-t tail")[1] <= 0.05
    assert conformal_min == pytest.approx(1 / 19)
    assert 0.03 <= flagged / reps <= 0.08, flagged / reps  # 0.054 measured over 3000


def _twin_records(spec, subjects, vision="EC", amp=1.0):
    """Per-segment FRF records of twin trials through the workflow's chain (raw markers,
    ingestion, angles, FRFs as the ``frf`` rule computes them)."""
    from headsway.data.angles import trial_angles
    from headsway.data.ingest import IngestSettings, ingest
    from headsway.data.raw import RawTrial
    from headsway.experiment.frf import FRFPlan, FRFSettings
    from headsway.twin.cohort import synthetic_raw_trial

    stim = PRTSStimulus()
    out = []
    for s in subjects:
        rt = synthetic_raw_trial(spec, s, vision, amp, 1, noise=True, stimulus=stim)
        raw = RawTrial(rt.t_raw_s, rt.platform_deg, rt.markers_mm, rt.command_deg,
                       dict(rt.meta), "twin")  # fmt: skip
        uni, _ = ingest(raw, IngestSettings())
        ang = trial_angles(uni, stim, amp)
        c = ang.columns
        plan = FRFPlan.onset(c["stimulus_deg"], uni.fs_hz,
                             ang.alignment.onset_s - float(c["time_s"][0]),
                             stim.with_amplitude(amp), FRFSettings().discard_cycles)  # fmt: skip
        body = (c["legs_deg"], c["trunk_deg"])
        sig = {"legs": (c["legs_deg"], ()), "trunk": (c["trunk_deg"], ()),
               "head": (c["head_deg"], body),
               "head_trunk": (c["head_deg"] - c["trunk_deg"], body)}  # fmt: skip
        frfs = {k: plan.frf(v, reg) for k, (v, reg) in sig.items()}
        subj = rt.truth["subject"]
        out.append(dict(trial=f"{spec.seed}-{subj}", subject=f"{spec.seed}-{subj}",
                        vision=vision, amplitude_deg=amp, freq_hz=frfs["head"].freq_hz,
                        H={k: f.H for k, f in frfs.items()}))  # fmt: skip
    return out


@pytest.fixture(scope="module")
def twin_reference():
    """The default twin's 19 subjects at EC 1 deg, as the reference cohort."""
    from headsway.twin.spec import CohortSpec

    spec = CohortSpec()
    return assemble(_twin_records(spec, range(spec.n_subjects)), SEGS)


def test_the_reference_cohorts_own_trials_get_a_typicality_that_can_reach_alpha(twin_reference):
    """Each of the reference's own trials against its 18 others: the log-t tail, about
    alpha of them atypical, and the column is not bounded below by 1/19."""
    st = FRFStatisticsSettings(resamples=199)
    own = cohort_frf_tables(twin_reference, "h", twin_reference, "h", st, 0.05)["trial_scores"]
    assert all(r["method"] == "log-t tail" and r["n_reference"] == 18 for r in own)
    assert len(own) == 2 * 19 and {r["role"] for r in own} == {"head", "body"}
    assert sum(not r["typical"] for r in own) <= 5  # 38 typical scores at alpha = 0.05
    assert min(r["typicality"] for r in own) < 1 / 19


def test_a_stiff_neck_is_flagged_against_a_reference_cohort_of_the_default_size(twin_reference):
    """Trials of a generator whose passive neck is ten times as stiff (K_PP, K_PD), against
    the 19-subject reference: by the head atypical (conformal p = 1/20, beyond every
    reference trial), by the body segments (the same generator's legs and trunk) not;
    trials of another cohort of the default generator are typical by both."""
    from headsway.twin.spec import CohortSpec

    stiff = CohortSpec(seed=77, differences={"K_PP": 10.0, "K_PD": 10.0})
    recs = _twin_records(stiff, range(3))
    for r in recs:
        r["trial"] = r["subject"] = "stiff-" + r["subject"]
    other = assemble(recs + _twin_records(CohortSpec(seed=77), range(3)), SEGS)
    st = FRFStatisticsSettings(resamples=199)
    scores = cohort_frf_tables(other, "x", twin_reference, "h", st, 0.05)["trial_scores"]
    assert all(r["method"] == "conformal" and r["n_reference"] == 19 for r in scores)
    by = {(r["trial"].startswith("stiff"), r["role"]): [] for r in scores}
    for r in scores:
        by[(r["trial"].startswith("stiff"), r["role"])].append(r)
    assert sum(not r["typical"] for r in by[(True, "head")]) >= 2  # 3 of 3 measured
    assert all(r["typicality"] == pytest.approx(1 / 20) for r in by[(True, "head")]
               if not r["typical"])  # fmt: skip
    assert all(r["typical"] for r in by[(True, "body")])
    assert all(r["typical"] for r in by[(False, "head")] + by[(False, "body")])


@pytest.mark.slow
def test_the_profile_statistic_is_calibrated():
    """Typical units called atypical at 0.05: the conformal p with 19 reference units, the
    log-t tail with 18 (0.028-0.052 measured over three populations, 600 draws each)."""
    from headsway.statistics.frfstats import profile_null, profile_statistic, typicality_p

    pop = Population()
    rng = np.random.default_rng(22)
    for n, method in ((18, "log-t tail"), (19, "conformal")):
        reps, hits = 400, 0
        for _ in range(reps):
            R = np.stack([pop.draw(rng, n), pop.draw(rng, n)], axis=1)
            Z = np.stack([pop.draw(rng, 1), pop.draw(rng, 1)], axis=1)
            s = profile_statistic(Z, R, FREQ)[0]
            hits += typicality_p(s, profile_null(R, FREQ), method) <= 0.05
        assert 0.015 <= hits / reps <= 0.08, (n, hits / reps)
    # a unit shifted by a third of a gain in every band is found
    R = np.stack([pop.draw(rng, 19), pop.draw(rng, 19)], axis=1)
    Z = np.stack([pop.draw(rng, 1) / 3.0, pop.draw(rng, 1)], axis=1)
    assert profile_statistic(Z, R, FREQ)[0] > profile_null(R, FREQ).max()
