"""One function per workflow rule, named after it: paths in, outputs written atomically.

The workflow's scripts call these with ``snakemake.input``, ``output`` and ``params``;
nothing here imports Snakemake.  Settings arrive as plain data (a config section, every
key filled in: :func:`headsway.adapters.config.section`) and are built into the package's
settings objects once, here, by :func:`headsway.adapters.config.build`.

A trial excluded in its sample sheet, or failing a data-quality check
(:class:`~headsway.data.ingest.QualityError`), gets an *exclusion record* in place of each of
its per-trial outputs (:func:`headsway.formats.exclusion.write_exclusion`), which later stages pass on,
so the rest of the cohort goes on and the exclusion is listed with its reason.  Any
other error (an unreadable file, wrong units, a wrong setting) stops the job with a
message naming the file.

Each rule's code hash follows what its function here can import
(:mod:`headsway.formats.provenance`), so the imports that a stage needs stay inside its function:
the module level imports only the file formats.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from ..formats.exclusion import read_exclusion, write_exclusion
from ..formats.fits import FIT_COLUMNS
from ..formats.sheets import exclusion_of

__all__ = [
    "RECOVERY_COLUMNS",
    "angles",
    "between_cohorts",
    "collect_fits",
    "collect_recovery",
    "excluded",
    "figure_errors",
    "figure_frf",
    "figure_frf_between",
    "figure_parameters",
    "figure_population",
    "figure_prts",
    "figure_recovery",
    "figures_trials",
    "fit",
    "frf",
    "frf_between",
    "frf_statistics",
    "ingest",
    "population",
    "population_between",
    "recovery_fit",
    "report",
    "simulate_cohort",
    "statistics",
]


def _excluded_inputs(*paths: str) -> tuple[str, str] | None:
    for p in paths:
        rec = read_exclusion(p)
        if rec is not None:
            return rec
    return None


def _paths(paths: str | Sequence[str]) -> list[str]:
    """A list of paths from a command line's ``NAME=PATH`` words (one word: a string)."""
    return [paths] if isinstance(paths, str) else list(paths)


# ------------------------------------------------------------------ per trial
def simulate_cohort(
    synthetic: Mapping,
    stimulus: Mapping,
    out_sheet: str,
    out_truth: str,
    out_raw_dir: str,
    threads: int = 1,
) -> None:
    """Rule ``simulate_cohort``: generate a synthetic cohort
    (:func:`headsway.twin.cohort.generate_cohort`) into the workflow's layout: ``trials.tsv``,
    ``truth.tsv`` and ``raw/`` in one directory."""
    from ..experiment.stimulus import PRTSStimulus
    from ..twin.cohort import generate_cohort
    from ..twin.spec import CohortSpec
    from .config import build

    out = Path(out_sheet).parent
    if (Path(out_truth), Path(out_raw_dir)) != (out / "truth.tsv", out / "raw"):
        raise ValueError(f"cohort outputs must be {out}/trials.tsv, truth.tsv and raw/")
    generate_cohort(
        CohortSpec.from_mapping(synthetic),
        out,
        stimulus=build(PRTSStimulus, stimulus, "stimulus"),
        threads=threads,
    )


def ingest(
    raw_path: str,
    out_uniform: str,
    out_quality: str,
    *,
    raw_format: Mapping,
    settings: Mapping,
    meta: Mapping,
    exclude: str = "",
) -> None:
    """Rule ``ingest``: one raw trial onto a uniform time base (or its exclusion
    records)."""
    from ..data.ingest import IngestSettings, QualityError, ingest_file
    from ..data.raw import RawFormat
    from .config import build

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
            build(RawFormat, raw_format, "raw_format"),
            build(IngestSettings, settings, "ingest"),
            extra_meta=dict(meta),
        )
    except QualityError as exc:
        write_exclusion(out_uniform, "ingest", str(exc))
        write_exclusion(out_quality, "ingest", str(exc))


def angles(
    uniform: str, out_angles: str, *, stimulus: Mapping, amplitude_deg: float, meta: Mapping
) -> None:
    """Rule ``angles``: the angles table of one ingested trial (or its exclusion)."""
    from ..data.angles import angles_file
    from ..data.ingest import QualityError
    from ..experiment.stimulus import PRTSStimulus
    from .config import build

    rec = _excluded_inputs(uniform)
    if rec is not None:
        write_exclusion(out_angles, *rec)
        return
    try:
        angles_file(
            uniform,
            out_angles,
            build(PRTSStimulus, stimulus, "stimulus"),
            float(amplitude_deg),
            extra_meta=dict(meta),
        )
    except QualityError as exc:
        write_exclusion(out_angles, "angles", str(exc))


