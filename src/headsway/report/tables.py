"""The report's tables, each from one results table: Table 2 and its check against the
paper, the ANOVA, the variant audit, the recovery audit, the between-cohort comparison,
the population values and contrasts, the FRF tests, and the data section's rows."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ..formats.rows import read_rows
from ..model.parameters import UNITS
from ..statistics.anova_rows import TESTS
from .format import (
    Table,
    _cond,
    _f,
    _interval,
    _level_label,
    _num,
    _p,
    _peq,
    _pir_points,
    _share,
    _true,
)

__all__ = [
    "anova_table",
    "audit_table",
    "between_table",
    "check_summary",
    "data_rows",
    "frf_band_notes",
    "frf_tests_table",
    "load_cohort",
    "population_between_table",
    "population_contrasts_table",
    "population_table",
    "recovery_table",
    "table2_table",
]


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


def table2_table(rows: Sequence[Mapping], variant: str) -> tuple[Table, list[str]]:
    """Table 2 of a variant and its notes."""
    sel = [r for r in rows if r["variant"] == variant]
    params = list(dict.fromkeys(r["parameter"] for r in sel))
    cell = {(r["parameter"], r["vision"], _num(r["amplitude_deg"])): r for r in sel}
    # the cohort's design: the conditions its table has, in Table 2 order
    conditions = list(dict.fromkeys((r["vision"], _num(r["amplitude_deg"])) for r in sel))
    head = (
        ["parameter"]
        + [f"{_cond(v, a)} mean" for v, a in conditions]
        + [f"{_cond(v, a)} std" for v, a in conditions]
        + [f"{_cond(v, a)} CV" for v, a in conditions]
        + [f"{_cond(v, a)} on a bound" for v, a in conditions]
    )
    body = []
    upper = []
    for k in params:
        cs = [cell.get((k, v, a), {}) for v, a in conditions]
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
        [str(cell.get((params[0], v, a), {}).get("n", "0")) for v, a in conditions]
        if params
        else []
    )
    body.append(["n trials", *ns, *([""] * (3 * len(conditions)))])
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

    tests = list(dict.fromkeys(r["test"] for r in sel)) or list(TESTS)  # the design's
    body = []
    for k in params:
        first = by.get((k, "vision"), {})
        note = first.get("message", "")
        if first.get("dropped"):
            note = (
                (note + "; " if note else "") + "dropped (a condition missing): " + first["dropped"]
            )
        body.append(
            [k, first.get("n_subjects", "")] + [cell(by.get((k, t))) for t in tests] + [note]
        )
    return Table(["parameter", "subjects", *tests, "note"], body, "anova")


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
