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

from ..experiment.frf import FRFPlan
from .parameters import PARAM_NAMES, Anthropometrics, NeckParams, Variant
from .simulation import (
    FrequencyDomainModel,
    TrialInputs,
    divergence_share,
    prepare_td,
    run_td,
)
from .stability import instability, is_stable

__all__ = [
    "MAX_STARTS",
    "UNSTABLE_COST",
    "FitResult",
    "FitSettings",
    "Identifiability",
    "TrialObjective",
    "fit_trial",
]

#: Least cost of a parameter set whose closed loop is unstable or whose simulation
#: diverges; the cost rises to twice this the more unstable the set is.
UNSTABLE_COST = 1.0e6


@dataclass(frozen=True)
class FitSettings:
    """Search settings.

    Attributes
    ----------
    n_starts
        Nelder-Mead starts (the variant's start values plus seeded perturbations).
    seed
        Seed of the perturbed starts.
    start_spread
        Log-normal sigma of the perturbed starts.
    max_evals_start, max_evals_restart
        Evaluation limits per Nelder-Mead run.
    max_restarts
        Nelder-Mead restarts from the best point (when ``polish`` is off).
    n_polish
        Number of best distinct Nelder-Mead results that are polished.
    nested_starts
        Starts of a warm-started (nesting) variant: the nested optimum plus
        ``nested_starts - 1`` perturbations; its best result is polished once.
    max_iter_polish
        Iteration limit of one polish (each costs ``n_free + 1`` evaluations at most).
    xatol, fatol
        Nelder-Mead tolerances (transformed parameters, cost).
    polish
        Least-squares polish of the best point.
    td_substeps
        RK4 steps per sample of the time-domain simulator (variants with theta_G).
    practical_rel_std
        A parameter whose local relative standard error exceeds this is flagged as not
        determined by the data.
    structural_rel_sv
        A singular value below this fraction of the largest marks a structurally
        non-identifiable direction.
    optimality_tol
        A fit has converged when it meets the first-order conditions of its bounds: for
        every free parameter the cosine ``c`` between the residual vector and the
        residuals' derivative along it is within this of 0 (inside its bounds), or has
        the sign of an optimum at its bound.  No move of one parameter can then lower
        ``chi^2`` by more than about ``c^2`` of it (0.25% at 0.05).  A fit that fails is
        first polished with its bounds as bounds (not through the transforms, whose
        slope vanishes on a bound), then refitted with three times the starts and
        twice the iterations, before it is ever called unconverged.
    """

    n_starts: int = 3
    seed: int = 0
    start_spread: float = 0.4
    max_evals_start: int = 150
    max_evals_restart: int = 600
    max_restarts: int = 3
    n_polish: int = 2
    nested_starts: int = 1
    max_iter_polish: int = 60
    xatol: float = 1e-7
    fatol: float = 1e-9
    polish: bool = True
    td_substeps: int = 1
    practical_rel_std: float = 0.5
    structural_rel_sv: float = 1e-6
    optimality_tol: float = 0.05

    def __post_init__(self) -> None:
        for name, lo, hi in _FIT_RANGES:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int):
                raise ValueError(f"{name} must be a whole number, got {v!r}")
            if v < lo:
                raise ValueError(f"{name} must be at least {lo}, got {v}")
            if v > hi:
                raise ValueError(
                    f"{name} must be at most {hi}, got {v} (a fit would run for hours)"
                )


#: Most starts a fit may be asked for (``n_starts``, ``--starts``): a variant-ii start
#: costs about 0.1 s, so the limit is a few minutes a trial.
MAX_STARTS = 1000
#: Ranges of the whole-number search settings (at least, at most).
_FIT_RANGES = (
    ("n_starts", 1, MAX_STARTS),
    ("nested_starts", 1, MAX_STARTS),
    ("n_polish", 0, MAX_STARTS),
    ("max_evals_start", 10, 100_000),
    ("max_evals_restart", 10, 100_000),
    ("max_restarts", 0, 100),
    ("max_iter_polish", 1, 10_000),
    ("td_substeps", 1, 100),
)