def frf(angles_path: str, out_frf: str, *, stimulus: Mapping, settings: Mapping) -> None:
    """Rule ``frf``: FRFs of legs, trunk, head and head-to-trunk with coherence and 95%
    bounds (:func:`headsway.formats.frf_table.write_frf_table`)."""
    from ..experiment.frf import FRFPlan, FRFSettings
    from ..experiment.stimulus import PRTSStimulus
    from ..formats.angles_table import read_angles_table
    from ..formats.frf_table import write_frf_table
    from .config import build

    rec = _excluded_inputs(angles_path)
    if rec is not None:
        write_exclusion(out_frf, *rec)
        return
    tab = read_angles_table(angles_path)
    st = build(PRTSStimulus, stimulus, "stimulus").with_amplitude(tab.amplitude_deg)
    fs = build(FRFSettings, settings, "frf")
    plan = FRFPlan.onset(tab["stimulus_deg"], tab.fs_hz, tab.onset_s(), st, fs.discard_cycles)
    sig = {
        "legs": tab["legs_deg"],
        "trunk": tab["trunk_deg"],
        "head": tab["head_deg"],
        "head_trunk": tab["head_deg"] - tab["trunk_deg"],
    }
    # a head band's noise is what the legs' and trunk's own sway do not explain: they
    # drive the head through the neck, and a model driven by them has that part
    body = (tab["legs_deg"], tab["trunk_deg"])
    reg = {"legs": (), "trunk": (), "head": body, "head_trunk": body}
    write_frf_table(out_frf, tab.meta, {k: plan.frf(v, reg[k]) for k, v in sig.items()})


def fit(
    angles_path: str,
    out_json: str,
    *,
    variant: str,
    variants: Mapping,
    settings: Mapping,
    anthropometrics: Mapping,
    stimulus: Mapping,
    frf: Mapping,
    nested_json: str | None = None,
    partner_angles: str | Sequence[str] = (),
) -> None:
    """Rule ``fit``: one variant fitted to one trial (:func:`headsway.model.analysis.fit_record`);
    a nesting variant is warm-started from the nested variant's fit (``nested_json``);
    the fit predicts the trials ``partner_angles`` (the same subject and vision at the
    other amplitudes; excluded ones are skipped)."""
    from ..experiment.frf import FRFSettings
    from ..experiment.stimulus import PRTSStimulus
    from ..formats.angles_table import read_angles_table
    from ..formats.fits import read_fit_json, write_fit_json
    from ..model.analysis import fit_record
    from ..model.fit_settings import FitSettings
    from ..model.parameters import Anthropometrics
    from .config import build
    from .config import variants as build_variants

    rec = _excluded_inputs(angles_path, *([nested_json] if nested_json else []))
    if rec is not None:
        write_exclusion(out_json, *rec)
        return
    paths = [partner_angles] if isinstance(partner_angles, str) else list(partner_angles)
    partners = [read_angles_table(p) for p in paths if read_exclusion(p) is None]
    record = fit_record(
        read_angles_table(angles_path),
        variant,
        build_variants(variants),
        stimulus=build(PRTSStimulus, stimulus, "stimulus"),
        frf=build(FRFSettings, frf, "frf"),
        settings=build(FitSettings, settings, "fit"),
        anthro=build(Anthropometrics, anthropometrics, "anthropometrics"),
        nested=read_fit_json(nested_json) if nested_json else None,
        partners=partners,
    )
    write_fit_json(out_json, record)


def collect_fits(
    fit_jsons: Sequence[str], out_tsv: str, out_ci: str, *, variant: str, variants: Mapping
) -> None:
    """Rule ``collect_fits``: one row per fitted trial (inputs' order), excluded trials
    left out; and the 95% interval of every fitted parameter of every trial
    (:func:`headsway.model.intervals.trial_intervals`)."""
    from ..formats.fits import fit_row, read_fit_json, write_fit_table
    from ..formats.rows import write_rows
    from ..model.intervals import CI_COLUMNS, trial_intervals
    from ..model.variants import Variant

    v = Variant.from_mapping(variant, variants[variant])
    rows, cis = [], []
    for p in fit_jsons:
        if read_exclusion(p) is not None:
            continue
        rec = read_fit_json(p)
        rows.append(fit_row(rec))
        ident = {k: rows[-1][k] for k in CI_COLUMNS[:4]}
        cis.extend({**ident, **c} for c in trial_intervals(rec, v))
    write_fit_table(out_tsv, rows)
    write_rows(out_ci, CI_COLUMNS, cis)


