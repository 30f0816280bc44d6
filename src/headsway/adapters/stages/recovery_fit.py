"""The workflow rule ``recovery_fit``: :func:`recovery_fit`."""

from __future__ import annotations

from collections.abc import Sequence

from ...data.ingest import IngestSettings
from ...experiment.frf import FRFSettings
from ...experiment.stimulus import PRTSStimulus
from ...formats.fits import RECOVERY_COLUMNS
from ...formats.rows import write_rows
from ...model.fit_settings import FitSettings
from ...model.parameters import Anthropometrics
from ...model.time_domain import time_domain_kernel
from ...model.variants import Variants
from ...numerics.parallel import map_processes
from ...twin.recovery import refit_subject
from ...twin.spec import CohortSpec


def _refit(args) -> list[dict]:
    """One subject at one noise level (a worker of :func:`recovery_fit`)."""
    spec, subject, factor, kw = args
    return refit_subject(spec, subject, factor, **kw)


def recovery_fit(
    synthetic: CohortSpec,
    noise_factor: float,
    out_tsv: str,
    *,
    variants: Variants,
    names: Sequence[str],
    fit: FitSettings,
    anthropometrics: Anthropometrics,
    stimulus: PRTSStimulus,
    ingest: IngestSettings,
    frf: FRFSettings,
    threads: int = 1,
) -> None:
    """Rule ``recovery_fit``: refit every subject of a synthetic cohort at
    ``noise_factor`` x its marker noise (:func:`headsway.twin.recovery.refit_subject`); one
    row per trial and variant, in subject order whatever ``threads`` (worker
    processes)."""
    factor = float(noise_factor)
    kw = dict(
        stimulus=stimulus,
        variants=variants,
        names=list(names),
        settings=fit,
        anthro=anthropometrics,
        ingest_settings=ingest,
        frf=frf,
    )
    jobs = [(synthetic, s, factor, kw) for s in range(synthetic.n_subjects)]
    # the compiled simulator is loaded once, before the workers fork
    parts = map_processes(_refit, jobs, threads, preload=time_domain_kernel)
    mm = synthetic.marker_noise_mm * factor
    rows = [dict(r, noise_factor=factor, marker_noise_mm=mm) for part in parts for r in part]
    write_rows(out_tsv, RECOVERY_COLUMNS, rows)
