"""The HTML report: every cohort's section (its first screen of key findings beside the
headline figure, then the folded sections), the provenance (versions, settings, data and
code hashes), rendered with the Jinja2 templates and style sheet of ``templates/``."""

from __future__ import annotations

import base64
import datetime as _dt
import hashlib
import math
import platform
from collections.abc import Mapping, Sequence
from pathlib import Path

from ..figures.style import COLOUR_NAMES, amp_colour
from ..formats.files import atomic_write
from ..formats.provenance import package_hash
from ..formats.rows import read_comments, read_rows
from ..model.parameters import REFERENCE_VARIANT
from .format import (
    Sentence,
    Table,
    _by_role,
    _f,
    _num,
)
from .sentences import (
    design_sentence,
    frf_test_sentence,
    methods,
    trial_score_sentence,
    unreliable_population_sentence,
    what_the_data_say,
)
from .tables import (
    anova_table,
    audit_table,
    between_table,
    check_summary,
    data_rows,
    frf_band_notes,
    frf_tests_table,
    load_cohort,
    population_between_table,
    population_contrasts_table,
    population_table,
    recovery_table,
    table2_table,
)

__all__ = ["LONG_TABLE_ROWS", "TEMPLATES", "write_report"]


TEMPLATES = Path(__file__).with_name("templates")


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
    from ..twin.spec import CohortSpec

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
        "design": design_sentence(st.get("table2", []), st.get("anova", [])),
        "amp_legend": ", ".join(
            f"{a:g} deg {COLOUR_NAMES[amp_colour(a)]}"
            for a in sorted({_num(r["amplitude_deg"]) for r in st.get("table2", [])} or {0.5, 1.0})
        ),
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
