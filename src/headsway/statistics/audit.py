"""The variant audit: how each model variant fits a cohort against the reference variant.

Per variant: the in-sample and out-of-sample errors, AIC and AICc (of the weighted
chi-square), paired Wilcoxon tests on subject means against the reference, the share of
converged fits, the nesting check, and the chi-bar-square reference of a likelihood-ratio
test on a bound (:func:`chi_bar_square_p`).  The rows of ``audit.tsv`` are made in
:mod:`headsway.statistics.audit_rows`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["AuditRow", "aic", "variant_audit"]


@dataclass(frozen=True)
class AuditRow:
    """A variant's fit quality over a cohort."""

    variant: str
    n: int
    mean_error: float
    median_error: float
    mean_aic: float
    wilcoxon_vs: str
    wilcoxon_n: int
    wilcoxon_p: float
    median_difference: float
    message: str = ""
    mean_aicc: float = math.nan
    n_lower: int = 0
    subject_n: int = 0
    subject_wilcoxon_p: float = math.nan
    cross_amplitude_error: float = math.nan
    cross_median_difference: float = math.nan
    cross_n_lower: int = 0
    cross_n: int = 0
    cross_wilcoxon_p: float = math.nan


def subject_means(values: Mapping[tuple, float]) -> dict[str, float]:
    """Per subject the mean of its trials' finite values (trial keys: subject first)."""
    by: dict[str, list[float]] = {}
    for k, x in values.items():
        if math.isfinite(x):
            by.setdefault(str(k[0]), []).append(x)
    return {s: float(np.mean(v)) for s, v in by.items()}


def chi_bar_square_p(lr: Sequence[float]) -> float:
    """p of a cohort's likelihood-ratio test of one parameter on its bound per trial
    (theta_G = 0 of iii against ii): under the null each trial's statistic is
    ``1/2 chi^2_0 + 1/2 chi^2_1`` (Self and Liang 1987), so their sum over ``n``
    independent trials is the chi-bar-square mixture ``sum_k Bin(k; n, 1/2) chi^2_k``.
    NaN without a finite statistic."""
    from scipy.stats import binom, chi2

    x = np.array([v for v in lr if math.isfinite(v)])
    if x.size == 0:
        return math.nan
    t = float(np.sum(np.maximum(x, 0.0)))
    n = x.size
    k = np.arange(n + 1)
    tail = np.where(k == 0, float(t <= 0.0), chi2.sf(t, np.maximum(k, 1)))
    return float(min(1.0, np.sum(binom.pmf(k, n, 0.5) * tail)))


def aic(chi2: float, n_free: int) -> float:
    """Akaike's criterion of one fit from its weighted chi-square: with the band values'
    variances known from the record (a Gaussian likelihood), ``-2 ln L = chi^2 +``
    a constant of the data, so ``AIC = chi^2 + 2 k`` (up to that constant, the same for
    every variant of a trial)."""
    return float(chi2) + 2 * n_free


def aicc(chi2: float, n_free: int, n_values: int = 22) -> float:
    """AIC with the small-sample correction ``2 k (k + 1) / (n - k - 1)``: with 22 real
    residuals and 6-7 parameters it penalises a parameter about twice as much as AIC."""
    k, n = n_free, n_values
    return aic(chi2, k) + (2 * k * (k + 1) / (n - k - 1) if n - k - 1 > 0 else math.inf)


def _paired(e: Mapping, ref: Mapping, tie: float):
    """Paired differences (ties below ``tie`` set to 0), their Wilcoxon p (NaN below two
    non-zero differences), median and the count of lower ones."""
    from scipy.stats import wilcoxon

    keys = sorted(k for k in set(e) & set(ref) if math.isfinite(e[k]) and math.isfinite(ref[k]))
    d = np.array([e[k] - ref[k] for k in keys])
    d[np.abs(d) < tie] = 0.0
    if np.count_nonzero(d) < 2:
        return keys, d, math.nan, math.nan
    return keys, d, float(wilcoxon(d, zero_method="wilcox").pvalue), float(np.median(d))


