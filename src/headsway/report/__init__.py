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

from ..io import atomic_write, read_comments, read_rows
from ..model import CONDITIONS, REFERENCE_VARIANT, UNITS
from ..provenance import package_hash
from ..tables import TESTS

__all__ = [
    "Sentence",
    "Table",
    "load_cohort",
    "methods",
    "what_the_data_say",
    "write_report",
]

TEMPLATES = Path(__file__).with_name("templates")
STAT_TABLES = ("table2", "table2_paper", "anova", "audit", "recovery", "table2_check")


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
    )
    body = []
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
        )
    ns = (
        [str(cell.get((params[0], v, a), {}).get("n", "0")) for v, a in CONDITIONS]
        if params
        else []
    )
    body.append(["n trials", *ns, *([""] * 8)])
    notes = []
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
                f"median {_num(r['median_difference']):+.3g}, {_peq(r['wilcoxon_p'])} "
                f"(n = {r['wilcoxon_n']})"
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
                cells.append(
                    [
                        {"text": "✓" if ok else "✗", "cls": "ok" if ok else "bad"},
                        {"text": " " + txt},
                    ]
                )
            body.append(cells)
    return Table(head, body, "rec")


def check_summary(rows: Sequence[Mapping], n_se: float) -> tuple[str, Table | None, float]:
    """The Table 2 check: its sentence, its table and the share of identifiable cells
    within ``n_se`` standard errors (NaN: no identifiable cell)."""
    if not rows:
        return "", None, math.nan
    ident = [r for r in rows if _true(r["identifiable"])]
    share = sum(_true(r["within"]) for r in ident) / len(ident) if ident else math.nan
    outside = [r for r in ident if not _true(r["within"])]
    body = [
        [
            _cond(r["vision"], r["amplitude_deg"]),
            r["parameter"],
            r["n"],
            _f(r["mean"]),
            _f(r["se"], 3),
            _f(r["paper_mean"]),
            _f(r["z"], 3),
            "yes" if _true(r["within"]) else {"text": "no", "cls": "sig"},
            "yes" if _true(r["identifiable"]) else "no",
        ]
        for r in rows
    ]
    if ident:
        txt = (
            f"{len(ident)} of {len(rows)} cells are of parameters the recovery audit calls "
            f"identifiable at that amplitude; of these, {100 * share:.0f}% lie within "
            f"{n_se:g} standard errors (std / √n) of the paper's mean"
        )
    else:
        txt = "No cell is of a parameter the recovery audit calls identifiable"
    if outside:
        txt += ". Outside: " + ", ".join(
            f"{r['parameter']} at {_cond(r['vision'], r['amplitude_deg'])} (z = {_f(r['z'], 3)})"
            for r in outside
        )
    txt += "."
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


# ------------------------------------------------------------------ decisions: text
def what_the_data_say(
    anova: Sequence[Mapping],
    audit: Sequence[Mapping],
    recovery: Sequence[Mapping],
    check_share: float,
    *,
    alpha: float,
    n_se: float,
    reference_variant: str = REFERENCE_VARIANT,
) -> list[Sentence]:
    """Sentences on one cohort generated from its tables: the effects significant after
    Holm's correction at ``alpha`` (reference variant), the variant comparison, the
    nesting check, what the recovery audit says, and the Table 2 check."""
    out: list[Sentence] = []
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
                f"With variant {ref}, significant after Holm's correction at α = {alpha:g}: "
                + "; ".join(parts)
                + ".",
                {
                    "variant": ref,
                    "alpha": alpha,
                    "effects": [(r["parameter"], r["test"], _num(r["p_holm"])) for r in sig],
                },
            )
        )
    by = {r["variant"]: r for r in audit}
    for r in audit:
        if r["variant"] == r["reference"] or not math.isfinite(_num(r["wilcoxon_p"])):
            continue
        d = _num(r["median_difference"])
        word = "worse" if d > 0 else "better"
        significant = _num(r["wilcoxon_p"]) < alpha
        base = by[r["reference"]]
        out.append(
            Sentence(
                "variant_comparison",
                f"Variant {r['variant']} fits {'' if significant else 'not significantly '}"
                f"{word} than {r['reference']} (mean error {_f(r['mean_error'], 3)} against "
                f"{_f(base['mean_error'], 3)}, Wilcoxon {_peq(r['wilcoxon_p'])}; mean AIC "
                f"{_f(r['mean_aic'], 4)} against {_f(base['mean_aic'], 4)}).",
                {
                    "variant": r["variant"],
                    "reference": r["reference"],
                    "median_difference": d,
                    "p": _num(r["wilcoxon_p"]),
                    "significant": significant,
                },
            )
        )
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
    own = [
        r
        for r in recovery
        if r["variant"] == ref and _num(r["noise_factor"]) == 1.0 and r["subset"] == "all"
    ]
    if own:
        good = [r["parameter"] for r in own if _true(r["identifiable"])]
        bad = [r["parameter"] for r in own if not _true(r["identifiable"])]
        out.append(
            Sentence(
                "recovery_own",
                f"Recovery at the cohort's own marker noise (variant {ref}): identifiable "
                + (", ".join(good) if good else "none")
                + "; not identifiable "
                + (", ".join(bad) if bad else "none")
                + ".",
                {"variant": ref, "identifiable": good, "not_identifiable": bad},
            )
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
                "table2_check",
                f"Table 2 check: {100 * check_share:.0f}% of the identifiable cell means lie "
                f"within {n_se:g} standard errors of the paper's (target at least 90%).",
                {"share": check_share, "n_se": n_se},
            )
        )
    return out


