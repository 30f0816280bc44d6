"""The variant verdict in words: which model variant the data prefer, from the audit's
out-of-sample and cross-amplitude errors, subject-level tests and likelihood ratios
(each clause from one column of ``audit.tsv``)."""

from __future__ import annotations

import math
from collections.abc import Mapping

from .format import (
    Sentence,
    _f,
    _num,
    _peq,
)

__all__ = ["variant_verdict"]


def variant_verdict(r: Mapping, base: Mapping, alpha: float) -> Sentence:
    """The comparison of a variant with the reference in words that agree with the
    numbers: "better" only when the paired test on the subjects' means is significant
    *and* AIC of the weighted likelihood (which pays for parameters; AICc where there is
    none) *and* the out-of-sample error prefer it (the prediction of the same subject's
    trial at the other amplitude, which the fit never saw: the paper's own test of the
    dead zone; the subjects' median paired difference); a variant that nests the
    reference cannot fit worse in sample, so its in-sample improvement alone is never
    worded as a finding.  The likelihood-ratio test of a nesting variant's
    extra parameter (``lrt_p``) is reported but does not decide: against its
    chi-bar-square reference it rejected in 13 of the 20 null cohorts of
    ``benchmarks/bench_false_positives.py --lrt`` (a dead-zone threshold is not a regular
    parameter, and the mixture's reference is too small for it), where the verdict said
    "better" in none."""
    v, ref = r["variant"], r["reference"]
    d = _num(r["median_difference"])
    # trials of a subject are not independent: the paired test on the subjects' means
    p_subj = _num(r.get("subject_wilcoxon_p"))
    p = p_subj if math.isfinite(p_subj) else _num(r["wilcoxon_p"])
    lrt = _num(r.get("lrt_p"))
    sig = p < alpha
    # AIC of the weighted likelihood (the band variances are the record's own, known: no
    # small-sample correction for an estimated variance); AICc where there is no AIC
    crit = "AIC" if math.isfinite(_num(r.get("mean_aic"))) else "AICc"
    key = "mean_aic" if crit == "AIC" else "mean_aicc"
    a_v, a_ref = _num(r[key]), _num(base[key])
    aicc_prefers = v if a_v < a_ref else ref
    od = _num(r.get("cross_median_difference"))
    oos_prefers = (v if od < 0 else ref) if math.isfinite(od) else None
    prefer = aicc_prefers if oos_prefers in (None, aicc_prefers) else None
    also = (
        f" and the prediction of the other amplitude prefers {oos_prefers}" if oos_prefers else ""
    )
    nests = r.get("nests") == ref
    n_lower, n_pairs = int(_num(r["n_lower"])), int(_num(r["wilcoxon_n"]))
    on = f"on the {r.get('subject_n')} subjects' means" if math.isfinite(p_subj) else "on trials"
    numbers = (
        f"mean error {_f(r['mean_error'], 3)} against {_f(base['mean_error'], 3)}, lower in "
        f"{n_lower} of {n_pairs} trials, median paired difference {d:+.3g}, Wilcoxon {on} "
        f"{_peq(p)}; mean {crit} {_f(a_v, 4)} against {_f(a_ref, 4)}"
    )
    if math.isfinite(lrt):
        numbers += (
            f"; likelihood-ratio test of its extra parameter against the chi-bar-square "
            f"reference {_peq(lrt)} (not used for the verdict: that reference is too small "
            f"for a dead-zone threshold, it rejected in null cohorts)"
        )
    if oos_prefers is not None:
        numbers += (
            f"; predicting the same subject's trial at the other amplitude, mean error "
            f"{_f(r.get('cross_amplitude_error'), 3)} against "
            f"{_f(base.get('cross_amplitude_error'), 3)}, lower in {r.get('cross_n_lower')} "
            f"of {r.get('cross_n')} subjects, median difference {od:+.3g}, Wilcoxon on the "
            f"subjects' means {_peq(r.get('cross_wilcoxon_p'))}"
        )
    if sig and d < 0 and prefer == v:
        verdict = "better"
        text = (
            f"Variant {v} fits better than {ref}, also when its parameters are paid for "
            f"({numbers})."
        )
    elif nests:
        verdict = "not_supported"
        text = (
            f"Variant {v} nests {ref}, so its in-sample error cannot be larger; that alone "
            f"is no finding. {crit} prefers {aicc_prefers}"
            + also
            + ": "
            + (
                f"no evidence that {v} describes the data better ({numbers})."
                if ref in (aicc_prefers, oos_prefers)
                else f"the improvement is not significant ({numbers})."
            )
        )
    elif sig and d > 0 and prefer == ref:
        verdict = "worse"
        text = f"Variant {v} fits worse than {ref} ({numbers})."
    elif sig:
        verdict = "unclear"
        text = (
            f"Variant {v} has a {'lower' if d < 0 else 'higher'} error than {ref} in sample, "
            f"but {crit} prefers {aicc_prefers}" + also + f": no clear difference ({numbers})."
        )
    else:
        verdict = "no_difference"
        text = f"Variant {v} and {ref} fit the data equally well within the test ({numbers})."
    return Sentence(
        "variant_comparison",
        text,
        {
            "variant": v,
            "reference": ref,
            "verdict": verdict,
            "median_difference": d,
            "p": p,
            "lrt_p": lrt,
            "significant": sig,
            "aicc_prefers": aicc_prefers,
            "oos_prefers": oos_prefers,
            "n_lower": n_lower,
        },
    )
