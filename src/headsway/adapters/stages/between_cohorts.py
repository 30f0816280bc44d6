"""The workflow rule ``between_cohorts``: :func:`between_cohorts`."""

from __future__ import annotations

from collections.abc import Mapping

from ...formats.fits import read_fit_table
from ...formats.rows import write_rows
from ...model.variants import Variants
from ...statistics.settings import StatisticsSettings
from ...statistics.tables import COLUMNS
from ...statistics.tables import between_cohorts as between


def between_cohorts(
    fits: Mapping[str, Mapping[str, str]],
    out_tsv: str,
    *,
    variants: Variants,
    reference: str,
    statistics: StatisticsSettings,
) -> None:
    """Rule ``between_cohorts``: ``results/statistics/between_cohorts.tsv``, mixed models
    across the cohorts."""
    if len(fits) < 2:
        write_rows(out_tsv, COLUMNS["between"], [], ["one cohort: no between-cohort comparison"])
        return
    rows = between(
        {c: {v: read_fit_table(p) for v, p in by.items()} for c, by in fits.items()},
        variants,
        reference,
        statistics,
    )
    write_rows(out_tsv, COLUMNS["between"], rows)