def methods(config: Mapping) -> dict:
    """The numbers the methods text states, from the run's settings (config sections as
    plain data; a missing section is its settings class's defaults)."""
    from ..config import build
    from ..fitting import FitSettings
    from ..frf import FRFSettings
    from ..ingest import IngestSettings
    from ..stimulus import PRTSStimulus

    st = build(PRTSStimulus, config.get("stimulus"), "stimulus")
    frf = build(FRFSettings, config.get("frf"), "frf")
    fit = build(FitSettings, config.get("fit"), "fit")
    ingest = build(IngestSettings, config.get("ingest"), "ingest")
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
    }


# ------------------------------------------------------------------ presentation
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
    return env


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    import numpy as np

    from .. import __version__

    out = {"headsway": __version__, "python": platform.python_version(), "numpy": np.__version__}
    for mod in ("scipy", "statsmodels", "numba", "pandas", "matplotlib", "seaborn", "jinja2"):
        try:
            out[mod] = version(mod)
        except PackageNotFoundError:
            out[mod] = "not installed"
    return out


def _cohort_section(
    name: str,
    data: Mapping,
    figures: Mapping[str, str],
    trial_dir: str | None,
    config: Mapping,
    alpha: float,
    n_se: float,
) -> dict:
    from ..cohort import CohortSpec
    from ..config import build
    from ..statistics import RecoverySettings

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
                "figure": figures.get(f"parameters_{v}"),
            }
        )
    recovery = []
    syn = (config.get("cohorts", {}).get(name) or {}).get("synthetic")
    made_by = CohortSpec.from_mapping(syn).head_variant if syn is not None else None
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
    rs = build(RecoverySettings, config.get("recovery"), "recovery")
    pngs = sorted(Path(trial_dir).glob("*.png")) if trial_dir and Path(trial_dir).is_dir() else []
    ex = data["excluded"]
    return {
        "name": name,
        "n_fit": n_fit,
        "n_subjects": len(subjects),
        "n_excluded": len(ex),
        "say": say,
        "fig6": figures.get("fig6_head_frf"),
        "variants": variants,
        "audit": audit_table(st.get("audit", [])),
        "paired_errors": figures.get("paired_errors"),
        "recovery": recovery,
        "recovery_rule": rs,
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
    }


def write_report(
    out_html: str,
    *,
    config: Mapping,
    fits: Mapping[str, Mapping[str, str]],
    excluded: str,
    statistics: Mapping[str, Mapping[str, str]],
    between: str,
    fig5: str,
    figures: Mapping[str, Mapping[str, str]],
    trial_figures: Mapping[str, str],
) -> None:
    """Write ``results/report.html``.

    Parameters
    ----------
    config
        The run's configuration, every section complete (shown and hashed).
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
    import yaml

    from ..config import build
    from ..statistics import StatisticsSettings

    config_text = yaml.safe_dump(dict(config), sort_keys=True)
    stats = build(StatisticsSettings, config.get("statistics"), "statistics")
    alpha, n_se = stats.alpha, stats.table2_n_se
    excl = read_rows(excluded)
    cohorts = [
        _cohort_section(
            c,
            load_cohort(by_v, statistics[c], [r for r in excl if r["cohort"] == c]),
            figures.get(c, {}),
            trial_figures.get(c),
            config,
            alpha,
            n_se,
        )
        for c, by_v in fits.items()
    ]
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    context = {
        "now": now,
        "versions": ", ".join(f"{k} {v}" for k, v in _versions().items()),
        "config_sha": hashlib.sha256(config_text.encode()).hexdigest(),
        "code_sha": package_hash(),
        "config_text": config_text,
        "variant_names": ", ".join(next(iter(fits.values()), {})),
        "methods": methods(config),
        "fig5": fig5,
        "alpha": alpha,
        "reference_variant": REFERENCE_VARIANT,
        "cohorts": cohorts,
        "between": between_table(read_rows(between), alpha),
        "between_comments": read_comments(between),
        "css": (TEMPLATES / "report.css").read_text(encoding="utf-8"),
    }
    html = _environment().get_template("report.html.j2").render(**context)
    with atomic_write(out_html) as f:
        f.write(html)
