"""The workflow rule ``statistics``: :func:`statistics`."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from ...experiment.design import PAPER_DESIGN, Design
from ...formats.fits import read_fit_table
from ...formats.rows import read_rows, write_rows
from ...formats.sheets import read_truth_table
from ...model.variants import Variants
from ...statistics.settings import RecoverySettings, StatisticsSettings
from ...statistics.tables import COLUMNS, cohort_tables
from ...twin.spec import CohortSpec


def statistics(
    fits: Mapping[str, str],
    out_dir: str,
    *,
    variants: Variants,
    truth: str | None = None,
    synthetic: CohortSpec | None = None,
    refits: str | None = None,
    intervals: Mapping[str, str] | None = None,
    recovery: RecoverySettings,
    statistics: StatisticsSettings,
    design: Design = PAPER_DESIGN,
) -> None:
    """Rule ``statistics``: the statistics tables of one cohort
    (:func:`headsway.statistics.tables.cohort_tables`) as ``{out_dir}/{table}.tsv``."""
    own = None
    if synthetic is not None:
        own = synthetic.marker_noise_mm
    tabs = cohort_tables(
        {v: read_fit_table(p) for v, p in fits.items()},
        variants,
        truth=read_truth_table(truth) if truth else None,
        own_noise_mm=own,
        refits=read_rows(refits) if refits else (),
        intervals={v: read_rows(p) for v, p in (intervals or {}).items()},
        recovery_settings=recovery,
        statistics_settings=statistics,
        design=design,
    )
    for name, rows in tabs.items():
        write_rows(Path(out_dir) / f"{name}.tsv", COLUMNS[name], rows)
