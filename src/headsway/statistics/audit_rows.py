"""The rows of the variant audit (``audit.tsv``): per variant against the reference, the
out-of-sample and cross-amplitude errors, the subject-level Wilcoxon tests, AIC and the
likelihood-ratio test where a variant nests another."""

from __future__ import annotations

import math
from collections.abc import Mapping

from ..model.parameters import REFERENCE_VARIANT
from ..model.variants import Variant
from .audit import variant_audit
from .trials import trial_key


def _num_or_nan(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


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
    (:func:`headsway.statistics.audit.chi_bar_square_p`); NaN where it does not apply.

    Too liberal for theta_G at this information (docs/workflow.md, "Statistics, audits and the
    report"), so the report shows it without letting it decide
    (:func:`headsway.report.verdict.variant_verdict`)."""
    from .audit import chi_bar_square_p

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
