"""The workflow rule ``statistics``: :func:`statistics`."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from ...formats.fits import read_fit_table
from ...formats.rows import read_rows, write_rows
from ...formats.sheets import read_truth_table
from ...statistics.settings import RecoverySettings, StatisticsSettings
from ...statistics.tables import COLUMNS, cohort_tables
from ...twin.spec import CohortSpec
from ..config import build
from ..config import variants as build_variants


def statistics(
    fits: Mapping[str, str],
    out_dir: str,
    *,
    variants: Mapping,
    truth: str | None = None,
    synthetic: Mapping | None = None,
    refits: str | None = None,
    intervals: Mapping[str, str] | None = None,
    recovery: Mapping,
    settings: Mapping,
) -> None:
    """Rule ``statistics``: the statistics tables of one cohort
    (:func:`headsway.statistics.tables.cohort_tables`) as ``{out_dir}/{table}.tsv``."""

    own = None
    if synthetic is not None:
        own = CohortSpec.from_mapping(synthetic).marker_noise_mm
    tabs = cohort_tables(
        {v: read_fit_table(p) for v, p in fits.items()},
        build_variants(variants),
        truth=read_truth_table(truth) if truth else None,
        own_noise_mm=own,
        refits=read_rows(refits) if refits else (),
        intervals={v: read_rows(p) for v, p in (intervals or {}).items()},
        recovery_settings=build(RecoverySettings, recovery, "recovery"),
        statistics_settings=build(StatisticsSettings, settings, "statistics"),
    )
    for name, rows in tabs.items():
        write_rows(Path(out_dir) / f"{name}.tsv", COLUMNS[name], rows)