def excluded(records: Sequence[Mapping], out_tsv: str) -> None:
    """Rule ``excluded``: ``results/excluded.tsv``, cohort, trial identity, stage and
    reason of every excluded trial.  ``records`` hold ``cohort, subject, vision,
    amplitude_deg, trial`` and ``path`` (the trial's last per-trial output, an exclusion
    record or not)."""
    from ..formats.rows import write_rows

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


# ------------------------------------------------------------------ recovery audit
#: Columns of a recovery table (``results/recovery/{cohort}/x{noise}.tsv``).
RECOVERY_COLUMNS = ("noise_factor", "marker_noise_mm", "variant", *FIT_COLUMNS, "excluded")


def _refit(args) -> list[dict]:
    """One subject at one noise level (a worker of :func:`recovery_fit`)."""
    from ..twin.recovery import refit_subject

    spec, subject, factor, kw = args
    return refit_subject(spec, subject, factor, **kw)


def recovery_fit(
    synthetic: Mapping,
    noise_factor: float,
    out_tsv: str,
    *,
    variants: Mapping,
    names: Sequence[str],
    settings: Mapping,
    anthropometrics: Mapping,
    stimulus: Mapping,
    ingest: Mapping,
    frf: Mapping,
    threads: int = 1,
) -> None:
    """Rule ``recovery_fit``: refit every subject of a synthetic cohort at
    ``noise_factor`` x its marker noise (:func:`headsway.twin.recovery.refit_subject`); one
    row per trial and variant, in subject order whatever ``threads`` (worker
    processes)."""
    from ..data.ingest import IngestSettings
    from ..experiment.frf import FRFSettings
    from ..experiment.stimulus import PRTSStimulus
    from ..formats.rows import write_rows
    from ..model.fit_settings import FitSettings
    from ..model.parameters import Anthropometrics
    from ..model.time_domain import time_domain_kernel
    from ..numerics.parallel import map_processes
    from ..twin.spec import CohortSpec
    from .config import build
    from .config import variants as build_variants

    spec = CohortSpec.from_mapping(synthetic)
    factor = float(noise_factor)
    kw = dict(
        stimulus=build(PRTSStimulus, stimulus, "stimulus"),
        variants=build_variants(variants),
        names=list(names),
        settings=build(FitSettings, settings, "fit"),
        anthro=build(Anthropometrics, anthropometrics, "anthropometrics"),
        ingest_settings=build(IngestSettings, ingest, "ingest"),
        frf=build(FRFSettings, frf, "frf"),
    )
    jobs = [(spec, s, factor, kw) for s in range(spec.n_subjects)]
    # the compiled simulator is loaded once, before the workers fork
    parts = map_processes(_refit, jobs, threads, preload=time_domain_kernel)
    mm = spec.marker_noise_mm * factor
    rows = [dict(r, noise_factor=factor, marker_noise_mm=mm) for part in parts for r in part]
    write_rows(out_tsv, RECOVERY_COLUMNS, rows)


def collect_recovery(paths: Sequence[str], out_tsv: str) -> None:
    """Rule ``collect_recovery``: the recovery tables of every noise level in one
    (inputs' order); their columns must agree."""
    from ..formats.rows import read_table, write_rows

    rows = [r for p in paths for r in read_table(p, RECOVERY_COLUMNS)]
    write_rows(out_tsv, RECOVERY_COLUMNS, rows)


