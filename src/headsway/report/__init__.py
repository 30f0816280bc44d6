"""The HTML report: one self-contained file a researcher reads.

Sections: a summary, provenance (package versions, the config and its hash, the code's
content hash, the date), methods (generated from the run's settings, with the Fig. 5
analogue), then per cohort: what the data say, the Fig. 6 analogue, Table 2 and the
ANOVA per variant with its parameter distributions, the variant audit, the recovery
audit and the Table 2 check (synthetic cohorts), the excluded trials, and every trial's
fit; then the between-cohort mixed models.

Three layers, each a function of the one before:

* loading -- :func:`load_cohort`: the cohort's TSV tables as rows (strings);
* decisions -- :func:`what_the_data_say` and the ``*_table`` functions: which effects
  are significant at the configured alpha, what each sentence says (as
  :class:`Sentence` data, tested as such), which cells are marked; numbers are
  formatted here, as plain text;
* presentation -- the Jinja2 templates beside this module (``templates/``, autoescaped,
  with the style sheet), which only lay the data out.

Everything shown is read from the workflow's TSV tables and PNG figures, so each number
in the report is traceable to a file; figures are embedded (base64), so the file opens in
a browser without a server.
"""

from __future__ import annotations

import base64
import datetime as _dt
import hashlib
import math
import platform
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..formats.files import atomic_write
from ..formats.provenance import package_hash
from ..formats.rows import read_comments, read_rows
from ..model.parameters import CONDITIONS, REFERENCE_VARIANT, UNITS
from ..statistics.tables import TESTS

__all__ = [
    "Sentence",
    "Table",
    "load_cohort",
    "methods",
    "what_the_data_say",
    "write_report",
]

TEMPLATES = Path(__file__).with_name("templates")


