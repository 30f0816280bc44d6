"""Population values of the neck parameters per condition, by partial pooling of trials.

At the paper's noise one trial pins down few of its parameters, but a cohort's trials
together say much more about a *condition's* value.  The model (a nonlinear mixed-effects
model) puts every trial's parameters, in the variant's pooling coordinates ``u``
(:class:`Coordinates`: ``K_P(1+K_G)``, ``K_D(1+K_G)``, ``K_PP``, ``K_PD``, ``K_G`` where
the variant identifies it and ``theta_G`` where it is fitted, each on ``log(x + s)``, and
the delay in seconds; :func:`quantity_scale`), as

    u_t = mu_c(t) + b_s(t) + e_t,      b_s ~ N(0, T),   e_t ~ N(0, Sigma)

(condition mean, subject effect, trial effect; ``T`` and ``Sigma`` full covariances), and
the data enter through each trial's own weighted likelihood
``exp(-chi^2_t(u_t) / (2 d))`` (:class:`headsway.model.fitting.TrialObjective`, each band
weighted by its noise from the record; ``d`` the cohort's pooled ``chi^2 / dof`` at the
per-trial fits, a quasi-likelihood dispersion).  Estimation alternates, as Lindstrom and
Bates' algorithm for such models does, (1) a linearisation of every trial's residuals at
its current estimate (``r_t(u) ~ r_t + J_t (u - u_t)``, a forward-difference Jacobian)
and (2) the exact maximum-likelihood fit of the resulting linear-Gaussian mixed model by
EM (each trial integrated out analytically, then each subject's effect), then moves every
trial to its posterior mode under the new model (a step to the linearised posterior
mean, halved until the trial's penalised objective decreases).

A condition's **population value** of a quantity is its mean over subjects on its scale:
the shifted geometric mean ``exp(mu_c) - s`` of a gain, the mean delay; ``K_P =
K_P(1+K_G) / (1+K_G)`` and ``K_D`` likewise are the values the model implies (averaged
over the population's normal spread of the two coordinates).  Their intervals are Wald
intervals on the scale from the model's information for ``mu`` (the linearised model's,
in precision form, so a trial whose own information is singular counts right) with
Student's t on ``n_subjects - 1`` degrees of freedom; contrasts are ratios of
condition values (the delta method to ``log x``), within subjects, with the same
reference.

The simple reference, the **two-stage** estimate, averages the constrained per-trial
fits on the same scales and resamples subjects for its intervals and p-values.

Validated on linear-Gaussian trials (``tests/test_population.py``) and measured on twin
cohorts by ``benchmarks/bench_population.py`` (README, "Population values").
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from ..model.fitting import TrialObjective
from ..model.parameters import COMBINATIONS, Variant
from .core import PopulationSettings, holm, with_combinations

__all__ = [
    "BETWEEN_COLUMNS",
    "CONTRASTS",
    "CONTRAST_COLUMNS",
    "COVERAGE_TARGET",
    "POPULATION_COLUMNS",
    "SUBJECT_COLUMNS",
    "TWIN_COVERAGE",
    "TWIN_WIDTH",
    "UNDEFINED_RATIO",
    "UNINFORMATIVE_WIDTH",
    "Coordinates",
    "Hierarchical",
    "PopulationSettings",
    "PopulationTrial",
    "TwoStage",
    "between_cohort_rows",
    "condition_rows",
    "contrast_rows",
    "coordinates",
    "hierarchical",
    "subject_rows",
    "true_condition_values",
    "two_stage",
]

#: Columns of ``results/population/{cohort}/{variant}.tsv``.
POPULATION_COLUMNS = (
    "parameter",
    "vision",
    "amplitude_deg",
    "estimate",
    "ci_low",
    "ci_high",
    "n_subjects",
    "method",
)
#: Columns of ``{variant}.contrasts.tsv`` (``between_cohorts.tsv`` adds ``variant`` and
#: ``cohort`` in front).
CONTRAST_COLUMNS = ("parameter", "contrast", "ratio", "ci_low", "ci_high", "p", "p_holm", "method")
#: Columns of ``{variant}.subjects.tsv``: the shrunken estimate of every subject in every
#: condition it was recorded in.
SUBJECT_COLUMNS = (
    "subject",
    "vision",
    "amplitude_deg",
    "trial",
    "parameter",
    "estimate",
    "ci_low",
    "ci_high",
)

#: Columns of ``results/population/between_cohorts.tsv``.
BETWEEN_COLUMNS = ("variant", "cohort", *CONTRAST_COLUMNS)

#: Coverage of the true condition values by the 95% intervals on the realistic twin, per
#: method and quantity of variant ii: ``python benchmarks/bench_population.py --seeds 20``
#: (seeds 300-319, the default cohort's settings otherwise, its true spread the
#: calibrated one, 80 condition cells each).
#: Where it is below 0.9 the estimate is biased on the twin or its interval too narrow;
#: the report shows it beside every population value.
TWIN_COVERAGE: dict[str, dict[str, float]] = {
    "hierarchical": {
        "K_P": 0.85,
        "K_D": 0.86,
        "K_PP": 0.74,
        "K_PD": 0.86,
        "K_G": 0.96,
        "delay_s": 0.70,
        "K_P(1+K_G)": 0.95,
        "K_D(1+K_G)": 0.93,
    },
    "two-stage": {
        "K_P": 0.65,
        "K_D": 0.74,
        "K_PP": 0.78,
        "K_PD": 0.91,
        "K_G": 0.94,
        "delay_s": 0.76,
        "K_P(1+K_G)": 0.91,
        "K_D(1+K_G)": 0.85,
    },
}

#: The share of the twin's true condition values a quantity's 95% intervals must hold
#: for its population values to be read as the population's (the report marks the rest).
COVERAGE_TARGET = 0.9

#: Median width of the hierarchical 95% intervals on the twin (same runs), on each
#: quantity's scale (log units of ``x + s``, seconds for the delay): an interval that
#: spans more than a factor of 10 (:data:`UNINFORMATIVE_WIDTH`) holds the truth because
#: it holds almost anything.
TWIN_WIDTH: dict[str, float] = {
    "K_P": 1.62,
    "K_D": 1.68,
    "K_PP": 0.77,
    "K_PD": 0.63,
    "K_G": 4.43,
    "delay_s": 0.056,
    "K_P(1+K_G)": 0.33,
    "K_D(1+K_G)": 0.47,
}
UNINFORMATIVE_WIDTH = math.log(10.0)

#: The within-subject contrasts, in table order.
CONTRASTS = (
    "vision",
    "amplitude",
    "vision:amplitude",
    "amplitude within EC",
    "amplitude within EO",
)

# the smallest p a table shows: Student's tail underflows far out
_P_FLOOR = 1e-300


# ------------------------------------------------------------------ coordinates
@dataclass(frozen=True)
class Coordinates:
    """A variant's pooling coordinates: each reported quantity on its :class:`Scale`.

    Attributes
    ----------
    variant
        The variant.
    names
        One quantity per coordinate (:data:`headsway.model.parameters.COMBINATIONS` in place of
        K_P and K_D where K_G is free; a structurally degenerate variant fits the
        combinations with K_G = 0).
    scales
        The scale of each (:func:`quantity_scale`).
    low, high
        Limits of each coordinate: the value 0 and the variant's upper bound.
    """

    variant: Variant
    names: tuple[str, ...]
    scales: tuple[Scale, ...]
    low: np.ndarray
    high: np.ndarray

    def values(self, u: np.ndarray) -> dict[str, float]:
        """The quantities of coordinates ``u`` (0 at and below the lower limit)."""
        out = {}
        for n, p, sc, lo in zip(self.names, u, self.scales, self.low, strict=True):
            p = float(p)
            if p <= lo:
                out[n] = 0.0
            elif sc.shift is None:
                out[n] = p
            else:  # (an overflow is a coordinate far beyond any bound: infinity)
                out[n] = math.exp(p) - sc.shift if p < 709.0 else math.inf
        return out

    def to_edge(self, u: np.ndarray) -> dict[str, float]:
        """Edge parameters (all of :data:`headsway.model.parameters.PARAM_NAMES`) of coordinates."""
        v = self.variant
        e = {k: float(x) for k, x in v.fixed.items()}
        x = self.values(u)
        kg = x.get("K_G", e.get("K_G", 0.0))
        for n, val in x.items():
            if n in COMBINATIONS:
                e[COMBINATIONS[n][0]] = val / (1.0 + kg)
            else:
                e[n] = val
        if v.structurally_degenerate and "K_G" in v.free:
            e["K_G"] = 0.0
        return e

    def from_edge(self, edge: Mapping[str, float]) -> np.ndarray:
        """Coordinates of edge parameters, clipped to the limits."""
        kg = float(edge.get("K_G", 0.0))  # a degenerate variant's own K_G too
        out = np.empty(len(self.names))
        for i, n in enumerate(self.names):
            val = (
                float(edge[COMBINATIONS[n][0]]) * (1.0 + kg)
                if n in COMBINATIONS
                else float(edge[n])
            )
            out[i] = float(self.scales[i].fwd(val))
        return np.clip(out, self.low, self.high)


@dataclass(frozen=True)
class Scale:
    """The scale ``u`` a quantity ``x`` is pooled and averaged on: ``log(x + shift)``,
    or ``x`` itself where ``shift`` is None (the delay)."""

    shift: float | None

    def fwd(self, x):
        x = np.maximum(x, 0.0)
        return x if self.shift is None else np.log(x + self.shift)

    def inv(self, u):
        if self.shift is None:
            return np.maximum(u, 0.0)
        with np.errstate(over="ignore"):  # infinity: an interval nothing bounds
            return np.maximum(np.exp(u) - self.shift, 0.0)

    def dlog_du(self, u):
        """``d log x / d u``: the delta method's factor from ``u`` to ``log x``."""
        x = np.maximum(self.inv(u), 1e-300)
        if self.shift is None:
            return 1.0 / x
        with np.errstate(over="ignore", invalid="ignore"):
            return np.where(np.isfinite(x), np.exp(u) / x, 1.0)


