"""The workflow rule ``angles``: :func:`angles`."""

from __future__ import annotations

from collections.abc import Mapping

from ...data.angles import angles_file
from ...data.ingest import QualityError
from ...experiment.stimulus import PRTSStimulus
from ...formats.exclusion import write_exclusion
from .common import excluded_inputs


def angles(
    uniform: str, out_angles: str, *, stimulus: PRTSStimulus, amplitude_deg: float, meta: Mapping
) -> None:
    """Rule ``angles``: the angles table of one ingested trial (or its exclusion)."""
    rec = excluded_inputs(uniform)
    if rec is not None:
        write_exclusion(out_angles, *rec)
        return
    try:
        angles_file(
            uniform,
            out_angles,
            stimulus,
            float(amplitude_deg),
            extra_meta=dict(meta),
        )
    except QualityError as exc:
        write_exclusion(out_angles, "angles", str(exc))
