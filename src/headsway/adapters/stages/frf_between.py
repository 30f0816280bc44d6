"""The workflow rule ``frf_between``: :func:`frf_between`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ...formats.rows import read_table, write_rows
from ...statistics.frfbetween import between_frf_tables, final_tests
from ...statistics.frftables import COHORT_TEST_COLUMNS, COLUMNS
from ...statistics.frftrials import assemble
from ...statistics.settings import FRFStatisticsSettings, StatisticsSettings
from .frf_statistics import frf_records


def frf_between(
    records: Mapping[str, Sequence[Mapping]],
    cohort_tests: Sequence[str],
    out_tests: str,
    out_differences: str,
    *,
    reference: str,
    frf_statistics: FRFStatisticsSettings,
    statistics: StatisticsSettings,
) -> None:
    """Rule ``frf_between``: ``results/statistics/frf_tests.tsv`` (every cohort's tests
    and the between-cohort ones, Holm-corrected together) and
    ``results/statistics/frf_differences.tsv`` (the between-cohort difference bands)."""
    alpha = statistics.alpha
    rows = [r for p in cohort_tests for r in read_table(p, COHORT_TEST_COLUMNS)]
    trials = {c: assemble(frf_records(rs), frf_statistics.segments) for c, rs in records.items()}
    tests, diffs = between_frf_tables(trials, reference, frf_statistics, alpha)
    write_rows(out_tests, COLUMNS["frf_tests"], final_tests([*rows, *tests], alpha))
    comments = [] if len(records) > 1 else ["one cohort: no between-cohort comparison"]
    write_rows(out_differences, COLUMNS["frf_differences"], diffs, comments)