def quantity_scale(variant: Variant, name: str) -> Scale:
    """A reported quantity's :class:`Scale`: the delay linear (its information hardly
    depends on its value, where a log's falls to nothing at a delay of 0), a gain or
    combination ``log(x + s)`` with ``s`` its zero step
    (:meth:`headsway.model.parameters.Variant.zero_step`; a combination's
    :data:`headsway.model.intervals.BAND_SHIFT`), so that a gain at its bound of 0 has a finite
    place where the trial's likelihood still has a slope."""
    from ..model.intervals import log_shift

    return Scale(None) if name == "delay_s" else Scale(log_shift(name, variant))


def coordinates(variant: Variant) -> Coordinates:
    """The pooling coordinates of a variant (:class:`Coordinates`)."""
    names, scales, high = [], [], []
    free = variant.free
    for k in free:
        if variant.structurally_degenerate and k == "K_G":
            continue
        if k in ("K_P", "K_D") and ("K_G" in free or variant.structurally_degenerate):
            name = next(c for c, (a, _) in COMBINATIONS.items() if a == k)
            hi = math.inf
        else:
            name, hi = k, variant.bound(k)[1]
        sc = quantity_scale(variant, name)
        names.append(name)
        scales.append(sc)
        high.append(float(sc.fwd(hi)) if math.isfinite(hi) else math.inf)
    low = np.array([float(sc.fwd(0.0)) for sc in scales])
    return Coordinates(variant, tuple(names), tuple(scales), low, np.array(high))


# ------------------------------------------------------------------ the trials
@dataclass(frozen=True)
class PopulationTrial:
    """One trial as the population model sees it.

    Attributes
    ----------
    subject, vision, amplitude_deg
        Who and in which condition.
    objective
        Its weighted least-squares objective for the variant.
    start
        Its constrained per-trial fit (edge parameters): the first linearisation point.
    trial
        Its number within the subject and condition.
    """

    subject: str
    vision: str
    amplitude_deg: float
    objective: TrialObjective
    start: Mapping[str, float]
    trial: int = 1

    @property
    def condition(self) -> tuple[str, float]:
        return (self.vision, float(self.amplitude_deg))