# ------------------------------------------------------------------ statistics
def statistics(
    fits: Mapping[str, str],
    out_dir: str,
    *,
    variants: Mapping,
    truth: str | None = None,
    synthetic: Mapping | None = None,
    refits: str | None = None,
    intervals: Mapping[str, str] | None = None,
    recovery: Mapping,
    settings: Mapping,
) -> None:
    """Rule ``statistics``: the statistics tables of one cohort
    (:func:`headsway.statistics.tables.cohort_tables`) as ``{out_dir}/{table}.tsv``."""
    from ..formats.fits import read_fit_table
    from ..formats.rows import read_rows, write_rows
    from ..formats.sheets import read_truth_table
    from ..statistics.settings import RecoverySettings, StatisticsSettings
    from ..statistics.tables import COLUMNS, cohort_tables
    from .config import build
    from .config import variants as build_variants

    own = None
    if synthetic is not None:
        from ..twin.spec import CohortSpec

        own = CohortSpec.from_mapping(synthetic).marker_noise_mm
    tabs = cohort_tables(
        {v: read_fit_table(p) for v, p in fits.items()},
        build_variants(variants),
        truth=read_truth_table(truth) if truth else None,
        own_noise_mm=own,
        refits=read_rows(refits) if refits else (),
        intervals={v: read_rows(p) for v, p in (intervals or {}).items()},
        recovery_settings=build(RecoverySettings, recovery, "recovery"),
        statistics_settings=build(StatisticsSettings, settings, "statistics"),
    )
    for name, rows in tabs.items():
        write_rows(Path(out_dir) / f"{name}.tsv", COLUMNS[name], rows)


def between_cohorts(
    fits: Mapping[str, Mapping[str, str]],
    out_tsv: str,
    *,
    variants: Mapping,
    reference: str,
    settings: Mapping,
) -> None:
    """Rule ``between_cohorts``: ``results/statistics/between_cohorts.tsv``, mixed models
    across the cohorts."""
    from ..formats.fits import read_fit_table
    from ..formats.rows import write_rows
    from ..statistics.settings import StatisticsSettings
    from ..statistics.tables import COLUMNS
    from ..statistics.tables import between_cohorts as between
    from .config import build
    from .config import variants as build_variants

    if len(fits) < 2:
        write_rows(out_tsv, COLUMNS["between"], [], ["one cohort: no between-cohort comparison"])
        return
    rows = between(
        {c: {v: read_fit_table(p) for v, p in by.items()} for c, by in fits.items()},
        build_variants(variants),
        reference,
        build(StatisticsSettings, settings, "statistics"),
    )
    write_rows(out_tsv, COLUMNS["between"], rows)


def population(
    fits_tsv: str,
    out_values: str,
    out_contrasts: str,
    out_subjects: str,
    out_model: str,
    *,
    variant: str,
    variants: Mapping,
    anthropometrics: Mapping,
    stimulus: Mapping,
    frf: Mapping,
    statistics: Mapping,
    settings: Mapping,
    angles: str | Sequence[str] = (),
) -> None:
    """Rule ``population``: the population values of one cohort and variant, hierarchical
    and two-stage (:mod:`headsway.statistics.population`), their contrasts, the shrunken trials and
    the fitted model (for the comparison between cohorts).  Every fitted trial's own
    likelihood enters the hierarchical model (its angles table among ``angles``); the
    two-stage reference averages the fits the statistics use
    (:func:`headsway.statistics.tables.usable_fits`)."""
    from ..experiment.frf import FRFSettings
    from ..experiment.stimulus import PRTSStimulus
    from ..formats.angles_table import read_angles_table
    from ..formats.fits import read_fit_table, write_population_model
    from ..formats.names import trial_id
    from ..formats.rows import write_rows
    from ..model.analysis import prepare_table
    from ..model.parameters import PARAM_NAMES, Anthropometrics
    from ..statistics.coordinates import PopulationTrial
    from ..statistics.hierarchical import hierarchical
    from ..statistics.population import (
        CONTRAST_COLUMNS,
        POPULATION_COLUMNS,
        SUBJECT_COLUMNS,
        UNDEFINED_RATIO,
        PopulationSettings,
        condition_rows,
        contrast_rows,
        subject_rows,
    )
    from ..statistics.settings import StatisticsSettings
    from ..statistics.tables import usable_fits
    from ..statistics.two_stage import two_stage
    from .config import build
    from .config import variants as build_variants

    vs = build_variants(variants)
    v = vs[variant]
    st = build(PRTSStimulus, stimulus, "stimulus")
    fr = build(FRFSettings, frf, "frf")
    anthro = build(Anthropometrics, anthropometrics, "anthropometrics")
    alpha = build(StatisticsSettings, statistics, "statistics").alpha
    ps = build(PopulationSettings, settings, "population")
    paths = _paths(angles)
    by_id = {Path(p).name.removesuffix(".tsv.gz"): p for p in paths}
    rows = read_fit_table(fits_tsv)
    if not rows:
        note = [f"variant {variant}: no fitted trials, no population values"]
        write_rows(out_values, POPULATION_COLUMNS, [], note)
        write_rows(out_contrasts, CONTRAST_COLUMNS, [], note)
        write_rows(out_subjects, SUBJECT_COLUMNS, [], note)
        write_population_model(out_model, {"hierarchical": None, "two_stage": None})
        return
    ts = two_stage(usable_fits(rows, v, vs)[0], v, ps)
    if variant not in ps.hierarchical_variants:
        note = [
            f"variant {variant}; hierarchical: not run (population.hierarchical_variants); "
            f"two-stage: {len(ts.subjects)} subjects, {ps.resamples} resamples; alpha {alpha:g}"
        ]
        write_rows(out_values, POPULATION_COLUMNS, condition_rows(ts, alpha), note)
        write_rows(out_contrasts, CONTRAST_COLUMNS, contrast_rows(ts, alpha), note)
        write_rows(out_subjects, SUBJECT_COLUMNS, [], note)
        write_population_model(out_model, {"hierarchical": None, "two_stage": ts.to_json_dict(ps)})
        return
    trials = []
    for r in rows:
        tid = trial_id(r["subject"], r["vision"], float(r["amplitude_deg"]), int(r["trial"]))
        if tid not in by_id:
            raise ValueError(f"{fits_tsv}: trial {tid} has no angles table among the inputs")
        prepared = prepare_table(read_angles_table(by_id[tid]), st, fr)
        trials.append(
            PopulationTrial(
                r["subject"],
                r["vision"],
                float(r["amplitude_deg"]),
                prepared.objective(v, anthro),
                {k: float(r[k]) for k in PARAM_NAMES},
                int(r["trial"]),
            )
        )
    h = hierarchical(trials, v, ps)
    note = [
        f"variant {variant}; hierarchical: {len(h.subjects)} subjects, "
        f"{'converged' if h.converged else 'NOT converged'} after "
        f"{h.n_relinearisations} relinearisations, dispersion {h.dispersion:.4g}; "
        f"two-stage: {len(ts.subjects)} subjects, {ps.resamples} resamples; alpha {alpha:g}"
    ]
    write_rows(
        out_values, POPULATION_COLUMNS, condition_rows(h, alpha) + condition_rows(ts, alpha), note
    )
    con = contrast_rows(h, alpha) + contrast_rows(ts, alpha)
    undefined = [UNDEFINED_RATIO] if any(r["ratio"] != r["ratio"] for r in con) else []
    write_rows(out_contrasts, CONTRAST_COLUMNS, con, note + undefined)
    write_rows(out_subjects, SUBJECT_COLUMNS, subject_rows(h, alpha), note)
    write_population_model(
        out_model, {"hierarchical": h.to_json_dict(), "two_stage": ts.to_json_dict(ps)}
    )


