"""The workflow rule ``report``: :func:`report`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from ...report.render import write_report
from ..config import Settings


def report(
    out_html: str,
    *,
    config: Mapping,
    settings: Settings,
    fits: Mapping[str, Mapping[str, str]],
    excluded: str,
    statistics: Mapping[str, Mapping[str, str]],
    between: str,
    fig5: str,
    figures: Sequence[str],
    trial_figures: Sequence[str],
    frf_tests: str | None = None,
    frf_between_figure: str | None = None,
    data: Mapping[str, Mapping] | None = None,
    population: Mapping[str, Mapping[str, Mapping[str, str]]] | None = None,
    population_between: str | None = None,
) -> None:
    """Rule ``report``: the self-contained HTML report
    (:func:`headsway.report.render.write_report`).

    ``figures`` are the cohorts' summary PNGs (``results/figures/{cohort}/{name}.png``),
    ``trial_figures`` the cohorts' per-trial figure folders."""
    by_cohort: dict[str, dict[str, str]] = {}
    for f in figures:
        p = Path(f)
        by_cohort.setdefault(p.parent.name, {})[p.stem] = f
    write_report(
        out_html,
        config=config,
        settings=settings,
        fits=fits,
        excluded=excluded,
        statistics=statistics,
        between=between,
        fig5=fig5,
        figures=by_cohort,
        trial_figures={Path(d).parent.name: d for d in trial_figures},
        frf_tests=frf_tests,
        frf_between_figure=frf_between_figure,
        data=data,
        population=population,
        population_between=population_between,
    )