# ------------------------------------------------------------------ the estimator
@dataclass(frozen=True)
class Hierarchical:
    """The fitted population model of one cohort and variant.

    Attributes
    ----------
    coords
        The coordinates (:class:`Coordinates`).
    conditions, subjects
        In table order.
    mu
        ``(n_conditions, n_coords)`` condition means of the coordinates.
    cov_mu
        Covariance of ``mu.ravel()`` (the linearised model's inverse information).
    sigma, tau
        Trial and subject covariances of the coordinates.
    trial_mean, trial_cov
        Each trial's posterior mean and covariance of its coordinates (inputs' order).
    trial_subject, trial_condition, trial_number
        Each trial's subject and condition index and its number.
    loglik
        Marginal log-likelihood of the final linearised model (up to a constant).
    dispersion
        The factor the trials' ``chi^2`` were divided by (1 without the correction).
    n_relinearisations, converged, n_evals
        Outer iterations used, whether they met the tolerance, model evaluations.
    """

    coords: Coordinates
    conditions: tuple[tuple[str, float], ...]
    subjects: tuple[str, ...]
    mu: np.ndarray
    cov_mu: np.ndarray
    sigma: np.ndarray
    tau: np.ndarray
    trial_mean: np.ndarray
    trial_cov: np.ndarray
    trial_subject: np.ndarray
    trial_condition: np.ndarray
    trial_number: np.ndarray
    loglik: float
    dispersion: float
    n_relinearisations: int
    converged: bool
    n_evals: int

    def to_json_dict(self) -> dict:
        """Plain data (lists) of everything but the coordinates (rebuilt from the variant)."""
        out = {"variant": self.coords.variant.name}
        for f in fields(self):
            if f.name == "coords":
                continue
            v = getattr(self, f.name)
            out[f.name] = v.tolist() if isinstance(v, np.ndarray) else v
        out["conditions"] = [list(c) for c in self.conditions]
        return out

    @classmethod
    def from_json_dict(cls, d: Mapping, variant: Variant) -> Hierarchical:
        kw = {}
        for f in fields(cls):
            if f.name == "coords":
                kw[f.name] = coordinates(variant)
            elif f.name == "conditions":
                kw[f.name] = tuple((str(v), float(a)) for v, a in d["conditions"])
            elif f.name == "subjects":
                kw[f.name] = tuple(d["subjects"])
            elif isinstance(d[f.name], list):
                kw[f.name] = np.asarray(d[f.name])
            else:
                kw[f.name] = d[f.name]
        return cls(**kw)

    @property
    def df(self) -> int:
        """Degrees of freedom of the intervals and tests: subjects minus one."""
        return max(len(self.subjects) - 1, 1)

    def n_subjects(self, condition: int) -> int:
        return len(set(self.trial_subject[self.trial_condition == condition].tolist()))


def _jacobian(
    obj: TrialObjective, co: Coordinates, phi: np.ndarray, r0: np.ndarray, h: float = 1e-4
):
    """Forward differences of the residuals in the coordinates (backward at an upper
    limit or where the forward point is unstable)."""
    J = np.empty((r0.size, phi.size))
    for j in range(phi.size):
        for sign in (1.0, -1.0):
            q = phi.copy()
            q[j] += sign * h
            if q[j] > co.high[j]:
                continue
            r = obj.residuals(co.to_edge(q))
            if r is not None:
                J[:, j] = sign * (r - r0) / h
                break
        else:
            J[:, j] = 0.0  # unstable both ways: this coordinate tells nothing here
    return J


@dataclass(frozen=True)
class _Linearised:
    """Every trial's residuals linearised at ``phi_0``:
    ``||r + J (phi - phi_0)||^2 = phi' I phi - 2 h' phi + c``."""

    info: np.ndarray  # (N, P, P) I = J'J
    lin: np.ndarray  # (N, P) h = J'(J phi_0 - r)
    const: np.ndarray  # (N,) c = ||J phi_0 - r||^2
    subject: np.ndarray  # (N,) subject index
    condition: np.ndarray  # (N,) condition index
    n_subjects: int
    n_conditions: int


@dataclass(frozen=True)
class _Posterior:
    """The linearised model's posterior given ``(mu, Sigma, T)``: each trial's phi_t
    integrated out analytically, then each subject's effect b_s (batched)."""

    M: np.ndarray  # (N, P, P) (S + I_t)^-1, S = Sigma^-1
    b: np.ndarray  # (n_subjects, P) posterior mean of b_s
    Cb: np.ndarray  # (n_subjects, P, P) its covariance
    phi: np.ndarray  # (N, P) posterior mean of phi_t
    Cphi: np.ndarray  # (N, P, P) its covariance
    Cphib: np.ndarray  # (N, P, P) Cov(phi_t, b_s)
    loglik: float


def _posterior(lz: _Linearised, mu: np.ndarray, sigma: np.ndarray, tau: np.ndarray) -> _Posterior:
    S, Tinv = np.linalg.inv(sigma), np.linalg.inv(tau)
    M = np.linalg.inv(S[None] + lz.info)
    K = M @ S
    mt = mu[lz.condition]
    Smt = mt @ S
    u = Smt + lz.lin  # S mu_t + h_t
    Mu = np.einsum("nij,nj->ni", M, u)
    W = S[None] - S[None] @ K  # each trial's marginal precision of b
    P = S.shape[0]
    Lam = np.repeat(Tinv[None], lz.n_subjects, axis=0)
    np.add.at(Lam, lz.subject, W)
    g = np.zeros((lz.n_subjects, P))
    np.add.at(g, lz.subject, Mu @ S - Smt)
    Cb = np.linalg.inv(Lam)
    b = np.einsum("sij,sj->si", Cb, g)
    phi = Mu + np.einsum("nij,nj->ni", K, b[lz.subject])
    KC = K @ Cb[lz.subject]
    Cphi = M + KC @ np.transpose(K, (0, 2, 1))
    # -2 log L: log|T| + log|Lam| + sum_t [log|Sigma| - log|M_t| + mu_t'S mu_t
    #           - u_t'M_t u_t + c_t] - g'Lam^-1 g   (the 2 pi terms cancel)
    ld_sigma = np.linalg.slogdet(sigma)[1]
    ld_tau = np.linalg.slogdet(tau)[1]
    per_trial = (
        ld_sigma
        - np.linalg.slogdet(M)[1]
        + np.einsum("ni,ni->n", mt, Smt)
        - np.einsum("ni,ni->n", u, Mu)
        + lz.const
    )
    m2 = lz.n_subjects * ld_tau + float(np.sum(np.linalg.slogdet(Lam)[1]))
    m2 += float(np.sum(per_trial)) - float(np.einsum("si,si->", g, b))
    return _Posterior(M, b, Cb, phi, Cphi, KC, -0.5 * m2)


