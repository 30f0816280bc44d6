"""The weighted least-squares objective of one trial: the model's FRF against the
trial's, each band weighted by its noise from the record (chi^2 = sum |H_model -
H_trial|^2 / var), in the fit's transformed coordinates, with its residuals and their
forward-difference Jacobian."""

from __future__ import annotations

import math

import numpy as np

from ..experiment.frf import FRFPlan
from .parameters import PARAM_NAMES, Anthropometrics, NeckParams
from .simulation import FrequencyDomainModel, TrialInputs
from .stability import instability, is_stable
from .time_domain import divergence_share, prepare_td, run_td
from .variants import Variant

__all__ = ["UNSTABLE_COST", "TrialObjective"]


#: Least cost of a parameter set whose closed loop is unstable or whose simulation
#: diverges; the cost rises to twice this the more unstable the set is.
UNSTABLE_COST = 1.0e6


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