def population_between(
    models: Mapping[str, Mapping[str, str]],
    out_tsv: str,
    *,
    variants: Mapping,
    reference: str,
    statistics: Mapping,
) -> None:
    """Rule ``population_between``: ``results/population/between_cohorts.tsv``, each
    cohort's population values against the reference cohort's, per variant
    (:func:`headsway.statistics.population.between_cohort_rows`)."""
    from ..formats.fits import read_population_model
    from ..formats.rows import write_rows
    from ..statistics.hierarchical import Hierarchical
    from ..statistics.population import BETWEEN_COLUMNS, UNDEFINED_RATIO, between_cohort_rows
    from ..statistics.settings import StatisticsSettings
    from ..statistics.two_stage import TwoStage
    from .config import build
    from .config import variants as build_variants

    if len(models) < 2:
        write_rows(out_tsv, BETWEEN_COLUMNS, [], ["one cohort: no between-cohort comparison"])
        return
    vs = build_variants(variants)
    alpha = build(StatisticsSettings, statistics, "statistics").alpha
    rows = []
    for name in vs:
        loaded = {c: read_population_model(by[name]) for c, by in models.items() if name in by}
        for method, cls, key in (
            ("hierarchical", Hierarchical, "hierarchical"),
            ("two-stage", TwoStage, "two_stage"),
        ):
            # a cohort without fitted trials of the variant (or not pooled) has none
            est = {
                c: cls.from_json_dict(d[key], vs[name])
                for c, d in loaded.items()
                if d[key] is not None
            }
            if reference not in est:
                continue
            rows += [
                {"variant": name, **r}
                for r in between_cohort_rows(est, reference, alpha)
                if r["method"] == method
            ]
    undefined = [UNDEFINED_RATIO] if any(r["ratio"] != r["ratio"] for r in rows) else []
    write_rows(out_tsv, BETWEEN_COLUMNS, rows, undefined)


