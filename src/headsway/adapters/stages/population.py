"""The workflow rule ``population``: :func:`population`."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ...experiment.frf import FRFSettings
from ...experiment.stimulus import PRTSStimulus
from ...formats.angles_table import read_angles_table
from ...formats.fits import read_fit_table, write_population_model
from ...formats.names import trial_id
from ...formats.rows import write_rows
from ...model.analysis import prepare_table
from ...model.parameters import PARAM_NAMES, Anthropometrics
from ...model.variants import Variants
from ...statistics.coordinates import PopulationTrial
from ...statistics.hierarchical import hierarchical
from ...statistics.population import (
    CONTRAST_COLUMNS,
    POPULATION_COLUMNS,
    SUBJECT_COLUMNS,
    UNDEFINED_RATIO,
    condition_rows,
    contrast_rows,
    subject_rows,
)
from ...statistics.settings import PopulationSettings, StatisticsSettings
from ...statistics.tables import usable_fits
from ...statistics.two_stage import two_stage
from .common import path_list


def population(
    fits_tsv: str,
    out_values: str,
    out_contrasts: str,
    out_subjects: str,
    out_model: str,
    *,
    variant: str,
    variants: Variants,
    anthropometrics: Anthropometrics,
    stimulus: PRTSStimulus,
    frf: FRFSettings,
    statistics: StatisticsSettings,
    population: PopulationSettings,
    angles: str | Sequence[str] = (),
) -> None:
    """Rule ``population``: the population values of one cohort and variant, hierarchical
    and two-stage (:mod:`headsway.statistics.population`), their contrasts, the shrunken trials and
    the fitted model (for the comparison between cohorts).  Every fitted trial's own
    likelihood enters the hierarchical model (its angles table among ``angles``); the
    two-stage reference averages the fits the statistics use
    (:func:`headsway.statistics.tables.usable_fits`)."""
    v = variants[variant]
    alpha = statistics.alpha
    paths = path_list(angles)
    by_id = {Path(p).name.removesuffix(".tsv.gz"): p for p in paths}
    rows = read_fit_table(fits_tsv)
    if not rows:
        note = [f"variant {variant}: no fitted trials, no population values"]
        write_rows(out_values, POPULATION_COLUMNS, [], note)
        write_rows(out_contrasts, CONTRAST_COLUMNS, [], note)
        write_rows(out_subjects, SUBJECT_COLUMNS, [], note)
        write_population_model(out_model, {"hierarchical": None, "two_stage": None})
        return
    ts = two_stage(usable_fits(rows, v, variants)[0], v, population)
    two = (
        f"two-stage: {len(ts.subjects)} subjects, {population.resamples} resamples; alpha {alpha:g}"
    )
    if variant not in population.hierarchical_variants:
        note = [
            f"variant {variant}; hierarchical: not run (population.hierarchical_variants); {two}"
        ]
        write_rows(out_values, POPULATION_COLUMNS, condition_rows(ts, alpha), note)
        write_rows(out_contrasts, CONTRAST_COLUMNS, contrast_rows(ts, alpha), note)
        write_rows(out_subjects, SUBJECT_COLUMNS, [], note)
        write_population_model(
            out_model, {"hierarchical": None, "two_stage": ts.to_json_dict(population)}
        )
        return
    trials = []
    for r in rows:
        tid = trial_id(r["subject"], r["vision"], float(r["amplitude_deg"]), int(r["trial"]))
        if tid not in by_id:
            raise ValueError(f"{fits_tsv}: trial {tid} has no angles table among the inputs")
        prepared = prepare_table(read_angles_table(by_id[tid]), stimulus, frf)
        trials.append(
            PopulationTrial(
                r["subject"],
                r["vision"],
                float(r["amplitude_deg"]),
                prepared.objective(v, anthropometrics),
                {k: float(r[k]) for k in PARAM_NAMES},
                int(r["trial"]),
            )
        )
    h = hierarchical(trials, v, population)
    note = [
        f"variant {variant}; hierarchical: {len(h.subjects)} subjects, "
        f"{'converged' if h.converged else 'NOT converged'} after "
        f"{h.n_relinearisations} relinearisations, dispersion {h.dispersion:.4g}; {two}"
    ]
    write_rows(
        out_values, POPULATION_COLUMNS, condition_rows(h, alpha) + condition_rows(ts, alpha), note
    )
    con = contrast_rows(h, alpha) + contrast_rows(ts, alpha)
    undefined = [UNDEFINED_RATIO] if any(r["ratio"] != r["ratio"] for r in con) else []
    write_rows(out_contrasts, CONTRAST_COLUMNS, con, note + undefined)
    write_rows(out_subjects, SUBJECT_COLUMNS, subject_rows(h, alpha), note)
    write_population_model(
        out_model, {"hierarchical": h.to_json_dict(), "two_stage": ts.to_json_dict(population)}
    )
