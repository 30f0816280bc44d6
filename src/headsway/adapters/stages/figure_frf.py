"""The workflow rule ``figure_frf``: :func:`figure_frf`."""

from __future__ import annotations

from collections.abc import Sequence

from ...figures.frf import cohort_frf_figure, difference_band_figure
from ...figures.style import save
from ...formats.exclusion import read_exclusion
from ...formats.frf_table import read_frf_table
from ...formats.rows import read_table
from ...statistics.frftables import COLUMNS
from .common import path_list


def figure_frf(
    cohort: str,
    frfs: str | Sequence[str],
    out_stem: str,
    bands: str | None = None,
    differences: str | None = None,
    out_differences: str | None = None,
) -> None:
    """Rule ``figure_frf``: a cohort's Fig. 6 analogue from its trials' FRF tables
    (excluded ones skipped) with the confidence bands of its means (``frf_bands``), and
    the difference bands of its paired comparisons (``frf_differences``)."""
    trials = []
    for p in path_list(frfs):
        if read_exclusion(p) is not None:
            continue
        meta, segs = read_frf_table(p)
        h = segs["head"]
        trials.append(
            {
                "vision": meta.get("vision"),
                "amplitude_deg": float(meta["amplitude_deg"]),
                "freq_hz": h["freq_hz"],
                "H": h["H"],
                "coherence": h["coherence"],
            }
        )
    by: dict = {}
    if bands:
        for r in read_table(bands, COLUMNS["frf_bands"]):
            if (r["segment"], r["domain"], r["kind"]) != ("head", "frf", "confidence"):
                continue
            if r["lower"] == "":
                continue
            d = by.setdefault((r["vision"], float(r["amplitude_deg"])), {})
            lo, hi = d.setdefault(r["quantity"], ([], []))
            lo.append(float(r["lower"]))
            hi.append(float(r["upper"]))
    title = f"Cohort {cohort}: head-in-space FRF"
    save(cohort_frf_figure(trials, title, by), out_stem)
    if differences and out_differences:
        rows = read_table(differences, COLUMNS["frf_differences"])
        title = f"Cohort {cohort}: paired differences of the PIR (95% simultaneous bands)"
        save(difference_band_figure(rows, title), out_differences)