def _linear_mixed_model(lz: _Linearised, mu, sigma, tau, max_iter: int, tol: float = 1e-4):
    """Maximum likelihood of the linearised model by EM, from ``(mu, sigma, tau)``, until
    the log-likelihood gains less than ``tol`` in an iteration."""
    N = lz.subject.size
    cnt = np.bincount(lz.condition, minlength=lz.n_conditions).astype(float)
    post = _posterior(lz, mu, sigma, tau)
    for _ in range(max_iter):
        d = post.phi - post.b[lz.subject]
        mu = np.zeros_like(mu)
        np.add.at(mu, lz.condition, d)
        mu /= cnt[:, None]
        e = d - mu[lz.condition]
        ce = post.Cphi - post.Cphib - np.transpose(post.Cphib, (0, 2, 1)) + post.Cb[lz.subject]
        sigma = _floor_cov((e.T @ e + ce.sum(axis=0)) / N)
        tau = _floor_cov((post.b.T @ post.b + post.Cb.sum(axis=0)) / lz.n_subjects)
        prev, post = post.loglik, _posterior(lz, mu, sigma, tau)
        if abs(post.loglik - prev) < tol:
            break
    return mu, sigma, tau, post


def _floor_cov(C: np.ndarray, floor: float = 1e-6) -> np.ndarray:
    """A covariance kept positive definite (eigenvalues at least ``floor``, 0.001 in log
    units, a spread no data could tell from none)."""
    C = (C + C.T) / 2.0
    w, V = np.linalg.eigh(C)
    return (V * np.maximum(w, floor)) @ V.T


def _information(lz: _Linearised, post: _Posterior, sigma: np.ndarray) -> np.ndarray:
    """Information matrix of ``mu.ravel()`` in the linearised model:
    ``sum_s [sum_t E_t' W_t E_t - G_s' Lambda_s^-1 G_s]``, ``W_t = S - S M_t S`` each
    trial's marginal precision, ``G_s = -sum_t W_t E_t`` (precision form: a trial whose
    own information is singular, at a bound, counts right)."""
    S = np.linalg.inv(sigma)
    P, C = S.shape[0], lz.n_conditions
    W = S[None] - S[None] @ post.M @ S[None]
    F = np.zeros((C * P, C * P))
    G = np.zeros((lz.n_subjects, P, C * P))
    for t in range(lz.subject.size):
        cs = slice(lz.condition[t] * P, (lz.condition[t] + 1) * P)
        F[cs, cs] += W[t]
        G[lz.subject[t], :, cs] -= W[t]
    F -= np.einsum("sia,sij,sjb->ab", G, post.Cb, G)
    return (F + F.T) / 2.0


class _Scaled:
    """A trial's objective with its residuals times ``factor`` (the dispersion)."""

    def __init__(self, objective, factor: float) -> None:
        self.objective, self.factor = objective, factor

    def residuals(self, edge):
        r = self.objective.residuals(edge)
        return None if r is None else r * self.factor


#: A trial's Jacobian is computed again once one of its coordinates has moved this far
#: from where it was (in units of the coordinate's scale: log units of a gain, 0.1 s of
#: the delay); nearer, the last one serves (the residuals are always the current ones).
_JACOBIAN_REUSE = 0.02


def _linearise(objectives, co, phi, res, si, ci, n_subjects, n_conditions, cache) -> _Linearised:
    """Every trial's residuals linearised at its coordinates (:class:`_Linearised`);
    ``cache`` (trial -> (coordinates, Jacobian)) keeps the Jacobians for reuse."""
    P = phi.shape[1]
    unit = np.array([1.0 if sc.shift is not None else 0.1 for sc in co.scales])
    info = np.empty((len(objectives), P, P))
    lin = np.empty((len(objectives), P))
    const = np.empty(len(objectives))
    for k, obj in enumerate(objectives):
        old = cache.get(k)
        if old is None or np.max(np.abs(phi[k] - old[0]) / unit) > _JACOBIAN_REUSE:
            cache[k] = (phi[k].copy(), _jacobian(obj, co, phi[k], res[k]))
        J = cache[k][1]
        z = J @ phi[k] - res[k]
        info[k], lin[k], const[k] = J.T @ J, J.T @ z, float(z @ z)
    return _Linearised(info, lin, const, si, ci, n_subjects, n_conditions)


def _penalised(
    obj: TrialObjective, co: Coordinates, phi: np.ndarray, prior: np.ndarray, S: np.ndarray
):
    r = obj.residuals(co.to_edge(phi))
    if r is None:
        return math.inf, None
    d = phi - prior
    return float(r @ r + d @ S @ d), r


