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
* ``table2_check`` -- the reference variant's cell means against the paper's;
* ``between`` -- the between-cohort mixed models (all cohorts at once).

Numbers only; no HTML, no files (see :mod:`headsway.stages` and :mod:`headsway.report`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from .model import (
    COMBINATIONS,
    CONDITIONS,
    PAPER_TABLE2,
    PARAM_NAMES,
    REFERENCE_VARIANT,
    UNITS,
    Variant,
)
from .statistics import (
    RecoverySettings,
    StatisticsSettings,
    amplitude_effect,
    dispersion,
    holm,
    mixed_model,
    recovery,
    rm_anova,
    table2_check,
    trial_key,
    variant_audit,
    with_combinations,
)

__all__ = ["COLUMNS", "TESTS", "between_cohorts", "cohort_tables"]

#: Columns of every table, in order.
COLUMNS: dict[str, tuple[str, ...]] = {
    "table2": (
        "variant", "parameter", "vision", "amplitude_deg", "n", "mean", "std", "cv",
        "identifiable", "note",
    ),
    "anova": (
        "variant", "parameter", "test", "n_subjects", "F", "df_num", "df_den", "p",
        "p_holm", "partial_eta2", "dropped", "message",
    ),
    "audit": (
        "variant", "n", "mean_error", "median_error", "mean_aic", "reference",
        "wilcoxon_n", "wilcoxon_p", "median_difference", "n_converged", "nests",
        "nesting_worse", "nesting_n", "message",
    ),
    "recovery": (
        "noise_factor", "marker_noise_mm", "variant", "parameter", "subset", "n", "bias",
        "rmse", "median_rel_error", "correlation", "identifiable", "message",
    ),
    "table2_paper": (
        "variant", "parameter", "unit",
        "EC 0.5 mean", "EC 0.5 std", "EC 1 mean", "EC 1 std",
        "EO 0.5 mean", "EO 0.5 std", "EO 1 mean", "EO 1 std", "identifiable",
    ),
    "table2_check": (
        "variant", "vision", "amplitude_deg", "parameter", "n", "mean", "se", "paper_mean",
        "z", "within", "identifiable",
    ),
    "between": (
        "variant", "parameter", "cohort", "reference", "estimate", "se", "z", "p", "p_holm",
        "n_subjects", "n_trials", "converged", "message",
    ),
}  # fmt: skip

TESTS = ("vision", "amplitude", "vision:amplitude", "amplitude within EC", "amplitude within EO")


def _floats(rows: Sequence[Mapping]) -> list[dict]:
    """Fit-table rows (strings) with the parameters and the error as floats."""
    out = []
    for r in rows:
        d = dict(r)
        for k in (*PARAM_NAMES, "error"):
            if k in d and d[k] not in ("", None):
                d[k] = float(d[k])
        d["amplitude_deg"] = float(d["amplitude_deg"])
        out.append(d)
    return out


def _table2_rows(variant: Variant, rows: list[dict]) -> list[dict]:
    reported, bad = variant.reported_parameters()
    free = list(variant.free)
    names = [*free, *(k for k in reported if k not in free)]
    data = with_combinations(rows) if any(k in COMBINATIONS for k in names) else rows
    out = []
    for d in dispersion(data, names, CONDITIONS):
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
                "identifiable": ident,
                "note": note,
            }
        )
    return out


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


def _anova_rows(variant: Variant, rows: list[dict]) -> list[dict]:
    reported, _ = variant.reported_parameters()
    data = with_combinations(rows) if any(k in COMBINATIONS for k in reported) else rows
    results = {
        "two-way": [rm_anova(data, k) for k in reported],
        "amplitude within EC": [amplitude_effect(data, k, "EC") for k in reported],
        "amplitude within EO": [amplitude_effect(data, k, "EO") for k in reported],
    }
    out = []
    for test in TESTS:
        src, eff = (
            ("two-way", test) if not test.startswith("amplitude within") else (test, "amplitude")
        )
        res = results[src]
        ps = [r.effects[eff].p if eff in r.effects else math.nan for r in res]
        adj = holm(ps)
        for k, r, pa in zip(reported, res, adj, strict=True):
            e = r.effects.get(eff)
            out.append(
                {
                    "variant": variant.name,
                    "parameter": k,
                    "test": test,
                    "n_subjects": r.n_subjects,
                    "F": e.F if e else math.nan,
                    "df_num": e.df_num if e else math.nan,
                    "df_den": e.df_den if e else math.nan,
                    "p": e.p if e else math.nan,
                    "p_holm": pa,
                    "partial_eta2": e.partial_eta2 if e else math.nan,
                    "dropped": " ".join(r.dropped),
                    "message": r.message,
                }
            )
    return out


def _reference(fits: Mapping) -> str:
    """The variant others are compared with: the paper's (ii) where it was fitted."""
    return REFERENCE_VARIANT if REFERENCE_VARIANT in fits else next(iter(fits), "")