# ------------------------------------------------------------------ formatting
def _num(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def _f(x, digits: int = 4) -> str:
    v = _num(x)
    return f"{v:.{digits}g}" if math.isfinite(v) else "–"


def _p(x) -> str:
    v = _num(x)
    if not math.isfinite(v):
        return "–"
    return "< 0.001" if v < 0.001 else f"{v:.3f}"


def _peq(x) -> str:
    """``p = 0.012`` or ``p < 0.001``."""
    v = _num(x)
    if not math.isfinite(v):
        return "p = –"
    return "p < 0.001" if v < 0.001 else f"p = {v:.3f}"


def _true(x) -> bool:
    return str(x).lower() == "true"


def _cond(vision: str, amplitude) -> str:
    return f"{vision} {_num(amplitude):g}°"


# ------------------------------------------------------------------ data
@dataclass(frozen=True)
class Sentence:
    """One statement of "what the data say": its kind, its text (plain), and the values
    it rests on (from the tables), so that a test can hold the words against them."""

    kind: str
    text: str
    values: Mapping = field(default_factory=dict)


@dataclass(frozen=True)
class Table:
    """A table for the template: header cells and rows of cells.  A cell is a string, or
    a ``{"text": ..., "cls": ...}`` mapping, or a list of those (spans in one cell)."""

    head: Sequence[str]
    rows: Sequence[Sequence]
    cls: str = ""


def load_cohort(
    fits: Mapping[str, str], statistics: Mapping[str, str], excluded_rows: Sequence[Mapping]
) -> dict:
    """A cohort's tables: ``fits`` (variant -> rows), ``stats`` (table -> rows) and its
    ``excluded`` rows."""
    return {
        "fits": {v: read_rows(p) for v, p in fits.items()},
        "stats": {k: read_rows(p) for k, p in statistics.items()},
        "excluded": list(excluded_rows),
    }


# ------------------------------------------------------------------ decisions: tables
def _share(x) -> str:
    """A share as a percentage ('' for none)."""
    v = _num(x)
    return f"{100 * v:.0f}%" if math.isfinite(v) else ""


def table2_table(rows: Sequence[Mapping], variant: str) -> tuple[Table, list[str]]:
    """Table 2 of a variant and its notes."""
    sel = [r for r in rows if r["variant"] == variant]
    params = list(dict.fromkeys(r["parameter"] for r in sel))
    cell = {(r["parameter"], r["vision"], _num(r["amplitude_deg"])): r for r in sel}
    head = (
        ["parameter"]
        + [f"{_cond(v, a)} mean" for v, a in CONDITIONS]
        + [f"{_cond(v, a)} std" for v, a in CONDITIONS]
        + [f"{_cond(v, a)} CV" for v, a in CONDITIONS]
        + [f"{_cond(v, a)} on a bound" for v, a in CONDITIONS]
    )
    body = []
    upper = []
    for k in params:
        cs = [cell.get((k, v, a), {}) for v, a in CONDITIONS]
        name = f"{k} [{UNITS.get(k, '')}]"
        if cs[0].get("identifiable", "yes") != "yes":
            name = {"text": f"{name} †", "cls": "ni"}
        body.append(
            [name]
            + [_f(c.get("mean")) for c in cs]
            + [_f(c.get("std")) for c in cs]
            + [_f(c.get("cv"), 2) for c in cs]
            + [_share(c.get("at_bound_share")) for c in cs]
        )
        n_up = sum(int(n) for n in (_num(c.get("at_upper")) for c in cs) if math.isfinite(n))
        if n_up:
            upper.append(f"{k}: {n_up}")
    ns = (
        [str(cell.get((params[0], v, a), {}).get("n", "0")) for v, a in CONDITIONS]
        if params
        else []
    )
    body.append(["n trials", *ns, *([""] * 12)])
    notes = []
    if upper:
        notes.append(
            "Fits on an upper bound (the search's limit, not physics; see the bounds in the "
            "methods): " + ", ".join(upper) + "."
        )
    if any(c.get("identifiable", "yes") != "yes" for c in cell.values()):
        notes.append(
            "† not identifiable in this variant (no tilt term: the model depends on K_P, K_D "
            "and K_G only through K_P(1+K_G) and K_D(1+K_G)); their means, spreads and CVs "
            "are artefacts of the optimiser, not properties of the subjects."
        )
    empty = sorted({(r["vision"], r["amplitude_deg"]) for r in sel if r["n"] == "0"})
    if empty:
        notes.append(
            "No fitted trials in "
            + ", ".join(_cond(v, a) for v, a in empty)
            + " (all excluded or none recorded)."
        )
    return Table(head, body, "t2"), notes


def anova_table(rows: Sequence[Mapping], variant: str, alpha: float) -> Table:
    """The ANOVA of a variant; a result significant after Holm at ``alpha`` is marked."""
    sel = [r for r in rows if r["variant"] == variant]
    params = list(dict.fromkeys(r["parameter"] for r in sel))
    by = {(r["parameter"], r["test"]): r for r in sel}

    def cell(r):
        if r is None:
            return "–"
        if not math.isfinite(_num(r.get("F"))):
            return {"text": r.get("message", ""), "cls": "msg"}
        text = (
            f"F({_f(r['df_num'], 3)},{_f(r['df_den'], 3)}) = {_f(r['F'], 3)}, {_peq(r['p'])}, "
            f"Holm {_p(r['p_holm'])}, ηp² = {_f(r['partial_eta2'], 2)}"
        )
        return {"text": text, "cls": "sig" if _num(r["p_holm"]) < alpha else ""}

    body = []
    for k in params:
        first = by.get((k, "vision"), {})
        note = first.get("message", "")
        if first.get("dropped"):
            note = (
                (note + "; " if note else "") + "dropped (a condition missing): " + first["dropped"]
            )
        body.append(
            [k, first.get("n_subjects", "")] + [cell(by.get((k, t))) for t in TESTS] + [note]
        )
    return Table(["parameter", "subjects", *TESTS, "note"], body, "anova")


def audit_table(rows: Sequence[Mapping]) -> Table:
    body = []
    for r in rows:
        if r["message"] == "reference":
            wil = "reference"
        elif math.isfinite(_num(r["wilcoxon_p"])):
            wil = (
                f"median {_num(r['median_difference']):+.3g}, lower in {r['n_lower']} of "
                f"{r['wilcoxon_n']}, {_peq(r['wilcoxon_p'])}"
            )
        else:
            wil = r["message"]
        nest = ""
        if r["nests"]:
            nest = (
                f"{100 * _num(r['nesting_worse']):.1f}% of {r['nesting_n']} trials worse than "
                f"{r['nests']}"
            )
        body.append(
            [
                r["variant"],
                r["n"],
                _f(r["mean_error"]),
                _f(r["median_error"]),
                _f(r["mean_aic"]),
                _f(r["mean_aicc"]),
                _f(r.get("cross_amplitude_error")),
                wil,
                f"{r['n_converged']}/{r['n']}",
                nest,
            ]
        )
    ref = rows[0]["reference"] if rows else ""
    head = [
        "variant",
        "trials",
        "mean error",
        "median error",
        "mean AIC",
        "mean AICc",
        "mean error predicting the other amplitude",
        f"paired error difference to {ref} (Wilcoxon)",
        "converged",
        "nesting check",
    ]
    return Table(head, body, "audit")


def _level_label(f: float, mm: float) -> str:
    return "noiseless" if f == 0 else f"x{f:g} ({mm:g} mm)" + (", own" if f == 1 else "")


def recovery_table(rows: Sequence[Mapping], variant: str) -> Table | None:
    sel = [r for r in rows if r["variant"] == variant]
    if not sel:
        return None
    levels = sorted({(_num(r["noise_factor"]), _num(r["marker_noise_mm"])) for r in sel})
    subsets = list(dict.fromkeys(r["subset"] for r in sel))
    params = list(dict.fromkeys(r["parameter"] for r in sel))
    by = {(r["parameter"], r["subset"], _num(r["noise_factor"])): r for r in sel}
    head = ["parameter", "subset"] + [
        f"{_level_label(f, mm)}: bias / RMSE / median rel. error / r" for f, mm in levels
    ]
    body = []
    for k in params:
        for sub in subsets:
            cells: list = [k, sub]
            for f, _ in levels:
                r = by.get((k, sub, f))
                if r is None:
                    cells.append("–")
                    continue
                ok = _true(r["identifiable"])
                txt = (
                    f"{_f(r['bias'], 3)} / {_f(r['rmse'], 3)} / "
                    f"{100 * _num(r['median_rel_error']):.0f}% / {_f(r['correlation'], 2)}"
                    if math.isfinite(_num(r["rmse"]))
                    else r["message"]
                )
                cov = _num(r.get("coverage"))
                if math.isfinite(cov):
                    txt += f" / CI coverage {100 * cov:.0f}%"
                cells.append(
                    [
                        {"text": "✓" if ok else "✗", "cls": "ok" if ok else "bad"},
                        {"text": " " + txt},
                    ]
                )
            body.append(cells)
    return Table(head, body, "rec")


def check_summary(rows: Sequence[Mapping], n_se: float) -> tuple[str, Table | None, float]:
    """A synthetic cohort's Table 2 check: the fitted cell means against the cohort's own
    true cell means (the recovery of the generator's input), with the paper's means
    beside them for what they are (the generator drew from them).  Returns the text, the
    table and the share of cells within ``n_se`` standard errors of the truth (NaN:
    none)."""
    if not rows:
        return "", None, math.nan
    ok = [r for r in rows if math.isfinite(_num(r.get("z_true")))]
    share = sum(_true(r["within_true"]) for r in ok) / len(ok) if ok else math.nan
    outside = [r for r in ok if not _true(r["within_true"])]
    ident = [r for r in rows if _true(r["identifiable"])]
    body = [
        [
            _cond(r["vision"], r["amplitude_deg"]),
            r["parameter"],
            r["n"],
            _f(r["mean"]),
            _f(r["se"], 3),
            _f(r.get("true_mean")),
            _f(r.get("z_true"), 3),
            "yes" if _true(r.get("within_true")) else {"text": "no", "cls": "sig"},
            _f(r["paper_mean"]),
            "yes" if _true(r["identifiable"]) else "no",
        ]
        for r in rows
    ]
    if ok:
        txt = (
            f"{sum(_true(r['within_true']) for r in ok)} of {len(ok)} fitted cell means "
            f"({100 * share:.0f}%) lie within {n_se:g} standard errors (std / √n) of the "
            "cohort's own true cell means"
        )
        if outside:
            txt += "; outside: " + ", ".join(
                f"{r['parameter']} at {_cond(r['vision'], r['amplitude_deg'])} "
                f"(z = {_f(r['z_true'], 3)})"
                for r in outside
            )
        txt += (
            f". {len(ident)} of {len(rows)} cells are of parameters the recovery audit calls "
            "identifiable at that amplitude. The paper's Table 2 means are shown beside: the "
            "generator drew the cohort from them, so agreeing with them reproduces nothing of "
            "the paper."
        )
    else:
        txt = "No cell has a true mean to compare with."
    head = [
        "condition",
        "parameter",
        "n",
        "fitted mean",
        "SE",
        "true mean",
        "z",
        f"within {n_se:g} SE",
        "paper (generator input)",
        "identifiable",
    ]
    return txt, Table(head, body), share


def between_table(rows: Sequence[Mapping], alpha: float) -> Table:
    body = []
    for r in rows:
        ok = math.isfinite(_num(r["estimate"]))
        holm = _p(r["p_holm"])
        body.append(
            [
                r["variant"],
                r["parameter"],
                f"{r['cohort']} − {r['reference']}",
                _f(r["estimate"]) if ok else "–",
                _f(r["se"], 3) if ok else "–",
                _p(r["p"]),
                {"text": holm, "cls": "sig"} if _num(r["p_holm"]) < alpha else holm,
                r["n_subjects"],
                r["message"],
            ]
        )
    head = ["variant", "parameter", "contrast", "estimate", "SE", "p", "Holm p", "subjects", "note"]
    return Table(head, body, "between")


def _interval(r: Mapping, digits: int = 3, key: str = "estimate") -> str:
    return f"{_f(r[key], digits)} [{_f(r['ci_low'], digits)}, {_f(r['ci_high'], digits)}]"


def population_table(rows: Sequence[Mapping], coverage: Mapping | None = None) -> Table:
    """A cohort's population values of one variant: each quantity and condition, the
    hierarchical estimate beside the two-stage reference, with their intervals; with
    ``coverage`` (method -> quantity -> share, :data:`headsway.statistics.population.TWIN_COVERAGE`)
    the share of the twin's true values the intervals held, below
    :data:`headsway.statistics.population.COVERAGE_TARGET` marked."""
    from ..statistics.population import COVERAGE_TARGET

    by = {(r["parameter"], r["vision"], r["amplitude_deg"], r["method"]): r for r in rows}

    def cov(method: str, q: str):
        x = (coverage or {}).get(method, {}).get(q)
        if x is None:
            return "-"
        return {"text": f"{x:.0%}", "cls": "bad"} if x < COVERAGE_TARGET else f"{x:.0%}"

    keys = list(dict.fromkeys((r["parameter"], r["vision"], r["amplitude_deg"]) for r in rows))
    out = []
    for q, vis, amp in keys:
        h, t = by.get((q, vis, amp, "hierarchical")), by.get((q, vis, amp, "two-stage"))
        out.append(
            [
                f"{q} ({UNITS.get(q, '')})",
                _cond(vis, amp),
                _interval(h) if h else "",
                _interval(t) if t else "",
                h["n_subjects"] if h else t["n_subjects"],
                [cov("hierarchical", q), " / ", cov("two-stage", q)],
            ]
        )
    head = ["quantity", "condition", "hierarchical [95% CI]", "two-stage [95% CI]", "subjects"]
    return Table([*head, "coverage on the twin (hierarchical / two-stage)"], out)


def population_contrasts_table(rows: Sequence[Mapping], alpha: float) -> Table:
    """A cohort's contrasts of one variant (ratios of condition values), hierarchical
    beside two-stage; bold where significant after Holm at ``alpha``."""
    by = {(r["parameter"], r["contrast"], r["method"]): r for r in rows}
    keys = list(dict.fromkeys((r["parameter"], r["contrast"]) for r in rows))

    def cell(r):
        if r is None:
            return ""
        if not math.isfinite(_num(r["ratio"])):
            return "not defined (a condition value at 0)"
        text = f"{_interval(r, 3, 'ratio')}, Holm p {_p(r['p_holm'])}"
        return {"text": text, "cls": "sig"} if _num(r["p_holm"]) < alpha else text

    return Table(
        ["quantity", "contrast", "hierarchical ratio [95% CI]", "two-stage ratio [95% CI]"],
        [
            [q, c, cell(by.get((q, c, "hierarchical"))), cell(by.get((q, c, "two-stage")))]
            for q, c in keys
        ],
    )


def population_between_table(rows: Sequence[Mapping], alpha: float) -> Table:
    """Each cohort's population values against the reference cohort's, per variant."""
    out = []
    for r in rows:
        if not math.isfinite(_num(r["ratio"])):
            cell = "not defined (a condition value at 0)"
        else:
            cell = f"{_interval(r, 3, 'ratio')}, Holm p {_p(r['p_holm'])}"
            cell = {"text": cell, "cls": "sig"} if _num(r["p_holm"]) < alpha else cell
        out.append([r["variant"], r["cohort"], r["parameter"], r["method"], cell])
    return Table(
        ["variant", "cohort", "quantity", "method", "ratio to the reference [95% CI]"], out
    )


def _pir_points(bands: str) -> int:
    """How many PIR time points a ``significant_bands`` text of the PIR domain names
    (spans ``a-b`` per segment)."""
    return sum(part.count("-") for part in bands.split(";")) if bands else 0


#: How the report names a segment role (:data:`headsway.statistics.frftrials.ROLES`).
ROLE_WORDS = {
    "head": "head (head in space and on the trunk, the controlled output)",
    "body": "body segments (legs and trunk, the model's inputs)",
    "other": "other segments",
}


def _by_role(rows) -> list[Mapping]:
    """Rows in the order of :data:`ROLE_WORDS` (the head first), stable within a role."""
    order = {role: k for k, role in enumerate(ROLE_WORDS)}
    return sorted(rows, key=lambda r: order.get(r.get("role", ""), len(order)))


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


def frf_tests_table(rows: Sequence[Mapping], alpha: float) -> Table:
    body = []
    for r in rows:
        holm = _p(r.get("p_holm"))
        sig = _true(r.get("significant"))
        bands = r.get("significant_bands", "")
        if r["domain"] == "pir" and bands:
            bands = f"{_pir_points(bands)} time span(s)"
        body.append(
            [
                r["comparison"],
                r.get("role", ""),
                r["design"],
                r["domain"],
                r.get("n_subjects", ""),
                _f(r.get("statistic"), 4),
                _p(r.get("p")),
                {"text": holm, "cls": "sig"} if sig else holm,
                bands if sig else "",
                r.get("status", ""),
            ]
        )
    head = [
        "comparison",
        "role",
        "design",
        "domain",
        "subjects",
        "statistic",
        "p",
        "Holm p",
        "significant at",
        "note",
    ]
    return Table(head, body, "frftests")


def frf_band_notes(rows: Sequence[Mapping]) -> list[str]:
    """The distinct reasons a band is missing (``status`` of ``frf_bands``)."""
    return list(dict.fromkeys(r["status"] for r in rows if r.get("status")))


# ------------------------------------------------------------------ decisions: text
def variant_verdict(r: Mapping, base: Mapping, alpha: float) -> Sentence:
    """The comparison of a variant with the reference in words that agree with the
    numbers: "better" only when the paired test on the subjects' means is significant
    *and* AIC of the weighted likelihood (which pays for parameters; AICc where there is
    none) *and* the out-of-sample error prefer it (the prediction of the same subject's
    trial at the other amplitude, which the fit never saw: the paper's own test of the
    dead zone; the subjects' median paired difference); a variant that nests the
    reference cannot fit worse in sample, so its in-sample improvement alone is never
    worded as a finding.  The likelihood-ratio test of a nesting variant's
    extra parameter (``lrt_p``) is reported but does not decide: against its
    chi-bar-square reference it rejected in 13 of the 20 null cohorts of
    ``benchmarks/bench_false_positives.py --lrt`` (a dead-zone threshold is not a regular
    parameter, and the mixture's reference is too small for it), where the verdict said
    "better" in none."""
    v, ref = r["variant"], r["reference"]
    d = _num(r["median_difference"])
    # trials of a subject are not independent: the paired test on the subjects' means
    p_subj = _num(r.get("subject_wilcoxon_p"))
    p = p_subj if math.isfinite(p_subj) else _num(r["wilcoxon_p"])
    lrt = _num(r.get("lrt_p"))
    sig = p < alpha
    # AIC of the weighted likelihood (the band variances are the record's own, known: no
    # small-sample correction for an estimated variance); AICc where there is no AIC
    crit = "AIC" if math.isfinite(_num(r.get("mean_aic"))) else "AICc"
    key = "mean_aic" if crit == "AIC" else "mean_aicc"
    a_v, a_ref = _num(r[key]), _num(base[key])
    aicc_prefers = v if a_v < a_ref else ref
    od = _num(r.get("cross_median_difference"))
    oos_prefers = (v if od < 0 else ref) if math.isfinite(od) else None
    prefer = aicc_prefers if oos_prefers in (None, aicc_prefers) else None
    also = (
        f" and the prediction of the other amplitude prefers {oos_prefers}" if oos_prefers else ""
    )
    nests = r.get("nests") == ref
    n_lower, n_pairs = int(_num(r["n_lower"])), int(_num(r["wilcoxon_n"]))
    on = f"on the {r.get('subject_n')} subjects' means" if math.isfinite(p_subj) else "on trials"
    numbers = (
        f"mean error {_f(r['mean_error'], 3)} against {_f(base['mean_error'], 3)}, lower in "
        f"{n_lower} of {n_pairs} trials, median paired difference {d:+.3g}, Wilcoxon {on} "
        f"{_peq(p)}; mean {crit} {_f(a_v, 4)} against {_f(a_ref, 4)}"
    )
    if math.isfinite(lrt):
        numbers += (
            f"; likelihood-ratio test of its extra parameter against the chi-bar-square "
            f"reference {_peq(lrt)} (not used for the verdict: that reference is too small "
            f"for a dead-zone threshold, it rejected in null cohorts)"
        )
    if oos_prefers is not None:
        numbers += (
            f"; predicting the same subject's trial at the other amplitude, mean error "
            f"{_f(r.get('cross_amplitude_error'), 3)} against "
            f"{_f(base.get('cross_amplitude_error'), 3)}, lower in {r.get('cross_n_lower')} "
            f"of {r.get('cross_n')} subjects, median difference {od:+.3g}, Wilcoxon on the "
            f"subjects' means {_peq(r.get('cross_wilcoxon_p'))}"
        )
    if sig and d < 0 and prefer == v:
        verdict = "better"
        text = (
            f"Variant {v} fits better than {ref}, also when its parameters are paid for "
            f"({numbers})."
        )
    elif nests:
        verdict = "not_supported"
        text = (
            f"Variant {v} nests {ref}, so its in-sample error cannot be larger; that alone "
            f"is no finding. {crit} prefers {aicc_prefers}"
            + also
            + ": "
            + (
                f"no evidence that {v} describes the data better ({numbers})."
                if ref in (aicc_prefers, oos_prefers)
                else f"the improvement is not significant ({numbers})."
            )
        )
    elif sig and d > 0 and prefer == ref:
        verdict = "worse"
        text = f"Variant {v} fits worse than {ref} ({numbers})."
    elif sig:
        verdict = "unclear"
        text = (
            f"Variant {v} has a {'lower' if d < 0 else 'higher'} error than {ref} in sample, "
            f"but {crit} prefers {aicc_prefers}" + also + f": no clear difference ({numbers})."
        )
    else:
        verdict = "no_difference"
        text = f"Variant {v} and {ref} fit the data equally well within the test ({numbers})."
    return Sentence(
        "variant_comparison",
        text,
        {
            "variant": v,
            "reference": ref,
            "verdict": verdict,
            "median_difference": d,
            "p": p,
            "lrt_p": lrt,
            "significant": sig,
            "aicc_prefers": aicc_prefers,
            "oos_prefers": oos_prefers,
            "n_lower": n_lower,
        },
    )


def _effects(anova: Sequence[Mapping], alpha: float) -> set[tuple[str, str]]:
    """``(parameter, test)`` of the ANOVA rows significant after Holm (below ``alpha``)."""
    return {(r["parameter"], r["test"]) for r in anova if _num(r["p_holm"]) < alpha}


def _recovery_level(recovery: Sequence[Mapping], variant: str, factor: float) -> list[Mapping]:
    """The recovery audit's rows of ``variant`` over all trials at noise ``factor``."""
    return [
        r
        for r in recovery
        if r["variant"] == variant and _num(r["noise_factor"]) == factor and r["subset"] == "all"
    ]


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
    from ..twin.cohort import SPREAD_FLOOR_CV, CohortSpec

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


# ------------------------------------------------------------------ presentation
#: A table of more rows than this comes folded (a ``<details>`` with its row count).
LONG_TABLE_ROWS = 30


def _img(path: str | Path) -> str:
    return "data:image/png;base64," + base64.b64encode(Path(path).read_bytes()).decode("ascii")


def _environment():
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES)),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.filters["img"] = _img
    env.globals["long_table_rows"] = LONG_TABLE_ROWS
    return env


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    import numpy as np

    from .. import __version__

    out = {"headsway": __version__, "python": platform.python_version(), "numpy": np.__version__}
    for mod in ("scipy", "statsmodels", "numba", "pandas", "matplotlib", "jinja2"):
        try:
            out[mod] = version(mod)
        except PackageNotFoundError:
            out[mod] = "not installed"
    return out


