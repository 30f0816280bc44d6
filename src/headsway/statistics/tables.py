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

Numbers only; no HTML, no files (see :mod:`headsway.adapters.stages` and :mod:`headsway.report`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ..formats.io import converged, on_bound
from ..model.parameters import (
    COMBINATIONS,
    CONDITIONS,
    PAPER_TABLE2,
    PARAM_NAMES,
    REFERENCE_VARIANT,
    UNITS,
    Variant,
)
from .core import (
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

__all__ = [
    "COHORT_TABLES",
    "COLUMNS",
    "TESTS",
    "between_cohorts",
    "cohort_tables",
    "usable_fits",
]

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

TESTS = ("vision", "amplitude", "vision:amplitude", "amplitude within EC", "amplitude within EO")
#: The tables of one cohort (``results/statistics/{cohort}/{table}.tsv``).
COHORT_TABLES = tuple(k for k in COLUMNS if k != "between")
#: Gains, whose ANOVA is also done on their logarithms.
GAINS = ("K_P", "K_D", "K_PP", "K_PD", "K_G", *COMBINATIONS)


def _num_or_nan(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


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


def _table2_rows(variant: Variant, rows: list[dict]) -> list[dict]:
    reported, bad = variant.reported_parameters()
    free = list(variant.free)
    names = [*free, *(k for k in reported if k not in free)]
    data = with_combinations(rows) if any(k in COMBINATIONS for k in names) else rows
    out = []
    for d in dispersion(data, names, CONDITIONS):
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


def _anova_rows(
    variant: Variant,
    rows: list[dict],
    log: bool = False,
    parameters: Sequence[str] | None = None,
    name: str | None = None,
) -> list[dict]:
    reported = list(parameters) if parameters is not None else variant.reported_parameters()[0]
    data = with_combinations(rows) if any(k in COMBINATIONS for k in reported) else rows
    if log:
        # log of the gains; a gain at 0 (a bound) has no log: that trial is left out of it
        reported = [k for k in reported if k in GAINS]
        data = [
            {**r, **{k: math.log(float(r[k])) if float(r[k]) > 0 else math.nan for k in reported}}
            for r in data
        ]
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
                    "variant": name or variant.name,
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
    (:func:`headsway.model.fitting.kkt_violations`)."""
    used, out = [], []
    for r in rows:
        if not converged(r):
            reason = "not converged: the first-order conditions of its bounds fail after a "
            reason += "polish within the bounds and a second search with three times the starts"
            out.append({**r, "variant": variant.name, "reason": reason})
        else:
            used.append(r)
    return used, out


def _reference(fits: Mapping) -> str:
    """The variant others are compared with: the paper's (ii) where it was fitted."""
    return REFERENCE_VARIANT if REFERENCE_VARIANT in fits else next(iter(fits), "")


def _audit_rows(fits: Mapping[str, list[dict]], variants: Mapping[str, Variant]) -> list[dict]:
    errors = {v: {trial_key(r): float(r["error"]) for r in rows} for v, rows in fits.items()}
    chi2 = {v: {trial_key(r): _num_or_nan(r.get("chi2")) for r in rows} for v, rows in fits.items()}
    n_free = {v: len(variants[v].free) for v in fits}
    ref = _reference(fits)
    cross = {
        v: {trial_key(r): _num_or_nan(r.get("cross_amplitude_error")) for r in rows}
        for v, rows in fits.items()
    }
    audit = (
        {a.variant: a for a in variant_audit(errors, n_free, ref, cross=cross, chi2=chi2)}
        if fits
        else {}
    )
    out = []
    for v, rows in fits.items():
        a = audit[v]
        worse, n_pairs = math.nan, 0
        base_name = variants[v].nests
        if base_name and base_name in chi2:
            # in what both minimise: the (weighted) chi-square
            base = chi2[base_name]
            pairs = [(e, base[k]) for k, e in chi2[v].items() if k in base]
            n_pairs = len(pairs)
            # worse by more than the simulators' ~1e-6 disagreement (relative)
            worse = (
                sum(x > y * (1 + 1e-5) + 1e-9 for x, y in pairs) / n_pairs if pairs else math.nan
            )
        out.append(
            {
                "variant": v,
                "n": a.n,
                "mean_error": a.mean_error,
                "median_error": a.median_error,
                "mean_aic": a.mean_aic,
                "mean_aicc": a.mean_aicc,
                "reference": ref,
                "wilcoxon_n": a.wilcoxon_n,
                "wilcoxon_p": a.wilcoxon_p,
                "median_difference": a.median_difference,
                "n_lower": a.n_lower,
                "n_converged": sum(str(r["converged"]).lower() == "true" for r in rows),
                "nests": base_name or "",
                "nesting_worse": worse,
                "nesting_n": n_pairs,
                "subject_n": a.subject_n,
                "subject_wilcoxon_p": a.subject_wilcoxon_p,
                "cross_amplitude_error": a.cross_amplitude_error,
                "cross_n": a.cross_n,
                "cross_wilcoxon_p": a.cross_wilcoxon_p,
                "cross_median_difference": a.cross_median_difference,
                "cross_n_lower": a.cross_n_lower,
                "lrt_p": _lrt_p(v, variants, chi2, {trial_key(r): r.get("dof") for r in rows}),
                "message": a.message,
            }
        )
    return out


def _lrt_p(v: str, variants: Mapping[str, Variant], chi2: Mapping, dofs: Mapping) -> float:
    """The cohort's likelihood-ratio test of a nesting variant that frees one parameter
    on a bound of the nested one (iii's theta_G = 0 against ii): each trial's statistic
    ``(chi^2_nested - chi^2) / (chi^2 / dof)`` against the chi-bar-square mixture
    (:func:`headsway.statistics.core.chi_bar_square_p`); NaN where it does not apply.

    Measured too liberal for theta_G (``benchmarks/bench_false_positives.py --lrt``: it
    rejects in null cohorts, the ``clean`` twin's too; the per-trial statistic is 0 in a
    quarter of the trials, not half: theta_G's effect is mostly collinear with K_G's, and
    at this information the chi-bar-square asymptotics do not hold), so the report shows
    it without letting it decide (:func:`headsway.report.variant_verdict`)."""
    from .core import chi_bar_square_p

    var = variants[v]
    base = var.nests
    if base is None or base not in chi2 or base not in variants:
        return math.nan
    extra = set(var.free) - set(variants[base].free)
    if len(extra) != 1 or var.bound(next(iter(extra)))[0] != variants[base].fixed.get(
        next(iter(extra)), math.nan
    ):
        return math.nan
    stats = []
    for k, x in chi2[v].items():
        dof = _num_or_nan(dofs.get(k))
        if k in chi2[base] and x > 0 and math.isfinite(chi2[base][k]) and dof > 0:
            stats.append((chi2[base][k] - x) / (x / dof))
    return chi_bar_square_p(stats)


def _recovery_rows(
    factor: float,
    noise_mm: float,
    variant: Variant,
    fitted: list[dict],
    truth: list[dict],
    settings: RecoverySettings,
    intervals: Sequence[Mapping] = (),
) -> list[dict]:
    reported, _ = variant.reported_parameters()
    cover = _coverage(intervals, truth, reported)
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
                "coverage": cover.get((r.parameter, r.subset), math.nan),
                "message": r.message,
            }
        )
    return out


def _finite_interval(c: Mapping) -> bool:
    return c.get("ci_low") not in ("", None) and all(
        math.isfinite(float(c[k])) for k in ("ci_low", "ci_high")
    )


def _interval_rows(variant: Variant, rows: list[dict], intervals: Sequence[Mapping]) -> list[dict]:
    """Per quantity: the trials, those with a finite interval, the intervals' median
    width, the cohort's spread of the estimates (their central 95% range) and whether the
    intervals are informative: at least half of the trials have a finite one and its
    median width is below that spread (else the trial-to-trial differences are within
    what one fit can tell) and below half of the parameter's range between its bounds,
    where it has two (an interval across most of ``[0, 10]`` for K_G tells nothing, even
    if the estimates scatter over all of it)."""
    reported = variant.reported_parameters()[0]
    est = with_combinations(rows) if any(k in COMBINATIONS for k in reported) else rows
    out = []
    for k in reported:
        vals = sorted(float(r[k]) for r in est)
        widths = sorted(
            float(c["ci_high"]) - float(c["ci_low"])
            for c in intervals
            if c["parameter"] == k and _finite_interval(c)
        )
        rng = _central_range(vals)
        med = widths[len(widths) // 2] if widths else math.nan
        lo, hi = variant.reported_range(k)
        within_bounds = not math.isfinite(hi - lo) or med < 0.5 * (hi - lo)
        out.append(
            {
                "variant": variant.name,
                "parameter": k,
                "n_trials": len(vals),
                "n_intervals": len(widths),
                "median_width": med,
                "cohort_range": rng,
                "informative": bool(widths)
                and 2 * len(widths) >= len(vals)
                and math.isfinite(rng)
                and med < rng
                and within_bounds,
            }
        )
    return out


def _central_range(sorted_vals: Sequence[float]) -> float:
    """The central 95% range of values (2.5th to 97.5th percentile, linear)."""
    import numpy as np

    if len(sorted_vals) < 2:
        return math.nan
    lo, hi = np.percentile(np.asarray(sorted_vals), [2.5, 97.5])
    return float(hi - lo)


def _coverage(
    intervals: Sequence[Mapping], truth: Sequence[Mapping], parameters: Sequence[str]
) -> dict[tuple[str, str], float]:
    """(parameter, subset) -> share of the trials whose 95% interval holds the true
    value (subsets as in the recovery table: ``all`` and per amplitude)."""
    if not intervals:
        return {}
    true_by = {trial_key(r): r for r in with_combinations(truth)}
    hits: dict[tuple[str, str], list[bool]] = {}
    for c in intervals:
        k = c["parameter"]
        if k not in parameters or not _finite_interval(c):
            continue
        t = true_by.get(trial_key(c))
        if t is None:
            continue
        ok = float(c["ci_low"]) <= float(t[k]) <= float(c["ci_high"])
        for sub in ("all", f"{float(c['amplitude_deg']):g} deg"):
            hits.setdefault((k, sub), []).append(ok)
    return {key: sum(h) / len(h) for key, h in hits.items()}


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
) -> dict[str, list[dict]]:
    """Every statistics table of one cohort.

    Parameters
    ----------
    fits
        variant -> fit-table rows (``results/fits/{cohort}/{variant}.tsv``).
    variants
        variant name -> :class:`headsway.model.parameters.Variant` (every key of ``fits``).
    truth, own_noise_mm
        A synthetic cohort's true parameters and its own marker noise.
    refits
        Recovery refits at other noise levels (rows of :func:`headsway.twin.recovery.refit_subject`
        with ``noise_factor`` and ``marker_noise_mm``; excluded trials carry ``excluded``).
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
        out["table2"].extend(_table2_rows(variants[v], used[v]))
        out["anova"].extend(_anova_rows(variants[v], used[v]))
        out["anova_log"].extend(_anova_rows(variants[v], used[v], log=True))
    out["table2_paper"] = _paper_layout(out["table2"])
    out["audit"] = _audit_rows(fl, variants)
    for v, rows in fl.items():
        out["intervals"].extend(_interval_rows(variants[v], rows, (intervals or {}).get(v, ())))
    if truth is not None:
        tr = _floats(truth)
        made = variants.get(REFERENCE_VARIANT) or next(iter(variants.values()))
        out["truth_anova"] = _anova_rows(
            made, tr, parameters=made.reported_parameters()[0], name="truth"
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