def _frf_records(records: Sequence[Mapping]) -> list[dict]:
    """Per trial (``trial, subject, vision, amplitude_deg, path`` of its FRF table): the
    band FRFs, or ``excluded`` with the reason."""
    from ..formats.frf_table import read_frf_table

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
    settings: Mapping,
    statistics: Mapping,
) -> None:
    """Rule ``frf_statistics``: a cohort's model-free FRF statistics
    (:func:`headsway.statistics.frftables.cohort_frf_tables`): ``out`` maps ``frf_bands``,
    ``frf_differences``, ``frf_cohort_tests`` and ``trial_scores`` to their TSVs."""
    from ..formats.rows import write_rows
    from ..statistics.frftables import COLUMNS, cohort_frf_tables
    from ..statistics.frftrials import assemble
    from ..statistics.settings import FRFStatisticsSettings, StatisticsSettings
    from .config import build

    st = build(FRFStatisticsSettings, settings, "frf_statistics")
    alpha = build(StatisticsSettings, statistics, "statistics").alpha
    own = assemble(_frf_records(records), st.segments)
    ref = own if cohort == reference else assemble(_frf_records(reference_records), st.segments)
    tabs = cohort_frf_tables(own, cohort, ref, reference, st, alpha)
    for name, rows in tabs.items():
        write_rows(out[name], COLUMNS[name], rows)


def frf_between(
    records: Mapping[str, Sequence[Mapping]],
    cohort_tests: Sequence[str],
    out_tests: str,
    out_differences: str,
    *,
    reference: str,
    settings: Mapping,
    statistics: Mapping,
) -> None:
    """Rule ``frf_between``: ``results/statistics/frf_tests.tsv`` (every cohort's tests
    and the between-cohort ones, Holm-corrected together) and
    ``results/statistics/frf_differences.tsv`` (the between-cohort difference bands)."""
    from ..formats.rows import read_table, write_rows
    from ..statistics.frfbetween import between_frf_tables, final_tests
    from ..statistics.frftables import COHORT_TEST_COLUMNS, COLUMNS
    from ..statistics.frftrials import assemble
    from ..statistics.settings import FRFStatisticsSettings, StatisticsSettings
    from .config import build

    st = build(FRFStatisticsSettings, settings, "frf_statistics")
    alpha = build(StatisticsSettings, statistics, "statistics").alpha
    rows = [r for p in cohort_tests for r in read_table(p, COHORT_TEST_COLUMNS)]
    trials = {c: assemble(_frf_records(rs), st.segments) for c, rs in records.items()}
    tests, diffs = between_frf_tables(trials, reference, st, alpha)
    write_rows(out_tests, COLUMNS["frf_tests"], final_tests([*rows, *tests], alpha))
    comments = [] if len(records) > 1 else ["one cohort: no between-cohort comparison"]
    write_rows(out_differences, COLUMNS["frf_differences"], diffs, comments)


# ------------------------------------------------------------------ figures
def figure_prts(
    angles_paths: str | Sequence[str], out_stem: str, *, stimulus: Mapping, frf: Mapping
) -> None:
    """Rule ``figure_prts``: the Fig. 5 analogue from the first trial that was not
    excluded."""
    from ..experiment.frf import FRFPlan, FRFSettings
    from ..experiment.stimulus import PRTSStimulus
    from ..figures.frf import prts_figure
    from ..figures.style import save
    from ..formats.angles_table import read_angles_table
    from .config import build

    st = build(PRTSStimulus, stimulus, "stimulus")
    for p in _paths(angles_paths):
        if read_exclusion(p) is None:
            tab = read_angles_table(p)
            break
    else:  # the stimulus alone: the report says why
        fig = prts_figure(st, st.pp_deg, None, "Stimulus (no trial of the reference cohort "
                          "is usable: every one is excluded)")  # fmt: skip
        save(fig, out_stem)
        return
    s = st.with_amplitude(tab.amplitude_deg)
    plan = FRFPlan.onset(
        tab["stimulus_deg"],
        tab.fs_hz,
        tab.onset_s(),
        s,
        build(FRFSettings, frf, "frf").discard_cycles,
    )
    res = plan.frf(tab["head_deg"])
    who = " ".join(str(tab.meta.get(k, "")) for k in ("cohort", "subject", "vision"))
    fig = prts_figure(st, tab.amplitude_deg, res, f"Stimulus and FRF method ({who.strip()})")
    save(fig, out_stem)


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
    from ..figures.frf import cohort_frf_figure, difference_band_figure
    from ..figures.style import save
    from ..formats.frf_table import read_frf_table
    from ..formats.rows import read_table
    from ..statistics.frftables import COLUMNS

    trials = []
    for p in _paths(frfs):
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


