"""The statistics tables of a cohort, as rows: what the report shows, as TSV.

* ``table2`` -- the paper's Table 2 per variant: mean, std and coefficient of variation
  of every parameter per condition, structurally non-identifiable parameters marked and
  their identifiable combinations added;
* ``anova`` -- the two-way repeated-measures ANOVA and the amplitude effect within each
  vision condition, Holm-adjusted across the parameters of a variant;
* ``audit`` -- the variant audit: errors, AIC, paired Wilcoxon against the reference
  variant, converged share, the nesting check;
* ``recovery`` -- for synthetic cohorts: fitted against true parameters at each
  marker-noise level;
* ``table2_check`` -- the reference variant's cell means against the paper's (and, for
  a synthetic cohort, against the cohort's own true cell means);
* ``anova_log`` -- the same ANOVA on the logarithms of the gains (they are skewed);
* ``truth_anova`` -- a synthetic cohort's ANOVA of its *true* parameters: the effects
  the generator built in, beside those the fits find;
* ``left_out`` -- the fits left out of Table 2, the ANOVAs and the mixed models (not
  converged, or stopped at a bound), with the reason;
* ``intervals`` -- per variant and parameter, how many trials have a 95% interval and
  whether the intervals are informative: narrower, in the median, than the spread of
  the estimates across the cohort (else the trial-to-trial differences are within what
  one trial's fit cannot tell apart);
* ``between`` -- the between-cohort mixed models (all cohorts at once).

Numbers only; no HTML, no files (see :mod:`headsway.adapters.stages.statistics` and
:mod:`headsway.report`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ..experiment.design import PAPER_DESIGN, Design
from ..formats.fits import converged, on_bound
from ..model.parameters import (
    COMBINATIONS,
    PAPER_TABLE2,
    PARAM_NAMES,
    REFERENCE_VARIANT,
    UNITS,
)
from ..model.variants import Variant
from .anova import holm
from .anova_rows import TESTS, _anova_rows, design_tests
from .audit_rows import _audit_rows
from .mixed import mixed_model
from .recovery_audit import dispersion, table2_check
from .recovery_rows import _interval_rows, _recovery_rows
from .settings import RecoverySettings, StatisticsSettings
from .trials import trial_key, with_combinations

__all__ = [
    "COHORT_TABLES", "COLUMNS", "TESTS", "between_cohorts", "cohort_tables", "design_tests",
    "usable_fits",
]  # fmt: skip

#: Columns of every table, in order.
COLUMNS: dict[str, tuple[str, ...]] = {
    "table2": (
        "variant", "parameter", "vision", "amplitude_deg", "n", "mean", "std", "cv",
        "at_bound_share", "at_upper", "identifiable", "note",
    ),
    "anova": (
        "variant", "parameter", "test", "n_subjects", "F", "df_num", "df_den", "p",
        "p_holm", "partial_eta2", "dropped", "message",
    ),
    "audit": (
        "variant", "n", "mean_error", "median_error", "mean_aic", "mean_aicc", "reference",
        "wilcoxon_n", "wilcoxon_p", "median_difference", "n_lower", "n_converged",
        "nests", "nesting_worse", "nesting_n", "subject_n", "subject_wilcoxon_p",
        "cross_amplitude_error", "cross_n", "cross_wilcoxon_p", "cross_median_difference",
        "cross_n_lower", "lrt_p", "message",
    ),
    "recovery": (
        "noise_factor", "marker_noise_mm", "variant", "parameter", "subset", "n", "bias",
        "rmse", "median_rel_error", "correlation", "identifiable", "coverage", "message",
    ),
    "table2_paper": (
        "variant", "parameter", "unit",
        "EC 0.5 mean", "EC 0.5 std", "EC 1 mean", "EC 1 std",
        "EO 0.5 mean", "EO 0.5 std", "EO 1 mean", "EO 1 std", "identifiable",
    ),
    "table2_check": (
        "variant", "vision", "amplitude_deg", "parameter", "n", "mean", "se", "paper_mean",
        "z", "within", "identifiable", "true_mean", "z_true", "within_true",
    ),
    "anova_log": (
        "variant", "parameter", "test", "n_subjects", "F", "df_num", "df_den", "p",
        "p_holm", "partial_eta2", "dropped", "message",
    ),
    "truth_anova": (
        "variant", "parameter", "test", "n_subjects", "F", "df_num", "df_den", "p",
        "p_holm", "partial_eta2", "dropped", "message",
    ),
    "left_out": (
        "variant", "subject", "vision", "amplitude_deg", "trial", "error", "converged",
        "at_bound", "reason",
    ),
    "intervals": (
        "variant", "parameter", "n_trials", "n_intervals", "median_width", "cohort_range",
        "informative",
    ),
    "between": (
        "variant", "parameter", "cohort", "reference", "estimate", "se", "z", "p", "p_holm",
        "n_subjects", "n_trials", "converged", "message",
    ),
}  # fmt: skip

#: The tables of one cohort (``results/statistics/{cohort}/{table}.tsv``).
COHORT_TABLES = tuple(k for k in COLUMNS if k != "between")


def _floats(rows: Sequence[Mapping]) -> list[dict]:
    """Fit-table rows (strings) with the parameters and the error as floats."""
    out = []
    for r in rows:
        d = dict(r)
        for k in (*PARAM_NAMES, "error", "chi2"):
            if k in d and d[k] not in ("", None):
                d[k] = float(d[k])
        d["amplitude_deg"] = float(d["amplitude_deg"])
        out.append(d)
    return out


def _table2_rows(variant: Variant, rows: list[dict], design: Design = PAPER_DESIGN) -> list[dict]:
    reported, bad = variant.reported_parameters()
    free = list(variant.free)
    names = [*free, *(k for k in reported if k not in free)]
    data = with_combinations(rows) if any(k in COMBINATIONS for k in names) else rows
    out = []
    for d in dispersion(data, names, design.conditions):
        cell = [
            r for r in rows if r["vision"] == d.vision and r["amplitude_deg"] == d.amplitude_deg
        ]
        share, upper = _bound_share(cell, d.parameter, variant)
        note = ""
        ident = "yes"
        if d.parameter in bad:
            ident = "no (structural)"
            note = "not identifiable without the tilt term: see " + ", ".join(COMBINATIONS)
        elif d.parameter in COMBINATIONS:
            note = "identifiable combination"
        if d.n == 0:
            note = (note + "; " if note else "") + "no fitted trials in this condition"
        out.append(
            {
                "variant": variant.name,
                "parameter": d.parameter,
                "vision": d.vision,
                "amplitude_deg": d.amplitude_deg,
                "n": d.n,
                "mean": d.mean,
                "std": d.std,
                "cv": d.cv,
                "at_bound_share": share,
                "at_upper": upper,
                "identifiable": ident,
                "note": note,
            }
        )
    return out


def _bound_share(cell: Sequence[Mapping], parameter: str, variant: Variant) -> tuple[float, int]:
    """Share of a cell's fits with ``parameter`` on a bound, and how many on its upper
    bound (NaN, 0 for a combination or an empty cell)."""
    if parameter not in variant.free or not cell:
        return math.nan, 0
    on = [r for r in cell if parameter in on_bound(r)]
    hi = variant.bound(parameter)[1]
    upper = sum(
        1 for r in on if math.isfinite(hi) and abs(float(r[parameter]) - hi) < 1e-6 * max(1.0, hi)
    )
    return len(on) / len(cell), upper


def _paper_layout(rows: list[dict]) -> list[dict]:
    """Table 2 as the paper prints it: a row per variant and parameter, mean and std per
    condition in columns."""
    out: dict[tuple[str, str], dict] = {}
    for r in rows:
        d = out.setdefault(
            (r["variant"], r["parameter"]),
            {
                "variant": r["variant"],
                "parameter": r["parameter"],
                "unit": UNITS.get(r["parameter"], ""),
                "identifiable": r["identifiable"],
            },
        )
        c = f"{r['vision']} {r['amplitude_deg']:g}"
        d[f"{c} mean"], d[f"{c} std"] = r["mean"], r["std"]
    return list(out.values())


def _against_truth(c, true_mean: float, n_se: float) -> dict:
    z = (c.mean - true_mean) / c.se if c.se > 0 and math.isfinite(true_mean) else math.nan
    return {"true_mean": true_mean, "z_true": z, "within_true": bool(abs(z) <= n_se)}


def usable_fits(
    rows: Sequence[Mapping], variant: Variant, variants: Mapping[str, Variant]
) -> tuple[list[dict], list[dict]]:
    """A variant's fit-table rows split into those the statistics use and those left out
    (with a ``reason``).  Every converged fit is used, whatever bounds it touches: a
    value at a bound (K_G = 0, a delay of 0) is the constrained estimate, and leaving
    such fits out would select trials by their outcome.  Left out are only the fits that
    do not meet their first-order conditions after the search's extra effort
    (:func:`headsway.model.identifiability.kkt_violations`)."""
    used, out = [], []
    for r in rows:
        if not converged(r):
            reason = "not converged: the first-order conditions of its bounds fail after a "
            reason += "polish within the bounds and a second search with three times the starts"
            out.append({**r, "variant": variant.name, "reason": reason})
        else:
            used.append(r)
    return used, out


def cohort_tables(
    fits: Mapping[str, Sequence[Mapping]],
    variants: Mapping[str, Variant],
    *,
    truth: Sequence[Mapping] | None = None,
    own_noise_mm: float | None = None,
    refits: Sequence[Mapping] = (),
    intervals: Mapping[str, Sequence[Mapping]] | None = None,
    recovery_settings: RecoverySettings = RecoverySettings(),
    statistics_settings: StatisticsSettings = StatisticsSettings(),
    design: Design = PAPER_DESIGN,
) -> dict[str, list[dict]]:
    """Every statistics table of one cohort.

    Parameters
    ----------
    fits
        variant -> fit-table rows (``results/fits/{cohort}/{variant}.tsv``).
    variants
        variant name -> :class:`headsway.model.variants.Variant` (every key of ``fits``).
    truth, own_noise_mm
        A synthetic cohort's true parameters and its own marker noise.
    refits
        Recovery refits at other noise levels (rows of :func:`headsway.twin.recovery.refit_subject`
        with ``noise_factor`` and ``marker_noise_mm``; excluded trials carry ``excluded``).
    design
        The cohort's conditions (from its sample sheet): Table 2 has a row per condition of
        the design, and a test it has no levels for says so.
    """
    fl = {v: _floats(r) for v, r in fits.items()}
    out: dict[str, list[dict]] = {k: [] for k in COHORT_TABLES}
    used = {}
    for v, rows in fl.items():
        if statistics_settings.include_unconverged:
            used[v] = rows
        else:
            used[v], gone = usable_fits(rows, variants[v], variants)
            out["left_out"].extend(gone)
        out["table2"].extend(_table2_rows(variants[v], used[v], design))
        out["anova"].extend(_anova_rows(variants[v], used[v], design=design))
        out["anova_log"].extend(_anova_rows(variants[v], used[v], log=True, design=design))
    out["table2_paper"] = _paper_layout(out["table2"])
    out["audit"] = _audit_rows(fl, variants)
    for v, rows in fl.items():
        out["intervals"].extend(_interval_rows(variants[v], rows, (intervals or {}).get(v, ())))
    if truth is not None:
        tr = _floats(truth)
        made = variants.get(REFERENCE_VARIANT) or next(iter(variants.values()))
        out["truth_anova"] = _anova_rows(
            made, tr, parameters=made.reported_parameters()[0], name="truth", design=design
        )
        levels: dict[tuple[float, float, str], list[dict]] = {}
        for v, rows in fl.items():
            levels[(1.0, float(own_noise_mm or math.nan), v)] = rows
        for r in _floats([r for r in refits if not r.get("excluded")]):
            key = (float(r["noise_factor"]), float(r["marker_noise_mm"]), str(r["variant"]))
            levels.setdefault(key, []).append(r)
        for (f, mm, v), rows in sorted(levels.items(), key=lambda kv: (kv[0][2], kv[0][0])):
            if rows:
                cis = (intervals or {}).get(v, ()) if f == 1.0 else ()
                out["recovery"].extend(
                    _recovery_rows(f, mm, variants[v], rows, tr, recovery_settings, cis)
                )
        ref = REFERENCE_VARIANT if REFERENCE_VARIANT in fl else None
        if ref is not None and not variants[ref].structurally_degenerate:
            ident = {
                (r["parameter"], r["subset"]): r["identifiable"]
                for r in out["recovery"]
                if r["variant"] == ref and r["noise_factor"] == 1.0
            }
            cells, _ = table2_check(
                used[ref],
                PAPER_TABLE2,
                lambda k, a: bool(ident.get((k, f"{a:g} deg"), False)),
                statistics_settings.table2_n_se,
            )
            true_by = {trial_key(r): r for r in tr}
            n_se = statistics_settings.table2_n_se

            def true_mean(c) -> float:
                xs = [
                    float(true_by[trial_key(r)][c.parameter])
                    for r in used[ref]
                    if r["vision"] == c.vision
                    and float(r["amplitude_deg"]) == c.amplitude_deg
                    and trial_key(r) in true_by
                ]
                return sum(xs) / len(xs) if xs else math.nan

            out["table2_check"] = [
                {
                    "variant": ref,
                    "vision": c.vision,
                    "amplitude_deg": c.amplitude_deg,
                    "parameter": c.parameter,
                    "n": c.n,
                    "mean": c.mean,
                    "se": c.se,
                    "paper_mean": c.paper_mean,
                    "z": c.z,
                    "within": c.within,
                    "identifiable": c.identifiable,
                    **_against_truth(c, true_mean(c), n_se),
                }
                for c in cells
            ]
    return out


def between_cohorts(
    fits: Mapping[str, Mapping[str, Sequence[Mapping]]],
    variants: Mapping[str, Variant],
    reference: str,
    statistics_settings: StatisticsSettings = StatisticsSettings(),
) -> list[dict]:
    """Mixed models per variant and reported parameter across all cohorts.

    ``fits``: cohort -> variant -> fit-table rows (fits that did not converge or stopped
    at a bound left out unless ``statistics_settings.include_unconverged``).  Holm across
    the parameters of a variant, per contrast cohort.
    """
    cohorts = list(fits)
    names = list(dict.fromkeys(v for c in cohorts for v in fits[c]))
    out = []
    for v in names:
        reported, _ = variants[v].reported_parameters()
        rows = []
        for c in cohorts:
            rs = _floats(fits[c].get(v, ()))
            if not statistics_settings.include_unconverged:
                rs = usable_fits(rs, variants[v], variants)[0]
            rows.extend({**r, "cohort": c} for r in rs)
        if any(k in COMBINATIONS for k in reported):
            rows = with_combinations(rows)
        res = [mixed_model(rows, k, reference) for k in reported]
        others = [c for c in cohorts if c != reference]
        for c in others or [""]:
            ps = []
            for r in res:
                m = [x for x in r.contrasts if x.cohort == c]
                ps.append(m[0].p if m else math.nan)
            adj = holm(ps)
            for k, r, pa in zip(reported, res, adj, strict=True):
                m = [x for x in r.contrasts if x.cohort == c]
                x = m[0] if m else None
                out.append(
                    {
                        "variant": v,
                        "parameter": k,
                        "cohort": c,
                        "reference": reference,
                        "estimate": x.estimate if x else math.nan,
                        "se": x.se if x else math.nan,
                        "z": x.z if x else math.nan,
                        "p": x.p if x else math.nan,
                        "p_holm": pa,
                        "n_subjects": r.n_subjects,
                        "n_trials": r.n_trials,
                        "converged": r.converged,
                        "message": r.message,
                    }
                )
    return out
