"""Linear mixed models of the per-trial estimates (statsmodels' MixedLM): the
vision x amplitude model of one cohort, and the between-cohorts contrast."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

__all__ = ["Contrast", "MixedResult", "mixed_model"]


@dataclass(frozen=True)
class Contrast:
    """A cohort's difference to the reference cohort, averaged over the conditions."""

    cohort: str
    estimate: float
    se: float
    z: float
    p: float


@dataclass(frozen=True)
class MixedResult:
    """Linear mixed model of one parameter across cohorts."""

    parameter: str
    reference: str
    n_subjects: int
    n_trials: int
    contrasts: tuple[Contrast, ...] = ()
    converged: bool = True
    message: str = ""


def mixed_model(rows: Sequence[Mapping], parameter: str, reference: str) -> MixedResult:
    """Cohort x vision x amplitude linear mixed model with a random intercept per subject.

    ``y ~ C(cohort, Treatment(reference)) * C(vision, Sum) * C(amplitude, Sum)``, fitted
    by REML (statsmodels ``MixedLM``).  Vision and amplitude are sum-coded, so a cohort
    coefficient is that cohort's difference to ``reference`` averaged over the four
    conditions.

    Parameters
    ----------
    rows
        Fit-table rows with ``cohort, subject, vision, amplitude_deg`` and the parameter.
        Subjects are identified within their cohort.
    """
    import warnings

    cohorts = list(dict.fromkeys(str(r["cohort"]) for r in rows))
    n_trials = len(rows)
    subjects = {(str(r["cohort"]), str(r["subject"])) for r in rows}
    base = MixedResult(parameter, reference, len(subjects), n_trials)
    if reference not in cohorts:
        return replace(base, message=f"reference cohort {reference!r} has no fitted trials")
    if len(cohorts) < 2:
        return replace(base, message="one cohort only: no between-cohort comparison")
    per = {c: sum(1 for s in subjects if s[0] == c) for c in cohorts}
    small = [c for c, n in per.items() if n < 2]
    if small:
        return replace(base, message=f"cohort(s) {small} have fewer than 2 subjects: no model")
    y = np.array([float(r[parameter]) for r in rows])
    if np.ptp(y) == 0:
        return replace(base, message=f"{parameter} is constant across trials: no model")
    import pandas as pd
    import statsmodels.formula.api as smf

    df = pd.DataFrame(
        {
            "y": y,
            "cohort": [str(r["cohort"]) for r in rows],
            "vision": [str(r["vision"]) for r in rows],
            "amplitude": [f"{float(r['amplitude_deg']):g}" for r in rows],
            "subject": [f"{r['cohort']}/{r['subject']}" for r in rows],
        }
    )
    levels = [reference] + [c for c in cohorts if c != reference]
    df["cohort"] = pd.Categorical(df["cohort"], categories=levels)
    one_level = [k for k in ("vision", "amplitude") if df[k].nunique() < 2]
    terms = [f"C(cohort, Treatment({reference!r}))"] + [
        f"C({k}, Sum)" for k in ("vision", "amplitude") if k not in one_level
    ]
    formula = "y ~ " + " * ".join(terms)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            fit = smf.mixedlm(formula, df, groups=df["subject"]).fit(reml=True)
        except (ValueError, np.linalg.LinAlgError) as exc:
            return replace(base, message=f"MixedLM failed: {exc}")
    notes = sorted({str(w.message).splitlines()[0] for w in caught})
    contrasts = []
    for c in levels[1:]:
        name = f"C(cohort, Treatment({reference!r}))[T.{c}]"
        contrasts.append(
            Contrast(
                c,
                float(fit.params[name]),
                float(fit.bse[name]),
                float(fit.tvalues[name]),
                float(fit.pvalues[name]),
            )
        )
    msg = "; ".join(notes)
    if one_level:
        msg = (f"only one level of {', '.join(one_level)}; " + msg).rstrip("; ")
    return replace(base, contrasts=tuple(contrasts), converged=bool(fit.converged), message=msg)
