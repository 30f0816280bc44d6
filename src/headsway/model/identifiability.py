"""Whether a fit is done and what it pins down: the first-order (KKT) conditions with
the active bounds, and each parameter's local identifiability from the objective's
curvature."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .fit_settings import FitSettings
from .objective import TrialObjective
from .variants import Variant

__all__ = ["Identifiability", "identifiability", "kkt_violations"]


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