def figure_frf_between(differences: str, out_stem: str) -> None:
    """Rule ``figure_frf_between``: the between-cohort PIR difference bands."""
    from ..figures.frf import difference_band_figure
    from ..figures.style import save
    from ..formats.rows import read_table
    from ..statistics.frftables import COLUMNS

    rows = read_table(differences, COLUMNS["frf_differences"])
    save(difference_band_figure(rows, "Between cohorts: PIR differences (95% bands)"), out_stem)


def figure_parameters(
    cohort: str,
    fits: Mapping[str, str],
    out_stems: Mapping[str, str],
    *,
    variants: Mapping,
    include_unconverged: bool,
) -> None:
    """Rule ``figure_parameters``: parameter distributions per condition of every variant
    (``fits``, ``out_stems`` and ``variants`` keyed by variant) and the identifiable
    combinations; a structurally degenerate variant shows its raw K_P, K_D, K_G
    (marked) beside them.  The boxes are of the fits Table 2 uses
    (:func:`headsway.statistics.tables.usable_fits`, all with ``include_unconverged``), the others
    marked as left out."""
    from ..figures.parameters import parameter_figure
    from ..figures.style import save
    from ..formats.fits import read_fit_table
    from ..statistics.tables import usable_fits
    from ..statistics.trials import with_combinations
    from .config import variants as build_variants

    vs = build_variants(variants)
    for variant, path in fits.items():
        rows = read_fit_table(path)
        used, gone = (rows, []) if include_unconverged else usable_fits(rows, vs[variant], vs)
        reported, bad = vs[variant].reported_parameters()
        shown = list(dict.fromkeys([*bad, *reported]))
        title = f"Cohort {cohort}, variant {variant}: parameters per condition"
        fig = parameter_figure(with_combinations(used), shown, title, bad, with_combinations(gone))
        save(fig, out_stems[variant])


def figure_errors(cohort: str, fits: Mapping[str, str], out_stem: str) -> None:
    """Rule ``figure_errors``: each trial's fit error under every variant."""
    from ..figures.parameters import paired_error_figure
    from ..figures.style import save
    from ..formats.fits import read_fit_table
    from ..statistics.trials import trial_key

    errors = {
        v: {trial_key(r): float(r["error"]) for r in read_fit_table(p)} for v, p in fits.items()
    }
    save(paired_error_figure(errors, f"Cohort {cohort}: fit error per variant"), out_stem)


def figure_population(
    cohort: str,
    values: str,
    contrasts: str,
    out_stem: str,
    out_contrasts_stem: str,
    *,
    variant: str,
    alpha: float,
) -> None:
    """Rule ``figure_population``: forest plots of a cohort's population values and
    contrasts of one variant (:func:`headsway.figures.population.population_figure`)."""
    from ..figures.population import population_contrast_figure, population_figure
    from ..figures.style import save
    from ..formats.rows import read_rows

    title = f"Cohort {cohort}, variant {variant}: population values"
    save(population_figure(read_rows(values), title), out_stem)
    title = f"Cohort {cohort}, variant {variant}: contrasts"
    save(population_contrast_figure(read_rows(contrasts), title, alpha), out_contrasts_stem)


def figure_recovery(
    cohort: str,
    fits: Mapping[str, str],
    truth: str,
    refits: str,
    out_stems: Mapping[str, str],
    *,
    variants: Mapping,
) -> None:
    """Rule ``figure_recovery``: true against fitted parameters of every variant
    (``fits``, ``out_stems`` and ``variants`` keyed by variant) at every noise level it
    was fitted at (the cohort's own fits are level x1)."""
    from ..figures.parameters import recovery_figure
    from ..figures.style import save
    from ..formats.fits import converged, on_bound, read_fit_table
    from ..formats.rows import read_rows
    from ..formats.sheets import read_truth_table
    from ..statistics.trials import trial_key, with_combinations
    from .config import variants as build_variants

    vs = build_variants(variants)
    true_by = {trial_key(r): r for r in with_combinations(read_truth_table(truth))}
    refit_rows = read_rows(refits)
    for variant, path in fits.items():
        reported = [k for k in vs[variant].reported_parameters()[0] if k != "theta_G_deg"]
        levels = {1.0: read_fit_table(path)}
        for r in refit_rows:
            if r["variant"] == variant and not r.get("excluded"):
                levels.setdefault(float(r["noise_factor"]), []).append(r)
        pairs, marks = {}, {}
        for f in sorted(levels):
            lr = with_combinations(levels[f])
            keys = [trial_key(r) for r in lr]
            lab = "noiseless" if f == 0 else f"noise x{f:g}" + (" (own)" if f == 1 else "")
            pairs[lab] = (
                {k: [float(true_by[t][k]) for t in keys] for k in reported},
                {k: [float(r[k]) for r in lr] for k in reported},
            )
            marks[lab] = {
                k: [
                    "left out" if not converged(r) else "bound" if k in on_bound(r) else ""
                    for r in lr
                ]
                for k in reported
            }
        title = f"Cohort {cohort}, variant {variant}: true against fitted"
        save(recovery_figure(pairs, reported, title, marks), out_stems[variant])


