"""The HTML report: one self-contained file a researcher reads.

Sections: provenance (package versions, the config and its hash, the code's content
hash, the date), methods (with the Fig. 5 analogue), then per cohort: what the data say
(generated from the numbers), the Fig. 6 analogue, Table 2 and the ANOVA per variant with
its parameter distributions, the variant audit, the recovery audit and the Table 2 check
(synthetic cohorts), the excluded trials, and every trial's fit; then the between-cohort
mixed models.  Everything shown is read from the workflow's TSV tables and PNG figures,
so each number in the report is traceable to a file; figures are embedded (base64), so
the file opens in a browser without a server.
"""

from __future__ import annotations

import base64
import datetime as _dt
import hashlib
import html
import math
import platform
from collections.abc import Mapping, Sequence
from pathlib import Path

from .io import atomic_write, read_comments, read_rows
from .statistics import UNITS

__all__ = ["code_hash", "what_the_data_say", "write_report"]

CONDITIONS = (("EC", 0.5), ("EC", 1.0), ("EO", 0.5), ("EO", 1.0))


def code_hash(root: str | Path | None = None) -> str:
    """SHA-256 over the package's source files (sorted by name, by content)."""
    root = Path(root) if root else Path(__file__).parent
    h = hashlib.sha256()
    for p in sorted(root.glob("*.py")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()


# ------------------------------------------------------------------ helpers
def _num(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def _f(x, digits: int = 4) -> str:
    v = _num(x)
    if not math.isfinite(v):
        return "&ndash;"
    return f"{v:.{digits}g}"


def _p(x) -> str:
    v = _num(x)
    if not math.isfinite(v):
        return "&ndash;"
    return "&lt; 0.001" if v < 0.001 else f"{v:.3f}"


def _peq(x) -> str:
    """``p = 0.012`` or ``p < 0.001``."""
    v = _num(x)
    if not math.isfinite(v):
        return "p = &ndash;"
    return "p &lt; 0.001" if v < 0.001 else f"p = {v:.3f}"


def _e(s) -> str:
    return html.escape(str(s))


def _table(head: Sequence[str], rows: Sequence[Sequence[str]], cls: str = "") -> str:
    th = "".join(f"<th>{h}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f'<table class="{cls}"><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>'


def _img(path: str | Path, alt: str, cls: str = "fig") -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f'<img class="{cls}" alt="{_e(alt)}" src="data:image/png;base64,{data}">'


def _true(x) -> bool:
    return str(x).lower() == "true"


# ------------------------------------------------------------------ tables
def _table2_html(rows: Sequence[Mapping], variant: str) -> str:
    sel = [r for r in rows if r["variant"] == variant]
    params = list(dict.fromkeys(r["parameter"] for r in sel))
    cell = {(r["parameter"], r["vision"], _num(r["amplitude_deg"])): r for r in sel}
    head = (
        ["parameter"]
        + [f"{v} {a:g}&deg; mean" for v, a in CONDITIONS]
        + [f"{v} {a:g}&deg; std" for v, a in CONDITIONS]
        + [f"{v} {a:g}&deg; CV" for v, a in CONDITIONS]
    )
    body = []
    for k in params:
        cs = [cell.get((k, v, a), {}) for v, a in CONDITIONS]
        ident = cs[0].get("identifiable", "yes")
        name = f"{_e(k)} [{_e(UNITS.get(k, ''))}]"
        if ident != "yes":
            name = f"<span class='ni'>{name} &dagger;</span>"
        body.append(
            [name]
            + [_f(c.get("mean")) for c in cs]
            + [_f(c.get("std")) for c in cs]
            + [_f(c.get("cv"), 2) for c in cs]
        )
    ns = (
        [str(cell.get((params[0], v, a), {}).get("n", "0")) for v, a in CONDITIONS]
        if params
        else []
    )
    body.append(["n trials", *ns, *([""] * 8)])
    out = _table(head, body, "t2")
    if any(cell[c].get("identifiable", "yes") != "yes" for c in cell):
        out += (
            "<p class='note'>&dagger; not identifiable in this variant (no tilt term: the model "
            "depends on K_P, K_D and K_G only through K_P(1+K_G) and K_D(1+K_G)); their means, "
            "spreads and CVs are artefacts of the optimiser, not properties of the subjects.</p>"
        )
    empty = sorted({(r["vision"], r["amplitude_deg"]) for r in sel if r["n"] == "0"})
    if empty:
        out += (
            "<p class='note'>No fitted trials in "
            + ", ".join(f"{_e(v)} {_num(a):g}&deg;" for v, a in empty)
            + " (all excluded or none recorded).</p>"
        )
    return out


def _anova_html(rows: Sequence[Mapping], variant: str) -> str:
    sel = [r for r in rows if r["variant"] == variant]
    params = list(dict.fromkeys(r["parameter"] for r in sel))
    by = {(r["parameter"], r["test"]): r for r in sel}
    tests = [
        "vision",
        "amplitude",
        "vision:amplitude",
        "amplitude within EC",
        "amplitude within EO",
    ]

    def cell(r):
        if r is None or not math.isfinite(_num(r.get("F"))):
            return f"<span class='msg'>{_e(r.get('message', '')) if r else ''}</span>" or "&ndash;"
        sig = " class='sig'" if _num(r["p_holm"]) < 0.05 else ""
        return (
            f"<span{sig}>F({_f(r['df_num'], 3)},{_f(r['df_den'], 3)}) = {_f(r['F'], 3)}, "
            f"{_peq(r['p'])}, Holm {_p(r['p_holm'])}, &eta;&sup2;<sub>p</sub> = "
            f"{_f(r['partial_eta2'], 2)}</span>"
        )

    body = []
    for k in params:
        first = by.get((k, "vision"), {})
        note = first.get("message", "")
        if first.get("dropped"):
            note = (
                (note + "; " if note else "") + "dropped (a condition missing): " + first["dropped"]
            )
        body.append(
            [_e(k), _e(first.get("n_subjects", ""))]
            + [cell(by.get((k, t))) for t in tests]
            + [_e(note)]
        )
    head = ["parameter", "subjects", *tests, "note"]
    return _table(head, body, "anova")


def _audit_html(rows: Sequence[Mapping]) -> str:
    body = []
    for r in rows:
        if r["message"] == "reference":
            wil = "reference"
        elif math.isfinite(_num(r["wilcoxon_p"])):
            wil = f"median {_num(r['median_difference']):+.3g}, {_peq(r['wilcoxon_p'])} (n = {r['wilcoxon_n']})"
        else:
            wil = _e(r["message"])
        nest = ""
        if r["nests"]:
            nest = (
                f"{100 * _num(r['nesting_worse']):.1f}% of {r['nesting_n']} trials worse than "
                f"{_e(r['nests'])}"
            )
        body.append(
            [
                _e(r["variant"]),
                _e(r["n"]),
                _f(r["mean_error"]),
                _f(r["median_error"]),
                _f(r["mean_aic"]),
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
        "mean AIC (22 residuals)",
        f"paired error difference to {_e(ref)} (Wilcoxon)",
        "converged",
        "nesting check",
    ]
    return _table(head, body, "audit")


def _recovery_html(rows: Sequence[Mapping], variant: str) -> str:
    sel = [r for r in rows if r["variant"] == variant]
    if not sel:
        return ""
    levels = sorted({(_num(r["noise_factor"]), _num(r["marker_noise_mm"])) for r in sel})
    subsets = list(dict.fromkeys(r["subset"] for r in sel))
    params = list(dict.fromkeys(r["parameter"] for r in sel))
    by = {(r["parameter"], r["subset"], _num(r["noise_factor"])): r for r in sel}
    head = ["parameter", "subset"]
    for f, mm in levels:
        lab = "noiseless" if f == 0 else f"x{f:g} ({mm:g} mm)" + (", own" if f == 1 else "")
        head.append(f"{lab}: bias / RMSE / median rel. error / r")
    body = []
    for k in params:
        for sub in subsets:
            cells = [_e(k), _e(sub)]
            for f, _ in levels:
                r = by.get((k, sub, f))
                if r is None:
                    cells.append("&ndash;")
                    continue
                ok = _true(r["identifiable"])
                txt = (
                    f"{_f(r['bias'], 3)} / {_f(r['rmse'], 3)} / "
                    f"{100 * _num(r['median_rel_error']):.0f}% / {_f(r['correlation'], 2)}"
                    if math.isfinite(_num(r["rmse"]))
                    else _e(r["message"])
                )
                mark = "&#10003;" if ok else "&#10007;"
                cells.append(f"<span class='{'ok' if ok else 'bad'}'>{mark}</span> {txt}")
            body.append(cells)
    return _table(head, body, "rec")


def _check_html(rows: Sequence[Mapping], n_se: float) -> tuple[str, float]:
    if not rows:
        return "", math.nan
    ident = [r for r in rows if _true(r["identifiable"])]
    share = sum(_true(r["within"]) for r in ident) / len(ident) if ident else math.nan
    outside = [r for r in ident if not _true(r["within"])]
    body = [
        [
            f"{_e(r['vision'])} {_num(r['amplitude_deg']):g}&deg;",
            _e(r["parameter"]),
            _e(r["n"]),
            _f(r["mean"]),
            _f(r["se"], 3),
            _f(r["paper_mean"]),
            _f(r["z"], 3),
            "yes" if _true(r["within"]) else "<b>no</b>",
            "yes" if _true(r["identifiable"]) else "no",
        ]
        for r in rows
    ]
    txt = (
        f"<p>{len(ident)} of {len(rows)} cells are of parameters the recovery audit calls "
        f"identifiable at that amplitude; of these, <b>{100 * share:.0f}%</b> lie within "
        f"{n_se:g} standard errors (std / &radic;n) of the paper's mean"
        if ident
        else "<p>No cell is of a parameter the recovery audit calls identifiable"
    )
    txt += (
        (
            ". Outside: "
            + ", ".join(
                f"{_e(r['parameter'])} at {_e(r['vision'])} {_num(r['amplitude_deg']):g}&deg; "
                f"(z = {_f(r['z'], 3)})"
                for r in outside
            )
            + ".</p>"
        )
        if outside
        else ".</p>"
    )
    head = [
        "condition",
        "parameter",
        "n",
        "mean",
        "SE",
        "paper",
        "z",
        f"within {n_se:g} SE",
        "identifiable",
    ]
    return txt + "<details><summary>every cell</summary>" + _table(head, body) + "</details>", share


def _between_html(rows: Sequence[Mapping], comments: Sequence[str]) -> str:
    if not rows:
        return "<p>" + _e("; ".join(comments) or "No between-cohort comparison.") + "</p>"
    body = []
    for r in rows:
        ok = math.isfinite(_num(r["estimate"]))
        body.append(
            [
                _e(r["variant"]),
                _e(r["parameter"]),
                f"{_e(r['cohort'])} &minus; {_e(r['reference'])}",
                _f(r["estimate"]) if ok else "&ndash;",
                _f(r["se"], 3) if ok else "&ndash;",
                _p(r["p"]),
                f"<span class='sig'>{_p(r['p_holm'])}</span>"
                if _num(r["p_holm"]) < 0.05
                else _p(r["p_holm"]),
                _e(r["n_subjects"]),
                _e(r["message"]),
            ]
        )
    head = ["variant", "parameter", "contrast", "estimate", "SE", "p", "Holm p", "subjects", "note"]
    return (
        "<p>Per parameter a linear mixed model, cohort &times; vision &times; amplitude with a "
        "random intercept per subject (statsmodels MixedLM, REML); vision and amplitude are "
        "sum-coded, so a contrast is the cohort's difference to the reference averaged over the "
        "four conditions. Holm's correction is across the parameters of a variant.</p>"
        + _table(head, body, "between")
    )


# ------------------------------------------------------------------ the text
def what_the_data_say(
    anova: Sequence[Mapping],
    audit: Sequence[Mapping],
    recovery: Sequence[Mapping],
    check_share: float,
    alpha: float = 0.05,
    n_se: float = 3.0,
    reference_variant: str = "ii",
) -> list[str]:
    """Sentences on one cohort generated from its tables: the significant effects after
    Holm's correction (reference variant), the variant comparison, what the recovery audit
    says, and the Table 2 check."""
    out = []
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
            f"With variant {ref}, no repeated-measures test was possible"
            + (f" ({'; '.join(msgs)})." if msgs else ".")
        )
    elif not sig:
        out.append(
            f"With variant {ref}, no effect of vision or amplitude on any parameter survives "
            f"Holm's correction at &alpha; = {alpha:g} ({len(tested)} tests)."
        )
    else:
        parts = [
            f"{_e(r['parameter'])}: {_e(r['test'])} (F({_f(r['df_num'], 3)},{_f(r['df_den'], 3)}) = "
            f"{_f(r['F'], 3)}, Holm {_peq(r['p_holm'])})"
            for r in sig
        ]
        out.append(
            f"With variant {ref}, significant after Holm's correction at &alpha; = {alpha:g}: "
            + "; ".join(parts)
            + "."
        )
    by = {r["variant"]: r for r in audit}
    for r in audit:
        if r["variant"] == r["reference"] or not math.isfinite(_num(r["wilcoxon_p"])):
            continue
        d = _num(r["median_difference"])
        word = "worse" if d > 0 else "better"
        sigw = "" if _num(r["wilcoxon_p"]) < alpha else "not significantly "
        out.append(
            f"Variant {_e(r['variant'])} fits {sigw}{word} than {_e(r['reference'])} "
            f"(mean error {_f(r['mean_error'], 3)} against {_f(by[r['reference']]['mean_error'], 3)}, "
            f"Wilcoxon {_peq(r['wilcoxon_p'])}; mean AIC {_f(r['mean_aic'], 4)} against "
            f"{_f(by[r['reference']]['mean_aic'], 4)})."
        )
    for r in audit:
        if r["nests"] and math.isfinite(_num(r["nesting_worse"])):
            w = _num(r["nesting_worse"])
            out.append(
                f"Nesting check: variant {_e(r['variant'])} fits worse than {_e(r['nests'])} in "
                f"{100 * w:.1f}% of {r['nesting_n']} trials"
                + (" (must be 0: investigate)." if w > 0 else ", as it must.")
            )
    own = [
        r
        for r in recovery
        if r["variant"] == ref and _num(r["noise_factor"]) == 1.0 and r["subset"] == "all"
    ]
    if own:
        good = [r["parameter"] for r in own if _true(r["identifiable"])]
        bad = [r["parameter"] for r in own if not _true(r["identifiable"])]
        out.append(
            f"Recovery at the cohort's own marker noise (variant {ref}): identifiable "
            + (", ".join(good) if good else "none")
            + "; not identifiable "
            + (", ".join(bad) if bad else "none")
            + "."
        )
        for f in sorted({_num(r["noise_factor"]) for r in recovery if r["variant"] == ref} - {1.0}):
            lv = [
                r
                for r in recovery
                if r["variant"] == ref and _num(r["noise_factor"]) == f and r["subset"] == "all"
            ]
            good = [r["parameter"] for r in lv if _true(r["identifiable"])]
            lab = "noiseless" if f == 0 else f"at {f:g} x the noise"
            out.append(
                f"{lab.capitalize()}: {len(good)} of {len(lv)} parameters identifiable"
                + (f" ({', '.join(good)})." if good else ".")
            )
    if math.isfinite(check_share):
        out.append(
            f"Table 2 check: {100 * check_share:.0f}% of the identifiable cell means lie within "
            f"{n_se:g} standard errors of the paper's (target at least 90%)."
        )
    return out


# ------------------------------------------------------------------ the report
def write_report(
    out_html: str,
    *,
    config: Mapping,
    config_text: str,
    fits: Mapping[str, Mapping[str, str]],
    excluded: str,
    statistics: Mapping[str, Mapping[str, str]],
    between: str,
    fig5: str,
    figures: Mapping[str, Mapping[str, str]],
    trial_figures: Mapping[str, str],
    reference_variant: str = "ii",
) -> None:
    """Write ``results/report.html``.

    Parameters
    ----------
    config, config_text
        The run's configuration and its YAML text (hashed and shown).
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
    """
    import numpy as np

    from . import __version__

    cfg_hash = hashlib.sha256(config_text.encode()).hexdigest()
    versions = {
        "headsway": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
    }
    for mod in ("scipy", "statsmodels", "numba", "pandas", "matplotlib", "seaborn"):
        try:
            from importlib.metadata import version

            versions[mod] = version(mod)
        except Exception:  # a missing distribution is shown as such
            versions[mod] = "not installed"
    stats_cfg = dict(config.get("statistics") or {})
    alpha = float(stats_cfg.get("alpha", 0.05))
    n_se = float(stats_cfg.get("table2_n_se", 3.0))
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    parts = [
        "<h1>headsway report</h1><p class='sub'>Head sway during support-surface tilt: FRFs and "
        f"DEC neck-model fits, {_e(now)}</p>"
    ]
    toc = [
        "<a href='#summary'>Summary</a>",
        "<a href='#provenance'>Provenance</a>",
        "<a href='#methods'>Methods</a>",
    ]
    toc += [f"<a href='#cohort-{_e(c)}'>Cohort {_e(c)}</a>" for c in fits]
    toc.append("<a href='#between'>Between cohorts</a>")
    parts.append("<nav>" + " &middot; ".join(toc) + "</nav>")
    prov = _table(
        ["item", "value"],
        [
            ["date", _e(now)],
            ["versions", _e(", ".join(f"{k} {v}" for k, v in versions.items()))],
            ["config sha256", f"<code>{cfg_hash}</code>"],
            ["code sha256", f"<code>{code_hash()}</code>"],
            ["cohorts", _e(", ".join(fits))],
            ["variants", _e(", ".join(next(iter(fits.values()), {})))],
        ],
        "prov",
    )
    parts.append(
        f"<section id='provenance'><h2>Provenance</h2>{prov}"
        f"<details><summary>configuration</summary><pre>{_e(config_text)}</pre>"
        "</details></section>"
    )
    parts.append(
        _METHODS.replace(
            "<!--fig5-->",
            "<figure>"
            + _img(fig5, "Fig. 5 analogue: PRTS spectrum and one trial's FRF")
            + "<figcaption>Fig. 5 analogue. (a) The PRTS has power only at the odd harmonics of "
            "its 0.05 Hz fundamental. (b, c) One trial's head-in-space FRF at every stimulated "
            "harmonic (light) and averaged over the 11 bands (dark; bands shaded alternately)."
            "</figcaption></figure>",
        )
    )
    excl = read_rows(excluded)
    specs = config.get("variants", {})
    summary = []
    for cohort, by_variant in fits.items():
        st = {k: read_rows(p) for k, p in statistics[cohort].items()}
        figs = figures.get(cohort, {})
        sec = [f"<section id='cohort-{_e(cohort)}'><h2>Cohort {_e(cohort)}</h2>"]
        rows_by_v = {v: read_rows(p) for v, p in by_variant.items()}
        n_fit = len(next(iter(rows_by_v.values()), []))
        ex_rows = [r for r in excl if r["cohort"] == cohort]
        subjects = {r["subject"] for rs in rows_by_v.values() for r in rs}
        sec.append(
            f"<p>{n_fit} trials of {len(subjects)} subjects fitted, {len(ex_rows)} excluded.</p>"
        )
        check_txt, share = _check_html(st.get("table2_check", []), n_se)
        say = what_the_data_say(
            st.get("anova", []),
            st.get("audit", []),
            st.get("recovery", []),
            share,
            alpha,
            n_se,
            reference_variant,
        )
        say_html = "<ul class='say'>" + "".join(f"<li>{s}</li>" for s in say) + "</ul>"
        sec.append("<h3>What the data say</h3>" + say_html)
        summary.append(
            f"<h3>Cohort {_e(cohort)}</h3><p>{n_fit} trials of {len(subjects)} subjects "
            f"fitted, {len(ex_rows)} excluded.</p>" + say_html
        )
        if "fig6_head_frf" in figs:
            sec.append(
                "<h3>Head-in-space FRF (Fig. 6 analogue)</h3><figure>"
                + _img(figs["fig6_head_frf"], f"Fig. 6 analogue, cohort {cohort}")
                + "<figcaption>Mean head-in-space FRF per vision condition, averaged in the "
                "complex domain; 0.5 deg blue, 1 deg vermillion; every trial as a faint line."
                "</figcaption></figure>"
            )
        for v in rows_by_v:
            sec.append(f"<h3>Variant {_e(v)}: {_e(specs.get(v, {}).get('description', ''))}</h3>")
            sec.append(f"<h4>Table 2, variant {_e(v)}</h4>")
            sec.append(
                _table2_html(st.get("table2", []), v)
                if rows_by_v[v]
                else "<p>No fitted trials.</p>"
            )
            sec.append(
                f"<h4>ANOVA, variant {_e(v)} (vision &times; amplitude within subjects)</h4>"
            )
            sec.append(_anova_html(st.get("anova", []), v))
            if f"parameters_{v}" in figs:
                sec.append(
                    "<figure>"
                    + _img(figs[f"parameters_{v}"], f"parameters of variant {v}")
                    + f"<figcaption>Variant {_e(v)}: every trial's parameters per condition "
                    "(box: quartiles; points: trials).</figcaption></figure>"
                )
        sec.append("<h3>Variant audit</h3>")
        sec.append(_audit_html(st.get("audit", [])))
        sec.append(
            "<p>The dispersion of each parameter is its coefficient of variation per condition "
            "in the Table 2 of each variant above.</p>"
        )
        if "paired_errors" in figs:
            sec.append(
                "<figure>"
                + _img(figs["paired_errors"], "paired errors")
                + "<figcaption>Each trial's fit error under every variant (lines join a trial)."
                "</figcaption></figure>"
            )
        if st.get("recovery"):
            sec.append("<h3>Recovery audit (fitted against true parameters)</h3>")
            rs = config.get("recovery", {})
            sec.append(
                "<p>A parameter is called identifiable (&#10003;) when its median relative "
                f"error is at most {100 * float(rs.get('max_median_rel_error', 0.25)):.0f}% and "
                f"the fits correlate with the truth at r &ge; {float(rs.get('min_correlation', 0.7)):g}. "
                "The noiseless and larger-noise levels refit the same trials (same truth, same "
                "body sway) made with the marker noise scaled.</p>"
            )
            syn = (config.get("cohorts", {}).get(cohort) or {}).get("synthetic") or {}
            made_by = str(syn.get("head_variant", "ii"))
            for v in dict.fromkeys(r["variant"] for r in st["recovery"]):
                sec.append(f"<h4>Variant {_e(v)}</h4>")
                if v != made_by:
                    sec.append(
                        f"<p class='note'>The truth is made by variant {_e(made_by)}; for "
                        f"variant {_e(v)} this audit shows what fitting another model does to "
                        "the parameters it shares, not the design's identifiability.</p>"
                    )
                sec.append(_recovery_html(st["recovery"], v))
                if f"recovery_{v}" in figs:
                    sec.append(
                        "<figure>"
                        + _img(figs[f"recovery_{v}"], f"recovery of variant {v}")
                        + "<figcaption>True against fitted parameters; the line is identity."
                        "</figcaption></figure>"
                    )
        if check_txt:
            sec.append(f"<h3>Table 2 against the paper (variant {_e(reference_variant)})</h3>")
            sec.append(check_txt)
        sec.append("<h3>Excluded trials</h3>")
        sec.append(
            _table(
                ["subject", "vision", "amplitude", "trial", "stage", "reason"],
                [
                    [
                        _e(r[k])
                        for k in ("subject", "vision", "amplitude_deg", "trial", "stage", "reason")
                    ]
                    for r in ex_rows
                ],
            )
            if ex_rows
            else "<p>None.</p>"
        )
        tdir = trial_figures.get(cohort)
        if tdir and Path(tdir).is_dir():
            pngs = sorted(Path(tdir).glob("*.png"))
            sec.append(
                f"<h3>Every trial's fit</h3><details><summary>{len(pngs)} trials: data FRF "
                "against each variant's fitted FRF</summary><div class='trials'>"
                + "".join(_img(p, f"trial {p.stem}", "trial") for p in pngs)
                + "</div></details>"
            )
        sec.append("</section>")
        parts.append("".join(sec))
    parts.insert(2, "<section id='summary'><h2>Summary</h2>" + "".join(summary) + "</section>")
    parts.append(
        "<section id='between'><h2>Between cohorts</h2>"
        + _between_html(read_rows(between), read_comments(between))
        + "</section>"
    )
    doc = (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>headsway report</title><style>{_CSS}</style></head><body>{''.join(parts)}"
        "</body></html>\n"
    )
    with atomic_write(out_html) as f:
        f.write(doc)


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{margin-bottom:0}.sub{color:#555;margin-top:.2em}
table{border-collapse:collapse;margin:.6em 0 1.2em;font-size:.92em}
th,td{border:1px solid #ccc;padding:.25em .55em;text-align:right}th{background:#f2f2f2}
td:first-child,th:first-child{text-align:left}
table.prov td{text-align:left}
pre{background:#f7f7f7;padding:.8em;overflow:auto;font-size:.85em}
code{font-size:.85em}section{margin-bottom:2.2em}.note{color:#7a4a00}
nav{margin:1em 0;font-size:.95em}figure{margin:1em 0}img.fig{max-width:100%;height:auto}
img.trial{width:49%;height:auto}figcaption{font-size:.88em;color:#444}
.sig{font-weight:600}.msg{color:#7a4a00}.ni{color:#a33}.ok{color:#007a4d}.bad{color:#b3261e}
table.anova td,table.rec td{text-align:left;font-size:.9em}ul.say li{margin:.3em 0}
"""

_METHODS = """
<section id='methods'><h2>Methods</h2>
<p>Each trial's markers are resampled to a uniform rate, gaps up to the configured limit filled
by shape-preserving interpolation; the legs angle is the line from the ankle axis to the hip
marker, the trunk angle the line from the hip marker to the upper-chest centroid, the head angle
the pitch of the head markers' rigid body (least-squares rotation) relative to the quiet stance.
The ideal PRTS is aligned to the measured platform track to a fraction of a sample.  FRFs are
computed per 20 s cycle at the odd harmonics (first cycle discarded), averaged over 11 overlapping
bands: <i>H</i> = &lang;<i>G<sub>xy</sub></i>&rang; / &lang;<i>G<sub>xx</sub></i>&rang;.</p>
<p>The neck model (DEC): <i>u</i> = <i>K<sub>P</sub></i>(<i>x</i> + <i>G&#770;</i>) + <i>K<sub>D</sub></i> d/dt(<i>x</i> + <i>G&#770;</i>),
<i>&tau;<sub>act</sub></i>(<i>t</i>) = &minus;<i>u</i>(<i>t</i> &minus; &Delta;<i>t</i>), <i>G&#770;</i> = <i>K<sub>G</sub></i> dz(<i>&alpha;<sub>HS</sub></i>, <i>&theta;<sub>G</sub></i>),
<i>x</i> = <i>&alpha;<sub>HS</sub></i> + <i>e<sub>FS</sub></i> (or <i>&alpha;<sub>HT</sub></i>),
<i>&tau;<sub>pass</sub></i> = &minus;<i>K<sub>PP</sub></i> <i>&alpha;<sub>HT</sub></i> &minus; <i>K<sub>PD</sub></i> d/dt <i>&alpha;<sub>HT</sub></i>,
<i>J<sub>H</sub></i> &alpha;&#776;<sub>HS</sub> = <i>&tau;<sub>act</sub></i> + <i>&tau;<sub>pass</sub></i> + <i>m<sub>H</sub> g h<sub>H</sub></i> <i>&alpha;<sub>HS</sub></i> &minus; <i>m<sub>H</sub> h<sub>H</sub></i>(<i>l<sub>L</sub></i> &alpha;&#776;<sub>LS</sub> + <i>l<sub>T</sub></i> &alpha;&#776;<sub>TS</sub>),
driven by the trial's own leg and trunk sway and the tilt-estimate error <i>e<sub>FS</sub></i> of the ideal stimulus
(velocity dead zone <i>&theta;<sub>FS</sub></i>).  Each trial and variant is fitted by minimising
||<i>H</i><sub>data</sub> &minus; <i>H</i><sub>model</sub>||<sub>2</sub> over the 11 complex head-in-space FRF values
(Nelder-Mead from several seeded starts, then Levenberg-Marquardt); a nesting variant starts from the
optimum of the variant it nests and never ends with a larger error.</p>
<!--fig5--></section>
"""