def variant_audit(
    errors: Mapping[str, Mapping[tuple, float]],
    n_free: Mapping[str, int],
    reference: str,
    tie_tolerance: float = 1e-5,
    cross: Mapping[str, Mapping[tuple, float]] | None = None,
    chi2: Mapping[str, Mapping[tuple, float]] | None = None,
) -> list[AuditRow]:
    """Mean and median error, mean AIC, and the paired Wilcoxon signed-rank test of each
    variant's per-trial errors against ``reference``'s.

    Parameters
    ----------
    errors
        variant -> trial key -> error.
    n_free
        variant -> number of free parameters.
    reference
        Variant the others are compared with (the paper's: ``ii``).
    tie_tolerance
        Paired differences smaller than this count as ties (dropped by the signed-rank
        test): the two simulators agree to ~1e-6 in the error, so a nesting variant that
        only reproduces its nested optimum differs by numerics, not by fit.
    cross
        variant -> trial key -> cross-amplitude error (the mean error of the fit's
        predictions of the same subject's trials at the other amplitudes, in the same
        vision condition): the out-of-sample comparison, paired on the subjects' means
        (the fits never saw the trials they predict).
    chi2
        variant -> trial key -> the fit's weighted chi-square: its AIC and AICc
        (:func:`aic`); without it, the squared error stands for it.
    """
    out = []
    ref = errors.get(reference, {})
    for v, e in errors.items():
        vals = np.array(list(e.values()), dtype=float)
        if vals.size == 0:
            out.append(
                AuditRow(
                    v,
                    0,
                    math.nan,
                    math.nan,
                    math.nan,
                    reference,
                    0,
                    math.nan,
                    math.nan,
                    "no fitted trials",
                )
            )
            continue
        c2 = np.array(
            [x for x in (chi2 or {}).get(v, {}).values() if math.isfinite(x)]
            if chi2 is not None
            else vals**2
        )
        a = float(np.mean([aic(x, n_free[v]) for x in c2])) if c2.size else math.nan
        ac = float(np.mean([aicc(x, n_free[v]) for x in c2])) if c2.size else math.nan
        keys, d, p, med = _paired(e, ref, tie_tolerance)
        n_lower = int(np.count_nonzero(d < 0))
        msg = ""
        if v == reference:
            msg = "reference"
        elif np.count_nonzero(d) < 2:
            msg = f"no paired differences above {tie_tolerance:g} (n = {len(keys)})"
        # the same paired test on subjects' means: trials of a subject are not independent
        se, sr = subject_means(e), subject_means(ref)
        subj = {(k,): x for k, x in se.items()}
        _, sd, sp, _ = _paired(subj, {(k,): x for k, x in sr.items()}, tie_tolerance)
        o = {
            "subject_n": len(sd),
            "subject_wilcoxon_p": sp if v != reference else math.nan,
        }
        if cross is not None and v in cross:
            cv = np.array([x for x in cross[v].values() if math.isfinite(x)])
            cs, cr = subject_means(cross[v]), subject_means(cross.get(reference, {}))
            ck, cd, cp, cmed = _paired(
                {(k,): x for k, x in cs.items()}, {(k,): x for k, x in cr.items()}, tie_tolerance
            )
            o.update(
                {
                    "cross_amplitude_error": float(np.mean(cv)) if cv.size else math.nan,
                    "cross_median_difference": cmed,
                    "cross_n_lower": int(np.count_nonzero(cd < 0)),
                    "cross_n": len(ck),
                    "cross_wilcoxon_p": cp if v != reference else math.nan,
                }
            )
        out.append(
            AuditRow(
                v,
                int(vals.size),
                float(np.mean(vals)),
                float(np.median(vals)),
                a,
                reference,
                len(keys),
                p,
                med,
                msg,
                ac,
                n_lower,
                **o,
            )
        )
    return out


# ------------------------------------------------------------ reported parameters


# ------------------------------------------------------------------ dispersion


# ------------------------------------------------------------------ recovery


# ------------------------------------------------------------------ Table 2 check


# ------------------------------------------------------------------ between cohorts
