"""The workflow rule ``frf_statistics``: :func:`frf_statistics`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ...experiment.design import PAPER_DESIGN, Design
from ...formats.exclusion import read_exclusion
from ...formats.frf_table import read_frf_table
from ...formats.rows import write_rows
from ...statistics.frftables import COLUMNS, cohort_frf_tables
from ...statistics.frftrials import assemble
from ...statistics.settings import FRFStatisticsSettings, StatisticsSettings


def frf_records(records: Sequence[Mapping]) -> list[dict]:
    """Per trial (``trial, subject, vision, amplitude_deg, path`` of its FRF table): the
    band FRFs, or ``excluded`` with the reason."""
    out = []
    for r in records:
        ident = {
            "trial": str(r["trial_id"]),
            "subject": str(r["subject"]),
            "vision": str(r["vision"]),
            "amplitude_deg": float(r["amplitude_deg"]),
        }
        rec = read_exclusion(r["path"])
        if rec is not None:
            out.append({**ident, "excluded": f"{rec[0]}: {rec[1]}"})
            continue
        _, segs = read_frf_table(r["path"])
        freq = next(iter(segs.values()))["freq_hz"] if segs else []
        out.append({**ident, "freq_hz": freq, "H": {k: v["H"] for k, v in segs.items()}})
    return out


def frf_statistics(
    records: Sequence[Mapping],
    reference_records: Sequence[Mapping],
    out: Mapping[str, str],
    *,
    cohort: str,
    reference: str,
    frf_statistics: FRFStatisticsSettings,
    statistics: StatisticsSettings,
    design: Design = PAPER_DESIGN,
) -> None:
    """Rule ``frf_statistics``: a cohort's model-free FRF statistics
    (:func:`headsway.statistics.frftables.cohort_frf_tables`): ``out`` maps ``frf_bands``,
    ``frf_differences``, ``frf_cohort_tests`` and ``trial_scores`` to their TSVs."""
    alpha = statistics.alpha
    own = assemble(frf_records(records), frf_statistics.segments)
    ref = (
        own
        if cohort == reference
        else assemble(frf_records(reference_records), frf_statistics.segments)
    )
    tabs = cohort_frf_tables(own, cohort, ref, reference, frf_statistics, alpha, design)
    for name, rows in tabs.items():
        write_rows(out[name], COLUMNS[name], rows)
