"""The workflow rule ``ingest``: :func:`ingest`."""

from __future__ import annotations

from collections.abc import Mapping

from ...data.ingest import IngestSettings, QualityError, ingest_file
from ...data.raw import RawFormat
from ...formats.exclusion import write_exclusion
from ...formats.sheets import exclusion_of


def ingest(
    raw_path: str,
    out_uniform: str,
    out_quality: str,
    *,
    raw_format: RawFormat,
    ingest: IngestSettings,
    meta: Mapping,
    exclude: str = "",
) -> None:
    """Rule ``ingest``: one raw trial onto a uniform time base (or its exclusion
    records)."""
    exclude = exclusion_of(exclude)  # a boolean or a reason, as in the sheet
    if exclude:
        reason = "excluded in the sample sheet" + ("" if exclude == "yes" else f": {exclude}")
        write_exclusion(out_uniform, "sheet", reason)
        write_exclusion(out_quality, "sheet", reason)
        return
    try:
        ingest_file(
            raw_path,
            out_uniform,
            out_quality,
            raw_format,
            ingest,
            extra_meta=dict(meta),
        )
    except QualityError as exc:
        write_exclusion(out_uniform, "ingest", str(exc))
        write_exclusion(out_quality, "ingest", str(exc))
