"""Stage functions of the rules after the per-trial fits: the recovery refits, the
statistics tables, the figures.  As :mod:`headsway.stages` (one function per rule, paths
in, outputs written atomically), kept apart so that editing a figure does not change the
code hash of the per-trial rules and rerun every fit.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .io import read_exclusion
from .stages import FIT_COLUMNS, read_frf_table

__all__ = [
    "RECOVERY_COLUMNS",
    "collect_rows",
    "figure_errors",
    "figure_frf",
    "figure_parameters",
    "figure_prts",
    "figure_recovery",
    "figures_trials",
    "recovery_level",
    "statistics_between",
    "statistics_cohort",
]


# ------------------------------------------------------------------ recovery audit
RECOVERY_COLUMNS = ("noise_factor", "marker_noise_mm", "variant", *FIT_COLUMNS, "excluded")


def _refit(args) -> list[dict]:
    """One subject at one noise level (a worker of :func:`recovery_level`)."""
    from .recovery import refit_subject

    spec, subject, factor, kw = args
    return refit_subject(spec, subject, factor, **kw)


def recovery_level(
    synthetic: Mapping,
    noise_factor: float,
    out_tsv: str,
    *,
    variants: Mapping,
    names: Sequence[str],
    fit: Mapping,
    anthropometrics: Mapping,
    stimulus: Mapping,
    ingest: Mapping,
    frf: Mapping,
    threads: int = 1,
) -> None:
    """Refit every subject of a synthetic cohort at ``noise_factor`` x its marker noise
    (:func:`headsway.recovery.refit_subject`); one row per trial and variant, in subject
    order whatever ``threads`` (worker processes)."""
    from .cohort import CohortSpec
    from .config import anthropometrics as build_anthro
    from .config import fit_settings, ingest_settings
    from .config import stimulus as build_stimulus
    from .config import variants as build_variants
    from .io import write_rows

    spec = CohortSpec.from_mapping(synthetic)
    factor = float(noise_factor)
    kw = dict(
        stimulus=build_stimulus(stimulus),
        variants=build_variants(variants),
        names=list(names),
        settings=fit_settings(fit),
        anthro=build_anthro(anthropometrics),
        ingest_settings=ingest_settings(ingest),
        discard_cycles=int(frf.get("discard_cycles", 1)),
        lowpass_hz=frf.get("lowpass_hz", 10.0),
    )
    from .parallel import map_processes
    from .simulation import time_domain_kernel

    jobs = [(spec, s, factor, kw) for s in range(spec.n_subjects)]
    # the compiled simulator is loaded once, before the workers fork
    parts = map_processes(_refit, jobs, threads, preload=time_domain_kernel)
    mm = spec.marker_noise_mm * factor
    rows = [dict(r, noise_factor=factor, marker_noise_mm=mm) for part in parts for r in part]
    write_rows(out_tsv, RECOVERY_COLUMNS, rows)


def collect_rows(paths: Sequence[str], out_tsv: str) -> None:
    """Concatenate TSVs of the same columns (inputs' order)."""
    from .io import read_rows, write_rows

    rows, cols = [], None
    for p in paths:
        with open(p, encoding="utf-8") as f:
            head = next((ln for ln in f if not ln.startswith("#")), "").rstrip("\n").split("\t")
        if cols is None:
            cols = head
        elif head != cols:
            raise ValueError(f"{p}: columns {head} differ from {cols} of {paths[0]}")
        rows.extend(read_rows(p))
    write_rows(out_tsv, cols or [], rows)


# ------------------------------------------------------------------ statistics
def statistics_cohort(
    fits: Mapping[str, str],
    out_dir: str,
    *,
    variants: Mapping,
    truth: str | None = None,
    synthetic: Mapping | None = None,
    refits: str | None = None,
    recovery: Mapping | None = None,
    statistics: Mapping | None = None,
) -> None:
    """Write the statistics tables of one cohort (:func:`headsway.tables.cohort_tables`)
    as ``{out_dir}/{table}.tsv``."""
    from .config import variants as build_variants
    from .io import read_rows, write_rows
    from .tables import COLUMNS, cohort_tables

    vs = build_variants(variants)
    own = None
    if synthetic is not None:
        from .cohort import CohortSpec

        own = CohortSpec.from_mapping(synthetic).marker_noise_mm
    tabs = cohort_tables(
        {v: read_rows(p) for v, p in fits.items()},
        variants,
        {v: vs[v].nests for v in vs},
        truth=read_rows(truth) if truth else None,
        own_noise_mm=own,
        refits=read_rows(refits) if refits else (),
        recovery_settings=recovery,
        table2_n_se=float((statistics or {}).get("table2_n_se", 3.0)),
    )
    for name, rows in tabs.items():
        write_rows(Path(out_dir) / f"{name}.tsv", COLUMNS[name], rows)


def statistics_between(
    fits: Mapping[str, Mapping[str, str]], out_tsv: str, *, variants: Mapping, reference: str
) -> None:
    """``results/statistics/between_cohorts.tsv``: mixed models across the cohorts."""
    from .io import read_rows, write_rows
    from .tables import COLUMNS, between_cohorts

    rows = between_cohorts(
        {c: {v: read_rows(p) for v, p in by.items()} for c, by in fits.items()},
        variants,
        reference,
    )
    note = [] if len(fits) > 1 else ["one cohort: no between-cohort comparison"]
    write_rows(out_tsv, COLUMNS["between"], rows if len(fits) > 1 else [], note)


# ------------------------------------------------------------------ figures
def figure_prts(angles: Sequence[str], out_stem: str, *, stimulus: Mapping, frf: Mapping) -> None:
    """Fig. 5 analogue from the first trial that was not excluded."""
    from .config import stimulus as build_stimulus
    from .figures import prts_figure, save
    from .frf import FRFPlan
    from .io import read_angles_table

    st = build_stimulus(stimulus)
    for p in angles:
        if read_exclusion(p) is None:
            tab = read_angles_table(p)
            break
    else:
        raise ValueError("Fig. 5 needs one trial that is not excluded; all are")
    s = st.with_amplitude(tab.amplitude_deg)
    plan = FRFPlan.onset(
        tab["stimulus_deg"], tab.fs_hz, tab.onset_s(), s, int(frf.get("discard_cycles", 1))
    )
    res = plan.frf(tab["head_deg"])
    who = " ".join(str(tab.meta.get(k, "")) for k in ("cohort", "subject", "vision"))
    fig = prts_figure(st, tab.amplitude_deg, res, f"Stimulus and FRF method ({who.strip()})")
    save(fig, out_stem)


def figure_frf(cohort: str, frfs: Sequence[str], out_stem: str) -> None:
    """Fig. 6 analogue of a cohort from its trials' FRF tables (excluded ones skipped)."""
    from .figures import cohort_frf_figure, save

    trials = []
    for p in frfs:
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
    save(cohort_frf_figure(trials, f"Cohort {cohort}: head-in-space FRF"), out_stem)


def figure_parameters(
    cohort: str, fits: Mapping[str, str], out_stems: Mapping[str, str], *, specs: Mapping
) -> None:
    """Parameter distributions per condition of every variant (``fits``, ``out_stems``
    and ``specs`` keyed by variant); a structurally degenerate variant shows its raw
    K_P, K_D, K_G (marked) beside their identifiable combinations."""
    from .figures import parameter_figure, save
    from .io import read_rows
    from .statistics import reported_parameters, with_combinations

    for variant, path in fits.items():
        rows = read_rows(path)
        reported, bad = reported_parameters(specs.get(variant))
        shown = list(dict.fromkeys([*bad, *reported]))
        data = with_combinations(rows) if bad else rows
        title = f"Cohort {cohort}, variant {variant}: parameters per condition"
        save(parameter_figure(data, shown, title, bad), out_stems[variant])


def figure_errors(cohort: str, fits: Mapping[str, str], out_stem: str) -> None:
    """Each trial's fit error under every variant."""
    from .figures import paired_error_figure, save
    from .io import read_rows
    from .statistics import trial_key

    errors = {v: {trial_key(r): float(r["error"]) for r in read_rows(p)} for v, p in fits.items()}
    save(paired_error_figure(errors, f"Cohort {cohort}: fit error per variant"), out_stem)


def figure_recovery(
    cohort: str,
    fits: Mapping[str, str],
    truth: str,
    refits: str,
    out_stems: Mapping[str, str],
    *,
    specs: Mapping,
) -> None:
    """True against fitted parameters of every variant (``fits``, ``out_stems`` and
    ``specs`` keyed by variant) at every noise level it was fitted at (the cohort's own
    fits are level x1)."""
    from .figures import recovery_figure, save
    from .io import read_rows
    from .statistics import reported_parameters, trial_key, with_combinations

    true_by = {trial_key(r): r for r in with_combinations(read_rows(truth))}
    refit_rows = read_rows(refits)
    for variant, path in fits.items():
        reported = [k for k in reported_parameters(specs.get(variant))[0] if k != "theta_G_deg"]
        levels = {1.0: read_rows(path)}
        for r in refit_rows:
            if r["variant"] == variant and not r.get("excluded"):
                levels.setdefault(float(r["noise_factor"]), []).append(r)
        pairs = {}
        for f in sorted(levels):
            lr = with_combinations(levels[f])
            keys = [trial_key(r) for r in lr]
            lab = "noiseless" if f == 0 else f"noise x{f:g}" + (" (own)" if f == 1 else "")
            pairs[lab] = (
                {k: [float(true_by[t][k]) for t in keys] for k in reported},
                {k: [float(r[k]) for r in lr] for k in reported},
            )
        title = f"Cohort {cohort}, variant {variant}: true against fitted"
        save(recovery_figure(pairs, reported, title), out_stems[variant])


def _trial_figure(args) -> None:
    from .figures import save, trial_fit_figure

    name, jsons, frf_path, stem = args
    H_models, errors, H_data, f = {}, {}, None, None
    for v, p in jsons.items():
        if read_exclusion(p) is not None:
            return
        with open(p, encoding="utf-8") as g:
            d = json.load(g)
        H_models[v] = np.array([complex(a, b) for a, b in d["H_model"]])
        errors[v] = float(d["error"])
        H_data = np.array([complex(a, b) for a, b in d["H_data"]])
        f = np.array(d["freq_hz"])
    ci = None
    if frf_path and read_exclusion(frf_path) is None:
        ci = read_frf_table(frf_path)[1]["head"]["gain_ci95"]
    save(
        trial_fit_figure(f, H_data, H_models, errors, f"Trial {name}: data and fitted FRFs", ci),
        stem,
        dpi=80,
    )


def figures_trials(
    trials: Mapping[str, Mapping[str, str]],
    frfs: Mapping[str, str],
    out_dir: str,
    threads: int = 1,
) -> None:
    """One figure per fitted trial (``{out_dir}/{trial}.png`` and ``.svg``): the data FRF
    against every variant's fit.  ``trials``: trial -> variant -> fit JSON."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    from .parallel import map_processes

    jobs = [(t, js, frfs.get(t), str(out / t)) for t, js in trials.items()]
    map_processes(_trial_figure, jobs, threads, chunksize=4)
