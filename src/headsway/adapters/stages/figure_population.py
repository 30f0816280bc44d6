"""The workflow rule ``figure_population``: :func:`figure_population`."""

from __future__ import annotations

from ...figures.population import population_contrast_figure, population_figure
from ...figures.style import save
from ...formats.rows import read_rows


def figure_population(
    cohort: str,
    values: str,
    contrasts: str,
    out_stem: str,
    out_contrasts_stem: str,
    *,
    variant: str,
    alpha: float,
) -> None:
    """Rule ``figure_population``: forest plots of a cohort's population values and
    contrasts of one variant (:func:`headsway.figures.population.population_figure`)."""
    title = f"Cohort {cohort}, variant {variant}: population values"
    save(population_figure(read_rows(values), title), out_stem)
    title = f"Cohort {cohort}, variant {variant}: contrasts"
    save(population_contrast_figure(read_rows(contrasts), title, alpha), out_contrasts_stem)