def hierarchical(
    trials: Sequence[PopulationTrial],
    variant: Variant,
    settings: PopulationSettings = PopulationSettings(),
) -> Hierarchical:
    """Fit the population model of one cohort and variant (module docstring).

    Parameters
    ----------
    trials
        The cohort's fitted trials (:class:`PopulationTrial`), each with its
        constrained per-trial fit as the start.
    variant
        The variant the objectives belong to.
    settings
        Iteration limits (:class:`PopulationSettings`).

    Raises
    ------
    ValueError
        If there are no trials, or a start is not a stable parameter set.
    """
    if not trials:
        raise ValueError(f"variant {variant.name!r}: no fitted trials to pool")
    co = coordinates(variant)
    conditions = tuple(sorted({t.condition for t in trials}))
    subjects = tuple(sorted({t.subject for t in trials}))
    ci = np.array([conditions.index(t.condition) for t in trials])
    si = np.array([subjects.index(t.subject) for t in trials])
    nS, nC = len(subjects), len(conditions)
    phi = np.array([co.from_edge(t.start) for t in trials])
    res = []
    for t, p in zip(trials, phi, strict=True):
        r = t.objective.residuals(co.to_edge(p))
        if r is None:
            raise ValueError(
                f"subject {t.subject} {t.vision} {t.amplitude_deg:g} deg: its fit is not a "
                f"stable parameter set of variant {variant.name!r}"
            )
        res.append(r)
    evals0 = sum(t.objective.n_evals for t in trials)
    disp = 1.0
    if settings.dispersion:
        dof = sum(r.size for r in res) - len(res) * len(co.names)
        disp = max(sum(float(r @ r) for r in res) / max(dof, 1), 1e-12)
    objectives = [_Scaled(t.objective, 1.0 / math.sqrt(disp)) for t in trials]
    res = [r / math.sqrt(disp) for r in res]
    # start: the spread of the starts, half to the subjects and half to the trials
    mu = np.array([phi[ci == c].mean(axis=0) for c in range(nC)])
    sigma = _floor_cov(np.diag(np.var(phi - mu[ci], axis=0) / 2.0 + 0.01))
    tau = sigma.copy()
    mu_prev, converged, n_outer = None, False, 0
    jac: dict = {}
    for n_outer in range(1, settings.max_relinearisations + 1):
        lz = _linearise(objectives, co, phi, res, si, ci, nS, nC, jac)
        mu, sigma, tau, post = _linear_mixed_model(lz, mu, sigma, tau, settings.em_iterations)
        S = np.linalg.inv(sigma)
        for k, obj in enumerate(objectives):
            # to the posterior mode under the new model: towards the linearised model's
            # posterior mean, the step halved until the trial's penalised objective
            # decreases
            prior = mu[ci[k]] + post.b[si[k]]
            f0, _ = _penalised(obj, co, phi[k], prior, S)
            # (half of it after the first: the full step can swing between two points)
            step = np.clip(post.phi[k], co.low, co.high) - phi[k]
            step *= 1.0 if n_outer == 1 else 0.5
            for _ in range(6):
                f1, r1 = _penalised(obj, co, phi[k] + step, prior, S)
                if r1 is not None and f1 <= f0:
                    phi[k], res[k] = phi[k] + step, r1
                    break
                step = step / 2.0
        se = np.sqrt(np.maximum(np.diag(np.linalg.inv(_information(lz, post, sigma))), 1e-300))
        if mu_prev is not None and np.max(np.abs(mu - mu_prev).ravel() / se) < settings.tolerance:
            converged = True
            break
        mu_prev = mu.copy()
    # the model at the final linearisation points
    lz = _linearise(objectives, co, phi, res, si, ci, nS, nC, jac)
    mu, sigma, tau, post = _linear_mixed_model(lz, mu, sigma, tau, settings.em_iterations)
    F = _information(lz, post, sigma)
    return Hierarchical(
        co,
        conditions,
        subjects,
        mu,
        np.linalg.inv(F),
        sigma,
        tau,
        post.phi,
        post.Cphi,
        si,
        ci,
        np.array([int(t.trial) for t in trials]),
        post.loglik,
        disp,
        n_outer,
        converged,
        sum(t.objective.n_evals for t in trials) - evals0,
    )


# ------------------------------------------------------------------ what is reported
# Gauss-Hermite nodes (probabilists') for means over the population's spread
_GH_X, _GH_W = np.polynomial.hermite_e.hermegauss(16)
_GH_W = _GH_W / _GH_W.sum()
_GH2 = np.stack(np.meshgrid(_GH_X, _GH_X, indexing="ij"), axis=-1).reshape(-1, 2)
_GH2_W = np.outer(_GH_W, _GH_W).ravel()


def _quantities(variant: Variant) -> list[str]:
    """The reported quantities of a variant's population values, in table order: its
    reported parameters (:meth:`headsway.model.parameters.Variant.reported_parameters`)."""
    return list(variant.reported_parameters()[0])


def _scale_values(h: Hierarchical, mu: np.ndarray) -> np.ndarray:
    """``(n_conditions, n_quantities)`` population values, each on its quantity's scale,
    for condition means ``mu``: a coordinate's ``mu``; K_P (K_D) the mean over the
    population of its scale's ``log(K_P + s)``, ``K_P = K_P(1+K_G) / (1 + K_G)``, the two
    coordinates normal with the model's spread (subject plus trial covariance; a 16 x 16
    Gauss-Hermite rule)."""
    co = h.coords
    names = list(co.names)
    qs = _quantities(co.variant)
    out = np.empty((mu.shape[0], len(qs)))
    spread = h.sigma + h.tau
    for j, q in enumerate(qs):
        if q in names:
            out[:, j] = mu[:, names.index(q)]
            continue
        combo = next(c for c, (a, _) in COMBINATIONS.items() if a == q)
        a, g = names.index(combo), names.index("K_G")
        L = np.linalg.cholesky(spread[np.ix_([a, g], [a, g])] + 1e-12 * np.eye(2))
        sq = quantity_scale(co.variant, q)
        for c in range(mu.shape[0]):
            pts = mu[c, [a, g]] + _GH2 @ L.T
            x = co.scales[a].inv(pts[:, 0]) / (1.0 + co.scales[g].inv(pts[:, 1]))
            out[c, j] = float(_GH2_W @ sq.fwd(x))
    return out


def _value_cov(h: Hierarchical) -> tuple[np.ndarray, np.ndarray]:
    """The population values on their scales and the covariance of their ravel (the
    delta method from ``mu``'s)."""
    v0 = _scale_values(h, h.mu)
    flat = h.mu.ravel()
    G = np.empty((v0.size, flat.size))
    eps = 1e-5
    for i in range(flat.size):
        up, dn = flat.copy(), flat.copy()
        up[i] += eps
        dn[i] -= eps
        G[:, i] = (
            _scale_values(h, up.reshape(h.mu.shape)) - _scale_values(h, dn.reshape(h.mu.shape))
        ).ravel() / (2 * eps)
    return v0, G @ h.cov_mu @ G.T


def _log_ratio_cov(variant: Variant, v: np.ndarray, cov: np.ndarray):
    """``log x`` of the population values (from their scales; minus infinity for a value
    at 0) and the factors ``d log x / d u`` of the delta method."""
    scales = [quantity_scale(variant, q) for q in _quantities(variant)]
    lx = np.empty_like(v)
    D = np.empty_like(v)
    with np.errstate(divide="ignore"):
        for j, sc in enumerate(scales):
            lx[:, j] = np.log(sc.inv(v[:, j]))
            D[:, j] = sc.dlog_du(v[:, j])
    return lx.ravel(), D.ravel(), cov


