"""Stability of the delayed neck loop, in closed form (theta_G = 0).

The linearised closed loop has the characteristic quasi-polynomial::

    f(s) = J s^2 + d s + c + (a + b s) e^{-s dt}
    a = K_P (1 + K_G),  b = K_D (1 + K_G),  c = K_PP - m g h,  d = K_PD

It is retarded, so its right-half-plane roots change only where a root pair crosses the
imaginary axis (Cooke and van den Driessche 1986).  :func:`instability` counts those
crossings below the delay and grades how unstable a parameter set is, so that a fit's
penalty can lead a search back to stability; :func:`is_stable` is its yes/no.
"""

from __future__ import annotations

import math

from .parameters import Anthropometrics, NeckParams

__all__ = ["instability", "is_stable"]


def _loop_coefficients(p: NeckParams, anthro: Anthropometrics):
    J = anthro.inertia_kg_m2
    a = p.K_P * (1.0 + p.K_G)
    b = p.K_D * (1.0 + p.K_G)
    c = p.K_PP - anthro.mgh
    d = p.K_PD
    return J, a, b, c, d


def _families(J: float, a: float, b: float, c: float, d: float) -> list[tuple[float, float, int]]:
    """The imaginary-axis crossings as arithmetic families ``(phi, omega, direction)``:
    a root pair crosses at ``s = +-i omega`` for the delays ``(phi + 2 pi k) / omega``,
    k = 0, 1, ..., into the right half-plane if ``direction`` is +1."""
    out = []
    B2 = d * d - b * b - 2.0 * c * J
    C2 = c * c - a * a
    disc = B2 * B2 - 4.0 * J * J * C2
    if disc < 0:
        return out
    sq = math.sqrt(disc)
    for W in {(-B2 + sq) / (2 * J * J), (-B2 - sq) / (2 * J * J)}:
        if W <= 0:
            continue
        w = math.sqrt(W)
        slope = 2.0 * J * J * W + B2  # F'(W)
        if slope == 0:
            continue
        rho = -complex(c - J * W, d * w) / complex(a, b * w)  # = e^{-i w dt}
        phi = (-math.atan2(rho.imag, rho.real)) % (2 * math.pi)
        out.append((phi, w, 1 if slope > 0 else -1))
    return out


def _n_below(phi: float, w: float, t: float, strict: bool = True) -> int:
    """Number of k >= 0 with ``(phi + 2 pi k) / w`` below ``t`` (or at most ``t``),
    evaluated with exactly that expression at the boundary."""

    def inside(k: int) -> bool:
        x = (phi + 2 * math.pi * k) / w
        return x < t if strict else x <= t

    est = (t * w - phi) / (2 * math.pi)
    if not est < 2.0**52:  # beyond, neighbouring delays are one floating-point number
        return int(min(est, 2.0**62)) if est == est else 0
    k = max(0, math.floor(est) + 1)
    # the estimate is off by at most a step or two from rounding
    for _ in range(4):
        if k > 0 and not inside(k - 1):
            k -= 1
    for _ in range(4):
        if inside(k):
            k += 1
    return k


#: Up to this many crossings below the delay they are listed one by one.
_LISTED_CROSSINGS = 64


def _listed(fams: list[tuple[float, float, int]], counts: list[int]):
    """The first ``counts`` crossings of each family as ``(delay, direction)``, sorted."""
    out = []
    for (phi, w, direction), n in zip(fams, counts, strict=True):
        for k in range(n):
            out.append(((phi + 2 * math.pi * k) / w, direction))
    return sorted(out)


def _crossings(J: float, a: float, b: float, c: float, d: float, tau_max: float):
    """Delays below ``tau_max`` at which a root pair crosses the imaginary axis, with the
    direction (+1 into the right half-plane), sorted by delay."""
    fams = _families(J, a, b, c, d)
    return _listed(fams, [_n_below(phi, w, tau_max) for phi, w, _ in fams])


