"""The report's sentences as data (``Sentence``: the words and the table they come from,
each tested against its numbers): what the data say, the variant verdict, the FRF tests
and trial scores in words, a population value the twin cannot vouch for, and the
methods."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ..experiment.design import Design
from ..model.parameters import REFERENCE_VARIANT
from .format import (
    ROLE_WORDS,
    Sentence,
    _effects,
    _f,
    _num,
    _peq,
    _pir_points,
    _recovery_level,
    _true,
)
from .verdict import variant_verdict

__all__ = [
    "design_sentence",
    "frf_test_sentence",
    "methods",
    "trial_score_sentence",
    "unreliable_population_sentence",
    "what_the_data_say",
]


def design_sentence(table2: Sequence[Mapping], anova: Sequence[Mapping]) -> Sentence | None:
    """The cohort's design and the tests that do not apply to it (the reference variant's
    ANOVA rows whose message says so), or None where every test applies."""
    ref = [r for r in anova if r["variant"] == REFERENCE_VARIANT] or list(anova)
    why: dict[str, list[str]] = {}
    for r in ref:
        if r["message"].startswith("does not apply"):
            tests = why.setdefault(r["message"].split(": ", 1)[1], [])
            if r["test"] not in tests:
                tests.append(r["test"])
    if not why:
        return None
    conds = list(dict.fromkeys((r["vision"], _num(r["amplitude_deg"])) for r in table2))
    parts = [f"{', '.join(tests)} ({reason})" for reason, tests in why.items()]
    text = (
        f"Design (from the sample sheet): {Design.of_conditions(conds).describe()}. "
        f"Tests that do not apply to it: {'; '.join(parts)}."
    )
    return Sentence("design", text, {"conditions": conds, "not_applying": why})


def frf_test_sentence(r: Mapping, alpha: float) -> Sentence:
    """One FRF test in words, from its ``frf_tests`` row: significant (Holm p at most
    ``alpha``) or not, where (the FRF domain's bands), or why no test was possible."""
    what = {
        "paired": "paired sign-flip test over subjects",
        "unpaired": "unpaired permutation test of subjects",
        "permanova": "PERMANOVA" + (" within subjects" if r.get("cohort") else " of subjects"),
    }[r["design"]]
    dom = "pseudo impulse responses" if r["domain"] == "pir" else "band FRFs"
    head = f"{r['comparison']}"
    if r.get("cohort") and r["design"] != "unpaired":
        head = f"{r['cohort']}: {head}"
    if r.get("role"):
        head += f", {ROLE_WORDS.get(r['role'], r['role'])}"
    vals = {
        k: r.get(k, "")
        for k in (
            "comparison",
            "cohort",
            "design",
            "role",
            "domain",
            "p",
            "p_holm",
            "significant",
            "significant_bands",
            "status",
        )
    }
    if r.get("status") or not math.isfinite(_num(r.get("p"))):
        return Sentence("frf_none", f"{head} ({dom}): no test, {r.get('status')}.", vals)
    p = f"{_peq(r['p'])}, Holm {_peq(r['p_holm'])}"
    n = r.get("n_subjects", "")
    if _true(r.get("significant")):
        where = ""
        if r["design"] != "permanova" and r.get("significant_bands"):
            where = (
                f"; jointly significant at {r['significant_bands']}"
                if r["domain"] == "frf"
                else f"; jointly significant at {_pir_points(r['significant_bands'])} "
                "time span(s) of the PIR"
            )
        return Sentence(
            "frf_significant",
            f"{head} ({dom}, {what}, {n} subjects): the FRFs differ ({p}){where}.",
            vals,
        )
    return Sentence(
        "frf_not_significant",
        f"{head} ({dom}, {what}, {n} subjects): no difference shown ({p}, not significant "
        f"at α = {alpha}).",
        vals,
    )


def trial_score_sentence(rows: Sequence[Mapping], cohort: str, alpha: float) -> Sentence:
    """How many of a cohort's trials are atypical of the reference cohort (typicality at
    most ``alpha``), for the head and the body segments apart, by which method, and how
    many could not be scored."""
    ref = rows[0]["reference"] if rows else ""
    own = cohort == ref
    vals: dict = {"reference": ref}
    parts = []
    n_min = math.ceil(1.0 / alpha - 1.0 - 1e-9)
    any_tail = False
    for role in dict.fromkeys(r.get("role", "") for r in rows):
        rr = [r for r in rows if r.get("role", "") == role]
        scored = [r for r in rr if math.isfinite(_num(r.get("typicality")))]
        out = [r for r in scored if not _true(r.get("typical"))]
        tail = [r for r in scored if r.get("method") == "log-t tail"]
        any_tail = any_tail or bool(tail)
        vals[role] = {"n_scored": len(scored), "n_outside": len(out),
                      "n_unscored": len(rr) - len(scored), "n_tail": len(tail)}  # fmt: skip
        who = ROLE_WORDS.get(role, role)
        if not scored:
            why = rr[0].get("status", "") if rr else "no trials"
            parts.append(f"by the {who}, no trial could be scored: {why}")
            continue
        unscored = len(rr) - len(scored)
        more = f" ({unscored} not scored, listed in trial_scores.tsv)" if unscored else ""
        parts.append(f"by the {who}, {len(out)} of {len(scored)} trials are atypical{more}")
    text = (
        f"Against the reference cohort {ref} (typicality p ≤ α = {alpha:g}"
        + (", each trial against the other subjects" if own else "")
        + "): "
        + "; ".join(parts)
        + (
            f". Where the reference has fewer than {n_min} subjects the distribution-free "
            "(conformal) p cannot reach α, and p comes from a log-t tail fitted to the "
            "reference's own leave-one-out statistics"
            if any_tail
            else ""
        )
        + "."
    )
    return Sentence("frf_scores", text, vals)


def what_the_data_say(
    anova: Sequence[Mapping],
    audit: Sequence[Mapping],
    recovery: Sequence[Mapping],
    check_share: float,
    *,
    alpha: float,
    n_se: float,
    reference_variant: str = REFERENCE_VARIANT,
    truth_anova: Sequence[Mapping] = (),
    left_out: Sequence[Mapping] = (),
    n_fits: Mapping[str, int] | None = None,
    intervals: Sequence[Mapping] = (),
) -> list[Sentence]:
    """Sentences on one cohort generated from its tables: the effects significant after
    Holm's correction at ``alpha`` (reference variant) -- for a synthetic cohort beside
    the effects its generator built in (``truth_anova``) --, the fits left out, the
    variant comparison, the nesting check, what the recovery audit says, and the Table 2
    check."""
    out: list[Sentence] = []
    if n_fits is not None and n_fits and not any(n_fits.values()):
        return [
            Sentence(
                "no_trials",
                "This cohort has no usable trial: every trial is excluded (each is listed "
                "with its reason), so no fit, test or interval of it can be computed.",
                {"fits": dict(n_fits)},
            )
        ]
    synthetic = bool(truth_anova)
    ref = reference_variant
    sel = [r for r in anova if r["variant"] == ref]
    if not sel and anova:
        ref = anova[0]["variant"]
        sel = [r for r in anova if r["variant"] == ref]
    sig = [r for r in sel if _num(r["p_holm"]) < alpha]
    tested = [r for r in sel if math.isfinite(_num(r["p"]))]
    if not tested:
        msgs = sorted({r["message"] for r in sel if r["message"]})
        out.append(
            Sentence(
                "no_test",
                f"With variant {ref}, no repeated-measures test was possible"
                + (f" ({'; '.join(msgs)})." if msgs else "."),
                {"variant": ref, "messages": msgs},
            )
        )
    elif not sig:
        out.append(
            Sentence(
                "no_effect",
                f"With variant {ref}, no effect of vision or amplitude on any parameter "
                f"survives Holm's correction at α = {alpha:g} ({len(tested)} tests).",
                {"variant": ref, "n_tests": len(tested), "alpha": alpha},
            )
        )
    else:
        parts = [
            f"{r['parameter']}: {r['test']} (F({_f(r['df_num'], 3)},{_f(r['df_den'], 3)}) = "
            f"{_f(r['F'], 3)}, Holm {_peq(r['p_holm'])})"
            for r in sig
        ]
        out.append(
            Sentence(
                "effects",
                f"With variant {ref}, significant after Holm's correction at α = {alpha:g}"
                + (" (found in the fits)" if synthetic else "")
                + ": "
                + "; ".join(parts)
                + ".",
                {
                    "variant": ref,
                    "alpha": alpha,
                    "effects": [(r["parameter"], r["test"], _num(r["p_holm"])) for r in sig],
                },
            )
        )
    if synthetic:
        built = _effects(truth_anova, alpha)
        found = _effects(sig, alpha)
        name = ", ".join
        out.append(
            Sentence(
                "built_in",
                "Built in by the generator (the same ANOVA on the cohort's true parameters): "
                + (name(f"{k}: {t}" for k, t in sorted(built)) or "no effect")
                + ". Of the effects found, "
                + (
                    f"{len(found & built)} are built in and {len(found - built)} are not"
                    if found
                    else "none"
                )
                + (
                    f"; missed: {name(f'{k}: {t}' for k, t in sorted(built - found))}"
                    if built - found
                    else ""
                )
                + ".",
                {
                    "built_in": sorted(built),
                    "found": sorted(found),
                    "spurious": sorted(found - built),
                    "missed": sorted(built - found),
                },
            )
        )
    if left_out or n_fits:
        counts: dict[str, int] = {}
        for r in left_out:
            counts[r["variant"]] = counts.get(r["variant"], 0) + 1
        total = n_fits or {}
        parts = [f"{v}: {counts.get(v, 0)} of {n}" for v, n in total.items()]
        out.append(
            Sentence(
                "left_out",
                "Fits left out of Table 2, the ANOVAs and the mixed models (not converged: "
                "their first-order conditions fail after a second, larger search; a fit "
                "on a bound is a constrained estimate and kept): "
                + ("; ".join(parts) if parts else "none")
                + ".",
                {"left_out": counts, "fits": dict(total)},
            )
        )
    sel_i = [r for r in intervals if r["variant"] == ref]
    if sel_i:
        good = [r["parameter"] for r in sel_i if _true(r["informative"])]
        n_int = max(int(_num(r["n_intervals"])) for r in sel_i)
        n_tr = max(int(_num(r["n_trials"])) for r in sel_i)
        out.append(
            Sentence(
                "intervals",
                f"95% intervals (variant {ref}, {n_int} of {n_tr} trials have them; error "
                "bands calibrated on the synthetic twin, scaled by each fit's error: they "
                "assume data whose errors behave as the twin's, not yet the trial's own "
                "likelihood): "
                + (
                    "informative, narrower than the parameter's spread across the cohort, for "
                    + ", ".join(good)
                    if good
                    else "no parameter's intervals are narrower than its spread across the "
                    "cohort: the differences between trials are within what one fit can tell"
                )
                + ".",
                {"variant": ref, "informative": good, "n_intervals": n_int},
            )
        )
    by = {r["variant"]: r for r in audit}
    for r in audit:
        if r["variant"] == r["reference"] or not math.isfinite(_num(r["wilcoxon_p"])):
            continue
        out.append(variant_verdict(r, by[r["reference"]], alpha))
    for r in audit:
        if r["nests"] and math.isfinite(_num(r["nesting_worse"])):
            w = _num(r["nesting_worse"])
            out.append(
                Sentence(
                    "nesting",
                    f"Nesting check: variant {r['variant']} fits worse than {r['nests']} in "
                    f"{100 * w:.1f}% of {r['nesting_n']} trials"
                    + (" (must be 0: investigate)." if w > 0 else ", as it must."),
                    {"variant": r["variant"], "nests": r["nests"], "share_worse": w},
                )
            )
    own = _recovery_level(recovery, ref, 1.0)
    if own:
        good = [r["parameter"] for r in own if _true(r["identifiable"])]
        bad = [r["parameter"] for r in own if not _true(r["identifiable"])]
        plainly = (
            " At this noise no parameter of the model can be told apart from estimation "
            "noise: the fitted values, and their spread across trials, say little about "
            "the subjects."
            if not good
            else ""
        )
        out.append(
            Sentence(
                "recovery_own",
                f"Recovery at the cohort's own noise (variant {ref}): identifiable "
                + (", ".join(good) if good else "none")
                + "; not identifiable "
                + (", ".join(bad) if bad else "none")
                + "."
                + plainly,
                {"variant": ref, "identifiable": good, "not_identifiable": bad},
            )
        )
        for f in sorted({_num(r["noise_factor"]) for r in recovery if r["variant"] == ref} - {1.0}):
            lv = _recovery_level(recovery, ref, f)
            good = [r["parameter"] for r in lv if _true(r["identifiable"])]
            lab = "noiseless" if f == 0 else f"at {f:g} x the noise"
            out.append(
                Sentence(
                    "recovery_level",
                    f"{lab.capitalize()}: {len(good)} of {len(lv)} parameters identifiable"
                    + (f" ({', '.join(good)})." if good else "."),
                    {"variant": ref, "noise_factor": f, "identifiable": good, "n": len(lv)},
                )
            )
    if math.isfinite(check_share):
        out.append(
            Sentence(
                "generator_recovery",
                f"Recovery of the generator's input (variant {ref}): {100 * check_share:.0f}% of "
                f"the fitted Table 2 cell means lie within {n_se:g} standard errors of the "
                "cohort's true cell means.",
                {"share": check_share, "n_se": n_se},
            )
        )
    return out


def methods(config: Mapping, settings) -> dict:
    """The numbers the methods text states, from the run's settings (``settings``: a
    :class:`headsway.adapters.config.Settings`, whose ``stimulus``, ``frf``, ``fit`` and
    ``ingest`` are read; ``config``: the run's configuration, for its cohorts)."""
    from ..twin.spec import CohortSpec
    from ..twin.spread import SPREAD_FLOOR_CV

    st, frf, fit, ingest = settings.stimulus, settings.frf, settings.fit, settings.ingest
    return {
        "n_states": st.n_states,
        "state_duration_s": st.state_duration_s,
        "period_s": st.period_s,
        "f0_hz": 1.0 / st.period_s,
        "n_cycles": st.n_cycles,
        "n_bands": len(st.band_groups),
        "n_harmonics": len(st.odd_harmonics()),
        "discard_cycles": frf.discard_cycles,
        "lowpass_hz": frf.lowpass_hz,
        "max_gap_s": ingest.max_gap_s,
        "fs_hz": ingest.fs_hz,
        "n_starts": fit.n_starts,
        "n_polish": fit.n_polish,
        "n_residuals": 2 * len(st.band_groups),
        "twin": CohortSpec(),  # the realistic twin's defaults
        "spread_floor_cv": SPREAD_FLOOR_CV,
        "synthetic": any(
            (c or {}).get("synthetic") is not None for c in (config.get("cohorts") or {}).values()
        ),
    }


def unreliable_population_sentence(
    coverage: Mapping[str, Mapping[str, float]],
    widths: Mapping[str, float] | None = None,
    uninformative: float = math.inf,
) -> str | None:
    """What the twin shows the hierarchical estimator cannot be trusted with: the
    quantities whose intervals held fewer than 90% of the twin's true condition values
    (``coverage``: :data:`headsway.statistics.population.TWIN_COVERAGE`), those held only by
    intervals wider than ``uninformative`` on their scale (``widths``:
    :data:`headsway.statistics.population.TWIN_WIDTH`), and those held."""
    from ..statistics.population import COVERAGE_TARGET

    h = coverage.get("hierarchical", {})
    w = widths or {}
    held = {q: x >= COVERAGE_TARGET for q, x in h.items()}
    bad = [f"{q} ({x:.0%})" for q, x in h.items() if not held[q]]
    wide = [f"{q} ({x:.0%})" for q, x in h.items() if held[q] and w.get(q, 0) > uninformative]
    good = [f"{q} ({x:.0%})" for q, x in h.items() if held[q] and w.get(q, 0) <= uninformative]
    if not bad and not wide:
        return None
    text = ""
    if bad:
        text += (
            "Not estimated reliably at the population level (on 20 cohorts of the synthetic "
            "twin the hierarchical intervals held the true condition value in fewer than 90% "
            f"of cells): {', '.join(bad)}; their values here are not the population's. "
        )
    if wide:
        text += (
            f"Held only by intervals too wide to inform (spanning more than a factor of "
            f"{math.exp(uninformative):.0f} on the twin): {', '.join(wide)}. "
        )
    return text + f"Held in at least 90%: {', '.join(good) if good else 'none'}."
