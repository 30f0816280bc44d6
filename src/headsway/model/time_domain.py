"""The time-domain simulator: the delayed closed loop integrated by the compiled RK4
kernel on a fine grid (numba, cached), and the share of diverging runs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .parameters import Anthropometrics, NeckParams
from .simulation import TrialInputs

__all__ = [
    "DIVERGENCE_LIMIT_RAD",
    "TDInputs",
    "divergence_share",
    "prepare_td",
    "run_td",
    "simulate_td",
    "time_domain_kernel",
]


#: A head angle beyond this (rad) means the simulation diverged.
DIVERGENCE_LIMIT_RAD = 10.0


def _fine_grid(x: np.ndarray, m: int) -> np.ndarray:
    """Values at ``k / m`` sample steps by 4-point cubic convolution (Keys, a = -1/2).

    Exact for quadratics, also at the ends (quadratically extrapolated ghost points).
    """
    n = x.size
    if n < 3:
        raise ValueError(f"need at least 3 samples to simulate, got {n}")
    g0 = 3 * x[0] - 3 * x[1] + x[2]
    g1 = 3 * x[-1] - 3 * x[-2] + x[-3]
    g2 = 3 * g1 - 3 * x[-1] + x[-2]
    xp = np.concatenate([[g0], x, [g1, g2]])
    out = np.empty((n - 1) * m + 1)
    out[::m] = x
    for j in range(1, m):
        f = j / m
        w0 = (-f + 2 * f * f - f**3) / 2
        w1 = (2 - 5 * f * f + 3 * f**3) / 2
        w2 = (f + 4 * f * f - 3 * f**3) / 2
        w3 = (-f * f + f**3) / 2
        out[j::m] = w0 * xp[0 : n - 1] + w1 * xp[1:n] + w2 * xp[2 : n + 1] + w3 * xp[3 : n + 2]
    return out


@dataclass(frozen=True)
class TDInputs:
    """A trial's inputs prepared for the time-domain kernel (see :func:`prepare_td`)."""

    b: np.ndarray
    aT: np.ndarray
    e: np.ndarray
    tau: np.ndarray
    head_space: bool
    n: int
    h: float
    substeps: int
    anthro: Anthropometrics


def prepare_td(
    inputs: TrialInputs,
    theta_fs_rad_s: float,
    controlled: str = "head_space",
    anthro: Anthropometrics = Anthropometrics(),
    substeps: int = 1,
    n_samples: int | None = None,
    torque_nm: np.ndarray | None = None,
) -> TDInputs:
    """Inputs on the kernel's half-step grid: ``b = (m h / J)(l_L a_LS + l_T a_TS)``,
    ``a_TS``, ``e_FS`` (zeros for ``head_trunk``) and an external torque on the head
    (``torque_nm`` at the samples; zeros: the model has none, the twin adds one);
    independent of the parameters, so a fit prepares them once."""
    n = inputs.n if n_samples is None else min(int(n_samples), inputs.n)
    if substeps < 1:
        raise ValueError(f"substeps must be >= 1, got {substeps}")
    a = anthro
    m2 = 2 * substeps
    body = a.leg_length_m * inputs.legs_rad[:n] + a.trunk_length_m * inputs.trunk_rad[:n]
    b = _fine_grid(body * (a.mh / a.inertia_kg_m2), m2)
    aT = _fine_grid(inputs.trunk_rad[:n], m2)
    if controlled == "head_space":
        e = _fine_grid(inputs.tilt_error_rad(theta_fs_rad_s)[:n], m2)
    else:
        e = np.zeros_like(b)
    tau = np.zeros_like(b) if torque_nm is None else _fine_grid(np.asarray(torque_nm)[:n], m2)
    return TDInputs(
        b,
        aT,
        e,
        tau,
        controlled == "head_space",
        n,
        1.0 / (inputs.fs_hz * substeps),
        substeps,
        anthro,
    )


_KERNEL = None


