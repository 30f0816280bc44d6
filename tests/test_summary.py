"""The report's first screen (:mod:`headsway.report.summary`): each key finding against
the rows it is made from."""

from __future__ import annotations

import re

import pytest

from headsway.report.format import _peq
from headsway.report.summary import (
    MAX_FINDINGS,
    first_screen,
    key_findings,
    limits_finding,
    population_finding,
    role_finding,
    variant_finding,
)


def _test(comp, role, domain, p_holm, design="paired", status=""):
    return {
        "comparison": comp, "cohort": "h", "design": design, "role": role, "domain": domain,
        "n_subjects": "19", "p_holm": "" if status else str(p_holm),
        "significant": "" if status else str(p_holm <= 0.05).lower(), "status": status,
    }  # fmt: skip


def _frf_rows():
    return [
        # the head differs between EO and EC in the band FRFs only
        _test("EO - EC at 1 deg", "head", "pir", 0.21),
        _test("EO - EC at 1 deg", "head", "frf", 0.009),
        _test("1 - 0.5 deg in EO", "head", "pir", 0.6),
        _test("1 - 0.5 deg in EO", "head", "frf", 0.4),
        _test("EO - EC at 1 deg", "body", "pir", 0.004),
        _test("EO - EC at 1 deg", "body", "frf", 0.004),
        _test("1 - 0.5 deg in EO", "body", "pir", 0.03),
        _test("1 - 0.5 deg in EO", "body", "frf", 0.2),
        _test("conditions (...)", "body", "pir", 0, "permanova", status="PERMANOVA: 2 subject(s)"),
    ]


def test_the_head_and_the_body_are_stated_apart_each_from_its_own_tests():
    rows = _frf_rows()
    head = role_finding(rows, "head", 0.05)
    body = role_finding(rows, "body", 0.05)
    assert head.text.startswith("Head (") and "controlled output" in head.text
    assert body.text.startswith("Body segments (") and "the model's inputs" in body.text
    # the head: EO - EC differs (its band FRF), the amplitude does not
    assert [c for c, _ in head.values["differ"]] == ["EO - EC at 1 deg"]
    assert [c for c, _ in head.values["not_shown"]] == ["1 - 0.5 deg in EO"]
    assert "EO - EC at 1 deg (Holm p = 0.009 band FRF, 0.210 PIR)" in head.text
    assert (
        "no difference shown at α = 0.05: 1 - 0.5 deg in EO (Holm p = 0.400 band FRF" in head.text
    )
    # the body: both differ; the untested PERMANOVA says why
    assert [c for c, _ in body.values["differ"]] == ["EO - EC at 1 deg", "1 - 0.5 deg in EO"]
    assert "not tested: across the conditions (PERMANOVA) (PERMANOVA: 2 subject(s))" in body.text
    # one reason for several comparisons is said once
    same = [_test(c, "head", d, 0, status="paired test: 2 subject(s), at least 3 needed")
            for c in ("A", "B") for d in ("pir", "frf")]  # fmt: skip
    s = role_finding(same, "head", 0.05)
    assert s.text.endswith("not tested: A, B (paired test: 2 subject(s), at least 3 needed).")
    # every p the words give is one of the role's own rows'
    for s, role in ((head, "head"), (body, "body")):
        own = {_peq(float(r["p_holm"])) for r in rows if r["role"] == role and r["p_holm"]}
        for p in re.findall(r"Holm (p [=<] [0-9.]+)", s.text):
            assert p in own
    assert role_finding(rows, "other", 0.05) is None


def _contrast(q, c, ratio, lo, hi, p_holm, method="hierarchical"):
    return {"parameter": q, "contrast": c, "ratio": str(ratio), "ci_low": str(lo),
            "ci_high": str(hi), "p": str(p_holm), "p_holm": str(p_holm),
            "method": method}  # fmt: skip


def test_the_population_finding_splits_what_the_twin_estimates_reliably():
    rows = [
        _contrast("K_P(1+K_G)", "vision", 0.555, 0.464, 0.664, 1e-5),
        _contrast("K_P(1+K_G)", "amplitude", 0.9, 0.7, 1.1, 0.4),
        _contrast("K_PP", "vision:amplitude", 6.19, 2.62, 14.6, 0.002),
        _contrast("K_PP", "amplitude within EC", 0.4, 0.2, 0.8, 0.001),  # not a main contrast
        _contrast("K_G", "vision", "nan", "nan", "nan", "nan"),
        _contrast("K_PP", "vision", 0.1, 0.01, 0.5, 0.001, "two-stage"),  # not hierarchical
    ]
    cov = {"K_P(1+K_G)": 0.95, "K_PP": 0.74, "K_G": 0.96}
    s = population_finding(rows, cov, 0.05, "ii", 0.9)
    assert [r[:2] for r in s.values["reliable"]] == [("K_P(1+K_G)", "vision")]
    assert [r[:2] for r in s.values["unreliable"]] == [("K_PP", "vision:amplitude")]
    assert s.values["n_tested"] == 3
    assert "K_P(1+K_G), EO against EC: ratio 0.555 (95% interval 0.464-0.664, Holm p < 0.001)" in (
        s.text
    )
    i = s.text.index("not to be read as the population's")
    assert s.text.index("K_PP, the amplitude effect in EO against that in EC: ratio 6.19") > i
    # nothing significant: said plainly
    none = population_finding(rows[1:2], cov, 0.05, "ii", 0.9)
    assert "no contrast of a quantity the twin estimates reliably is significant" in none.text
    assert population_finding([], cov, 0.05, "ii", 0.9) is None


