"""The hierarchical estimator of population values: partial pooling of the trials.

At the paper's noise one trial pins down few of its parameters, but a cohort's trials
together say much more about a *condition's* value.  The model (a nonlinear mixed-effects
model) puts every trial's parameters, in the variant's pooling coordinates ``u``
(:class:`Coordinates`: ``K_P(1+K_G)``, ``K_D(1+K_G)``, ``K_PP``, ``K_PD``, ``K_G`` where
the variant identifies it and ``theta_G`` where it is fitted, each on ``log(x + s)``, and
the delay in seconds; :func:`quantity_scale`), as

    u_t = mu_c(t) + b_s(t) + e_t,      b_s ~ N(0, T),   e_t ~ N(0, Sigma)

(condition mean, subject effect, trial effect; ``T`` and ``Sigma`` full covariances), and
the data enter through each trial's own weighted likelihood
``exp(-chi^2_t(u_t) / (2 d))`` (:class:`headsway.model.objective.TrialObjective`, each band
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

The simple reference, the **two-stage** estimate, is :mod:`headsway.statistics.two_stage`.

Validated on linear-Gaussian trials (``tests/test_population.py``) and measured on twin
cohorts by ``benchmarks/bench_population.py`` (docs/workflow.md, "Population values").
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields

import numpy as np

from ..model.objective import TrialObjective
from ..model.parameters import COMBINATIONS
from ..model.variants import Variant
from .coordinates import (
    Coordinates,
    PopulationTrial,
    _quantities,
    coordinates,
    quantity_scale,
)
from .settings import PopulationSettings

__all__ = ["Hierarchical", "hierarchical"]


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


# Gauss-Hermite nodes (probabilists') for means over the population's spread
_GH_X, _GH_W = np.polynomial.hermite_e.hermegauss(16)


_GH_W = _GH_W / _GH_W.sum()


_GH2 = np.stack(np.meshgrid(_GH_X, _GH_X, indexing="ij"), axis=-1).reshape(-1, 2)


_GH2_W = np.outer(_GH_W, _GH_W).ravel()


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