class _NoSciPy:
    """Import hook refusing SciPy while numba loads its typing registries.

    On its first dispatch numba imports ``numba.np.arraymath``, which imports
    ``scipy.linalg`` only to learn whether ``np.dot`` can be supported (a large share
    of a fit job's start-up); the kernel uses no linear algebra.  Installed only for
    that first call and only if SciPy is not yet imported.  It rests on that numba
    internal: ``tests/test_simulation.py::test_the_scipy_hook_still_matters_and_still_works``
    fails when a numba release changes it.
    """

    def find_spec(self, name, path=None, target=None):
        if name == "scipy" or name.startswith("scipy."):
            raise ImportError("scipy is not needed by the headsway kernel")
        return None


def time_domain_kernel():
    """The compiled RK4 kernel, loaded (from numba's on-disk cache) on first use."""
    global _KERNEL
    if _KERNEL is None:
        import sys

        hook = _NoSciPy() if "scipy" not in sys.modules else None
        if hook is not None:
            sys.meta_path.insert(0, hook)
        try:
            from ..numerics._kernels import rk4_neck

            z = np.zeros(4)
            rk4_neck(z, z, z, z, True, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.01, 1, 1.0,
                     np.zeros(2))  # fmt: skip
        finally:
            if hook is not None:
                sys.meta_path.remove(hook)
        _KERNEL = rk4_neck
    return _KERNEL


def run_td(td: TDInputs, p: NeckParams) -> tuple[np.ndarray, int]:
    """Integrate prepared inputs: the head angle (rad) and the step of divergence (0: none)."""
    rk4_neck = time_domain_kernel()
    out = np.zeros(td.n)
    a = td.anthro
    status = rk4_neck(
        td.b,
        td.aT,
        td.e,
        td.tau,
        td.head_space,
        a.inertia_kg_m2,
        a.mgh,
        p.K_P,
        p.K_D,
        p.K_PP,
        p.K_PD,
        p.K_G,
        p.delay_s,
        p.theta_G_rad,
        td.h,
        td.substeps,
        DIVERGENCE_LIMIT_RAD,
        out,
    )
    return out, int(status)


def simulate_td(
    inputs: TrialInputs,
    p: NeckParams,
    theta_fs_rad_s: float,
    controlled: str = "head_space",
    anthro: Anthropometrics = Anthropometrics(),
    substeps: int = 1,
    n_samples: int | None = None,
    return_status: bool = False,
    torque_nm: np.ndarray | None = None,
) -> tuple[np.ndarray, bool]:
    """Head-in-space response (rad) by time-domain integration, for any ``theta_G``.

    Parameters
    ----------
    inputs
        The trial's model inputs.
    p
        Parameters (``theta_G_rad`` may be positive).
    theta_fs_rad_s
        Tilt dead zone of the variant.
    controlled
        ``"head_space"`` or ``"head_trunk"``.
    substeps
        RK4 steps per sample (default 1: within 4e-5 of the frequency-domain path's
        FRF across Table 2 +- 2 std, ``tests/test_simulation.py``).
    n_samples
        Simulate only the first ``n_samples`` samples (default: all).
    return_status
        Return the RK4 step at which the head diverged (0: never) instead of a flag.
    torque_nm
        An external torque on the head at the samples (N m), unmodelled head motion of
        the digital twin; none by default, as in the model.

    Returns
    -------
    a_hs : numpy.ndarray
        Head-in-space angle at the samples (rad); zeros after a divergence.
    diverged : bool
        True when the head angle left ``DIVERGENCE_LIMIT_RAD``.
    """
    td = prepare_td(inputs, theta_fs_rad_s, controlled, anthro, substeps, n_samples, torque_nm)
    out, status = run_td(td, p)
    if return_status:
        return out, status
    return out, status != 0


def divergence_share(step: int, n: int) -> float:
    """Share of ``n`` samples simulated before divergence at RK4 ``step`` (0: none)."""
    return 1.0 if step == 0 else step / n
