"""The population estimators against a generator's ground truth.

The trials here are linear-Gaussian: each trial's residuals are ``L_t (phi - phi_t) +
eps_t`` in the variant's pooling coordinates, with ``phi_t`` drawn from the model
``mu_c + b_s + e_t`` (known), so the truth of every condition value and contrast is
known in closed form and the linearised model is exact.  (On the twin the estimator is
validated by ``benchmarks/bench_population.py``.)
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from headsway.model.parameters import COMBINATIONS
from headsway.model.variants import BUILTIN_VARIANTS
from headsway.statistics import population as pop
from headsway.statistics.contrasts import CONTRASTS
from headsway.statistics.coordinates import PopulationTrial, coordinates, true_condition_values
from headsway.statistics.hierarchical import hierarchical
from headsway.statistics.two_stage import two_stage
from headsway.twin.cohort import draw_parameters
from headsway.twin.spec import CohortSpec

VARIANT = BUILTIN_VARIANTS["ii"]
CO = coordinates(VARIANT)
CONDS = [("EC", 0.5), ("EC", 1.0), ("EO", 0.5), ("EO", 1.0)]
# condition means on the coordinates' scales (log(x + s) of the gains, the delay in s),
# and the unit of each coordinate's spread
BASE = CO.from_edge(
    {"K_P": 13.0 / 1.9, "K_D": 2.0 / 1.9, "K_PP": 9.0, "K_PD": 3.0, "K_G": 0.9, "delay_s": 0.06}
)
UNIT = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 0.03])


class LinearTrial:
    """A trial whose residuals are linear in the coordinates (an exact Gaussian
    likelihood of known information)."""

    def __init__(self, L: np.ndarray, phi_true: np.ndarray, eps: np.ndarray) -> None:
        self.L, self.phi_true, self.eps, self.n_evals = L, phi_true, eps, 0

    def residuals(self, edge):
        self.n_evals += 1
        return self.L @ (CO.from_edge(edge) - self.phi_true) + self.eps


def linear_cohort(seed: int, n_subjects: int = 19, effect: np.ndarray | None = None, name="S"):
    """Trials of a linear-Gaussian cohort and the true phi of each (rows: trials)."""
    rng = np.random.default_rng(seed)
    P = len(CO.names)
    mu = np.tile(BASE, (4, 1))
    if effect is not None:  # added to the EO conditions
        mu[2:] += effect
    b = rng.normal(0.0, 0.3, (n_subjects, P)) * UNIT
    trials, truth = [], []
    scale = np.array([3.0, 1.0, 1.0, 1.0, 0.3, 1.0]) / UNIT  # K_G weakly determined
    for s in range(n_subjects):
        for c, (v, a) in enumerate(CONDS):
            phi = mu[c] + b[s] + rng.normal(0.0, 0.3, P) * UNIT
            L = rng.normal(0.0, 1.0, (22, P)) * scale
            eps = rng.normal(0.0, 1.0, 22)
            start = np.clip(phi - np.linalg.lstsq(L, eps, rcond=None)[0], CO.low, CO.high)
            trials.append(
                PopulationTrial(f"{name}{s:02d}", v, a, LinearTrial(L, phi, eps), CO.to_edge(start))
            )
            truth.append(phi)
    return trials, np.array(truth), mu


def _fit(trials):
    return hierarchical(trials, VARIANT, pop.PopulationSettings(max_relinearisations=2))


def test_coordinates_round_trip_and_the_degenerate_variant():
    e = {
        "K_P": 4.0,
        "K_D": 1.5,
        "K_PP": 9.0,
        "K_PD": 2.0,
        "K_G": 0.7,
        "delay_s": 0.06,
        "theta_G_deg": 0.0,
    }
    phi = CO.from_edge(e)
    assert CO.names == ("K_P(1+K_G)", "K_D(1+K_G)", "K_PP", "K_PD", "K_G", "delay_s")
    # gains on log(x + s), s the zero step (1 for K_P(1+K_G)); the delay linear
    assert phi[0] == pytest.approx(math.log(4.0 * 1.7 + 1.0))
    assert phi[4] == pytest.approx(math.log(0.7 + VARIANT.zero_step("K_G")))
    assert phi[5] == pytest.approx(0.06)
    back = CO.to_edge(phi)
    assert all(back[k] == pytest.approx(e[k]) for k in e)
    # a gain at its bound of 0 is the lower limit log(s), finite; the delay's upper bound
    assert CO.from_edge({**e, "K_G": 0.0})[4] == CO.low[4] == pytest.approx(math.log(0.1))
    assert CO.to_edge(CO.low)["K_G"] == 0.0
    assert CO.from_edge({**e, "delay_s": 0.5})[5] == pytest.approx(0.3)
    assert CO.from_edge({**e, "delay_s": 0.0})[5] == CO.low[5] == 0.0
    lin = coordinates(BUILTIN_VARIANTS["i"])
    assert "K_G" not in lin.names and "K_P(1+K_G)" in lin.names
    back = lin.to_edge(lin.from_edge(e))  # the combinations kept, with K_G = 0
    assert back["K_G"] == 0.0 and back["K_P"] == pytest.approx(4.0 * 1.7)
    assert back["K_D"] == pytest.approx(1.5 * 1.7)


def test_condition_values_cover_the_cohorts_truth():
    """Over 4 cohorts x 4 conditions x 8 quantities, the 95% intervals hold the cohort's
    true condition value (mean over its subjects of the true log values) in >= 90%,
    and no estimate is off by more than 4 of its standard errors."""
    inside = total = 0
    for seed in range(4):
        trials, truth, _ = linear_cohort(seed)
        h = _fit(trials)
        rows = pop.condition_rows(h, 0.05)
        for r in rows:
            if r["parameter"] not in CO.names:
                continue
            j = CO.names.index(r["parameter"])
            c = h.conditions.index((r["vision"], r["amplitude_deg"]))
            t = truth[h.trial_condition == c, j].mean()
            sc = CO.scales[j]
            lo, hi = float(sc.fwd(r["ci_low"])), float(sc.fwd(r["ci_high"]))
            se = (hi - lo) / (2 * 2.1)
            assert abs(float(sc.fwd(r["estimate"])) - t) < 4 * se, r
            inside += lo <= t <= hi
            total += 1
    assert total == 4 * 4 * 6
    assert inside / total >= 0.9


def test_k_p_is_the_geometric_mean_the_model_implies():
    """K_P's population value: the mean over the population's (normal) spread of its
    coordinates of log(K_P + 1), K_P = K_P(1+K_G) / (1 + K_G), here by Monte Carlo."""
    trials, _, _ = linear_cohort(0)
    h = _fit(trials)
    rows = {(r["parameter"], r["vision"], r["amplitude_deg"]): r for r in pop.condition_rows(h)}
    a, g = CO.names.index("K_P(1+K_G)"), CO.names.index("K_G")
    cov = (h.sigma + h.tau)[np.ix_([a, g], [a, g])]
    z = np.random.default_rng(0).multivariate_normal([0, 0], cov, 400_000)
    for c, (v, amp) in enumerate(h.conditions):
        comb = np.maximum(np.exp(h.mu[c, a] + z[:, 0]) - 1.0, 0.0)
        kg = np.maximum(np.exp(h.mu[c, g] + z[:, 1]) - 0.1, 0.0)
        want = math.exp(np.mean(np.log(comb / (1 + kg) + 1.0))) - 1.0
        assert rows[("K_P", v, amp)]["estimate"] == pytest.approx(want, rel=2e-3)
        assert rows[("K_P(1+K_G)", v, amp)]["estimate"] == pytest.approx(math.exp(h.mu[c, a]) - 1)


def test_a_built_in_vision_effect_is_found_and_none_elsewhere():
    effect = np.zeros(len(CO.names))
    effect[CO.names.index("K_PP")] = 0.6  # EO's K_PP 1.8 times EC's
    trials, _, _ = linear_cohort(11, effect=effect)
    rows = pop.contrast_rows(_fit(trials), 0.05)
    by = {(r["parameter"], r["contrast"]): r for r in rows}
    hit = by[("K_PP", "vision")]
    assert hit["p_holm"] < 0.05
    j = CO.names.index("K_PP")
    want = float(CO.scales[j].inv(BASE[j] + 0.6) / CO.scales[j].inv(BASE[j]))  # about 1.9
    assert hit["ci_low"] <= want <= hit["ci_high"]
    assert {r["contrast"] for r in rows} == set(CONTRASTS)
    # the generator has no other effect: at most one false rejection among the rest
    others = [r for r in rows if (r["parameter"], r["contrast"]) != ("K_PP", "vision")]
    assert sum(r["p_holm"] < 0.05 for r in others) <= 1
    assert all(0 < r["p"] <= 1 and r["p"] <= r["p_holm"] <= 1 for r in rows)


def test_p_values_are_never_0_and_intervals_follow_alpha():
    effect = np.zeros(len(CO.names))
    effect[0] = 5.0  # a 150-fold K_P(1+K_G): a t statistic in the hundreds
    trials, _, _ = linear_cohort(3, effect=effect)
    h = _fit(trials)
    wide = {(r["parameter"], r["contrast"]): r for r in pop.contrast_rows(h, 0.01)}
    narrow = {(r["parameter"], r["contrast"]): r for r in pop.contrast_rows(h, 0.2)}
    big = wide[("K_P(1+K_G)", "vision")]
    assert 0 < big["p"] < 1e-20
    for k, r in wide.items():
        assert r["p"] > 0 and r["p_holm"] > 0
        assert r["ci_low"] < narrow[k]["ci_low"] <= narrow[k]["ci_high"] < r["ci_high"]
        assert r["p"] == narrow[k]["p"]  # the test does not depend on the level


def test_a_ratio_with_a_condition_value_at_0_is_nan_and_none_other():
    effect = np.zeros(len(CO.names))
    effect[CO.names.index("K_G")] = -5.0  # EO's K_G at its bound of 0
    trials, _, _ = linear_cohort(4, effect=effect)
    h = _fit(trials)
    values = {(r["parameter"], r["vision"]): r["estimate"] for r in pop.condition_rows(h)}
    assert values[("K_G", "EO")] == 0.0 and values[("K_G", "EC")] > 0
    for r in pop.contrast_rows(h, 0.05):
        undefined = r["parameter"] == "K_G" and r["contrast"] != "amplitude within EC"
        for k in ("ratio", "ci_low", "ci_high", "p", "p_holm"):
            assert math.isnan(r[k]) == undefined, (r, k)


def test_between_cohorts_finds_a_built_in_difference_and_none_without():
    trials_a, _, _ = linear_cohort(21, n_subjects=12, name="A")
    same, _, _ = linear_cohort(22, n_subjects=12, name="B")
    shifted = []
    k_pd = CO.names.index("K_PD")
    for t in linear_cohort(23, n_subjects=12, name="C")[0]:
        o = t.objective
        phi = o.phi_true.copy()
        phi[k_pd] += 0.8  # the patients' K_PD 2.2 times the controls'
        start = CO.from_edge(t.start)
        start[k_pd] += 0.8
        shifted.append(replace(t, objective=LinearTrial(o.L, phi, o.eps), start=CO.to_edge(start)))
    est = {"ref": _fit(trials_a), "same": _fit(same), "patients": _fit(shifted)}
    rows = pop.between_cohort_rows(est, "ref", 0.05)
    assert {r["cohort"] for r in rows} == {"same", "patients"}
    hit = next(r for r in rows if r["cohort"] == "patients" and r["parameter"] == "K_PD")
    want = float(CO.scales[k_pd].inv(BASE[k_pd] + 0.8) / CO.scales[k_pd].inv(BASE[k_pd]))
    assert hit["p_holm"] < 0.05 and hit["ci_low"] <= want <= hit["ci_high"]
    assert not any(r["p_holm"] < 0.05 for r in rows if r["cohort"] == "same")


def _fit_rows(values_by_subject):
    rows = []
    for s, conds in values_by_subject.items():
        for (v, a), x in conds.items():
            rows.append({"subject": s, "vision": v, "amplitude_deg": a, **x})
    return rows


def test_two_stage_is_the_mean_on_each_scale_with_a_subject_bootstrap():
    rng = np.random.default_rng(5)
    vals = {}
    for s in range(10):
        vals[f"S{s:02d}"] = {
            c: {
                "K_P": float(rng.uniform(1, 10)),
                "K_D": float(rng.uniform(0.5, 3)),
                "K_PP": float(rng.uniform(1, 10)) * (2.0 if c[0] == "EO" else 1.0),
                "K_PD": float(rng.uniform(0.5, 3)),
                "K_G": 0.0 if s % 3 == 0 else float(rng.uniform(0.1, 2)),
                "delay_s": float(rng.uniform(0.0, 0.1)),
                "theta_G_deg": 0.0,
            }
            for c in CONDS
        }
    rows = _fit_rows(vals)
    ts = two_stage(rows, VARIANT, pop.PopulationSettings(resamples=500))
    out = {(r["parameter"], r["vision"], r["amplitude_deg"]): r for r in pop.condition_rows(ts)}
    for q in ("K_P", "K_G", "delay_s", "K_P(1+K_G)"):
        shift = 1.0 if q == "K_P(1+K_G)" else VARIANT.zero_step(q)
        for c in CONDS:
            xs = []
            for s in vals:
                x = dict(vals[s][c])
                for n, (a, g) in COMBINATIONS.items():
                    x[n] = x[a] * (1 + x[g])
                xs.append(x[q])
            if q == "delay_s":  # linear
                want = float(np.mean(xs))
            else:  # the shifted geometric mean
                want = math.exp(np.mean(np.log(np.array(xs) + shift))) - shift
            r = out[(q, *c)]
            assert r["estimate"] == pytest.approx(want)
            assert r["ci_low"] <= r["estimate"] <= r["ci_high"] and r["n_subjects"] == 10
    con = {(r["parameter"], r["contrast"]): r for r in pop.contrast_rows(ts)}
    assert con[("K_PP", "vision")]["p"] >= 2 / 501
    assert con[("K_PP", "vision")]["p_holm"] < 0.05  # every subject's EO K_PP is doubled... in mean
    assert all(r["method"] == "two-stage" for r in con.values())


def test_contrast_weights_follow_the_design():
    w = pop.contrast_weights(CONDS)
    assert list(w) == list(CONTRASTS)
    np.testing.assert_allclose(w["vision"], [-0.5, -0.5, 0.5, 0.5])
    np.testing.assert_allclose(w["vision:amplitude"], [1, -1, -1, 1])
    ec_only = pop.contrast_weights([("EC", 0.5), ("EC", 1.0)])
    assert list(ec_only) == ["amplitude", "amplitude within EC"]


def test_effect_scale_scales_the_condition_differences():
    spec = CohortSpec(n_subjects=3, seed=9)
    same = [draw_parameters(spec, 0, v, a, 1) for v, a in CONDS]
    one = [draw_parameters(replace(spec, effect_scale=1.0), 0, v, a, 1) for v, a in CONDS]
    assert same == one  # the default is the paper's differences, bit for bit
    flat = [draw_parameters(replace(spec, effect_scale=0.0), 0, v, a, 1) for v, a in CONDS]
    double = [draw_parameters(replace(spec, effect_scale=2.0), 0, v, a, 1) for v, a in CONDS]
    # with the same random draws, log K_PP moves from the pooled mean twice as far
    for f, s1, s2 in zip(flat, same, double, strict=True):
        d1 = math.log(s1.K_PP / f.K_PP)
        d2 = math.log(s2.K_PP / f.K_PP)
        assert d2 == pytest.approx(2 * d1, rel=1e-6, abs=1e-9)


def test_the_reports_tables_show_both_methods_and_the_twins_coverage():
    from headsway.report.sentences import unreliable_population_sentence
    from headsway.report.tables import population_contrasts_table, population_table

    trials, _, _ = linear_cohort(2, n_subjects=8)
    h = _fit(trials)
    ts = two_stage(
        [{"subject": t.subject, "vision": t.vision, "amplitude_deg": t.amplitude_deg, **t.start}
         for t in trials],
        VARIANT,
        pop.PopulationSettings(resamples=200),
    )  # fmt: skip
    rows = pop.condition_rows(h) + pop.condition_rows(ts)
    tab = population_table(rows, pop.TWIN_COVERAGE)
    assert len(tab.rows) == 8 * 4  # a row per quantity and condition, both methods in it
    for row in tab.rows:  # the twin's coverage, marked below 90%
        x = pop.TWIN_COVERAGE["hierarchical"][row[0].split(" (")[0]]
        assert row[-1][0] == ({"text": f"{x:.0%}", "cls": "bad"} if x < 0.9 else f"{x:.0%}")
    assert any(isinstance(row[-1][0], dict) for row in tab.rows)
    # the report names every quantity the twin shows it cannot be trusted with
    say = unreliable_population_sentence(pop.TWIN_COVERAGE, pop.TWIN_WIDTH, pop.UNINFORMATIVE_WIDTH)
    bad, _, rest = say.partition("Held only by intervals too wide")
    wide, _, good = rest.partition("Held in at least 90%")
    for q, x in pop.TWIN_COVERAGE["hierarchical"].items():
        uninformative = pop.TWIN_WIDTH[q] > pop.UNINFORMATIVE_WIDTH
        where = bad if x < 0.9 else wide if uninformative else good
        assert f"{q} ({x:.0%})" in where, q
    assert "K_G" in wide  # its intervals span a factor of about 80
    assert unreliable_population_sentence({"hierarchical": {"K_PD": 0.95}}) is None
    con = pop.contrast_rows(h) + pop.contrast_rows(ts)
    con[0] = {**con[0], "ratio": math.nan, "ci_low": math.nan, "ci_high": math.nan}
    ctab = population_contrasts_table(con, 0.05)
    assert ctab.rows[0][2] == "not defined (a condition value at 0)"
    assert len(ctab.rows) == 8 * 5


def test_the_model_file_round_trip_gives_the_same_comparison(tmp_path):
    """The between-cohorts rule reads the fitted models back (io's one writer and reader):
    the comparison from the files equals the one from the fits."""
    from headsway.formats.fits import read_population_model, write_population_model

    a, _, _ = linear_cohort(31, n_subjects=6, name="A")
    b, _, _ = linear_cohort(32, n_subjects=6, name="B")
    ps = pop.PopulationSettings(resamples=300)
    est = {}
    for name, trials in (("ref", a), ("other", b)):
        h = _fit(trials)
        rows = [
            {"subject": t.subject, "vision": t.vision, "amplitude_deg": t.amplitude_deg, **t.start}
            for t in trials
        ]
        ts = two_stage(rows, VARIANT, ps)
        path = tmp_path / f"{name}.json"
        write_population_model(
            path, {"hierarchical": h.to_json_dict(), "two_stage": ts.to_json_dict(ps)}
        )
        d = read_population_model(path)
        est[name] = (h, ts, pop.Hierarchical.from_json_dict(d["hierarchical"], VARIANT),
                     pop.TwoStage.from_json_dict(d["two_stage"], VARIANT))  # fmt: skip
    for i, j in ((0, 2), (1, 3)):
        direct = pop.between_cohort_rows({k: v[i] for k, v in est.items()}, "ref")
        via_file = pop.between_cohort_rows({k: v[j] for k, v in est.items()}, "ref")
        assert direct == via_file and len(direct) == 8
    with pytest.raises(ValueError, match="not a population model"):
        (tmp_path / "bad.json").write_text("{}")
        read_population_model(tmp_path / "bad.json")


# ------------------------------------------------------------------ on small twin cohorts
def _twin_fits(spec, subjects=None):
    """The variant-ii fits of a noiseless twin cohort through the workflow's chain in
    memory, each with its prepared trial and its truth."""
    from headsway.adapters.config import settings
    from headsway.model.time_domain import time_domain_kernel
    from headsway.numerics.parallel import map_processes

    cfg = settings({})
    jobs = [(spec, s, cfg) for s in (subjects or range(spec.n_subjects))]
    parts = map_processes(_refit, jobs, 2, preload=time_domain_kernel)
    return [r for p in parts for r in p if "error" in r]


def _refit(args):
    from headsway.twin.recovery import refit_subject

    spec, s, cfg = args
    return refit_subject(
        spec,
        s,
        0.0,
        names=["ii"],
        **cfg.refit_settings(),
        prepared=True,
    )


def _pooled(rows):
    from headsway.adapters.config import settings

    anthro = settings({}).anthropometrics
    trials = [
        PopulationTrial(
            r["subject"],
            r["vision"],
            float(r["amplitude_deg"]),
            r["prepared"].objective(VARIANT, anthro),
            {k: r[k] for k in ("K_P", "K_D", "K_PP", "K_PD", "K_G", "delay_s", "theta_G_deg")},
        )
        for r in rows
    ]
    return hierarchical(trials, VARIANT, pop.PopulationSettings())


def _true_values(rows):
    """The cohort's true condition values: the means over its subjects of the true
    quantities on the estimates' scales."""
    return true_condition_values(
        [(r["vision"], r["amplitude_deg"], r["truth"]) for r in rows], VARIANT
    )


@pytest.fixture(scope="module")
def noiseless_twin():
    spec = CohortSpec(n_subjects=4, seed=41)
    rows = _twin_fits(spec)
    return rows, _pooled(rows)


def test_on_a_noiseless_twin_the_condition_values_and_contrasts_are_the_truth(noiseless_twin):
    rows, h = noiseless_twin
    assert len(rows) == 16
    truth = _true_values(rows)
    for r in pop.condition_rows(h, 0.05):
        sc = pop.quantity_scale(VARIANT, r["parameter"])
        t = truth[(r["vision"], r["amplitude_deg"], r["parameter"])]
        assert float(sc.fwd(r["estimate"])) == pytest.approx(t, abs=0.05), r
        assert r["ci_low"] <= float(sc.inv(t)) <= r["ci_high"], r
    # the contrasts are the true ratios of the condition values
    w = pop.contrast_weights(h.conditions)
    for r in pop.contrast_rows(h, 0.05):
        q = r["parameter"]
        if not math.isfinite(r["ratio"]):
            continue
        sc = pop.quantity_scale(VARIANT, q)
        logs = np.array([math.log(float(sc.inv(truth[(v, a, q)]))) for v, a in h.conditions])
        want = math.exp(float(w[r["contrast"]] @ logs))
        assert r["ratio"] == pytest.approx(want, rel=0.06), r
        assert r["ci_low"] <= want <= r["ci_high"], r


@pytest.mark.slow
def test_between_twin_cohorts_a_built_in_neck_difference_is_found_and_none_without():
    """Three noiseless twin cohorts, eyes closed: two of one generator (other seeds) and
    one whose passive neck stiffness K_PP is 2.5 times theirs (``differences``)."""
    design = {"n_subjects": 5, "visions": ("EC",)}
    ref = _twin_fits(CohortSpec(seed=51, **design))
    same = _twin_fits(CohortSpec(seed=52, **design))
    stiff = _twin_fits(CohortSpec(seed=53, differences={"K_PP": 2.5}, **design))
    est = {"ref": _pooled(ref), "same": _pooled(same), "patients": _pooled(stiff)}
    rows = pop.between_cohort_rows(est, "ref", 0.05)
    hit = next(r for r in rows if r["cohort"] == "patients" and r["parameter"] == "K_PP")
    assert hit["p_holm"] < 0.05 and hit["ratio"] > 1.5
    # the true ratio of the cohorts' condition values (means of the true log K_PP + s)
    t_ref, t_stiff = _true_values(ref), _true_values(stiff)
    sc = pop.quantity_scale(VARIANT, "K_PP")
    logs = [
        math.log(float(sc.inv(t[("EC", a, "K_PP")]))) for t in (t_stiff, t_ref) for a in (0.5, 1.0)
    ]
    want = math.exp((logs[0] + logs[1] - logs[2] - logs[3]) / 2)
    assert hit["ci_low"] <= want <= hit["ci_high"]
    assert not any(r["p_holm"] < 0.05 for r in rows if r["cohort"] == "same")
    assert all(r["p"] > 0 for r in rows if math.isfinite(r["p"]))
