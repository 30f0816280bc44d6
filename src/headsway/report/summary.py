"""The report's first screen: a cohort's key findings, at most :data:`MAX_FINDINGS`, each
one sentence from one table with its numbers and their uncertainty.

In this order: what differs between conditions (and from the reference cohort) for the
head, the controlled output; the same for the body segments, the model's inputs, named
as such; the population values' contrasts (the hierarchical estimator, with the twin's
word on which quantities it estimates reliably); the variant verdict; what the data
cannot tell (the recovery audit, the ANOVA of the fits against what was built in); for
a cohort that is not the reference, how many of its trials are atypical of the
reference.  Every :class:`~headsway.report.format.Sentence` carries the values it states, so
that a test holds the words against its table.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from html.parser import HTMLParser

from .format import ROLE_WORDS, Sentence, _effects, _f, _num, _p, _peq, _recovery_level, _true
from .sentences import trial_score_sentence
from .verdict import variant_verdict

__all__ = [
    "CONTRAST_WORDS",
    "MAX_FINDINGS",
    "FirstScreen",
    "first_screen",
    "key_findings",
    "limits_finding",
    "population_finding",
    "role_finding",
    "variant_finding",
]

#: The most findings the first screen shows per cohort.
MAX_FINDINGS = 6

#: The population contrasts the first screen states, and what each ratio compares
#: (:func:`headsway.statistics.contrasts.contrast_weights`).
CONTRAST_WORDS = {
    "vision": "EO against EC",
    "amplitude": "the larger tilt against the smaller",
    "vision:amplitude": "the amplitude effect in EO against that in EC",
}

_ROLE_LEAD = {
    "head": "Head (head in space and on the trunk, the controlled output)",
    "body": "Body segments (legs and trunk: the model's inputs, not its output)",
}


def role_finding(rows: Sequence[Mapping], role: str, alpha: float) -> Sentence | None:
    """What differs for one segment role, from the ``frf_tests`` rows of a cohort (its
    paired tests and PERMANOVA, and its tests against the reference cohort): per
    comparison, the smallest Holm p of its domains (PIR, band FRF); "differ" where it is
    at most ``alpha``.  None if the role has no rows."""
    rr = [r for r in rows if r.get("role", "") == role]
    if not rr:
        return None
    by: dict[str, list[Mapping]] = {}
    for r in rr:
        by.setdefault(r["comparison"], []).append(r)
    differ, not_shown, untested = [], [], []
    for comp, rs in by.items():
        tested = [r for r in rs if math.isfinite(_num(r.get("p_holm")))]
        name = "across the conditions (PERMANOVA)" if rs[0]["design"] == "permanova" else comp
        if not tested:
            untested.append((name, rs[0].get("status", "") or "no test"))
            continue
        # the comparison's domains, the smallest Holm p first: it differs if one does
        ps = sorted(((_num(r["p_holm"]), r["domain"]) for r in tested), key=lambda x: x[0])
        item = (name, ps)
        sig = any(_true(r.get("significant")) for r in tested)
        (differ if sig else not_shown).append(item)
    n = max(
        (int(_num(r["n_subjects"])) for r in rr if math.isfinite(_num(r.get("n_subjects")))),
        default=0,
    )
    dom = {"pir": "PIR", "frf": "band FRF"}

    def say(items):
        # "EO - EC at 1 deg (Holm p = 0.009 band FRF, 0.209 PIR)"
        out = []
        for c, ((p0, d0), *rest) in items:
            more = "".join(f", {_p(p)} {dom[d]}" for p, d in rest)
            out.append(f"{c} (Holm {_peq(p0)} {dom[d0]}{more})")
        return "; ".join(out)

    parts = []
    if differ:
        parts.append(f"differ: {say(differ)}")
    if not_shown:
        parts.append(f"no difference shown at α = {alpha:g}: {say(not_shown)}")
    if untested:
        why: dict[str, list[str]] = {}  # one reason, said once
        for c, w in untested:
            why.setdefault(w, []).append(c)
        parts.append("not tested: " + "; ".join(f"{', '.join(cs)} ({w})" for w, cs in why.items()))
    lead = _ROLE_LEAD.get(role, ROLE_WORDS.get(role, role).capitalize())
    text = (
        f"{lead}, model-free FRF tests"
        + (f" of up to {n} subjects" if n else "")
        + ": "
        + "; ".join(parts)
        + "."
    )
    return Sentence(
        f"key_{role}",
        text,
        {"role": role, "differ": differ, "not_shown": not_shown, "untested": untested},
    )


def population_finding(
    contrasts: Sequence[Mapping],
    coverage: Mapping[str, float],
    alpha: float,
    variant: str,
    target: float,
) -> Sentence | None:
    """The population values' main contrasts (:data:`CONTRAST_WORDS`) of the
    hierarchical estimator that are significant after Holm at ``alpha``, as ratios with
    their intervals, split by whether the twin's intervals held the truth in at least
    ``target`` of cells (``coverage``: quantity -> share).  None without rows."""
    rows = [
        r
        for r in contrasts
        if r.get("method") == "hierarchical" and r.get("contrast") in CONTRAST_WORDS
    ]
    if not rows:
        return None
    tested = [r for r in rows if math.isfinite(_num(r.get("p_holm")))]
    sig = [r for r in tested if _num(r["p_holm"]) <= alpha]
    good = [r for r in sig if coverage.get(r["parameter"], 0.0) >= target]
    bad = [r for r in sig if coverage.get(r["parameter"], 0.0) < target]

    def say(r):
        return (
            f"{r['parameter']}, {CONTRAST_WORDS[r['contrast']]}: ratio {_f(r['ratio'], 3)} "
            f"(95% interval {_f(r['ci_low'], 3)}-{_f(r['ci_high'], 3)}, Holm {_peq(r['p_holm'])})"
        )

    text = f"Population values (variant {variant}, every trial's likelihood pooled over subjects): "
    if good:
        text += "; ".join(say(r) for r in good)
    else:
        text += (
            f"no contrast of a quantity the twin estimates reliably is significant after "
            f"Holm at α = {alpha:g}"
        )
    if bad:
        text += (
            f". Significant but not to be read as the population's (on the twin its "
            f"intervals held the truth in fewer than {target:.0%} of cells): "
            + "; ".join(say(r) for r in bad)
        )
    text += f" ({len(tested)} contrasts tested)."
    key = ("parameter", "contrast", "ratio", "ci_low", "ci_high", "p_holm")
    return Sentence(
        "key_population",
        text,
        {
            "variant": variant,
            "reliable": [tuple(r[k] for k in key) for r in good],
            "unreliable": [tuple(r[k] for k in key) for r in bad],
            "n_tested": len(tested),
        },
    )


def variant_finding(audit: Sequence[Mapping], alpha: float) -> Sentence | None:
    """Each variant's verdict against the reference variant
    (:func:`headsway.report.verdict.variant_verdict`) in one sentence with its paired p."""
    by = {r["variant"]: r for r in audit}
    verdicts = [
        variant_verdict(r, by[r["reference"]], alpha)
        for r in audit
        if r["variant"] != r["reference"] and math.isfinite(_num(r.get("wilcoxon_p")))
    ]
    if not verdicts:
        return None
    ref = verdicts[0].values["reference"]

    def say(v: Mapping) -> str:
        p = f"paired Wilcoxon {_peq(v['p'])}"
        if v["verdict"] == "not_supported":
            prefer = [
                x
                for x, who in (
                    ("AIC", v["aicc_prefers"]),
                    ("the other amplitude", v["oos_prefers"]),
                )
                if who == ref
            ]
            which = (
                f"{' and '.join(prefer)} prefer{'s' if len(prefer) == 1 else ''} {ref}"
                if prefer
                else f"neither AIC nor the other amplitude prefers {ref}"
            )
            return (
                f"{v['variant']}, which nests {ref}: no evidence it describes the data better "
                f"(in sample {p}, as a nesting variant must; {which})"
            )
        return {
            "better": f"{v['variant']} fits better, also with its parameters paid for ({p})",
            "worse": f"{v['variant']} fits worse ({p})",
            "unclear": f"{v['variant']}: no clear difference ({p}, AIC prefers "
            f"{v['aicc_prefers']})",
            "no_difference": f"{v['variant']} fits equally well ({p})",
        }[v["verdict"]]

    text = (
        f"Model variants against {ref} (paired on the subjects' mean errors, with AIC and "
        "the prediction of the other amplitude): "
        + "; ".join(say(s.values) for s in verdicts)
        + "."
    )
    return Sentence(
        "key_variants",
        text,
        {
            "reference": ref,
            "verdicts": {
                s.values["variant"]: (s.values["verdict"], s.values["p"]) for s in verdicts
            },
        },
    )


def limits_finding(
    recovery: Sequence[Mapping],
    anova: Sequence[Mapping],
    truth_anova: Sequence[Mapping],
    alpha: float,
    variant: str,
) -> Sentence | None:
    """What the data cannot tell: the parameters one trial identifies at the cohort's
    own noise (the recovery audit) and, for a synthetic cohort, how many of the effects
    its generator built in the ANOVA of the fits finds.  None without a recovery audit."""
    own = _recovery_level(recovery, variant, 1.0)
    if not own:
        return None
    good = [r["parameter"] for r in own if _true(r["identifiable"])]
    noiseless = _recovery_level(recovery, variant, 0.0)
    clean = [r["parameter"] for r in noiseless if _true(r["identifiable"])]
    text = (
        f"What one trial cannot tell (variant {variant}): at this cohort's noise a single "
        f"fit identifies {', '.join(good) if good else 'no parameter'} ({len(good)} of "
        f"{len(own)}" + (f"; {len(clean)} without noise" if noiseless else "") + ")"
    )
    vals: dict = {"variant": variant, "identifiable": good, "n": len(own), "noiseless": clean}
    if truth_anova:
        built = _effects(truth_anova, alpha)
        found = _effects([r for r in anova if r["variant"] == variant], alpha)
        if built:
            text += (
                f"; the ANOVA of the per-trial fits finds {len(found & built)} of the "
                f"{len(built)} effects the generator built in"
            )
            if found - built:
                text += f" and {len(found - built)} it did not"
        else:
            text += (
                "; the generator built in no effect the ANOVA of its true parameters finds, "
                f"and the ANOVA of the fits finds {len(found) if found else 'none'}"
            )
        vals.update(n_built=len(built), n_found=len(found & built), n_spurious=len(found - built))
    return Sentence("key_limits", text + ".", vals)


def key_findings(
    *,
    frf_tests: Sequence[Mapping],
    contrasts: Sequence[Mapping],
    coverage: Mapping[str, float],
    coverage_target: float,
    audit: Sequence[Mapping],
    recovery: Sequence[Mapping],
    anova: Sequence[Mapping],
    truth_anova: Sequence[Mapping],
    trial_scores: Sequence[Mapping],
    cohort: str,
    variant: str,
    alpha: float,
) -> list[Sentence]:
    """A cohort's key findings for the first screen, in the module's order, at most
    :data:`MAX_FINDINGS`; ``frf_tests`` are the cohort's rows of ``frf_tests.tsv`` (its
    own tests and its tests against the reference cohort)."""
    out = [
        role_finding(frf_tests, "head", alpha),
        role_finding(frf_tests, "body", alpha),
        population_finding(contrasts, coverage, alpha, variant, coverage_target),
        variant_finding(audit, alpha),
        limits_finding(recovery, anova, truth_anova, alpha, variant),
    ]
    if trial_scores and trial_scores[0].get("reference") != cohort:
        out.append(trial_score_sentence(trial_scores, cohort, alpha))
    return [s for s in out if s is not None][:MAX_FINDINGS]


# ------------------------------------------------------------------ the page's first screen
@dataclass(frozen=True)
class FirstScreen:
    """Where a report's first figure sits in its HTML, in reading order.

    Attributes
    ----------
    text_before_figure
        Characters of visible text (whitespace runs as one) before the first ``<img>``.
    figure_before_sections
        Whether the first ``<img>`` comes before the first ``<section>`` after the
        summary.
    figure_id
        The ``id`` of the first ``<img>``'s ``<figure>``.
    findings
        The number of key findings of each cohort (``<ul class="key">`` items).
    """

    text_before_figure: int
    figure_before_sections: bool
    figure_id: str
    findings: tuple[int, ...]


def first_screen(html: str) -> FirstScreen:
    """The layout facts of a report's first screen (:class:`FirstScreen`), read from its
    HTML: what a reader meets before the first figure."""

    class P(HTMLParser):
        def __init__(self):
            super().__init__()
            self.text, self.hidden, self.seen_img = 0, 0, False
            self.sections, self.fig_id, self.before_sections = [], "", False
            self.findings: list[int] = []
            self.figure: str = ""
            self.in_key = False

        def handle_starttag(self, tag, attrs):
            a = dict(attrs)
            if tag in ("style", "script", "title", "head"):
                self.hidden += 1
            elif tag == "section":
                self.sections.append(a.get("id", ""))
            elif tag == "figure":
                self.figure = a.get("id", "")
            elif tag == "img" and not self.seen_img:
                self.seen_img = True
                self.fig_id = self.figure
                self.before_sections = all(s == "summary" for s in self.sections)
            elif tag == "ul":
                self.in_key = "key" in (a.get("class") or "").split()
                if self.in_key:
                    self.findings.append(0)
            elif tag == "li" and self.in_key:
                self.findings[-1] += 1

        def handle_endtag(self, tag):
            if tag in ("style", "script", "title", "head"):
                self.hidden -= 1
            elif tag == "ul":
                self.in_key = False

        def handle_data(self, data):
            if not self.hidden and not self.seen_img:
                self.text += len(" ".join(data.split()))

    p = P()
    p.feed(html)
    return FirstScreen(p.text, p.seen_img and p.before_sections, p.fig_id, tuple(p.findings))
