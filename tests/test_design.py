"""A cohort's design from its sample sheet (headsway.experiment.design): the statistics,
the FRF statistics and the report follow it, and a test the design has no levels for says
so instead of a number (a paired t-test by SciPy is the independent truth where one
factor has one level)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from headsway.experiment.design import PAPER_DESIGN, Design
from headsway.model.variants import builtin_variant
from headsway.report.sentences import design_sentence
from headsway.statistics.tables import TESTS, cohort_tables

PARAMS = ("K_P", "K_D", "K_PP", "K_PD", "K_G", "delay_s", "theta_G_deg")


def _fits(conditions, n=6, seed=0):
    rng = np.random.default_rng(seed)
    rows = []
    for s in range(n):
        for v, a in conditions:
            r = {"subject": f"S{s:02d}", "vision": v, "amplitude_deg": a, "trial": 1,
                 "error": 2.0, "chi2": 16.0, "dof": 16, "n_evals": 100, "converged": "true",
                 "at_bound": "", "cross_amplitude_error": ""}  # fmt: skip
            for k in PARAMS:
                r[k] = float(rng.lognormal(0.0, 0.3)) * (0.0 if k == "theta_G_deg" else 1.0)
            r["delay_s"] = 0.1 + 0.01 * rng.standard_normal()
            rows.append(r)
    return rows


def test_a_design_has_the_sheets_levels_in_table_order():
    d = Design.of_conditions([("EO", 1), ("EC", 0.5), ("EC", 1.0), ("EO", 0.5)])
    assert d == PAPER_DESIGN and d.conditions == (("EC", 0.5), ("EC", 1.0), ("EO", 0.5),
                                                  ("EO", 1.0))  # fmt: skip
    assert Design.from_mapping(d.plain()) == d
    ec = Design.of_conditions([("EC", 1.0), ("EC", 0.5)])
    assert ec.visions == ("EC",) and ec.describe() == "EC at 0.5 and 1 deg"
    assert [t for t in TESTS if not PAPER_DESIGN.does_not_apply(t)] == list(TESTS)
    assert ec.does_not_apply("vision") == "does not apply: the design has one vision level (EC)"
    assert ec.does_not_apply("amplitude within EO") == "does not apply: the design has no EO trials"
    assert ec.does_not_apply("amplitude") == ""
    one = Design(("EC", "EO"), (1.0,))
    assert "one amplitude (1 deg)" in one.does_not_apply("vision:amplitude")
    for bad in [(("EO", "EC"), (0.5,)), (("XX",), (0.5,)), (("EC",), (1.0, 0.5)), (("EC",), ())]:
        with pytest.raises(ValueError, match="a design"):
            Design(*bad)


def test_an_eyes_closed_cohort_gets_table2_for_its_conditions_and_says_what_does_not_apply():
    conds = [("EC", 0.5), ("EC", 1.0)]
    rows = _fits(conds)
    variants = {"ii": builtin_variant("ii")}
    tabs = cohort_tables({"ii": rows}, variants, design=Design.of_conditions(conds))
    assert {(r["vision"], r["amplitude_deg"]) for r in tabs["table2"]} == set(conds)
    by = {(r["parameter"], r["test"]): r for r in tabs["anova"]}
    for k in ("K_P", "delay_s"):
        for t in ("vision", "vision:amplitude"):
            assert by[(k, t)]["message"].startswith("does not apply: the design has one vision")
            assert math.isnan(by[(k, t)]["p"])
        assert by[(k, "amplitude within EO")]["message"].endswith("no EO trials")
        # the amplitude effect: the paired t-test within EC (SciPy's), as F = t^2
        x = {(r["subject"], r["amplitude_deg"]): r[k] for r in rows}
        subs = sorted({r["subject"] for r in rows})
        t = stats.ttest_rel([x[(s, 0.5)] for s in subs], [x[(s, 1.0)] for s in subs])
        for test in ("amplitude", "amplitude within EC"):
            assert by[(k, test)]["F"] == pytest.approx(t.statistic**2, rel=1e-10)
            assert by[(k, test)]["p"] == pytest.approx(t.pvalue, rel=1e-8)
    s = design_sentence(tabs["table2"], tabs["anova"])
    assert s.text == (
        "Design (from the sample sheet): EC at 0.5 and 1 deg. Tests that do not apply to it: "
        "vision, vision:amplitude (the design has one vision level (EC)); amplitude within EO "
        "(the design has no EO trials)."
    )


def test_one_amplitude_tests_vision_by_the_paired_test():
    conds = [("EC", 1.0), ("EO", 1.0)]
    rows = _fits(conds, seed=3)
    tabs = cohort_tables({"ii": rows}, {"ii": builtin_variant("ii")},
                         design=Design.of_conditions(conds))  # fmt: skip
    by = {(r["parameter"], r["test"]): r for r in tabs["anova"]}
    x = {(r["subject"], r["vision"]): r["K_PP"] for r in rows}
    subs = sorted({r["subject"] for r in rows})
    t = stats.ttest_rel([x[(s, "EC")] for s in subs], [x[(s, "EO")] for s in subs])
    assert by[("K_PP", "vision")]["F"] == pytest.approx(t.statistic**2, rel=1e-10)
    for test in ("amplitude", "vision:amplitude", "amplitude within EC", "amplitude within EO"):
        assert "one amplitude (1 deg)" in by[("K_PP", test)]["message"], test


def test_the_papers_design_says_nothing_extra():
    rows = _fits(PAPER_DESIGN.conditions)
    tabs = cohort_tables({"ii": rows}, {"ii": builtin_variant("ii")})
    assert not any(r["message"].startswith("does not apply") for r in tabs["anova"])
    assert design_sentence(tabs["table2"], tabs["anova"]) is None
