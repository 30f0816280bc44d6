"""The workflow rule ``figure_frf_between``: :func:`figure_frf_between`."""

from __future__ import annotations

from ...figures.frf import difference_band_figure
from ...figures.style import save
from ...formats.rows import read_table
from ...statistics.frftables import COLUMNS


def figure_frf_between(differences: str, out_stem: str) -> None:
    """Rule ``figure_frf_between``: the between-cohort PIR difference bands."""
    rows = read_table(differences, COLUMNS["frf_differences"])
    save(difference_band_figure(rows, "Between cohorts: PIR differences (95% bands)"), out_stem)