def _audit(variant, p, d, aic, cross_d, nests=""):
    return {
        "variant": variant, "reference": "ii", "mean_error": "2.0", "mean_aicc": str(aic),
        "mean_aic": str(aic), "wilcoxon_p": str(p), "subject_wilcoxon_p": str(p),
        "subject_n": "19", "median_difference": str(d), "n_lower": "40", "wilcoxon_n": "76",
        "cross_amplitude_error": "3.9", "cross_median_difference": str(cross_d),
        "cross_n_lower": "8", "cross_n": "19", "cross_wilcoxon_p": "0.5", "nests": nests,
    }  # fmt: skip


def test_the_variant_finding_is_each_verdict_with_its_paired_p():
    audit = [
        _audit("ii", "nan", "nan", 27.6, "nan"),
        _audit("i", 0.0004, 0.013, 28.8, 0.007),
        _audit("iii", 0.0002, -0.002, 29.0, 0.02, nests="ii"),
    ]
    s = variant_finding(audit, 0.05)
    assert s.values["verdicts"] == {"i": ("worse", 0.0004), "iii": ("not_supported", 0.0002)}
    assert "i fits worse (paired Wilcoxon p < 0.001)" in s.text
    assert "iii, which nests ii: no evidence it describes the data better" in s.text
    assert "AIC and the other amplitude prefer ii" in s.text
    assert variant_finding(audit[:1], 0.05) is None


def _recovery(q, factor, ok):
    return {"variant": "ii", "parameter": q, "noise_factor": str(factor), "subset": "all",
            "identifiable": str(ok).lower()}  # fmt: skip


def _anova(q, test, p_holm, variant="ii"):
    return {"variant": variant, "parameter": q, "test": test, "p_holm": str(p_holm)}


def test_the_limits_finding_counts_what_one_trial_and_the_anova_cannot_tell():
    rec = [_recovery("K_P", 1, False), _recovery("K_P(1+K_G)", 1, True), _recovery("K_D", 1, False)]
    rec += [_recovery(q, 0, True) for q in ("K_P", "K_P(1+K_G)", "K_D")]
    truth = [_anova("K_P", "vision", 0.001, "truth"), _anova("K_D", "amplitude", 0.01, "truth"),
             _anova("K_PP", "vision", 0.6, "truth")]  # fmt: skip
    anova = [_anova("K_P", "vision", 0.01), _anova("K_PP", "vision", 0.02),
             _anova("K_D", "amplitude", 0.3), _anova("K_P", "vision", 0.001, "i")]  # fmt: skip
    s = limits_finding(rec, anova, truth, 0.05, "ii")
    assert s.values["identifiable"] == ["K_P(1+K_G)"] and s.values["n"] == 3
    assert (s.values["n_built"], s.values["n_found"], s.values["n_spurious"]) == (2, 1, 1)
    assert "identifies K_P(1+K_G) (1 of 3; 3 without noise)" in s.text
    assert "finds 1 of the 2 effects the generator built in and 1 it did not" in s.text
    assert limits_finding([], anova, truth, 0.05, "ii") is None
    nothing = [_anova("K_P", "vision", 0.5, "truth")]
    s = limits_finding(rec, anova[2:3], nothing, 0.05, "ii")
    assert (
        "the generator built in no effect the ANOVA of its true parameters finds, and the" in s.text
    )
    assert s.text.endswith("the ANOVA of the fits finds none.")
    s = limits_finding(rec, anova, nothing, 0.05, "ii")
    assert s.text.endswith("the ANOVA of the fits finds 2.") and s.values["n_spurious"] == 2


def test_key_findings_are_head_first_and_at_most_six():
    scores = [{"trial": "t", "role": "head", "reference": "healthy", "typicality": "0.5",
               "typical": "true", "method": "conformal"}]  # fmt: skip
    kw = dict(
        frf_tests=_frf_rows(),
        contrasts=[_contrast("K_P(1+K_G)", "vision", 0.555, 0.464, 0.664, 1e-5)],
        coverage={"K_P(1+K_G)": 0.95},
        coverage_target=0.9,
        audit=[_audit("ii", "nan", "nan", 27.6, "nan"), _audit("i", 0.0004, 0.013, 28.8, 0.007)],
        recovery=[_recovery("K_P", 1, False)],
        anova=[],
        truth_anova=[],
        variant="ii",
        alpha=0.05,
    )
    own = key_findings(trial_scores=scores, cohort="healthy", **kw)
    kinds = [s.kind for s in own]
    assert kinds == ["key_head", "key_body", "key_population", "key_variants", "key_limits"]
    other = key_findings(trial_scores=scores, cohort="lab", **kw)
    assert [s.kind for s in other][-1] == "frf_scores" and len(other) <= MAX_FINDINGS


@pytest.mark.parametrize(
    ("html", "text", "before", "fid"),
    [
        (
            '<html><head><style>p{}</style></head><body><h1>T</h1><section id="summary">'
            '<figure id="headline-h"><img src="x"></figure></section><section id="a"></section>',
            1,
            True,
            "headline-h",
        ),
        (
            '<body><section id="summary"><p>ab  cd</p></section><section id="a">'
            '<figure><img src="x"></figure></section>',
            5,
            False,
            "",
        ),
    ],
)
def test_the_first_screen_check_finds_the_first_figure(html, text, before, fid):
    fs = first_screen(html + '<ul class="key"><li>a</li><li>b</li></ul>')
    assert (fs.text_before_figure, fs.figure_before_sections, fs.figure_id) == (text, before, fid)
    assert fs.findings == (2,)
