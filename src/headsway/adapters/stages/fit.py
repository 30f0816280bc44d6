"""The workflow rule ``fit``: :func:`fit`."""

from __future__ import annotations

from collections.abc import Sequence

from ...experiment.frf import FRFSettings
from ...experiment.stimulus import PRTSStimulus
from ...formats.angles_table import read_angles_table
from ...formats.exclusion import read_exclusion, write_exclusion
from ...formats.fits import read_fit_json, write_fit_json
from ...model.analysis import fit_record
from ...model.fit_settings import FitSettings
from ...model.parameters import Anthropometrics
from ...model.variants import Variants
from .common import excluded_inputs


def fit(
    angles_path: str,
    out_json: str,
    *,
    variant: str,
    variants: Variants,
    fit: FitSettings,
    anthropometrics: Anthropometrics,
    stimulus: PRTSStimulus,
    frf: FRFSettings,
    nested_json: str | None = None,
    partner_angles: str | Sequence[str] = (),
) -> None:
    """Rule ``fit``: one variant fitted to one trial (:func:`headsway.model.analysis.fit_record`);
    a nesting variant is warm-started from the nested variant's fit (``nested_json``);
    the fit predicts the trials ``partner_angles`` (the same subject and vision at the
    other amplitudes; excluded ones are skipped)."""
    rec = excluded_inputs(angles_path, *([nested_json] if nested_json else []))
    if rec is not None:
        write_exclusion(out_json, *rec)
        return
    paths = [partner_angles] if isinstance(partner_angles, str) else list(partner_angles)
    partners = [read_angles_table(p) for p in paths if read_exclusion(p) is None]
    record = fit_record(
        read_angles_table(angles_path),
        variant,
        variants,
        stimulus=stimulus,
        frf=frf,
        settings=fit,
        anthro=anthropometrics,
        nested=read_fit_json(nested_json) if nested_json else None,
        partners=partners,
    )
    write_fit_json(out_json, record)
