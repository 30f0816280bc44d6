"""A plain SciPy implementation of the neck model, independent of the package's simulators.

Eq. (7) in its original form, state ``(a_HS, a_HS')``, the inputs' first and second
derivatives taken from cubic splines of the sampled inputs, integrated by
``scipy.integrate.solve_ivp`` with the method of steps for the delay: on each interval
of one delay length the delayed active torque ``u(t - dt)`` comes from the previous
interval's dense output.  Used by the tests as a third opinion and by the benchmark as
the baseline the compiled simulator is compared with.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from headsway.model.parameters import Anthropometrics, NeckParams


def simulate_reference(
    t_s: np.ndarray,
    legs_rad: np.ndarray,
    trunk_rad: np.ndarray,
    e_fs_rad: np.ndarray,
    p: NeckParams,
    head_space: bool = True,
    anthro: Anthropometrics = Anthropometrics(),
    rtol: float = 1e-8,
    atol: float = 1e-11,
    max_step: float = 0.01,
) -> np.ndarray:
    """Head-in-space angle (rad) at ``t_s`` from rest, inputs starting at 0."""
    L = CubicSpline(t_s, legs_rad, bc_type="natural")
    T = CubicSpline(t_s, trunk_rad, bc_type="natural")
    E = CubicSpline(t_s, e_fs_rad, bc_type="natural")
    dL, dT, dE = L.derivative(), T.derivative(), E.derivative()
    ddL, ddT = dL.derivative(), dT.derivative()
    J, mgh, mh = anthro.inertia_kg_m2, anthro.mgh, anthro.mh
    lL, lT = anthro.leg_length_m, anthro.trunk_length_m
    th = p.theta_G_rad

    def u_of(t: float, a: float, da: float) -> float:
        """Active controller output u = K_P z + K_D z' (eq. 1) at time t."""
        if head_space:
            x, dx = a + E(t), da + dE(t)
        else:
            x, dx = a - T(t), da - dT(t)
        g = math.copysign(max(abs(a) - th, 0.0), a)
        dg = da if abs(a) > th else 0.0
        return p.K_P * (x + p.K_G * g) + p.K_D * (dx + p.K_G * dg)

    history: list = []  # dense outputs of the finished intervals

    def delayed_u(t: float) -> float:
        tq = t - p.delay_s
        if tq <= 0.0:
            return 0.0
        for sol in reversed(history):
            if sol.t_min <= tq <= sol.t_max + 1e-12:
                a, da = sol(tq)
                return u_of(tq, a, da)
        raise RuntimeError("delay history lookup failed")

    def rhs(t, y):
        a, da = y
        if p.delay_s == 0.0:
            u = u_of(t, a, da)
        else:
            u = delayed_u(t)
        aht, daht = a - T(t), da - dT(t)
        acc = (-u - p.K_PP * aht - p.K_PD * daht + mgh * a - mh * (lL * ddL(t) + lT * ddT(t))) / J
        return [da, acc]

    t_end = float(t_s[-1])
    step = p.delay_s if p.delay_s > 0 else t_end
    # inputs are 0 before t = 0 (linear convolution from rest): a sway velocity at t = 0
    # means an impulse of input acceleration, which sets the head moving at once
    y0 = [0.0, -mh * (lL * dL(0.0) + lT * dT(0.0)) / J]
    t0 = 0.0
    out = np.empty_like(t_s, dtype=float)
    while t0 < t_end - 1e-12:
        t1 = min(t0 + step, t_end)
        sol = solve_ivp(
            rhs, (t0, t1), y0, rtol=rtol, atol=atol, dense_output=True, max_step=max_step
        )
        if not sol.success:
            raise RuntimeError(sol.message)
        history.append(sol.sol)
        if len(history) > 3:  # only one delay of history is ever needed
            history.pop(0)
        mask = (t_s >= t0) & (t_s <= t1)
        out[mask] = sol.sol(t_s[mask])[0]
        y0 = sol.y[:, -1]
        t0 = t1
    return out
