"""The workflow rule ``excluded``: :func:`excluded`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ...formats.exclusion import read_exclusion
from ...formats.rows import write_rows


def excluded(records: Sequence[Mapping], out_tsv: str) -> None:
    """Rule ``excluded``: ``results/excluded.tsv``, cohort, trial identity, stage and
    reason of every excluded trial.  ``records`` hold ``cohort, subject, vision,
    amplitude_deg, trial`` and ``path`` (the trial's last per-trial output, an exclusion
    record or not)."""
    cols = ("cohort", "subject", "vision", "amplitude_deg", "trial", "stage", "reason")
    rows = []
    for r in records:
        rec = read_exclusion(r["path"])
        if rec is None:
            continue
        rows.append(
            {
                **{k: r[k] for k in cols[:5]},
                "amplitude_deg": f"{float(r['amplitude_deg']):g}",
                "trial": str(r["trial"]),
                "stage": rec[0],
                "reason": rec[1],
            }
        )
    write_rows(out_tsv, cols, rows)