def _generator_settings(spec) -> list[tuple[str, str]]:
    """A synthetic cohort's generator settings, every one, as (name, value) text."""
    from dataclasses import fields

    return [(f.name, str(getattr(spec, f.name))) for f in fields(spec)]


def _cohort_section(
    name: str,
    data: Mapping,
    figures: Mapping[str, str],
    trial_dir: str | None,
    config: Mapping,
    alpha: float,
    n_se: float,
    frf_tests: Sequence[Mapping] = (),
    population: Mapping[str, Mapping[str, str]] | None = None,
    recovery_settings=None,
) -> dict:
    from ..twin.cohort import CohortSpec

    st = data["stats"]
    rows_by_v = data["fits"]
    n_fit = len(next(iter(rows_by_v.values()), []))
    subjects = {r["subject"] for rs in rows_by_v.values() for r in rs}
    check_txt, check_tab, share = check_summary(st.get("table2_check", []), n_se)
    say = what_the_data_say(
        st.get("anova", []),
        st.get("audit", []),
        st.get("recovery", []),
        share,
        alpha=alpha,
        n_se=n_se,
        truth_anova=st.get("truth_anova", []),
        left_out=st.get("left_out", []),
        n_fits={v: len(rows) for v, rows in rows_by_v.items()},
        intervals=st.get("intervals", []),
    )
    variants = []
    specs = config.get("variants", {})
    for v, rows in rows_by_v.items():
        t2, notes = table2_table(st.get("table2", []), v)
        variants.append(
            {
                "name": v,
                "description": (specs.get(v) or {}).get("description", ""),
                "has_fits": bool(rows),
                "table2": t2,
                "table2_notes": notes,
                "anova": anova_table(st.get("anova", []), v, alpha),
                "anova_log": anova_table(st.get("anova_log", []), v, alpha),
                "figure": figures.get(f"parameters_{v}"),
                **_population_block((population or {}).get(v), alpha, v),
                "population_figures": [
                    figures[k] for k in ("population", "population_contrasts") if k in figures
                ]
                if v == REFERENCE_VARIANT
                else [],
            }
        )
    recovery = []
    syn = (config.get("cohorts", {}).get(name) or {}).get("synthetic")
    spec = CohortSpec.from_mapping(syn) if syn is not None else None
    made_by = spec.head_variant if spec is not None else None
    for v in dict.fromkeys(r["variant"] for r in st.get("recovery", [])):
        recovery.append(
            {
                "name": v,
                "other_model": v != made_by,
                "made_by": made_by,
                "table": recovery_table(st["recovery"], v),
                "figure": figures.get(f"recovery_{v}"),
            }
        )
    key = _key_findings(name, st, frf_tests, (population or {}).get(REFERENCE_VARIANT), alpha)
    pngs = sorted(Path(trial_dir).glob("*.png")) if trial_dir and Path(trial_dir).is_dir() else []
    ex = data["excluded"]
    left = st.get("left_out", [])
    return {
        "name": name,
        "synthetic": _generator_settings(spec) if spec is not None else None,
        "truth_anova": anova_table(st.get("truth_anova", []), "truth", alpha)
        if st.get("truth_anova")
        else None,
        "left_out": Table(
            ["variant", "subject", "vision", "amplitude", "trial", "error", "reason"],
            [
                [
                    r["variant"],
                    r["subject"],
                    r["vision"],
                    r["amplitude_deg"],
                    r["trial"],
                    _f(r["error"], 3),
                    r["reason"],
                ]
                for r in left
            ],
        )
        if left
        else None,
        "n_fit": n_fit,
        "n_subjects": len(subjects),
        "n_excluded": len(ex),
        "say": say,
        "key": key,
        "fig6": figures.get("fig6_head_frf"),
        "variants": variants,
        "audit": audit_table(st.get("audit", [])),
        "paired_errors": figures.get("paired_errors"),
        "recovery": recovery,
        "recovery_rule": recovery_settings,
        "check_text": check_txt,
        "check_table": check_tab,
        "excluded": Table(
            ["subject", "vision", "amplitude", "trial", "stage", "reason"],
            [
                [r[k] for k in ("subject", "vision", "amplitude_deg", "trial", "stage", "reason")]
                for r in ex
            ],
        )
        if ex
        else None,
        "trial_pngs": [str(p) for p in pngs],
        **_frf_section(name, st, frf_tests, figures, alpha),
    }


