"""Statistics of the fitted parameters: the paper's ANOVA and its within-vision contrasts.

* :func:`rm_anova` -- two-way repeated-measures ANOVA, vision x amplitude within subjects
  (the balanced design's sums of squares, each effect against its subject-by-effect
  stratum: statsmodels ``AnovaRM``'s test, without its model fit), with partial eta
  squared.  Subjects lacking a condition are
  dropped from the test and named in the result.
* :func:`amplitude_effect` -- the amplitude effect within one vision condition (a one-way
  repeated-measures ANOVA with two levels, F = t^2 of the paired t-test), the paper's
  "K_PP larger at 0.5 deg with EC, p = 0.04; EO p = 0.24".
* :func:`holm` -- Holm's step-down adjustment across parameters.

Degenerate input (fewer than two complete subjects, a parameter constant across trials)
gives a result with a ``message`` and no statistics instead of an exception, so a report
can say why a test is missing.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ..model.parameters import COMBINATIONS, CONDITIONS

__all__ = [
    "AnovaResult",
    "AuditRow",
    "Dispersion",
    "MixedResult",
    "PopulationSettings",
    "Recovery",
    "RecoverySettings",
    "StatisticsSettings",
    "Table2Cell",
    "aic",
    "amplitude_effect",
    "dispersion",
    "holm",
    "mixed_model",
    "recovery",
    "rm_anova",
    "table2_check",
    "variant_audit",
    "with_combinations",
]


@dataclass(frozen=True)
class StatisticsSettings:
    """The ``statistics`` section of the configuration.

    Attributes
    ----------
    alpha
        Significance level of every test (after Holm's correction where it applies).
    table2_n_se
        The Table 2 check's tolerance: a cell mean lies "within" when it is at most this
        many standard errors (std / sqrt(n)) from the paper's.
    include_unconverged
        Keep fits that did not converge or stopped at a bound in Table 2, the ANOVAs and
        the mixed models (by default they are left out, counted and listed).
    """

    alpha: float = 0.05
    table2_n_se: float = 3.0
    include_unconverged: bool = False

    def __post_init__(self) -> None:
        if not 0 < self.alpha < 1:
            raise ValueError(f"alpha must lie in (0, 1), got {self.alpha}")
        if not self.table2_n_se > 0:
            raise ValueError(f"table2_n_se must be positive, got {self.table2_n_se}")


@dataclass(frozen=True)
class RecoverySettings:
    """The ``recovery`` section: the recovery audit of synthetic cohorts.

    Attributes
    ----------
    noise_factors
        Marker-noise levels refitted, as multiples of the cohort's own (0: noiseless);
        the own level (1) is the cohort's main fits.
    variants
        Variants refitted at those levels (every variant is audited at the own level).
    max_median_rel_error, min_correlation
        A parameter is called *identifiable* when its median relative error is at most
        ``max_median_rel_error`` and its fits correlate with the truth at
        ``r >= min_correlation``.
    """

    noise_factors: tuple[float, ...] = (0.0, 3.0)
    variants: tuple[str, ...] = ("ii",)
    max_median_rel_error: float = 0.25
    min_correlation: float = 0.7

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise_factors", tuple(float(f) for f in self.noise_factors))
        object.__setattr__(self, "variants", tuple(str(v) for v in self.variants))
        if any(not (math.isfinite(f) and f >= 0) for f in self.noise_factors):
            raise ValueError(f"noise_factors must be >= 0, got {list(self.noise_factors)}")
        if len(set(self.noise_factors)) != len(self.noise_factors):
            raise ValueError(f"noise_factors repeat a level: {list(self.noise_factors)}")
        if not self.max_median_rel_error > 0:
            raise ValueError("max_median_rel_error must be positive")
        if not -1 <= self.min_correlation <= 1:
            raise ValueError("min_correlation must lie in [-1, 1]")

    @property
    def refit_levels(self) -> tuple[float, ...]:
        """The levels that are refitted (the own level, 1, is the main fits)."""
        return tuple(f for f in self.noise_factors if f != 1.0)


@dataclass(frozen=True)
class PopulationSettings:
    """The ``population`` section of the configuration (:mod:`headsway.statistics.population`).

    Attributes
    ----------
    max_relinearisations
        Upper limit of the outer iterations (linearise every trial, fit the linear
        mixed model, move every trial to its posterior mode).
    tolerance
        The outer iterations stop when no condition mean moves by more than this many
        of its standard errors.
    em_iterations
        Upper limit of the EM iterations of one linear mixed-model fit.
    resamples, seed
        Subject resamples of the two-stage reference and their seed.
    dispersion
        Scale every trial's likelihood by the cohort's pooled ``chi^2 / dof`` at the
        per-trial fits (quasi-likelihood): the band noise from the record can be off by
        a common factor (on the ``clean`` twin it is about 30 times too large), and the
        pooling weighs trials by it.
    hierarchical_variants
        The variants whose trials are pooled hierarchically (10-20 s of one core each
        on the default cohort); every variant gets the two-stage reference.
    """

    hierarchical_variants: tuple[str, ...] = ("ii",)
    max_relinearisations: int = 20
    tolerance: float = 0.05
    em_iterations: int = 100
    resamples: int = 2000
    seed: int = 0
    dispersion: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "hierarchical_variants", tuple(self.hierarchical_variants))
        for k in ("max_relinearisations", "em_iterations", "resamples"):
            if int(getattr(self, k)) < 1:
                raise ValueError(f"population {k} must be >= 1, got {getattr(self, k)}")
        if not self.tolerance > 0:
            raise ValueError(f"population tolerance must be positive, got {self.tolerance}")


@dataclass(frozen=True)
class Effect:
    """One F test: F, its degrees of freedom, p and partial eta squared."""

    F: float
    df_num: float
    df_den: float
    p: float
    partial_eta2: float


@dataclass(frozen=True)
class AnovaResult:
    """Result of a repeated-measures test on one parameter.

    ``effects`` maps the effect's name (``vision``, ``amplitude``, ``vision:amplitude``)
    to its :class:`Effect`; empty when ``message`` says why no test was possible.
    """

    parameter: str
    n_subjects: int
    dropped: tuple[str, ...] = ()
    effects: dict[str, Effect] = field(default_factory=dict)
    message: str = ""


def _cells(rows: Sequence[Mapping], parameter: str, conditions: Sequence[tuple[str, float]]):
    """subject -> condition -> mean value (trials of a condition averaged; subjects and
    their conditions in the order they first appear)."""
    wanted = {(str(v), float(a)) for v, a in conditions}
    sums: dict[str, dict[tuple[str, float], list[float]]] = {}
    for r in rows:
        c = (str(r["vision"]), float(r["amplitude_deg"]))
        y = float(r[parameter])
        if c not in wanted or not math.isfinite(y):  # no value (a log of 0) is no cell
            continue
        acc = sums.setdefault(str(r["subject"]), {}).setdefault(c, [0.0, 0])
        acc[0] += y
        acc[1] += 1
    return {s: {c: t / n for c, (t, n) in d.items()} for s, d in sums.items()}


def _complete(rows, parameter, conditions, what: str):
    """Per-subject cell means of the subjects having every condition, those dropped, and
    a result standing for the test when fewer than two subjects remain."""
    cells = _cells(rows, parameter, conditions)
    keep = sorted(s for s, d in cells.items() if all(c in d for c in conditions))
    dropped = tuple(sorted(s for s in cells if s not in keep))
    early = None
    if len(keep) < 2:
        early = AnovaResult(
            parameter, len(keep), dropped, message=f"{len(keep)} subject(s) with {what}: no test"
        )
    return cells, keep, dropped, early


def rm_anova(
    rows: Sequence[Mapping],
    parameter: str,
    visions: Sequence[str] = ("EC", "EO"),
    amplitudes: Sequence[float] = (0.5, 1.0),
) -> AnovaResult:
    """Two-way repeated-measures ANOVA (vision x amplitude within subjects) of one parameter.

    Parameters
    ----------
    rows
        Fit-table rows with ``subject, vision, amplitude_deg`` and the parameter.
    parameter
        Column to test.
    """
    visions = list(dict.fromkeys(visions))
    amplitudes = list(dict.fromkeys(float(a) for a in amplitudes))
    conditions = [(v, a) for v in visions for a in amplitudes]
    cells, keep, dropped, early = _complete(rows, parameter, conditions, "all four conditions")
    if early is not None:
        return early
    vals = np.array([[cells[s][c] for c in conditions] for s in keep])
    if np.ptp(vals) == 0:
        return AnovaResult(
            parameter, len(keep), dropped, message=f"{parameter} is constant across trials: no test"
        )
    y = vals.reshape(len(keep), len(visions), len(amplitudes))
    effects = {
        name: _rm_effect(*ss) for name, ss in zip(RM_EFFECTS, _rm_sums_of_squares(y), strict=True)
    }
    return AnovaResult(parameter, len(keep), dropped, effects)


#: The effects of :func:`rm_anova`, in the order of statsmodels' ``AnovaRM`` table.
RM_EFFECTS = ("vision", "amplitude", "vision:amplitude")


def _rm_sums_of_squares(y: np.ndarray) -> list[tuple[float, float, float, float]]:
    """``(SS_effect, df_effect, SS_error, df_error)`` of a two-way within-subject design,
    ``y[subject, a, b]`` (one value per cell): each effect is tested against its own
    interaction with subjects, as ``AnovaRM`` does::

        SS_A  = n b sum_i (m_i.. - m)^2          SS_AS  = b sum_is (m_is - m_i - m_s + m)^2
        SS_AB = n sum_ij (m_ij - m_i - m_j + m)^2
        SS_ABS = sum_ijs (y_ijs - m_ij - m_is - m_js + m_i + m_j + m_s - m)^2
    """
    n, a, b = y.shape
    m = y.mean()
    m_s = y.mean(axis=(1, 2))[:, None, None]
    m_a = y.mean(axis=(0, 2))[None, :, None]
    m_b = y.mean(axis=(0, 1))[None, None, :]
    m_ab = y.mean(axis=0)[None, :, :]
    m_as = y.mean(axis=2)[:, :, None]
    m_bs = y.mean(axis=1)[:, None, :]
    ss_a = n * b * float(((m_a - m) ** 2).sum())
    ss_as = b * float(((m_as - m_a - m_s + m) ** 2).sum())
    ss_b = n * a * float(((m_b - m) ** 2).sum())
    ss_bs = a * float(((m_bs - m_b - m_s + m) ** 2).sum())
    ss_ab = n * float(((m_ab - m_a - m_b + m) ** 2).sum())
    ss_abs = float(((y - m_ab - m_as - m_bs + m_a + m_b + m_s - m) ** 2).sum())
    return [
        (ss_a, a - 1.0, ss_as, (a - 1.0) * (n - 1.0)),
        (ss_b, b - 1.0, ss_bs, (b - 1.0) * (n - 1.0)),
        (ss_ab, (a - 1.0) * (b - 1.0), ss_abs, (a - 1.0) * (b - 1.0) * (n - 1.0)),
    ]


def _rm_effect(ss: float, d1: float, ss_err: float, d2: float) -> Effect:
    """F test of one within-subject effect against its error stratum."""
    from scipy.stats import f as fdist

    if ss_err > 0:
        F = (ss / d1) / (ss_err / d2)
        p = float(fdist.sf(F, d1, d2))
    else:  # no scatter of the effect across subjects: an exact effect, or none
        F, p = (math.inf, 0.0) if ss > 0 else (math.nan, math.nan)
    eta = F * d1 / (F * d1 + d2) if math.isfinite(F) else math.nan
    return Effect(float(F), d1, d2, p, eta)


def amplitude_effect(
    rows: Sequence[Mapping], parameter: str, vision: str, amplitudes: Sequence[float] = (0.5, 1.0)
) -> AnovaResult:
    """Amplitude effect within one vision condition (paired, F = t^2)."""
    conditions = [(vision, float(a)) for a in amplitudes]
    cells, keep, dropped, early = _complete(rows, parameter, conditions, "both amplitudes")
    if early is not None:
        return early
    d = np.array([cells[s][conditions[0]] - cells[s][conditions[1]] for s in keep])
    n = d.size
    sd = float(np.std(d, ddof=1))
    if sd == 0:
        return AnovaResult(
            parameter,
            n,
            dropped,
            message=f"{parameter}: identical differences in every subject: no test",
        )
    t = float(np.mean(d)) / (sd / math.sqrt(n))
    from scipy.stats import f as fdist

    F = t * t
    p = float(fdist.sf(F, 1, n - 1))
    return AnovaResult(
        parameter, n, dropped, {"amplitude": Effect(F, 1.0, float(n - 1), p, F / (F + n - 1))}
    )


def holm(p: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p values; NaN entries (tests that were not possible) are
    kept as NaN and not counted.

    With the ``m`` finite p values sorted, ``p_(1) <= ... <= p_(m)``, the adjusted value
    is ``max_{j <= i} min(1, (m - j + 1) p_(j))`` (Holm 1979; statsmodels'
    ``multipletests(method="holm")``, which this equals to rounding, but which runs the
    garbage collector on every call)."""
    p = np.asarray(p, dtype=float)
    out = np.full(p.size, np.nan)
    ok = np.flatnonzero(np.isfinite(p))
    if ok.size:
        order = ok[np.argsort(p[ok], kind="stable")]
        m = order.size
        adj = np.minimum(1.0, (m - np.arange(m)) * p[order])
        out[order] = np.maximum.accumulate(adj)
    return out.tolist()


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
def with_combinations(rows: Sequence[Mapping]) -> list[dict]:
    """Rows with the :data:`COMBINATIONS` columns added (floats)."""
    out = []
    for r in rows:
        d = dict(r)
        for name, (a, g) in COMBINATIONS.items():
            d[name] = float(r[a]) * (1.0 + float(r[g]))
        out.append(d)
    return out


# ------------------------------------------------------------------ dispersion
@dataclass(frozen=True)
class Dispersion:
    """Spread of one parameter in one condition: mean, std (n - 1), CV = std / |mean|."""

    vision: str
    amplitude_deg: float
    parameter: str
    n: int
    mean: float
    std: float
    cv: float


def dispersion(
    rows: Sequence[Mapping],
    parameters: Sequence[str],
    conditions: Sequence[tuple[str, float]] = CONDITIONS,
) -> list[Dispersion]:
    """Coefficient of variation of each parameter per condition (NaN below two trials or
    at a zero mean: nothing to divide by)."""
    out = []
    for vis, amp in conditions:
        sel = [r for r in rows if r["vision"] == vis and float(r["amplitude_deg"]) == amp]
        for k in parameters:
            x = np.array([float(r[k]) for r in sel])
            m = float(np.mean(x)) if x.size else math.nan
            sd = float(np.std(x, ddof=1)) if x.size > 1 else math.nan
            cv = sd / abs(m) if x.size > 1 and m != 0 else math.nan
            out.append(Dispersion(vis, float(amp), k, int(x.size), m, sd, cv))
    return out


# ------------------------------------------------------------------ recovery
@dataclass(frozen=True)
class Recovery:
    """Fitted against true values of one parameter over a set of trials.

    ``bias`` and ``rmse`` are in the parameter's unit; ``median_rel_error`` is the median
    of ``|fit - true| / |true|``; ``correlation`` is Pearson's r between fitted and true.
    """

    parameter: str
    subset: str
    n: int
    bias: float
    rmse: float
    median_rel_error: float
    correlation: float
    identifiable: bool
    message: str = ""


def trial_key(r: Mapping) -> tuple[str, str, float, int]:
    """(subject, vision, amplitude_deg, trial) of a table row, normalised."""
    return (str(r["subject"]), str(r["vision"]), float(r["amplitude_deg"]), int(r["trial"]))


def recovery(
    fitted: Sequence[Mapping],
    truth: Sequence[Mapping],
    parameters: Sequence[str],
    *,
    max_median_rel_error: float = RecoverySettings.max_median_rel_error,
    min_correlation: float = RecoverySettings.min_correlation,
) -> list[Recovery]:
    """Bias, RMSE, median relative error and correlation of fitted against true values,
    over all trials and per amplitude.

    A parameter counts as *identifiable* by the design (in that subset) when its median
    relative error is at most ``max_median_rel_error`` and the fits follow the true
    between-trial variation (``correlation >= min_correlation``, i.e. the truth explains
    about half the variance of the fits or more).  Combination columns
    (:data:`COMBINATIONS`) are computed on both sides when asked for.

    Raises
    ------
    ValueError
        If a fitted trial has no true values (names the trial).
    """
    need_comb = any(k in COMBINATIONS for k in parameters)
    if need_comb:
        fitted, truth = with_combinations(fitted), with_combinations(truth)
    true_by = {trial_key(r): r for r in truth}
    pairs = []
    for r in fitted:
        k = trial_key(r)
        if k not in true_by:
            raise ValueError(f"recovery: fitted trial {k} is not in the truth table")
        pairs.append((k, r, true_by[k]))
    subsets = [("all", lambda k: True)]
    for a in sorted({k[2] for k, _, _ in pairs}):
        subsets.append((f"{a:g} deg", lambda k, a=a: k[2] == a))
    out = []
    for name, sel in subsets:
        chosen = [(r, t) for k, r, t in pairs if sel(k)]
        for p in parameters:
            f = np.array([float(r[p]) for r, _ in chosen])
            t = np.array([float(tt[p]) for _, tt in chosen])
            n = int(f.size)
            if n < 3:
                out.append(
                    Recovery(
                        p,
                        name,
                        n,
                        math.nan,
                        math.nan,
                        math.nan,
                        math.nan,
                        False,
                        f"{n} trial(s): too few to judge",
                    )
                )
                continue
            err = f - t
            nz = t != 0
            rel = float(np.median(np.abs(err[nz]) / np.abs(t[nz]))) if nz.any() else math.nan
            msg = ""
            if np.ptp(t) == 0 or np.ptp(f) == 0:
                r_ = math.nan
                msg = "the same true or fitted value in every trial: no correlation"
            else:
                r_ = float(np.corrcoef(f, t)[0, 1])
            ident = bool(
                math.isfinite(rel)
                and rel <= max_median_rel_error
                and math.isfinite(r_)
                and r_ >= min_correlation
            )
            out.append(
                Recovery(
                    p,
                    name,
                    n,
                    float(np.mean(err)),
                    float(np.sqrt(np.mean(err**2))),
                    rel,
                    r_,
                    ident,
                    msg,
                )
            )
    return out


# ------------------------------------------------------------------ Table 2 check
@dataclass(frozen=True)
class Table2Cell:
    """One cell mean of a fitted Table 2 against the paper's."""

    vision: str
    amplitude_deg: float
    parameter: str
    n: int
    mean: float
    se: float
    paper_mean: float
    z: float
    within: bool
    identifiable: bool


def table2_check(
    rows: Sequence[Mapping],
    paper: Mapping[tuple[str, float], Mapping[str, tuple[float, float]]],
    identifiable: Callable[[str, float], bool],
    n_se: float = StatisticsSettings.table2_n_se,
) -> tuple[list[Table2Cell], float]:
    """Cell means against the paper's: ``|mean - paper| <= n_se * std / sqrt(n)``.

    Parameters
    ----------
    rows
        Fit-table rows.
    paper
        condition -> parameter -> (mean, std), e.g. :data:`headsway.model.parameters.PAPER_TABLE2`.
    identifiable
        ``(parameter, amplitude_deg) -> bool`` from the recovery audit.

    Returns
    -------
    cells, share
        Every cell, and the share within ``n_se`` standard errors among the identifiable
        cells (NaN if none is identifiable).
    """
    cells = []
    for (vis, amp), params in paper.items():
        sel = [r for r in rows if r["vision"] == vis and float(r["amplitude_deg"]) == amp]
        for k, (pm, _) in params.items():
            x = np.array([float(r[k]) for r in sel])
            n = int(x.size)
            m = float(np.mean(x)) if n else math.nan
            se = float(np.std(x, ddof=1)) / math.sqrt(n) if n > 1 else math.nan
            z = (m - pm) / se if n > 1 and se > 0 else math.nan
            cells.append(
                Table2Cell(
                    vis,
                    amp,
                    k,
                    n,
                    m,
                    se,
                    pm,
                    z,
                    bool(math.isfinite(z) and abs(z) <= n_se),
                    bool(identifiable(k, amp)),
                )
            )
    chosen = [c for c in cells if c.identifiable]
    share = sum(c.within for c in chosen) / len(chosen) if chosen else math.nan
    return cells, share


# ------------------------------------------------------------------ between cohorts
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