@dataclass(frozen=True)
class Identifiability:
    """Local identifiability of a fit (Jacobian of the model FRF in log-parameters).

    Attributes
    ----------
    names
        Free parameters, in column order.
    log_scale
        Per parameter: True if differentiated in log (value > 0), False in absolute units
        (a parameter at a zero bound).
    singular_values
        Singular values of the Jacobian (2 x bands rows), descending.
    directions
        Right singular vectors as rows (same order as ``singular_values``).
    rel_std
        Local relative standard error per parameter (absolute, in edge units, for
        parameters at a zero bound); ``inf`` where not determined at all.
    structural
        Parameters loading on a structurally degenerate direction.
    practical
        Parameters whose local relative standard error exceeds the threshold.
    """

    names: tuple[str, ...]
    log_scale: tuple[bool, ...]
    singular_values: np.ndarray
    directions: np.ndarray
    rel_std: dict[str, float]
    structural: tuple[str, ...]
    practical: tuple[str, ...]
    covariance: np.ndarray | None = None
    gradient_cos: dict[str, float] = field(default_factory=dict)

    def degenerate_combinations(self, rel_sv: float = 1e-6) -> list[dict[str, float]]:
        """Directions with singular value below ``rel_sv`` of the largest, as
        ``{parameter: loading}`` (loadings above 1e-3 in magnitude)."""
        out = []
        s0 = self.singular_values[0] if self.singular_values.size else 0.0
        for sv, v in zip(self.singular_values, self.directions, strict=True):
            if s0 > 0 and sv <= rel_sv * s0:
                out.append(
                    {n: float(x) for n, x in zip(self.names, v, strict=True) if abs(x) > 1e-3}
                )
        return out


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
class _Transform:
    """Unconstrained coordinates ``p`` <-> bounded edge values ``x`` (fminsearchbnd)."""

    def __init__(self, variant: Variant) -> None:
        self.variant = variant
        self.names = variant.free
        self.lo = np.array([variant.bound(k)[0] for k in self.names])
        self.hi = np.array([variant.bound(k)[1] for k in self.names])
        self.two = np.isfinite(self.hi)

    def to_x(self, p: np.ndarray) -> np.ndarray:
        x = self.lo + p * p
        two = self.two
        x[two] = self.lo[two] + (self.hi[two] - self.lo[two]) * (np.sin(p[two]) + 1.0) / 2.0
        return x

    def edge(self, p: np.ndarray) -> dict[str, float]:
        """All edge parameters of the variant at the search coordinates ``p``."""
        return self.edge_x(self.to_x(np.asarray(p, float)))

    def edge_x(self, x: np.ndarray) -> dict[str, float]:
        """All edge parameters of the variant at the free parameters' values ``x``."""
        return self.variant.full(dict(zip(self.names, x, strict=True)))

    def to_p(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        p = np.sqrt(np.maximum(x - self.lo, 0.0))
        two = self.two
        r = np.clip(2.0 * (x[two] - self.lo[two]) / (self.hi[two] - self.lo[two]) - 1.0, -1, 1)
        p[two] = np.arcsin(r)
        return p


# ------------------------------------------------------------------ objective
class TrialObjective:
    """The paper's fit objective for one trial and variant.

    Parameters
    ----------
    inputs
        The trial's model inputs.
    plan
        FRF plan of the data's stimulus.
    H_data
        Head-in-space FRF of the data (bands).
    variant
        The model variant.
    anthro, td_substeps
        Anthropometrics; RK4 steps per sample of the time-domain path.
    noise_var
        Complex variance of each band value of the data (:attr:`FRFResult.noise_var
        <headsway.experiment.frf.FRFResult.noise_var>`): the objective is then the weighted
        least-squares (Gaussian) one, ``chi^2 = sum_b 2 |H_model - H_data|^2 /
        noise_var_b`` (each real and imaginary part with its variance ``noise_var / 2``);
        None: unweighted, the paper's ``|| H_model - H_data ||``.  A band whose variance
        the record cannot tell (NaN) takes the median of the others'.
    """

    def __init__(
        self,
        inputs: TrialInputs,
        plan: FRFPlan,
        H_data: np.ndarray,
        variant: Variant,
        anthro: Anthropometrics = Anthropometrics(),
        td_substeps: int = 1,
        noise_var: np.ndarray | None = None,
    ) -> None:
        self.inputs, self.plan, self.variant, self.anthro = inputs, plan, variant, anthro
        self.H_data = np.asarray(H_data, dtype=complex)
        if not np.all(np.isfinite(self.H_data)):
            raise ValueError("the data FRF has NaN or infinite values")
        self.noise_var = _usable_variances(noise_var, self.H_data.size)
        self.weights = (
            np.ones(self.H_data.size) if self.noise_var is None else np.sqrt(2.0 / self.noise_var)
        )
        self.td_substeps = td_substeps
        self._time_domain = variant.uses_time_domain
        self._fd: FrequencyDomainModel | None = None
        self._td = None
        self._last_divergence = 0
        self.n_evals = 0

    @property
    def td(self):
        """The trial's inputs prepared once for the time-domain kernel."""
        if self._td is None:
            v = self.variant
            self._td = prepare_td(
                self.inputs,
                v.theta_fs_rad_s,
                v.controlled,
                self.anthro,
                self.td_substeps,
                self.plan.n_needed,
            )
        return self._td

    @property
    def fd(self) -> FrequencyDomainModel:
        if self._fd is None:
            v = self.variant
            self._fd = FrequencyDomainModel(
                self.inputs, self.plan, v.theta_fs_rad_s, v.controlled, self.anthro
            )
        return self._fd

    def model_H(self, edge: dict[str, float]) -> np.ndarray | None:
        """Model FRF for full edge parameters, or None if unstable / diverged."""
        return self._model_H(NeckParams.from_edge(edge))

    def _model_H(self, p: NeckParams) -> np.ndarray | None:
        self.n_evals += 1
        v = self.variant
        # one simulator per variant keeps the cost smooth: the time-domain path for any
        # variant that can have theta_G > 0 (also at theta_G = 0), else the fast path
        if not self._time_domain:
            if p.theta_G_rad != 0.0:
                raise ValueError(
                    f"variant {v.name!r} fixes theta_G = 0 but got {p.theta_G_rad} rad"
                )
            if not is_stable(p, self.anthro):
                return None
            return self.fd.band_H(p)
        y, step = run_td(self.td, p)
        if step:
            self._last_divergence = step
            return None
        return self.plan.band_H(y * (180.0 / math.pi))

    def residuals(self, edge: dict[str, float]) -> np.ndarray | None:
        """The (weighted) real residuals: real and imaginary parts of each band."""
        H = self.model_H(edge)
        if H is None:
            return None
        d = (H - self.H_data) * self.weights
        return np.concatenate([d.real, d.imag])

    def cost(self, edge: dict[str, float]) -> float:
        """The objective's value: ``sqrt(chi^2)`` (weighted) or the paper's error."""
        return self._cost(NeckParams.from_edge(edge))

    def _cost(self, p: NeckParams) -> float:
        H = self._model_H(p)
        if H is None:
            return self._penalty(p)
        d = (H - self.H_data) * self.weights
        c = math.sqrt(float(np.vdot(d, d).real))
        return c if math.isfinite(c) else UNSTABLE_COST

    def error(self, H: np.ndarray) -> float:
        """The paper's unweighted error ``|| H - H_data ||`` of a model FRF."""
        d = np.asarray(H) - self.H_data
        return float(math.sqrt(float(np.vdot(d, d).real)))

    def _penalty(self, p: NeckParams) -> float:
        """Finite cost of an unstable set, graded by how unstable it is (analytically for
        the linear model, by how early the head diverges in the time domain), so that a
        search started among unstable sets is led back to stable ones."""
        if not self._time_domain:
            m = instability(p, self.anthro)
            return UNSTABLE_COST * (1.0 + m / (1.0 + m))  # monotone, below 2 x
        # _model_H has just run this set and kept the step at which the head diverged
        frac = divergence_share(self._last_divergence, self.td.n)
        return UNSTABLE_COST * (2.0 - frac)

    def params_builder(self):
        """Fast map from a free-parameter vector (edge units) to :class:`NeckParams`."""
        v = self.variant
        full = np.array([v.fixed.get(k, 0.0) for k in PARAM_NAMES], dtype=float)
        idx = np.array([PARAM_NAMES.index(k) for k in v.free])
        d2r = math.pi / 180.0

        def build(x: np.ndarray) -> NeckParams:
            a = full.copy()
            a[idx] = x
            return NeckParams(a[0], a[1], a[2], a[3], a[4], a[5], a[6] * d2r)

        return build


def _usable_variances(noise_var: np.ndarray | None, n: int) -> np.ndarray | None:
    """Band variances for the weights: positive and finite, a band the record cannot tell
    at the median of the others; None without any."""
    if noise_var is None:
        return None
    v = np.asarray(noise_var, dtype=float)
    if v.shape != (n,):
        raise ValueError(f"noise_var has {v.size} values for {n} bands")
    ok = np.isfinite(v) & (v > 0)
    if not ok.any():
        return None
    v = np.where(ok, v, float(np.median(v[ok])))
    return v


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


def kkt_violations(
    ident: Identifiability, variant: Variant, edge: Mapping[str, float], tol: float
) -> list[str]:
    """The free parameters whose first-order condition of a (bounded) least-squares
    optimum fails: the cosine ``c_k`` between the residuals and their derivative along
    parameter ``k`` (:attr:`Identifiability.gradient_cos`; ``d (chi^2 / 2) / d theta_k
    = c_k |r| |dr / d theta_k|``) must be within ``tol`` of 0 inside the bounds, at least
    ``-tol`` at the lower bound (a larger value costs more) and at most ``tol`` at the
    upper.  A derivative that could not be taken (an unstable neighbour) fails."""
    at = set(_at_bound(variant, edge))
    out = []
    for k in variant.free:
        c = ident.gradient_cos.get(k, math.nan)
        if not math.isfinite(c):
            out.append(k)
            continue
        lo, hi = variant.bound(k)
        if k in at and abs(edge[k] - lo) <= abs(edge[k] - hi):
            ok = c >= -tol
        elif k in at:
            ok = c <= tol
        else:
            ok = abs(c) <= tol
        if not ok:
            out.append(k)
    return out


def _at_bound(variant: Variant, edge: dict[str, float], rel: float = 1e-6) -> tuple[str, ...]:
    """Free parameters that stopped at (within ``rel`` of) one of their finite bounds."""
    out = []
    for k in variant.free:
        for b in variant.bound(k):
            if math.isfinite(b) and abs(edge[k] - b) <= rel * max(1.0, abs(b)):
                out.append(k)
                break
    return tuple(out)


def _residual_fn(objective: TrialObjective, edge_of):
    """The objective's residuals as a function of search coordinates (``edge_of`` maps
    them to edge parameters), a flat vector of the unstable cost where the model is
    unstable (a least-squares step never takes it)."""
    n_res = 2 * objective.H_data.size
    flat = np.full(n_res, UNSTABLE_COST / math.sqrt(n_res))

    def res(q: np.ndarray) -> np.ndarray:
        r = objective.residuals(edge_of(q))
        return flat if r is None else r

    return res


def _forward_jacobian(res, step):
    """The Jacobian of ``res`` by forward differences, ``step(q)`` the signed step of each
    coordinate (every model evaluation is counted by the objective)."""

    def jac(q: np.ndarray) -> np.ndarray:
        r0 = res(q)
        h = step(q)
        J = np.empty((r0.size, q.size))
        for i in range(q.size):
            dq = q.copy()
            dq[i] += h[i]
            J[:, i] = (res(dq) - r0) / h[i]
        return J

    return jac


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


def identifiability(
    objective: TrialObjective, edge: dict[str, float], settings: FitSettings = FitSettings()
) -> Identifiability:
    """Jacobian of the model FRF in log-parameters at ``edge``, its SVD and flags."""
    variant = objective.variant
    names = variant.free
    x = np.array([edge[k] for k in names])
    log_scale = tuple(bool(v > 0) for v in x)
    h = 1e-5
    r0 = objective.residuals(edge)
    cols = []
    for i, k in enumerate(names):
        hi = variant.bound(k)[1]
        if log_scale[i]:  # d r / d log x by central differences (one-sided at a bound)
            up, dn = x[i] * math.exp(h), x[i] * math.exp(-h)
            span = 2 * h
            if up > hi:
                up, span = x[i], h
        else:  # at a zero bound: forward difference in edge units
            d = variant.zero_step(k) * 1e-3
            up, dn, span = x[i] + d, x[i], d
        e_up, e_dn = dict(edge), dict(edge)
        e_up[k], e_dn[k] = up, dn
        r_up, r_dn = objective.residuals(e_up), objective.residuals(e_dn)
        if r_up is None or r_dn is None or r0 is None:
            cols.append(np.full(2 * objective.H_data.size, np.nan))
        else:
            cols.append((r_up - r_dn) / span)
    J = np.column_stack(cols)
    if not np.all(np.isfinite(J)):
        nan = np.full(len(names), np.nan)
        return Identifiability(
            names,
            log_scale,
            nan,
            np.eye(len(names)),
            {k: math.inf for k in names},
            tuple(names),
            tuple(names),
        )
    norms = np.linalg.norm(J, axis=0) * float(np.linalg.norm(r0))
    cos = np.divide(J.T @ r0, norms, out=np.zeros(len(names)), where=norms > 0)
    gradient_cos = {k: float(c) for k, c in zip(names, cos, strict=True)}
    _, s, Vt = np.linalg.svd(J, full_matrices=False)
    dof = max(J.shape[0] - J.shape[1], 1)
    s2 = float(r0 @ r0) / dof  # residual variance per real FRF value
    degenerate = s <= settings.structural_rel_sv * s[0]
    structural = set()
    for v in Vt[degenerate]:
        structural.update(k for k, a in zip(names, v, strict=True) if abs(a) > 0.05)
    ok = ~degenerate
    var = (Vt[ok].T ** 2) @ (1.0 / s[ok] ** 2) * s2
    # local covariance of (log) parameters, the degenerate directions left out: a
    # combination along which the model is flat (K_P(1+K_G)) keeps a finite variance
    cov = (Vt[ok].T * (s2 / s[ok] ** 2)) @ Vt[ok]
    rel = {
        k: (math.inf if k in structural else float(math.sqrt(v)))
        for k, v in zip(names, var, strict=True)
    }
    practical = tuple(k for k in names if not rel[k] <= settings.practical_rel_std)
    return Identifiability(
        names=tuple(names),
        log_scale=log_scale,
        singular_values=s,
        directions=Vt,
        rel_std=rel,
        structural=tuple(k for k in names if k in structural),
        practical=practical,
        covariance=cov,
        gradient_cos=gradient_cos,
    )