def _key_findings(
    name: str,
    st: Mapping,
    frf_tests: Sequence[Mapping],
    population: Mapping[str, str] | None,
    alpha: float,
) -> list[Sentence]:
    """The cohort's first-screen findings (:func:`headsway.report.summary.key_findings`)."""
    from ..statistics.population import COVERAGE_TARGET, TWIN_COVERAGE
    from .summary import key_findings

    return key_findings(
        frf_tests=_by_role(r for r in frf_tests if r.get("cohort") == name),
        contrasts=read_rows(population["contrasts"]) if population else [],
        coverage=TWIN_COVERAGE["hierarchical"],
        coverage_target=COVERAGE_TARGET,
        audit=st.get("audit", []),
        recovery=st.get("recovery", []),
        anova=st.get("anova", []),
        truth_anova=st.get("truth_anova", []),
        trial_scores=st.get("trial_scores", []),
        cohort=name,
        variant=REFERENCE_VARIANT,
        alpha=alpha,
    )


def _population_block(paths: Mapping[str, str] | None, alpha: float, variant: str) -> dict:
    """A variant's population values and contrasts for the template (none without)."""
    if not paths:
        return {"population": None}
    from ..statistics.population import TWIN_COVERAGE, TWIN_WIDTH, UNINFORMATIVE_WIDTH

    values, contrasts = read_rows(paths["values"]), read_rows(paths["contrasts"])
    return {
        # measured on the twin for the paper's variant only
        "population": population_table(
            values, TWIN_COVERAGE if variant == REFERENCE_VARIANT else None
        ),
        "population_contrasts": population_contrasts_table(contrasts, alpha),
        "population_notes": read_comments(paths["contrasts"]),
        "population_unreliable": unreliable_population_sentence(
            TWIN_COVERAGE, TWIN_WIDTH, UNINFORMATIVE_WIDTH
        )
        if variant == REFERENCE_VARIANT
        else None,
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


def _frf_section(
    name: str, st: Mapping, frf_tests: Sequence[Mapping], figures: Mapping, alpha: float
) -> dict:
    """The model-free FRF statistics of a cohort: its tests in words and as a table,
    its trials' typicality, the reasons for missing bands, the difference figure."""
    own = _by_role(r for r in frf_tests if r.get("cohort") == name and r["design"] != "unpaired")
    scores = st.get("trial_scores", [])
    return {
        "frf_say": [frf_test_sentence(r, alpha) for r in own]
        + ([trial_score_sentence(scores, name, alpha)] if scores else []),
        "frf_tests": frf_tests_table(own, alpha) if own else None,
        "frf_notes": frf_band_notes(st.get("frf_bands", [])),
        "frf_differences": figures.get("frf_differences"),
    }


def data_rows(data: Mapping[str, Mapping]) -> list[tuple[str, str]]:
    """Provenance rows naming each cohort's data: the generator, or the sample sheet and
    the content hashes of the sheet and of its trial files."""
    out = []
    for c, d in data.items():
        if d.get("synthetic"):
            out.append((f"data of {c}", "synthetic: made by the digital twin (its settings "
                        "are in the configuration below)"))  # fmt: skip
        else:
            out.append(
                (
                    f"data of {c}",
                    f"sample sheet {d['sheet']} (blake2b {d['sheet_content']}); "
                    f"{d['files']} trial files (blake2b of their contents {d['content']})",
                )
            )
    return out


def write_report(
    out_html: str,
    *,
    config: Mapping,
    settings,
    fits: Mapping[str, Mapping[str, str]],
    excluded: str,
    statistics: Mapping[str, Mapping[str, str]],
    between: str,
    fig5: str,
    figures: Mapping[str, Mapping[str, str]],
    trial_figures: Mapping[str, str],
    frf_tests: str | None = None,
    frf_between_figure: str | None = None,
    data: Mapping[str, Mapping] | None = None,
    population: Mapping[str, Mapping[str, Mapping[str, str]]] | None = None,
    population_between: str | None = None,
) -> None:
    """Write ``results/report.html``.

    Parameters
    ----------
    config
        The run's configuration, every section complete (shown and hashed).
    settings
        The same as settings objects (a :class:`headsway.adapters.config.Settings`, made by the
        caller: the report sits below the config layer).
    fits
        cohort -> variant -> ``results/fits/{cohort}/{variant}.tsv``.
    excluded
        ``results/excluded.tsv``.
    statistics
        cohort -> table name -> ``results/statistics/{cohort}/{table}.tsv``.
    between
        ``results/statistics/between_cohorts.tsv``.
    fig5, figures, trial_figures
        The Fig. 5 PNG; cohort -> figure name -> PNG; cohort -> per-trial figure directory.
    frf_tests, frf_between_figure
        ``results/statistics/frf_tests.tsv`` and the between-cohort difference figure.
    data
        cohort -> its data's provenance: ``{"synthetic": True}``, or a recorded cohort's
        ``sheet``, ``sheet_content`` (its content hash), ``files`` and ``content`` (one
        hash of its trial files' content hashes).
    population, population_between
        cohort -> variant -> ``{"values": ..., "contrasts": ...}`` of
        ``results/population/{cohort}/``; ``results/population/between_cohorts.tsv``.
    """
    import yaml

    config_text = yaml.safe_dump(dict(config), sort_keys=True)
    stats = settings.statistics
    alpha, n_se = stats.alpha, stats.table2_n_se
    excl = read_rows(excluded)
    tests = read_rows(frf_tests) if frf_tests else []
    cohorts = [
        _cohort_section(
            c,
            load_cohort(by_v, statistics[c], [r for r in excl if r["cohort"] == c]),
            figures.get(c, {}),
            trial_figures.get(c),
            config,
            alpha,
            n_se,
            tests,
            (population or {}).get(c),
            settings.recovery,
        )
        for c, by_v in fits.items()
    ]
    between_frf = [r for r in tests if r["design"] == "unpaired" or not r.get("cohort")]
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    context = {
        "now": now,
        "versions": ", ".join(f"{k} {v}" for k, v in _versions().items()),
        "config_sha": hashlib.sha256(config_text.encode()).hexdigest(),
        "code_sha": package_hash(),
        "config_text": config_text,
        "data_rows": data_rows(data or {}),
        "variant_names": ", ".join(next(iter(fits.values()), {})),
        "methods": methods(config, settings),
        "fig5": fig5,
        "alpha": alpha,
        "reference_variant": REFERENCE_VARIANT,
        "cohorts": cohorts,
        "between": between_table(read_rows(between), alpha),
        "between_comments": read_comments(between),
        "frf_between_say": [frf_test_sentence(r, alpha) for r in between_frf],
        "frf_between": frf_tests_table(between_frf, alpha) if between_frf else None,
        "frf_between_figure": frf_between_figure,
        "population_between": population_between_table(read_rows(population_between), alpha)
        if population_between and read_rows(population_between)
        else None,
        "frf_n_tests": sum(math.isfinite(_num(r.get("p"))) for r in tests),
        "css": (TEMPLATES / "report.css").read_text(encoding="utf-8"),
    }
    html = _environment().get_template("report.html.j2").render(**context)
    with atomic_write(out_html) as f:
        f.write(html)
