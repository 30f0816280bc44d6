"""Per-trial fit of a model variant to the head-in-space FRF (paper section 2.4).

Objective (the paper's): ``E = || H_data - H_model ||_2`` over the complex band values of
the head-in-space FRF, ``H_model`` computed from the simulated head by the same FRF
windows as the data.  Search:

1. Nelder-Mead (Lagarias et al. 1998, as ``fminsearch``) from several deterministic
   starts: the variant's start values and seeded log-normal perturbations of them.
   Parameters stay inside their bounds through the transforms of ``fminsearchbnd``:
   ``x = lo + p**2`` (lower bound only) and ``x = lo + (hi - lo)(sin p + 1)/2``.
2. Nelder-Mead restarts from the best point until they stop improving.
3. A least-squares polish of the same objective (Levenberg-Marquardt on the 2 x bands
   real residuals); the model is badly conditioned, and Nelder-Mead alone stalls long
   before the optimum is pinned down (0.3% of FRF moves K_G by 30%).
4. A nesting variant (``Variant.nests``) starts from the nested variant's optimum and
   keeps that optimum whenever the search does not beat it, so its error is never
   larger.
5. An optimum that fails its first-order conditions (:func:`kkt_violations`) is
   polished again with the bounds themselves (an active-set Levenberg-Marquardt in the
   parameters, and from just inside the bounds it should leave), and only if that
   fails searched again from three times the starts.

Local identifiability at the optimum: the Jacobian of the model FRF with respect to the
log-parameters, its singular values and directions, and the local relative standard
errors ``sqrt(diag(s^2 (J^T J)^-1))``; a combination the data cannot determine is flagged.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .fit_settings import MAX_STARTS, FitSettings
from .identifiability import Identifiability, _at_bound, identifiability, kkt_violations
from .objective import UNSTABLE_COST, TrialObjective, _forward_jacobian, _residual_fn, _Transform
from .parameters import PARAM_NAMES, NeckParams
from .stability import is_stable
from .variants import Variant

__all__ = ["FitResult", "fit_trial"]


@dataclass(frozen=True)
class FitResult:
    """Result of one trial x variant fit.

    ``params`` holds all of :data:`PARAM_NAMES` in edge units (fixed ones included).
    """

    variant: str
    params: dict[str, float]
    error: float
    n_evals: int
    converged: bool
    H_model: np.ndarray
    H_data: np.ndarray
    identifiability: Identifiability | None
    message: str = ""
    start_errors: tuple[float, ...] = field(default_factory=tuple)
    at_bound: tuple[str, ...] = ()
    chi2: float = math.nan
    dof: int = 0
    weighted: bool = False
    effort: int = 1
    starts_agree: bool = True

    def to_json_dict(self) -> dict:
        ident = self.identifiability
        d = {
            "variant": self.variant,
            "params": {k: float(self.params[k]) for k in PARAM_NAMES},
            "error": float(self.error),
            "chi2": _json_float(self.chi2),
            "dof": int(self.dof),
            "weighted": bool(self.weighted),
            "n_evals": int(self.n_evals),
            "converged": bool(self.converged),
            "effort": int(self.effort),
            "starts_agree": bool(self.starts_agree),
            "at_bound": list(self.at_bound),
            "message": self.message,
            "start_errors": [_json_float(e) for e in self.start_errors],
            "H_model": [[_json_float(h.real), _json_float(h.imag)] for h in self.H_model],
            "H_data": [[float(h.real), float(h.imag)] for h in self.H_data],
        }
        if ident is not None:
            d["identifiability"] = {
                "names": list(ident.names),
                "log_scale": list(ident.log_scale),
                "singular_values": [_json_float(s) for s in ident.singular_values],
                "directions": [[_json_float(x) for x in row] for row in ident.directions],
                "rel_std": {
                    k: (float(v) if math.isfinite(v) else None) for k, v in ident.rel_std.items()
                },
                "structural": list(ident.structural),
                "practical": list(ident.practical),
                "gradient_cos": {k: _json_float(v) for k, v in ident.gradient_cos.items()},
            }
            if ident.covariance is not None:
                d["identifiability"]["covariance"] = [
                    [_json_float(x) for x in row] for row in ident.covariance
                ]
        return d


def _json_float(x) -> float | None:
    """A float for strict JSON: None where it is not finite (undefined)."""
    x = float(x)
    return x if math.isfinite(x) else None


# ------------------------------------------------------------------ transforms


# ------------------------------------------------------------------ objective


# ------------------------------------------------------------------ search
def _starts(variant: Variant, settings: FitSettings, rng: np.random.Generator) -> list[np.ndarray]:
    base = np.array([variant.start_value(k) for k in variant.free])
    out = [base]
    for _ in range(max(settings.n_starts, 1) - 1):
        x = base * np.exp(settings.start_spread * rng.standard_normal(base.size))
        for i, k in enumerate(variant.free):
            lo, hi = variant.bound(k)
            if base[i] == 0.0:
                x[i] = lo + rng.uniform(0.0, 2.0) * variant.zero_step(k)
            x[i] = min(max(x[i], lo), hi - 1e-6 * (hi - lo) if math.isfinite(hi) else math.inf)
        out.append(x)
    return out


def _stabilise(x: np.ndarray, variant: Variant, objective: TrialObjective) -> np.ndarray:
    """Move an unstable start to the nearest stable point along a simple path: scale the
    free gains up by 1.3 and the delay down by 0.85 until the linear loop is stable
    (at most 30 steps); starting among unstable sets wastes the search on the penalty."""
    names = list(variant.free)
    x = np.array(x, dtype=float)
    for _ in range(30):
        edge = variant.full(dict(zip(names, x, strict=True)))
        p = NeckParams.from_edge(edge)
        if is_stable(NeckParams(p.K_P, p.K_D, p.K_PP, p.K_PD, p.K_G, p.delay_s), objective.anthro):
            break
        for i, k in enumerate(names):
            lo, hi = variant.bound(k)
            if k in ("K_P", "K_D", "K_PP", "K_PD"):
                x[i] = min(max(x[i], 1e-3) * 1.3, hi)
            elif k == "delay_s":
                x[i] = max(x[i] * 0.85, lo)
    return x


def _simplex(p0: np.ndarray, x0: np.ndarray, tr: _Transform, variant: Variant) -> np.ndarray:
    """Initial simplex: each vertex moves one parameter by ~10% (or its zero step)."""
    sim = [p0.copy()]
    for i, k in enumerate(tr.names):
        x = x0.copy()
        step = 0.1 * abs(x0[i]) if x0[i] != 0 else variant.zero_step(k)
        hi = variant.bound(k)[1]
        x[i] = x0[i] + step if (not math.isfinite(hi) or x0[i] + step < hi) else x0[i] - step
        p = tr.to_p(x)
        if abs(p[i] - p0[i]) < 1e-9:
            p[i] = p0[i] + 0.1
        sim.append(p)
    return np.array(sim)


def _nelder_mead(f, p0, simplex, settings: FitSettings, max_evals: int):
    from ..numerics.optimize import nelder_mead

    return nelder_mead(
        f,
        p0,
        initial_simplex=simplex,
        max_evals=max_evals,
        xatol=settings.xatol,
        fatol=settings.fatol,
        adaptive=len(p0) > 6,
    )


def fit_trial(
    objective: TrialObjective,
    settings: FitSettings = FitSettings(),
    warm_start: dict[str, float] | None = None,
    warm_error: float | None = None,
) -> FitResult:
    """Fit the objective's variant to its trial.

    Parameters
    ----------
    objective
        Objective of the trial and variant.
    settings
        Search settings.
    warm_start
        Edge parameters of the nested variant's optimum (for a variant with ``nests``);
        missing free parameters take their start values, ``theta_G_deg`` 0.
    warm_error
        The nested variant's objective value at ``warm_start`` (``sqrt(chi^2)`` of a
        weighted objective); the result never exceeds it.

    Returns
    -------
    FitResult
        ``error`` is the paper's unweighted error at the optimum, ``chi2`` the objective's
        (weighted) value and ``dof`` the real residuals less the free parameters;
        ``converged`` whether the optimum meets its first-order conditions
        (:func:`kkt_violations`), after a second search with more effort if the first did
        not.
    """
    variant = objective.variant
    tr = _Transform(variant)
    objective.n_evals = 0
    n_polish = settings.n_polish
    base = settings
    if warm_start is not None:
        from dataclasses import replace

        settings = replace(settings, n_starts=max(settings.nested_starts, 1))
        n_polish = 1
    starts = _starts(variant, settings, np.random.default_rng(settings.seed))
    if warm_start is not None:
        x_warm = np.array(
            [
                warm_start.get(k, 0.0 if k == "theta_G_deg" else variant.start_value(k))
                for k in variant.free
            ]
        )
        for i, k in enumerate(variant.free):
            lo, hi = variant.bound(k)
            x_warm[i] = min(max(x_warm[i], lo), hi)
        starts = [x_warm, *starts[1:]]
    best = _search(objective, tr, settings, starts, n_polish)
    effort = 1
    edge, best_f, message = _kept(variant, tr, best, warm_start, warm_error)
    H, ident, converged = _judge(objective, edge, best_f, base)
    if not converged and H is not None:
        # the search's coordinates have no slope on a bound (x = lo + p^2), so a
        # parameter that must leave its bound, or sits just off it, stalls there: a
        # least-squares polish with the bounds themselves (an active set) reaches the
        # bounded problem's first-order point at a fifth of the cost of new starts
        polished = _bounded_polish(objective, tr, best, base.max_iter_polish * 2)
        if ident is not None:
            bad = kkt_violations(ident, variant, edge, base.optimality_tol)
            released = _release(objective, tr, best, edge, bad, base)
            if released is not None and released.f < polished.f:
                polished = released
        if polished.f < best.f:
            best = polished
            edge, best_f, message = _kept(variant, tr, best, warm_start, warm_error)
            H, ident, converged = _judge(objective, edge, best_f, base)
        effort = 2
    if not converged and H is not None:
        # more effort before a fit is ever called unconverged: three times the starts
        # (the best point among them), twice the evaluations, other seeds
        from dataclasses import replace

        more = replace(
            base,
            n_starts=min(3 * settings.n_starts + 2, MAX_STARTS),
            max_evals_start=2 * base.max_evals_start,
            max_iter_polish=2 * base.max_iter_polish,
            seed=base.seed + 1,
        )
        extra = [tr.to_x(best.p), *_starts(variant, more, np.random.default_rng(more.seed))]
        again = _search(objective, tr, more, extra, max(n_polish, 2))
        effort = 3
        if again.f < best.f:
            best = again
            edge, best_f, message = _kept(variant, tr, best, warm_start, warm_error)
            H, ident, converged = _judge(objective, edge, best_f, base)
        else:
            converged = False
    if H is None:  # cannot happen for a finite best_f, but never report a silent NaN
        H = np.full_like(objective.H_data, np.nan)
        message = "no stable parameter set found"
    n_res = 2 * objective.H_data.size
    return FitResult(
        at_bound=_at_bound(variant, edge),
        variant=variant.name,
        params=edge,
        error=objective.error(H) if np.all(np.isfinite(H)) else math.inf,
        n_evals=objective.n_evals,
        converged=bool(converged),
        H_model=H,
        H_data=objective.H_data,
        identifiability=ident,
        message=message,
        start_errors=tuple(best.start_errors),
        chi2=float(best_f) ** 2,
        dof=n_res - len(variant.free),
        weighted=objective.noise_var is not None,
        effort=effort,
        starts_agree=best.agree,
    )


@dataclass(frozen=True)
class _Best:
    """The best point of a search: objective value, transformed coordinates, the
    Nelder-Mead values of every start, whether the two best polished points agree."""

    f: float
    p: np.ndarray
    start_errors: list[float]
    agree: bool


def _search(
    objective: TrialObjective,
    tr: _Transform,
    settings: FitSettings,
    starts: list[np.ndarray],
    n_polish: int,
) -> _Best:
    """Nelder-Mead from each start, then Levenberg-Marquardt from the best few (or
    Nelder-Mead restarts without ``polish``)."""
    variant = objective.variant
    build = objective.params_builder()

    def f(p: np.ndarray) -> float:
        return objective._cost(build(tr.to_x(p)))

    results = []  # (cost, p)
    for x0 in starts:
        x0 = _stabilise(x0, variant, objective)
        p0 = tr.to_p(x0)
        r = _nelder_mead(f, p0, _simplex(p0, x0, tr, variant), settings, settings.max_evals_start)
        results.append((float(r.fun), r.x))
    start_errors = [c for c, _ in results]
    results.sort(key=lambda t: t[0])
    best_f, best_p = results[0]
    polished: list[float] = []
    if settings.polish:
        # Levenberg-Marquardt from the best few Nelder-Mead points: it pins the
        # ill-conditioned directions (K_P, K_D, K_G) that Nelder-Mead crawls along
        tried: list[np.ndarray] = []
        for c, p in results:
            if len(tried) >= n_polish or c >= UNSTABLE_COST:
                break
            if any(np.allclose(tr.to_x(p), tr.to_x(q), rtol=1e-3) for q in tried):
                continue
            tried.append(p)
            p1, c1, _ = _polish(objective, tr.edge, p, c, settings.max_iter_polish)
            polished.append(c1)
            if c1 < best_f:
                best_p, best_f = p1, c1
    else:
        # Nelder-Mead restarts from the best point until they stop improving
        for _ in range(settings.max_restarts):
            x0 = tr.to_x(best_p)
            r = _nelder_mead(
                f, best_p, _simplex(best_p, x0, tr, variant), settings, settings.max_evals_restart
            )
            improved = best_f - r.fun
            if r.fun < best_f:
                best_p, best_f = r.x, float(r.fun)
            if improved <= 10 * settings.fatol:
                break
    polished.sort()
    agree = len(polished) < 2 or polished[1] - polished[0] <= 1e-3 * max(polished[0], 1e-12)
    return _Best(float(best_f), best_p, start_errors, bool(agree))


def _bounded_polish(objective: TrialObjective, tr: _Transform, best: _Best, max_iter: int) -> _Best:
    """Levenberg-Marquardt from the best point in the parameters themselves, held in
    their bounds by an active set (:func:`headsway.numerics.optimize.bounded_levenberg_marquardt`);
    the Jacobian by forward differences (backwards from an upper bound)."""
    from ..numerics.optimize import bounded_levenberg_marquardt

    scale = np.array([tr.variant.zero_step(k) for k in tr.names])
    res = _residual_fn(objective, tr.edge_x)

    def step(x: np.ndarray) -> np.ndarray:
        h = 1e-7 * np.maximum(np.abs(x), scale)
        return np.where(x + h > tr.hi, -h, h)

    jac = _forward_jacobian(res, step)
    x0 = tr.to_x(np.asarray(best.p, float))
    r = bounded_levenberg_marquardt(
        res, jac, x0, tr.lo, tr.hi, max_iter=max_iter, ftol=1e-10, xtol=1e-9
    )
    f1 = float(np.sqrt(2.0 * r.fun))
    if not f1 < best.f:
        return best
    return _Best(f1, tr.to_p(r.x), best.start_errors, best.agree)


def _release(
    objective: TrialObjective,
    tr: _Transform,
    best: _Best,
    edge: Mapping[str, float],
    names: list[str],
    settings: FitSettings,
) -> _Best | None:
    """Polish again with the parameters ``names`` that sit on a bound moved just inside
    it (a zero step in from a lower bound, 1% of the range from an upper one)."""
    variant = objective.variant
    at = set(_at_bound(variant, edge))
    x = tr.to_x(np.asarray(best.p, float))
    moved = False
    for i, k in enumerate(variant.free):
        if k in names and k in at:
            lo, hi = variant.bound(k)
            if abs(x[i] - lo) <= abs(x[i] - hi):
                x[i] = lo + variant.zero_step(k)
            else:
                x[i] = hi - 0.01 * (hi - lo)
            moved = True
    if not moved:
        return None

    p0 = tr.to_p(x)
    r0 = objective.residuals(tr.edge(p0))
    f0 = float(np.linalg.norm(r0)) if r0 is not None else UNSTABLE_COST
    p1, f1, _ = _polish(objective, tr.edge, p0, f0, settings.max_iter_polish)
    return _Best(float(f1), p1, best.start_errors, best.agree)


def _kept(variant: Variant, tr: _Transform, best: _Best, warm_start, warm_error):
    """The search's optimum, or the nested variant's when the search did not beat it (a
    point of this variant: theta_G = 0 etc.)."""
    edge = tr.edge(best.p)
    if warm_error is not None and warm_start is not None and best.f >= warm_error:
        edge = variant.full({k: warm_start.get(k, 0.0) for k in variant.free})
        return edge, float(warm_error), "nested optimum kept: the search did not improve on it"
    return edge, best.f, ""


def _judge(objective: TrialObjective, edge: dict[str, float], f: float, settings: FitSettings):
    """The model FRF, local identifiability and convergence (first-order conditions) of
    an optimum."""
    H = objective.model_H(edge)
    if H is None or not f < UNSTABLE_COST:
        return H, None, False
    ident = identifiability(objective, edge, settings)
    bad = kkt_violations(ident, objective.variant, edge, settings.optimality_tol)
    return H, ident, not bad


def _polish(objective: TrialObjective, edge_of, p: np.ndarray, f0: float, max_iter: int):
    """Levenberg-Marquardt on the residual vector, in the transformed coordinates.

    The Jacobian is taken by forward differences, so every model evaluation is counted
    and ``max_iter`` bounds the work: at most ``max_iter * (n + 2)`` evaluations.
    """
    from ..numerics.optimize import levenberg_marquardt

    res = _residual_fn(objective, edge_of)
    jac = _forward_jacobian(res, lambda q: 1e-7 * np.maximum(1.0, np.abs(q)))

    # tolerances at the objective's own precision: the two simulators agree to ~1e-6 and
    # the Jacobian is a forward difference, so a relative step below 1e-9 (in the
    # transformed coordinates) or a cost reduction below 1e-10 is convergence; tighter
    # tests only spend the iteration limit on rejected steps at a bound (K_PD -> 0).
    r = levenberg_marquardt(res, jac, p, max_iter=max_iter, ftol=1e-10, xtol=1e-9)
    f1 = float(np.sqrt(2.0 * r.fun))
    if f1 < f0:
        return r.x, f1, r.success
    return p, f0, r.success
