"""The workflow rule ``simulate_cohort``: :func:`simulate_cohort`."""

from __future__ import annotations

from pathlib import Path

from ...experiment.stimulus import PRTSStimulus
from ...twin.cohort import generate_cohort
from ...twin.spec import CohortSpec


def simulate_cohort(
    synthetic: CohortSpec,
    stimulus: PRTSStimulus,
    out_sheet: str,
    out_truth: str,
    out_raw_dir: str,
    threads: int = 1,
) -> None:
    """Rule ``simulate_cohort``: generate a synthetic cohort
    (:func:`headsway.twin.cohort.generate_cohort`) into the workflow's layout: ``trials.tsv``,
    ``truth.tsv`` and ``raw/`` in one directory."""
    out = Path(out_sheet).parent
    if (Path(out_truth), Path(out_raw_dir)) != (out / "truth.tsv", out / "raw"):
        raise ValueError(f"cohort outputs must be {out}/trials.tsv, truth.tsv and raw/")
    generate_cohort(
        synthetic,
        out,
        stimulus=stimulus,
        threads=threads,
    )