def _unstable_since(fams: list[tuple[float, float, int]], tau: float) -> tuple[int, float]:
    """Right-half-plane root count at ``tau`` and the last delay below it at which the
    loop became unstable, without listing the crossings.

    A search can step to an absurd gain (10^11) whose crossings below the delay number
    millions; their list cost memory without bound.  Two families at most exist, the
    destabilising one at the higher frequency (the larger root ``W``), so between two
    of its crossings at most one stabilising crossing falls: the count of roots just
    before the k-th destabilising crossing, ``k - M(k)`` pairs (``M``: stabilising
    crossings at or before it, which sort first), never decreases in k, and the loop
    becomes unstable exactly at the crossings where it is 0: a prefix of them, found by
    bisection.
    """
    up = [(phi, w) for phi, w, dr in fams if dr > 0]
    down = [(phi, w) for phi, w, dr in fams if dr < 0]
    n_up = _n_below(*up[0], tau) if up else 0
    n_down = _n_below(*down[0], tau) if down else 0
    n_rhp = 2 * (n_up - n_down)
    if n_rhp <= 0 or not up:
        return n_rhp, 0.0
    phi, w = up[0]

    def pairs_before(k: int) -> int:
        t = (phi + 2 * math.pi * k) / w
        return k - (_n_below(*down[0], t, strict=False) if down else 0)

    lo, hi = 0, n_up - 1  # largest k in [0, n_up) with pairs_before(k) <= 0
    if pairs_before(lo) > 0:
        return n_rhp, 0.0
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if pairs_before(mid) <= 0:
            lo = mid
        else:
            hi = mid - 1
    return n_rhp, (phi + 2 * math.pi * lo) / w


def instability(p: NeckParams, anthro: Anthropometrics = Anthropometrics()) -> float:
    """How unstable the linear (theta_G = 0) closed loop is: 0 if asymptotically stable.

    The characteristic quasi-polynomial ``f(s) = J s^2 + d s + c + (a + b s) e^{-s dt}``
    (``a = K_P (1+K_G)``, ``b = K_D (1+K_G)``, ``c = K_PP - m g h``, ``d = K_PD``) is
    retarded, so its right-half-plane roots change only when a root pair crosses the
    imaginary axis.  Crossings happen at the positive roots ``W = omega^2`` of
    ``F(W) = J^2 W^2 + (d^2 - b^2 - 2 c J) W + c^2 - a^2`` and at the delays
    ``dt_k = (phi + 2 pi k) / omega``; a crossing is destabilising where ``F'(W) > 0``
    (Cooke and van den Driessche 1986).  Starting from the delay-free count, the crossings
    below ``dt`` are added up (listed when there are few, counted in closed form when a
    search has stepped to gains so large that they number more than
    ``_LISTED_CROSSINGS``).

    Returns a measure that grows continuously away from stability: ``1 + deficit`` for a
    static (``a + c <= 0``) or damping (``b + d <= 0``) deficit, else the delay's excess
    over the delay at which the loop last became unstable, relative to the delay, in
    (0, 1].  It grades the fit's penalty so a search can find its way back.
    """
    J, a, b, c, d = _loop_coefficients(p, anthro)
    if a + c <= 0:  # a root at or right of s = 0 for every delay
        return 1.0 + (-(a + c)) / anthro.mgh
    n_rhp = 0 if b + d > 0 else 2
    if n_rhp:
        return 1.0 + (-(b + d)) / max(abs(a + c), 1e-9)
    tau = p.delay_s
    fams = _families(J, a, b, c, d)
    counts = [_n_below(phi, w, tau) for phi, w, _ in fams]
    if sum(counts) > _LISTED_CROSSINGS:
        n_rhp, since = _unstable_since(fams, tau)
    else:
        since = 0.0
        for tk, direction in _listed(fams, counts):
            before = n_rhp
            n_rhp += 2 * direction
            if before <= 0 < n_rhp:
                since = tk
    if n_rhp <= 0:
        return 0.0
    return max((tau - since) / max(tau, 1e-6), 1e-9)


def is_stable(p: NeckParams, anthro: Anthropometrics = Anthropometrics()) -> bool:
    """Whether the linear (theta_G = 0) closed loop is asymptotically stable
    (see :func:`instability`)."""
    return instability(p, anthro) == 0.0