#: Note of a contrast table whose ratio is undefined somewhere.
UNDEFINED_RATIO = "nan: a ratio with a condition value at 0 (its bound) is not defined"


def _log_ratio(L: np.ndarray, lx, D, cov, df: float, alpha: float):
    """Estimate, interval and two-sided p of the log ratio ``L . log x`` (the delta
    method on the scales' covariance ``cov``); all NaN where a value it needs is 0."""
    idx = np.flatnonzero(L)
    if not np.all(np.isfinite(lx[idx])):
        return (math.nan,) * 4
    g = L[idx] * D[idx]
    d = float(L[idx] @ lx[idx])
    se = math.sqrt(max(float(g @ cov[np.ix_(idx, idx)] @ g), 0.0))
    lo, hi = _ci(d, se, df, alpha)
    return d, lo, hi, (_t_two_sided(d / se, df) if se > 0 else 1.0)


def _t_quantile(p: float, df: float) -> float:
    from scipy.special import stdtrit

    return float(stdtrit(df, p))


def _t_two_sided(t: float, df: float) -> float:
    from scipy.special import stdtr

    return max(float(2.0 * stdtr(df, -abs(t))), _P_FLOOR)


def contrast_weights(conditions: Sequence[tuple[str, float]]) -> dict[str, np.ndarray]:
    """Weights over the conditions of each within-subject contrast of :data:`CONTRASTS`
    that the design has (the contrast is ``sum_c w_c log x_c`` of the condition values).

    ``vision`` is EO against EC averaged over the amplitudes both have, ``amplitude``
    the highest amplitude against the lowest averaged over the visions, ``vision:amplitude``
    the difference of the amplitude effects (EO's minus EC's)."""
    conds = [(v, float(a)) for v, a in conditions]
    idx = {c: i for i, c in enumerate(conds)}
    amps = sorted({a for _, a in conds})
    out: dict[str, np.ndarray] = {}
    both = [a for a in amps if ("EO", a) in idx and ("EC", a) in idx]
    if both:
        w = np.zeros(len(conds))
        for a in both:
            w[idx[("EO", a)]] += 1.0 / len(both)
            w[idx[("EC", a)]] -= 1.0 / len(both)
        out["vision"] = w
    within = {}
    if len(amps) >= 2:
        lo, hi = amps[0], amps[-1]
        for v in ("EC", "EO"):
            if (v, lo) in idx and (v, hi) in idx:
                w = np.zeros(len(conds))
                w[idx[(v, hi)]], w[idx[(v, lo)]] = 1.0, -1.0
                within[v] = w
    if within:
        out["amplitude"] = sum(within.values()) / len(within)
    if len(within) == 2:
        out["vision:amplitude"] = within["EO"] - within["EC"]
    for v, w in within.items():
        out[f"amplitude within {v}"] = w
    return {k: out[k] for k in CONTRASTS if k in out}


def _ci(est: float, se: float, df: float, alpha: float) -> tuple[float, float]:
    q = _t_quantile(1.0 - alpha / 2.0, df)
    return est - q * se, est + q * se


def _condition_row(q, vis, amp, u, lo, hi, n, method, scale: Scale) -> dict:
    """A condition value and its interval from its scale."""
    return {
        "parameter": q,
        "vision": vis,
        "amplitude_deg": float(amp),
        "estimate": float(scale.inv(u)),
        "ci_low": float(scale.inv(lo)),
        "ci_high": float(scale.inv(hi)),
        "n_subjects": int(n),
        "method": method,
    }


def _exp(x: float) -> float:
    """``exp`` that says infinity where a float cannot hold it (an interval of a cohort
    too small to bound it)."""
    return math.inf if x >= 709.0 else math.exp(x)  # NaN stays NaN


def _contrast_row(q, name, d, lo, hi, p, method) -> dict:
    """A contrast from its log ratio ``d``, interval ``(lo, hi)`` and p-value."""
    return {
        "parameter": q,
        "contrast": name,
        "ratio": _exp(d),
        "ci_low": _exp(lo),
        "ci_high": _exp(hi),
        "p": p,
        "p_holm": math.nan,
        "method": method,
    }


def _holm_per_contrast(
    rows: list[dict], keys: Sequence[str] = ("method", "contrast")
) -> list[dict]:
    """Holm's adjustment across the parameters of each contrast (as the ANOVA's)."""
    groups: dict[tuple, list[int]] = {}
    for i, r in enumerate(rows):
        groups.setdefault(tuple(r[k] for k in keys), []).append(i)
    for idx in groups.values():
        for i, pa in zip(idx, holm([rows[i]["p"] for i in idx]), strict=True):
            rows[i]["p_holm"] = pa
    return rows


def condition_rows(est: Hierarchical | TwoStage, alpha: float = 0.05) -> list[dict]:
    """Rows of :data:`POPULATION_COLUMNS`: every condition's population value of every
    reported quantity with its ``1 - alpha`` interval (Student's t on its scale)."""
    if isinstance(est, TwoStage):
        return est.condition_rows(alpha)
    v, cov = _value_cov(est)
    variant = est.coords.variant
    se = np.sqrt(np.maximum(np.diag(cov), 0.0)).reshape(v.shape)
    rows = []
    for j, q in enumerate(_quantities(variant)):
        sc = quantity_scale(variant, q)
        for c, (vis, amp) in enumerate(est.conditions):
            lo, hi = _ci(v[c, j], se[c, j], est.df, alpha)
            n = est.n_subjects(c)
            rows.append(_condition_row(q, vis, amp, v[c, j], lo, hi, n, "hierarchical", sc))
    return rows


def contrast_rows(est: Hierarchical | TwoStage, alpha: float = 0.05) -> list[dict]:
    """Rows of :data:`CONTRAST_COLUMNS`: each within-subject contrast of each quantity as
    a ratio of condition values, its ``1 - alpha`` interval, its p-value (two-sided,
    never 0) and Holm's across the parameters of the contrast."""
    if isinstance(est, TwoStage):
        return _holm_per_contrast(est.contrast_rows(alpha))
    variant = est.coords.variant
    lx, D, cov = _log_ratio_cov(variant, *_value_cov(est))
    names = _quantities(variant)
    rows = []
    for cname, w in contrast_weights(est.conditions).items():
        for j, q in enumerate(names):
            L = np.zeros(lx.size)
            L[np.arange(len(w)) * len(names) + j] = w
            d, lo, hi, p = _log_ratio(L, lx, D, cov, est.df, alpha)
            rows.append(_contrast_row(q, cname, d, lo, hi, p, "hierarchical"))
    return _holm_per_contrast(rows)