def _audit_rows(fits: Mapping[str, list[dict]], variants: Mapping[str, Variant]) -> list[dict]:
    errors = {v: {trial_key(r): float(r["error"]) for r in rows} for v, rows in fits.items()}
    n_free = {v: len(variants[v].free) for v in fits}
    ref = _reference(fits)
    audit = {a.variant: a for a in variant_audit(errors, n_free, ref)} if fits else {}
    out = []
    for v, rows in fits.items():
        a = audit[v]
        worse, n_pairs = math.nan, 0
        base_name = variants[v].nests
        if base_name and base_name in errors:
            base = errors[base_name]
            pairs = [(e, base[k]) for k, e in errors[v].items() if k in base]
            n_pairs = len(pairs)
            # worse by more than the simulators' ~1e-6 disagreement
            worse = sum(x > y + 1e-5 for x, y in pairs) / n_pairs if pairs else math.nan
        out.append(
            {
                "variant": v,
                "n": a.n,
                "mean_error": a.mean_error,
                "median_error": a.median_error,
                "mean_aic": a.mean_aic,
                "reference": ref,
                "wilcoxon_n": a.wilcoxon_n,
                "wilcoxon_p": a.wilcoxon_p,
                "median_difference": a.median_difference,
                "n_converged": sum(str(r["converged"]).lower() == "true" for r in rows),
                "nests": base_name or "",
                "nesting_worse": worse,
                "nesting_n": n_pairs,
                "message": a.message,
            }
        )
    return out


def _recovery_rows(
    factor: float,
    noise_mm: float,
    variant: Variant,
    fitted: list[dict],
    truth: list[dict],
    settings: RecoverySettings,
) -> list[dict]:
    reported, _ = variant.reported_parameters()
    out = []
    kw = {
        "max_median_rel_error": settings.max_median_rel_error,
        "min_correlation": settings.min_correlation,
    }
    for r in recovery(fitted, truth, reported, **kw):
        out.append(
            {
                "noise_factor": float(factor),
                "marker_noise_mm": float(noise_mm),
                "variant": variant.name,
                "parameter": r.parameter,
                "subset": r.subset,
                "n": r.n,
                "bias": r.bias,
                "rmse": r.rmse,
                "median_rel_error": r.median_rel_error,
                "correlation": r.correlation,
                "identifiable": r.identifiable,
                "message": r.message,
            }
        )
    return out


def cohort_tables(
    fits: Mapping[str, Sequence[Mapping]],
    variants: Mapping[str, Variant],
    *,
    truth: Sequence[Mapping] | None = None,
    own_noise_mm: float | None = None,
    refits: Sequence[Mapping] = (),
    recovery_settings: RecoverySettings = RecoverySettings(),
    statistics_settings: StatisticsSettings = StatisticsSettings(),
) -> dict[str, list[dict]]:
    """Every statistics table of one cohort.

    Parameters
    ----------
    fits
        variant -> fit-table rows (``results/fits/{cohort}/{variant}.tsv``).
    variants
        variant name -> :class:`headsway.model.Variant` (every key of ``fits``).
    truth, own_noise_mm
        A synthetic cohort's true parameters and its own marker noise.
    refits
        Recovery refits at other noise levels (rows of :func:`headsway.recovery.refit_subject`
        with ``noise_factor`` and ``marker_noise_mm``; excluded trials carry ``excluded``).
    """
    fl = {v: _floats(r) for v, r in fits.items()}
    out: dict[str, list[dict]] = {k: [] for k in COLUMNS if k != "between"}
    for v, rows in fl.items():
        out["table2"].extend(_table2_rows(variants[v], rows))
        out["anova"].extend(_anova_rows(variants[v], rows))
    out["table2_paper"] = _paper_layout(out["table2"])
    out["audit"] = _audit_rows(fl, variants)
    if truth is not None:
        tr = _floats(truth)
        levels: dict[tuple[float, float, str], list[dict]] = {}
        for v, rows in fl.items():
            levels[(1.0, float(own_noise_mm or math.nan), v)] = rows
        for r in _floats([r for r in refits if not r.get("excluded")]):
            key = (float(r["noise_factor"]), float(r["marker_noise_mm"]), str(r["variant"]))
            levels.setdefault(key, []).append(r)
        for (f, mm, v), rows in sorted(levels.items(), key=lambda kv: (kv[0][2], kv[0][0])):
            if rows:
                out["recovery"].extend(
                    _recovery_rows(f, mm, variants[v], rows, tr, recovery_settings)
                )
        ref = REFERENCE_VARIANT if REFERENCE_VARIANT in fl else None
        if ref is not None and not variants[ref].structurally_degenerate:
            ident = {
                (r["parameter"], r["subset"]): r["identifiable"]
                for r in out["recovery"]
                if r["variant"] == ref and r["noise_factor"] == 1.0
            }
            cells, _ = table2_check(
                fl[ref],
                PAPER_TABLE2,
                lambda k, a: bool(ident.get((k, f"{a:g} deg"), False)),
                statistics_settings.table2_n_se,
            )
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
                }
                for c in cells
            ]
    return out


def between_cohorts(
    fits: Mapping[str, Mapping[str, Sequence[Mapping]]],
    variants: Mapping[str, Variant],
    reference: str,
) -> list[dict]:
    """Mixed models per variant and reported parameter across all cohorts.

    ``fits``: cohort -> variant -> fit-table rows.  Holm across the parameters of a
    variant, per contrast cohort.
    """
    cohorts = list(fits)
    names = list(dict.fromkeys(v for c in cohorts for v in fits[c]))
    out = []
    for v in names:
        reported, _ = variants[v].reported_parameters()
        rows = [{**r, "cohort": c} for c in cohorts for r in _floats(fits[c].get(v, ()))]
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