def _trial_figure(args) -> None:
    """One trial's figure (a worker of :func:`figures_trials`)."""
    import numpy as np

    from ..figures.frf import trial_fit_figure
    from ..figures.style import save
    from ..formats.fits import read_fit_json
    from ..formats.frf_table import read_frf_table

    name, jsons, frf_path, stem = args
    H_models, errors, chi2_dof, H_data, f = {}, {}, {}, None, None
    for v, p in jsons.items():
        if read_exclusion(p) is not None:
            return
        d = read_fit_json(p)
        H_models[v] = np.array([complex(a, b) for a, b in d["H_model"]])
        errors[v] = float(d["error"])
        if d.get("chi2") is not None and d.get("dof"):
            chi2_dof[v] = float(d["chi2"]) / float(d["dof"])
        H_data = np.array([complex(a, b) for a, b in d["H_data"]])
        f = np.array(d["freq_hz"])
    ci = sd = None
    if frf_path and read_exclusion(frf_path) is None:
        head = read_frf_table(frf_path)[1]["head"]
        ci, sd = head["gain_ci95"], head["noise_sd"]
    title = f"Trial {name}: data and fitted FRFs"
    # a diagnostic per trial: a bitmap is enough (an SVG of each would cost a third more)
    fig = trial_fit_figure(f, H_data, H_models, errors, title, ci, sd, chi2_dof)
    save(fig, stem, formats=("png",))


def figures_trials(
    trials: Mapping[str, Mapping[str, str]],
    frfs: Mapping[str, str],
    out_dir: str,
    threads: int = 1,
) -> None:
    """Rule ``figures_trials``: one figure per fitted trial (``{out_dir}/{trial}.png``),
    the data FRF against every variant's fit.  ``trials``: trial ->
    variant -> fit JSON."""
    from ..numerics.parallel import map_processes

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(t, js, frfs.get(t), str(out / t)) for t, js in trials.items()]
    map_processes(_trial_figure, jobs, threads, chunksize=4)


# ------------------------------------------------------------------ report
def report(
    out_html: str,
    *,
    config: Mapping,
    fits: Mapping[str, Mapping[str, str]],
    excluded: str,
    statistics: Mapping[str, Mapping[str, str]],
    between: str,
    fig5: str,
    figures: Sequence[str],
    trial_figures: Sequence[str],
    frf_tests: str | None = None,
    frf_between_figure: str | None = None,
    data: Mapping[str, Mapping] | None = None,
    population: Mapping[str, Mapping[str, Mapping[str, str]]] | None = None,
    population_between: str | None = None,
) -> None:
    """Rule ``report``: the self-contained HTML report (:func:`headsway.report.render.write_report`).

    ``figures`` are the cohorts' summary PNGs (``results/figures/{cohort}/{name}.png``),
    ``trial_figures`` the cohorts' per-trial figure folders."""
    from ..report.render import write_report
    from .config import settings

    by_cohort: dict[str, dict[str, str]] = {}
    for f in figures:
        p = Path(f)
        by_cohort.setdefault(p.parent.name, {})[p.stem] = f
    write_report(
        out_html,
        config=config,
        settings=settings(config),
        fits=fits,
        excluded=excluded,
        statistics=statistics,
        between=between,
        fig5=fig5,
        figures=by_cohort,
        trial_figures={Path(d).parent.name: d for d in trial_figures},
        frf_tests=frf_tests,
        frf_between_figure=frf_between_figure,
        data=data,
        population=population,
        population_between=population_between,
    )