def subject_rows(h: Hierarchical, alpha: float = 0.05) -> list[dict]:
    """Rows of :data:`SUBJECT_COLUMNS`: every trial's shrunken estimate of each
    coordinate (its posterior under the population model) with the ``1 - alpha``
    posterior interval (normal on the coordinate's scale)."""
    from scipy.special import ndtri

    z = float(ndtri(1.0 - alpha / 2.0))
    rows = []
    for k in range(h.trial_mean.shape[0]):
        vis, amp = h.conditions[h.trial_condition[k]]
        for j, q in enumerate(h.coords.names):
            m, sd = h.trial_mean[k, j], math.sqrt(max(h.trial_cov[k, j, j], 0.0))
            sc = h.coords.scales[j]
            rows.append(
                {
                    "subject": h.subjects[h.trial_subject[k]],
                    "vision": vis,
                    "amplitude_deg": float(amp),
                    "trial": int(h.trial_number[k]),
                    "parameter": q,
                    "estimate": float(sc.inv(m)),
                    "ci_low": float(sc.inv(m - z * sd)),
                    "ci_high": float(sc.inv(m + z * sd)),
                }
            )
    return rows


# ------------------------------------------------------------------ the two-stage reference
@dataclass(frozen=True)
class TwoStage:
    """The simple reference: the constrained per-trial fits averaged per condition on
    each quantity's scale (:func:`quantity_scale`), subjects resampled.

    Attributes
    ----------
    variant, names
        The variant and its reported quantities.
    conditions, subjects
        In table order.
    values
        ``(n_subjects, n_conditions, n_quantities)`` each subject's mean over its trials
        in a condition, on the quantity's scale (NaN where it has none).
    boot
        ``(resamples, n_subjects)`` the resampled subjects (indices), seeded.
    """

    variant: Variant
    names: tuple[str, ...]
    conditions: tuple[tuple[str, float], ...]
    subjects: tuple[str, ...]
    values: np.ndarray
    boot: np.ndarray

    def scale(self, j: int) -> Scale:
        return quantity_scale(self.variant, self.names[j])

    def to_json_dict(self, settings: PopulationSettings) -> dict:
        """Plain data: the subjects' values (null where missing) and the resampling's
        settings (the resamples are drawn again from them)."""
        v = self.values.tolist()
        return {
            "variant": self.variant.name,
            "names": list(self.names),
            "conditions": [list(c) for c in self.conditions],
            "subjects": list(self.subjects),
            "values": [[[x if math.isfinite(x) else None for x in c] for c in s] for s in v],
            "resamples": settings.resamples,
            "seed": settings.seed,
        }

    @classmethod
    def from_json_dict(cls, d: Mapping, variant: Variant) -> TwoStage:
        values = np.array(
            [[[math.nan if x is None else x for x in c] for c in s] for s in d["values"]],
            dtype=float,
        )
        rng = np.random.default_rng(d["seed"])
        boot = rng.integers(0, len(d["subjects"]), size=(d["resamples"], len(d["subjects"])))
        conds = tuple((str(v), float(a)) for v, a in d["conditions"])
        return cls(variant, tuple(d["names"]), conds, tuple(d["subjects"]), values, boot)

    def means(self, idx: np.ndarray | None = None) -> np.ndarray:
        """``(n_conditions, n_quantities)`` condition means on the scales, over the
        subjects ``idx`` (all by default; repeated ones count as often)."""
        x = self.values if idx is None else self.values[idx]
        with np.errstate(invalid="ignore"):
            return np.nanmean(x, axis=0)

    def log_values(self, means: np.ndarray) -> np.ndarray:
        """``log x`` of condition means on the scales (minus infinity at 0)."""
        out = np.empty_like(means)
        with np.errstate(divide="ignore"):
            for j in range(len(self.names)):
                out[:, j] = np.log(self.scale(j).inv(means[:, j]))
        return out

    @cached_property
    def resampled_means(self) -> np.ndarray:
        """``(resamples, n_conditions, n_quantities)`` condition means of the resamples
        (computed once: the values, the contrasts and the cohort comparison read them)."""
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a cell nobody resampled
            return np.stack([self.means(b) for b in self.boot])

    def condition_rows(self, alpha: float) -> list[dict]:
        m, bs = self.means(), self.resampled_means
        n = np.sum(np.isfinite(self.values), axis=0)
        rows = []
        for j, q in enumerate(self.names):
            for c, (vis, amp) in enumerate(self.conditions):
                if n[c, j] == 0:
                    continue
                b = bs[:, c, j]
                lo, hi = np.quantile(b[np.isfinite(b)], [alpha / 2.0, 1.0 - alpha / 2.0])
                rows.append(
                    _condition_row(
                        q, vis, amp, m[c, j], lo, hi, int(n[c, j]), "two-stage", self.scale(j)
                    )
                )
        return rows

    def contrast_rows(self, alpha: float) -> list[dict]:
        lx = self.log_values(self.means())
        lb = np.stack([self.log_values(b) for b in self.resampled_means])
        rows = []
        for cname, w in contrast_weights(self.conditions).items():
            need = w != 0
            for j, q in enumerate(self.names):
                if not np.all(np.isfinite(lx[need, j])):  # a condition value at 0
                    rows.append(_contrast_row(q, cname, *(math.nan,) * 4, "two-stage"))
                    continue
                d = float(w[need] @ lx[need, j])
                with np.errstate(invalid="ignore"):
                    bs = lb[:, need, j] @ w[need]
                rows.append(_contrast_row(q, cname, d, *_boot_ci_p(bs, alpha), "two-stage"))
        return rows


def _boot_ci_p(bs: np.ndarray, alpha: float) -> tuple[float, float, float]:
    """Percentile interval of resampled contrasts and the p-value of 0 by inverting it
    (two-sided; at least ``2 / (resamples + 1)``: never 0).  A resample with a value at
    0 has an infinite log ratio and counts as such; one with two (NaN) is left out."""
    bs = bs[~np.isnan(bs)]
    lo, hi = np.quantile(bs, [alpha / 2.0, 1.0 - alpha / 2.0], method="inverted_cdf")
    n = bs.size
    below = (1 + int(np.sum(bs <= 0.0))) / (n + 1)
    above = (1 + int(np.sum(bs >= 0.0))) / (n + 1)
    return float(lo), float(hi), min(1.0, 2.0 * min(below, above))


