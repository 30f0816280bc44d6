"""The HTML report: one self-contained file a researcher reads.

Sections: provenance (versions, the config and its hash, the code's content hash, the
date), methods, then per cohort: the trials, Table 2 per variant (mean and std of every
parameter per condition, as in the paper), the variant audit (fit errors, the nesting
check), and the excluded trials with their reasons.  Built from the collected tables;
the statistics and figures of issue 5 add their sections here.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import html
import math
import platform
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .io import atomic_write
from .model import PARAM_NAMES, PARAM_UNITS

__all__ = ["code_hash", "read_table", "table2", "write_report"]

CONDITIONS = (("EC", 0.5), ("EC", 1.0), ("EO", 0.5), ("EO", 1.0))


def code_hash(root: str | Path | None = None) -> str:
    """SHA-256 over the package's source files (sorted by name, by content)."""
    root = Path(root) if root else Path(__file__).parent
    h = hashlib.sha256()
    for p in sorted(root.glob("*.py")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def read_table(path: str | Path) -> list[dict]:
    """A TSV (header row, ``#`` comments skipped) as a list of row dicts of strings."""
    lines = [
        ln
        for ln in Path(path).read_text(encoding="utf-8").splitlines()
        if ln and not ln.startswith("#")
    ]
    if not lines:
        return []
    head = lines[0].split("\t")
    return [dict(zip(head, ln.split("\t"), strict=True)) for ln in lines[1:]]


def table2(rows: Sequence[Mapping]) -> dict[tuple[str, float], dict[str, tuple[float, float, int]]]:
    """Mean, standard deviation (n - 1) and n of every parameter per condition."""
    out = {}
    for vis, amp in CONDITIONS:
        sel = [r for r in rows if r["vision"] == vis and float(r["amplitude_deg"]) == amp]
        cell = {}
        for k in PARAM_NAMES:
            x = np.array([float(r[k]) for r in sel])
            sd = float(np.std(x, ddof=1)) if x.size > 1 else math.nan
            cell[k] = (float(np.mean(x)) if x.size else math.nan, sd, int(x.size))
        out[(vis, amp)] = cell
    return out


def _f(x: float, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "&ndash;"
    return f"{x:.{digits}g}"


def _table(head: Sequence[str], rows: Sequence[Sequence[str]], cls: str = "") -> str:
    th = "".join(f"<th>{h}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f'<table class="{cls}"><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>'


def _table2_html(t2) -> str:
    head = (
        ["parameter"]
        + [f"{v} {a:g}&deg; mean" for v, a in CONDITIONS]
        + [f"{v} {a:g}&deg; std" for v, a in CONDITIONS]
    )
    rows = []
    for k in PARAM_NAMES:
        means = [_f(t2[c][k][0]) for c in CONDITIONS]
        stds = [_f(t2[c][k][1]) for c in CONDITIONS]
        rows.append([f"{k} [{PARAM_UNITS[k]}]", *means, *stds])
    ns = [str(t2[c]["K_P"][2]) for c in CONDITIONS]
    rows.append(["n trials", *ns, *([""] * 4)])
    return _table(head, rows, "t2")


def _degenerate(spec: Mapping | None) -> bool:
    """Variant i's structure: without the tilt term only K_P(1+K_G), K_D(1+K_G) count."""
    spec = spec or {}
    return (
        float(spec.get("theta_fs_deg_s", 1.0)) == 0.0
        and spec.get("controlled", "head_space") == "head_space"
    )


def _anova_html(rows: Sequence[Mapping], spec: Mapping | None) -> str:
    """Two-way RM ANOVA per free parameter, the amplitude effect within EC and EO, Holm
    across parameters; structurally non-identifiable parameters replaced by their
    identifiable combinations."""
    from .statistics import amplitude_effect, holm, rm_anova

    spec = spec or {}
    free = list(spec.get("free", ["K_P", "K_D", "K_PP", "K_PD", "K_G", "delay_s"]))
    rows = [dict(r) for r in rows]
    notes = []
    if _degenerate(spec):
        for r in rows:
            g = 1.0 + float(r["K_G"])
            r["K_P(1+K_G)"] = float(r["K_P"]) * g
            r["K_D(1+K_G)"] = float(r["K_D"]) * g
        free = [k for k in free if k not in ("K_P", "K_D", "K_G")] + ["K_P(1+K_G)", "K_D(1+K_G)"]
        notes.append(
            "K_P, K_D and K_G are not identifiable in this variant (no tilt term): only "
            "K_P(1+K_G) and K_D(1+K_G) are tested; their individual spread says nothing "
            "about the subjects."
        )
    res = [rm_anova(rows, k) for k in free]
    within = {v: [amplitude_effect(rows, k, v) for k in free] for v in ("EC", "EO")}
    p_amp = holm([r.effects["amplitude"].p if "amplitude" in r.effects else math.nan for r in res])
    p_vis = holm([r.effects["vision"].p if "vision" in r.effects else math.nan for r in res])
    p_w = {
        v: holm([r.effects["amplitude"].p if r.effects else math.nan for r in within[v]])
        for v in within
    }

    def cell(r, name):
        e = r.effects.get(name)
        if e is None:
            return "&ndash;"
        return f"F({e.df_num:g},{e.df_den:g}) = {e.F:.3g}, p = {e.p:.3g}, &eta;&sup2;<sub>p</sub> = {e.partial_eta2:.2f}"

    body = []
    for i, (k, r) in enumerate(zip(free, res, strict=True)):
        msg = r.message or (f"dropped {', '.join(r.dropped)}" if r.dropped else "")
        w = [
            f"p = {within[v][i].effects['amplitude'].p:.3g} (Holm {p_w[v][i]:.3g})"
            if within[v][i].effects
            else html.escape(within[v][i].message)
            for v in ("EC", "EO")
        ]
        body.append(
            [
                html.escape(k),
                str(r.n_subjects),
                cell(r, "vision"),
                f"{p_vis[i]:.3g}",
                cell(r, "amplitude"),
                f"{p_amp[i]:.3g}",
                cell(r, "vision:amplitude"),
                *w,
                html.escape(msg),
            ]
        )
    head = [
        "parameter",
        "subjects",
        "vision",
        "Holm p",
        "amplitude",
        "Holm p",
        "vision x amplitude",
        "amplitude within EC",
        "amplitude within EO",
        "note",
    ]
    text = "".join(f"<p class='note'>{html.escape(n)}</p>" for n in notes)
    return text + _table(head, body)


def _key(r: Mapping) -> tuple:
    return (r["subject"], r["vision"], r["amplitude_deg"], r["trial"])


def _audit_html(
    rows_by_v: Mapping[str, Sequence[Mapping]], specs: Mapping, nests: Mapping[str, str | None]
) -> str:
    """Errors, AIC (22 real residuals per trial), paired Wilcoxon against variant ii (or
    the first variant), converged share and the nesting check."""
    from .statistics import variant_audit

    errors = {v: {_key(r): float(r["error"]) for r in rows} for v, rows in rows_by_v.items()}
    six = ["K_P", "K_D", "K_PP", "K_PD", "K_G", "delay_s"]
    n_free = {v: len((specs.get(v) or {}).get("free", six)) for v in rows_by_v}
    ref = "ii" if "ii" in rows_by_v else next(iter(rows_by_v), "")
    audit = {a.variant: a for a in variant_audit(errors, n_free, ref)} if rows_by_v else {}
    body = []
    for v, rows in rows_by_v.items():
        a = audit[v]
        conv = sum(r["converged"] == "true" for r in rows)
        nest = ""
        if nests.get(v):
            base = errors.get(nests[v], {})
            pairs = [(e, base[k]) for k, e in errors[v].items() if k in base]
            share = sum(x > y for x, y in pairs) / len(pairs) if pairs else math.nan
            nest = f"{100 * share:.1f}% of {len(pairs)} worse than {html.escape(nests[v])}"
        wil = (
            f"median {a.median_difference:+.3g}, p = {a.wilcoxon_p:.3g} (n = {a.wilcoxon_n})"
            if math.isfinite(a.wilcoxon_p)
            else html.escape(a.message)
        )
        body.append(
            [
                html.escape(v),
                str(a.n),
                _f(a.mean_error),
                _f(a.median_error),
                _f(a.mean_aic),
                wil,
                f"{conv}/{len(rows)}",
                nest,
            ]
        )
    head = [
        "variant",
        "trials",
        "mean error",
        "median error",
        "mean AIC",
        f"paired difference to {html.escape(ref)} (Wilcoxon)",
        "converged",
        "nesting check",
    ]
    return _table(head, body)


def write_report(
    out_html: str,
    *,
    config: Mapping,
    config_text: str,
    fits: Mapping[str, Mapping[str, str]],
    excluded: str,
    nests: Mapping[str, str | None],
    extra_sections: Sequence[tuple[str, str]] = (),
) -> None:
    """Write ``results/report.html``.

    Parameters
    ----------
    config, config_text
        The run's configuration and its YAML text (hashed and shown).
    fits
        cohort -> variant -> path of ``results/fits/{cohort}/{variant}.tsv``.
    excluded
        Path of ``results/excluded.tsv``.
    nests
        variant -> the variant it nests (or None).
    extra_sections
        ``(title, html)`` pairs appended (statistics, figures).
    """
    from . import __version__

    cfg_hash = hashlib.sha256(config_text.encode()).hexdigest()
    versions = {
        "headsway": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
    }
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    parts = [
        f"<h1>headsway report</h1><p class='sub'>Head sway during support-surface tilt: "
        f"FRFs and DEC neck-model fits, {html.escape(now)}</p>"
    ]
    prov = _table(
        ["item", "value"],
        [
            ["date", html.escape(now)],
            ["versions", html.escape(", ".join(f"{k} {v}" for k, v in versions.items()))],
            ["config sha256", f"<code>{cfg_hash}</code>"],
            ["code sha256", f"<code>{code_hash()}</code>"],
            ["cohorts", html.escape(", ".join(fits))],
            ["variants", html.escape(", ".join(next(iter(fits.values()), {})))],
        ],
    )
    parts.append(
        f"<section id='provenance'><h2>Provenance</h2>{prov}"
        f"<details><summary>configuration</summary><pre>{html.escape(config_text)}</pre>"
        "</details></section>"
    )
    parts.append(_METHODS)
    excl = read_table(excluded)
    for cohort, by_variant in fits.items():
        sec = [f"<section id='cohort-{html.escape(cohort)}'><h2>Cohort {html.escape(cohort)}</h2>"]
        rows_by_v = {v: read_table(p) for v, p in by_variant.items()}
        n_fit = len(next(iter(rows_by_v.values()), []))
        n_ex = sum(1 for r in excl if r["cohort"] == cohort)
        sec.append(f"<p>{n_fit} trials fitted, {n_ex} excluded.</p>")
        variant_specs = config.get("variants", {})
        for v, rows in rows_by_v.items():
            sec.append(f"<h3>Table 2, variant {html.escape(v)}</h3>")
            if _degenerate(variant_specs.get(v)):
                sec.append(
                    "<p class='note'>Variant without the tilt term: K_P, K_D and K_G are "
                    "individually not identifiable (MODEL_NOTES, Identifiability); their "
                    "means and spreads below are not properties of the subjects.</p>"
                )
            sec.append(_table2_html(table2(rows)) if rows else "<p>No fitted trials.</p>")
            sec.append(
                f"<h4>ANOVA, variant {html.escape(v)} (vision x amplitude within subjects)</h4>"
            )
            sec.append(_anova_html(rows, variant_specs.get(v)) if rows else "")
        sec.append("<h3>Variant audit: fit errors</h3>")
        sec.append(_audit_html(rows_by_v, config.get("variants", {}), nests))
        ex_rows = [
            [
                html.escape(r[k])
                for k in ("subject", "vision", "amplitude_deg", "trial", "stage", "reason")
            ]
            for r in excl
            if r["cohort"] == cohort
        ]
        sec.append("<h3>Excluded trials</h3>")
        sec.append(
            _table(["subject", "vision", "amplitude", "trial", "stage", "reason"], ex_rows)
            if ex_rows
            else "<p>None.</p>"
        )
        sec.append("</section>")
        parts.append("".join(sec))
    for title, body in extra_sections:
        parts.append(f"<section><h2>{html.escape(title)}</h2>{body}</section>")
    doc = f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>headsway report</title><style>{_CSS}</style></head><body>{''.join(parts)}</body></html>\n"
    with atomic_write(out_html) as f:
        f.write(doc)


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{margin-bottom:0}.sub{color:#555;margin-top:.2em}
table{border-collapse:collapse;margin:.6em 0 1.2em;font-size:.92em}
th,td{border:1px solid #ccc;padding:.25em .55em;text-align:right}th{background:#f2f2f2}
td:first-child,th:first-child{text-align:left}
pre{background:#f7f7f7;padding:.8em;overflow:auto;font-size:.85em}
code{font-size:.85em}section{margin-bottom:2.2em}.note{color:#7a4a00}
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
optimum of the variant it nests and never ends with a larger error.</p></section>
"""
