"""Compiled inner loop of the time-domain neck simulator (numba, cached on disk).

Imported lazily by :func:`headsway.model.time_domain.simulate_td`, so jobs that never run the
time-domain path do not pay numba's import.  See that module for the equations.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _deadzone(v: float, th: float) -> float:
    if v > th:
        return v - th
    if v < -th:
        return v + th
    return 0.0


@njit(cache=True, inline="always")
def _hist(zh: np.ndarray, i: int) -> float:
    # z before the start of the record is 0: the loop is at rest
    return zh[i] if i >= 0 else 0.0


@njit(cache=True)
def _delayed(p: float, k: int, zh: np.ndarray, pos: float, z_now: float) -> float:
    """z at grid position ``p`` (in steps) given history ``zh[0..k]`` and the stage value."""
    if p <= 0.0:
        return 0.0
    if p >= pos:  # no delay (or less than the stage offset): the stage's own value
        return z_now
    j = int(math.floor(p))  # noqa: RUF046 (explicit int for numba typing)
    f = p - j
    if j + 2 <= k:
        # Catmull-Rom: C1 in p, so the cost is smooth in the delay
        z0 = _hist(zh, j - 1)
        z1 = zh[j]
        z2 = zh[j + 1]
        z3 = zh[j + 2]
        m1 = 0.5 * (z2 - z0)
        m2 = 0.5 * (z3 - z1)
        f2 = f * f
        f3 = f2 * f
        return (
            (2 * f3 - 3 * f2 + 1) * z1
            + (f3 - 2 * f2 + f) * m1
            + (-2 * f3 + 3 * f2) * z2
            + (f3 - f2) * m2
        )
    # delay shorter than ~2 steps: cubic Lagrange through the newest nodes
    if pos > k:
        x0, x1, x2, x3 = k - 2.0, k - 1.0, float(k), pos
        y0, y1, y2, y3 = _hist(zh, k - 2), _hist(zh, k - 1), zh[k], z_now
    else:
        x0, x1, x2, x3 = k - 3.0, k - 2.0, k - 1.0, float(k)
        y0, y1, y2, y3 = _hist(zh, k - 3), _hist(zh, k - 2), _hist(zh, k - 1), zh[k]
    l0 = (p - x1) * (p - x2) * (p - x3) / ((x0 - x1) * (x0 - x2) * (x0 - x3))
    l1 = (p - x0) * (p - x2) * (p - x3) / ((x1 - x0) * (x1 - x2) * (x1 - x3))
    l2 = (p - x0) * (p - x1) * (p - x3) / ((x2 - x0) * (x2 - x1) * (x2 - x3))
    l3 = (p - x0) * (p - x1) * (p - x2) / ((x3 - x0) * (x3 - x1) * (x3 - x2))
    return l0 * y0 + l1 * y1 + l2 * y2 + l3 * y3


@njit(cache=True)
def rk4_neck(
    b: np.ndarray,
    aT: np.ndarray,
    e: np.ndarray,
    tau: np.ndarray,
    head_space: bool,
    J: float,
    mgh: float,
    KP: float,
    KD: float,
    KPP: float,
    KPD: float,
    KG: float,
    delay: float,
    thG: float,
    h: float,
    substeps: int,
    limit: float,
    out: np.ndarray,
) -> int:
    """Integrate the neck model; inputs on a grid of spacing h/2; returns 0 or the step
    at which the head angle diverged.  ``out`` receives a_HS every ``substeps`` steps.
    ``tau`` is an external torque on the head (N m; zeros when fitting), added to
    ``w' = J a_HS'' + ...``."""
    n_steps = (b.size - 1) // 2
    zh = np.zeros(n_steps + 1)
    d = delay / h
    q = 0.0
    w = 0.0
    out[0] = 0.0
    dq = np.empty(4)
    dw = np.empty(4)
    for k in range(n_steps):
        for st in range(4):
            if st == 0:
                c = 0.0
                qs = q
                ws = w
            elif st == 1:
                c = 0.5
                qs = q + 0.5 * h * dq[0]
                ws = w + 0.5 * h * dw[0]
            elif st == 2:
                c = 0.5
                qs = q + 0.5 * h * dq[1]
                ws = w + 0.5 * h * dw[1]
            else:
                c = 1.0
                qs = q + h * dq[2]
                ws = w + h * dw[2]
            fi = 2 * k + int(2 * c)
            a = qs - b[fi]
            aht = a - aT[fi]
            x = a + e[fi] if head_space else aht
            z_now = x + KG * _deadzone(a, thG)
            pos = k + c
            zd = _delayed(pos - d, k, zh, pos, z_now)
            dq[st] = (ws - KD * zd - KPD * aht) / J
            dw[st] = -KP * zd - KPP * aht + mgh * a + tau[fi]
        q += h / 6.0 * (dq[0] + 2 * dq[1] + 2 * dq[2] + dq[3])
        w += h / 6.0 * (dw[0] + 2 * dw[1] + 2 * dw[2] + dw[3])
        fi = 2 * k + 2
        a = q - b[fi]
        if not (abs(a) < limit):
            return k + 1
        aht = a - aT[fi]
        x = a + e[fi] if head_space else aht
        zh[k + 1] = x + KG * _deadzone(a, thG)
        if (k + 1) % substeps == 0:
            out[(k + 1) // substeps] = a
    return 0