def two_stage(
    rows: Sequence[Mapping], variant: Variant, settings: PopulationSettings = PopulationSettings()
) -> TwoStage:
    """The two-stage reference of a variant from its fit-table rows (:class:`TwoStage`)."""
    if not rows:
        raise ValueError(f"variant {variant.name!r}: no fitted trials to average")
    names = tuple(_quantities(variant))
    scales = [quantity_scale(variant, q) for q in names]
    conditions = tuple(sorted({(r["vision"], float(r["amplitude_deg"])) for r in rows}))
    subjects = tuple(sorted({str(r["subject"]) for r in rows}))
    acc = np.zeros((len(subjects), len(conditions), len(names)))
    cnt = np.zeros((len(subjects), len(conditions)))
    for r in rows:
        s = subjects.index(str(r["subject"]))
        c = conditions.index((r["vision"], float(r["amplitude_deg"])))
        x = with_combinations([r])[0]
        acc[s, c] += [float(sc.fwd(float(x[q]))) for sc, q in zip(scales, names, strict=True)]
        cnt[s, c] += 1
    with np.errstate(invalid="ignore", divide="ignore"):
        values = acc / cnt[:, :, None]
    values[cnt == 0] = np.nan
    rng = np.random.default_rng(settings.seed)
    boot = rng.integers(0, len(subjects), size=(settings.resamples, len(subjects)))
    return TwoStage(variant, names, conditions, subjects, values, boot)


def true_condition_values(
    truths: Sequence[tuple[str, float, Mapping]], variant: Variant
) -> dict[tuple[str, float, str], float]:
    """A cohort's true condition values (what the estimates estimate): per condition and
    quantity the mean of its trials' true values on the quantity's scale
    (:func:`quantity_scale`).  ``truths``: ``(vision, amplitude_deg, edge parameters)``
    per trial, as a generator's truth table has them."""
    acc: dict[tuple[str, float, str], list[float]] = {}
    for vision, amp, edge in truths:
        x = with_combinations([{k: float(edge[k]) for k in _EDGE}])[0]
        for q, v in x.items():
            acc.setdefault((vision, float(amp), q), []).append(
                float(quantity_scale(variant, q).fwd(float(v)))
            )
    return {k: float(np.mean(v)) for k, v in acc.items()}


_EDGE = ("K_P", "K_D", "K_PP", "K_PD", "K_G", "delay_s")


# ------------------------------------------------------------------ between cohorts
def between_cohort_rows(
    estimates: Mapping[str, Hierarchical | TwoStage], reference: str, alpha: float = 0.05
) -> list[dict]:
    """Rows of ``cohort`` + :data:`CONTRAST_COLUMNS`: each cohort's population values
    against the reference cohort's (contrast ``cohort``: the log ratio averaged over the
    conditions both have).  Hierarchical: Wald with Welch-Satterthwaite degrees of
    freedom (independent cohorts); two-stage: each cohort's subjects resampled on their
    own.  Holm across the parameters per cohort and method."""
    ref = estimates[reference]
    rows = []
    for name, est in estimates.items():
        if name == reference:
            continue
        shared = [c for c in ref.conditions if c in est.conditions]
        if not shared:
            continue
        ia = [est.conditions.index(c) for c in shared]
        ib = [ref.conditions.index(c) for c in shared]
        if isinstance(est, TwoStage):
            la, lb = est.log_values(est.means()), ref.log_values(ref.means())
            ba = np.stack([est.log_values(m) for m in est.resampled_means])
            bb = np.stack([ref.log_values(m) for m in ref.resampled_means])
            n = min(ba.shape[0], bb.shape[0])
            for q in (q for q in est.names if q in ref.names):
                a, b = est.names.index(q), ref.names.index(q)
                d = float(np.mean(la[ia, a]) - np.mean(lb[ib, b]))
                if not math.isfinite(d):  # a condition value at 0
                    rows.append(
                        {
                            "cohort": name,
                            **_contrast_row(q, "cohort", *(math.nan,) * 4, "two-stage"),
                        }
                    )
                    continue
                with np.errstate(invalid="ignore"):
                    bs = ba[:n][:, ia, a].mean(axis=1) - bb[:n][:, ib, b].mean(axis=1)
                rows.append(
                    {
                        "cohort": name,
                        **_contrast_row(q, "cohort", d, *_boot_ci_p(bs, alpha), "two-stage"),
                    }
                )
            continue
        la, da, ca = _log_ratio_cov(est.coords.variant, *_value_cov(est))
        lb, db, cb = _log_ratio_cov(ref.coords.variant, *_value_cov(ref))
        qa, qb = _quantities(est.coords.variant), _quantities(ref.coords.variant)
        for q in (q for q in qa if q in qb):
            xa = np.array(ia) * len(qa) + qa.index(q)
            xb = np.array(ib) * len(qb) + qb.index(q)
            if not (np.all(np.isfinite(la[xa])) and np.all(np.isfinite(lb[xb]))):
                rows.append(
                    {"cohort": name, **_contrast_row(q, "cohort", *(math.nan,) * 4, "hierarchical")}
                )
                continue
            ga, gb = da[xa] / len(shared), db[xb] / len(shared)
            v1 = float(ga @ ca[np.ix_(xa, xa)] @ ga)
            v2 = float(gb @ cb[np.ix_(xb, xb)] @ gb)
            df = (v1 + v2) ** 2 / (v1**2 / est.df + v2**2 / ref.df) if v1 + v2 > 0 else 1.0
            d = float(np.mean(la[xa]) - np.mean(lb[xb]))
            se = math.sqrt(max(v1 + v2, 0.0))
            lo, hi = _ci(d, se, df, alpha)
            p = _t_two_sided(d / se, df) if se > 0 else 1.0
            rows.append(
                {"cohort": name, **_contrast_row(q, "cohort", d, lo, hi, p, "hierarchical")}
            )
    return _holm_per_contrast(rows, ("cohort", "method"))
