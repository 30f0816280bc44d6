"""Nelder-Mead and Levenberg-Marquardt on numpy alone.

:func:`nelder_mead` follows SciPy's ``minimize(method="Nelder-Mead")`` step for step
(Lagarias et al. 1998, the algorithm of MATLAB's ``fminsearch``; with ``adaptive`` the
dimension-dependent coefficients of Gao and Han 2012) and gives the same iterates;
:func:`levenberg_marquardt` is a Marquardt-scaled LM with Nielsen's damping update, and
:func:`bounded_levenberg_marquardt` the same step projected onto box bounds with an active
set (a variable on a bound that the gradient pushes outwards is held there).
Both live here so that a fitting job needs no SciPy import: a workflow job is a new
process, and SciPy's import costs about as much as a fit (measured by
``benchmarks/bench_workflow.py``; docs/performance.md gives the figures).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["OptimizeResult", "bounded_levenberg_marquardt", "levenberg_marquardt", "nelder_mead"]


@dataclass(frozen=True)
class OptimizeResult:
    x: np.ndarray
    fun: float
    nfev: int
    success: bool
    message: str


def nelder_mead(
    f,
    x0: np.ndarray,
    initial_simplex: np.ndarray | None = None,
    max_evals: int | None = None,
    max_iter: int | None = None,
    xatol: float = 1e-4,
    fatol: float = 1e-4,
    adaptive: bool = False,
) -> OptimizeResult:
    """Minimise ``f`` from ``x0`` by the Nelder-Mead simplex method.

    Parameters
    ----------
    f
        Objective of a 1-D array.
    x0
        Start (used for the default simplex: +5% per coordinate, 0.00025 for zeros).
    initial_simplex
        ``(n + 1, n)`` array of vertices (overrides ``x0``'s simplex).
    max_evals, max_iter
        Limits (default ``200 n`` each, as SciPy).
    xatol, fatol
        Stop when all vertices are within ``xatol`` of the best and their values within
        ``fatol`` of the best value.
    adaptive
        Dimension-dependent coefficients (better in higher dimensions).
    """
    x0 = np.asarray(x0, dtype=float).ravel()
    n = x0.size
    if adaptive:
        rho, chi, psi, sigma = 1.0, 1.0 + 2.0 / n, 0.75 - 1.0 / (2.0 * n), 1.0 - 1.0 / n
    else:
        rho, chi, psi, sigma = 1.0, 2.0, 0.5, 0.5
    if initial_simplex is None:
        sim = np.empty((n + 1, n))
        sim[0] = x0
        for k in range(n):
            y = x0.copy()
            y[k] = (1 + 0.05) * y[k] if y[k] != 0 else 0.00025
            sim[k + 1] = y
    else:
        sim = np.array(initial_simplex, dtype=float, copy=True)
        if sim.shape != (n + 1, n):
            raise ValueError(f"initial_simplex must have shape {(n + 1, n)}, got {sim.shape}")
    max_evals = 200 * n if max_evals is None else max_evals
    max_iter = 200 * n if max_iter is None else max_iter
    calls = [0]

    class _Stop(Exception):
        pass

    def fun(x: np.ndarray) -> float:
        if calls[0] >= max_evals:
            raise _Stop
        calls[0] += 1
        return float(f(x))

    fsim = np.full(n + 1, np.inf)
    message, success = "", False
    try:
        for k in range(n + 1):
            fsim[k] = fun(sim[k])
        order = np.argsort(fsim)
        sim, fsim = sim[order], fsim[order]
        it = 1
        while it < max_iter:
            if (
                np.max(np.abs(sim[1:] - sim[0])) <= xatol
                and np.max(np.abs(fsim[0] - fsim[1:])) <= fatol
            ):
                success, message = True, "converged"
                break
            xbar = np.add.reduce(sim[:-1], 0) / n
            xr = (1 + rho) * xbar - rho * sim[-1]
            fxr = fun(xr)
            shrink = False
            if fxr < fsim[0]:
                xe = (1 + rho * chi) * xbar - rho * chi * sim[-1]
                fxe = fun(xe)
                if fxe < fxr:
                    sim[-1], fsim[-1] = xe, fxe
                else:
                    sim[-1], fsim[-1] = xr, fxr
            elif fxr < fsim[-2]:
                sim[-1], fsim[-1] = xr, fxr
            else:
                if fxr < fsim[-1]:  # outside contraction
                    xc = (1 + psi * rho) * xbar - psi * rho * sim[-1]
                    fxc = fun(xc)
                    if fxc <= fxr:
                        sim[-1], fsim[-1] = xc, fxc
                    else:
                        shrink = True
                else:  # inside contraction
                    xcc = (1 - psi) * xbar + psi * sim[-1]
                    fxcc = fun(xcc)
                    if fxcc < fsim[-1]:
                        sim[-1], fsim[-1] = xcc, fxcc
                    else:
                        shrink = True
                if shrink:
                    for j in range(1, n + 1):
                        sim[j] = sim[0] + sigma * (sim[j] - sim[0])
                        fsim[j] = fun(sim[j])
            it += 1
            order = np.argsort(fsim)
            sim, fsim = sim[order], fsim[order]
        else:
            message = "maximum number of iterations reached"
    except _Stop:
        order = np.argsort(fsim)
        sim, fsim = sim[order], fsim[order]
        message = "maximum number of function evaluations reached"
    return OptimizeResult(sim[0].copy(), float(fsim[0]), calls[0], success, message)


def levenberg_marquardt(
    res,
    jac,
    x0: np.ndarray,
    max_iter: int = 100,
    ftol: float = 1e-12,
    xtol: float = 1e-12,
    gtol: float = 1e-12,
) -> OptimizeResult:
    """Minimise ``0.5 |res(x)|^2`` by Levenberg-Marquardt.

    Parameters
    ----------
    res, jac
        Residual vector and its Jacobian (``m x n``) as functions of ``x``.
    max_iter
        Jacobian evaluations at most.
    ftol, xtol, gtol
        Relative cost reduction, relative step and gradient tolerances.

    Returns
    -------
    OptimizeResult
        ``fun`` is the cost ``0.5 |r|^2``; ``nfev`` counts residual evaluations.
    """
    return _lm(res, jac, x0, None, None, max_iter, ftol, xtol, gtol)


def bounded_levenberg_marquardt(
    res,
    jac,
    x0: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    max_iter: int = 100,
    ftol: float = 1e-12,
    xtol: float = 1e-12,
    gtol: float = 1e-12,
) -> OptimizeResult:
    """Minimise ``0.5 |res(x)|^2`` subject to ``lo <= x <= hi`` by a projected
    Levenberg-Marquardt step with an active set.

    A variable on a bound whose gradient component points out of the box is held there
    (it is *active*); the Marquardt-scaled step is solved for the others and the new
    point clipped to the box.  At a solution the gradient vanishes in the free
    variables and points outwards in the active ones: the first-order (KKT) conditions
    of the bounded problem, which a search in transformed coordinates (``x = lo + p^2``,
    whose slope vanishes on the bound) cannot reach when a variable must leave its
    bound.

    Parameters
    ----------
    res, jac
        Residual vector and its Jacobian (``m x n``) as functions of ``x`` (``jac`` is
        only called inside the box).
    lo, hi
        Bounds (``-inf``/``inf`` where there is none).
    max_iter
        Jacobian evaluations at most.
    ftol, xtol, gtol
        Relative cost reduction, relative step and projected-gradient tolerances.
    """
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    return _lm(res, jac, x0, lo, hi, max_iter, ftol, xtol, gtol)


def _lm(res, jac, x0, lo, hi, max_iter, ftol, xtol, gtol) -> OptimizeResult:
    """The Levenberg-Marquardt iteration (Marquardt scaling, Nielsen's damping update);
    with bounds ``lo, hi`` (None: none) the step is taken in the free variables and
    clipped to the box."""
    bounded = lo is not None
    x = np.asarray(x0, dtype=float).copy()
    if bounded:
        x = np.clip(x, lo, hi)
    r = res(x)
    cost = 0.5 * float(r @ r)
    nfev = 1
    J = jac(x)
    A = J.T @ J
    lam = 1e-3 * max(float(np.max(np.diag(A))), 1e-300)
    nu = 2.0
    for _ in range(max_iter):
        g = J.T @ r
        if bounded:
            free = ~(((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0)))
            if not free.any() or np.max(np.abs(g[free])) <= gtol:
                return OptimizeResult(x, cost, nfev, True, "gradient below tolerance")
            Af = A[np.ix_(free, free)]
        else:
            if np.max(np.abs(g)) <= gtol:
                return OptimizeResult(x, cost, nfev, True, "gradient below tolerance")
            free, Af = slice(None), A
        D = np.maximum(np.diag(Af), 1e-12 * max(float(np.max(np.diag(A))), 1e-300))
        try:
            step = np.linalg.solve(Af + lam * np.diag(D), -g[free])
        except np.linalg.LinAlgError:
            return OptimizeResult(x, cost, nfev, False, "singular system")
        if bounded:
            dx = np.zeros_like(x)
            dx[free] = step
            x_new = np.clip(x + dx, lo, hi)
            dx = x_new - x
        else:
            dx = step
            x_new = x + dx
        if np.linalg.norm(dx) <= xtol * (np.linalg.norm(x) + xtol):
            return OptimizeResult(x, cost, nfev, True, "step below tolerance")
        r_new = res(x_new)
        nfev += 1
        cost_new = 0.5 * float(r_new @ r_new)
        pred = -float(dx @ g) - 0.5 * float(dx @ (A @ dx))
        if np.isfinite(cost_new) and cost_new < cost:
            ratio = (cost - cost_new) / pred if pred > 0 else 0.0
            done = (cost - cost_new) <= ftol * cost
            x, r, cost = x_new, r_new, cost_new
            if done:
                return OptimizeResult(x, cost, nfev, True, "cost reduction below tolerance")
            J = jac(x)
            A = J.T @ J
            lam *= max(1.0 / 3.0, 1.0 - (2.0 * ratio - 1.0) ** 3)
            nu = 2.0
        else:
            lam *= nu
            nu *= 2.0
    return OptimizeResult(x, cost, nfev, False, "maximum number of iterations reached")
