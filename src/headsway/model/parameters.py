"""The DEC neck model: anthropometrics, parameters and model variants as plain data.

Equations (docs/conventions.md section 3, explicit signs)::

    a_hatFS = integral dz(d a_FS / dt, theta_FS) dt             (6)
    e_FS    = a_FS - a_hatFS
    x       = a_HS + e_FS    (head_space)   or   a_HS - a_TS  (head_trunk)   (4)
    G_hat   = K_G dz(a_HS, theta_G)                               (3)
    u       = K_P (x + G_hat) + K_D d/dt (x + G_hat)              (1)
    tau_act = -u(t - delay)
    tau_pass= -K_PP a_HT - K_PD d/dt a_HT                         (2)
    J_H dd a_HS = tau_act + tau_pass + m_H g h_H a_HS - m_H h_H (l_L dd a_LS + l_T dd a_TS)   (7)

Values at the edges (config, tables) use the names of :data:`PARAM_NAMES`: gains in SI,
``delay_s`` in seconds and ``theta_G_deg`` in degrees; :class:`NeckParams` holds SI.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from ..experiment.design import PAPER_DESIGN

__all__ = [
    "COMBINATIONS",
    "CONDITIONS",
    "FITTED_PARAMS",
    "PAPER_TABLE2",
    "PARAM_NAMES",
    "PARAM_UNITS",
    "REFERENCE_VARIANT",
    "UNITS",
    "Anthropometrics",
    "NeckParams",
]

#: Parameter names at the edges, in table order.
PARAM_NAMES: tuple[str, ...] = ("K_P", "K_D", "K_PP", "K_PD", "K_G", "delay_s", "theta_G_deg")

#: The six parameters every variant of the paper fits (theta_G only in variant iii).
FITTED_PARAMS: tuple[str, ...] = PARAM_NAMES[:6]

#: The paper's conditions (vision, nominal peak-to-peak amplitude in deg), in its Table 2
#: column order: those of :data:`headsway.experiment.design.PAPER_DESIGN`.
CONDITIONS: tuple[tuple[str, float], ...] = PAPER_DESIGN.conditions


#: The paper's final model, the variant the others are compared with.
REFERENCE_VARIANT = "ii"

#: Units of the edge parameters, for tables and reports.
PARAM_UNITS: dict[str, str] = {
    "K_P": "N m/rad",
    "K_D": "N m s/rad",
    "K_PP": "N m/rad",
    "K_PD": "N m s/rad",
    "K_G": "-",
    "delay_s": "s",
    "theta_G_deg": "deg",
}

#: Identifiable combinations that replace K_P, K_D and K_G in a variant without the tilt
#: term (theta_FS = 0, head in space): there the gravity term only scales the PD gains,
#: ``D (1 + K_G)`` (docs/conventions.md section 3, "Identifiability").  Name -> (gain, K_G).
COMBINATIONS: dict[str, tuple[str, str]] = {
    "K_P(1+K_G)": ("K_P", "K_G"),
    "K_D(1+K_G)": ("K_D", "K_G"),
}

#: Units of every reported quantity: the edge parameters and :data:`COMBINATIONS`.
UNITS: dict[str, str] = {**PARAM_UNITS, "K_P(1+K_G)": "N m/rad", "K_D(1+K_G)": "N m s/rad"}

#: The paper's Table 2 (variant ii, n = 19): condition -> parameter -> (mean, std).
PAPER_TABLE2: dict[tuple[str, float], dict[str, tuple[float, float]]] = {
    ("EC", 0.5): {
        "K_P": (11.129, 10.34),
        "K_D": (1.5208, 1.465),
        "K_PP": (12.379, 9.8733),
        "K_PD": (3.3978, 3.1578),
        "K_G": (1.049, 0.49004),
        "delay_s": (0.060489, 0.040352),
    },
    ("EC", 1.0): {
        "K_P": (7.1597, 1.1701),
        "K_D": (1.1701, 0.91631),
        "K_PP": (6.9293, 4.6557),
        "K_PD": (3.7765, 3.0908),
        "K_G": (0.8516, 0.56258),
        "delay_s": (0.085444, 0.061062),
    },
    ("EO", 0.5): {
        "K_P": (8.4829, 5.2197),
        "K_D": (1.5034, 0.85115),
        "K_PP": (13.583, 11.079),
        "K_PD": (2.3834, 1.1103),
        "K_G": (0.90084, 0.45227),
        "delay_s": (0.036357, 0.028749),
    },
    ("EO", 1.0): {
        "K_P": (5.5033, 1.7324),
        "K_D": (1.5213, 0.8278),
        "K_PP": (10.139, 5.3557),
        "K_PD": (2.4437, 0.85655),
        "K_G": (0.96701, 0.36248),
        "delay_s": (0.053899, 0.017607),
    },
}

CONTROLLED_VARIABLES = ("head_space", "head_trunk")


@dataclass(frozen=True)
class Anthropometrics:
    """Head and body-segment constants (paper Table 1), SI units.

    ``inertia_kg_m2`` is the head's moment of inertia about the neck pivot ``J_H``.
    """

    inertia_kg_m2: float = 0.4797
    leg_length_m: float = 0.8543
    trunk_length_m: float = 0.5011
    com_height_m: float = 0.2053
    mass_kg: float = 4.5
    gravity_m_s2: float = 9.81

    def __post_init__(self) -> None:
        for name in ("inertia_kg_m2", "leg_length_m", "trunk_length_m", "com_height_m", "mass_kg"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"anthropometric {name} must be positive, got {v}")

    @property
    def mgh(self) -> float:
        """Gravitational stiffness ``m_H g h_H`` (N m/rad)."""
        return self.mass_kg * self.gravity_m_s2 * self.com_height_m

    @property
    def mh(self) -> float:
        """``m_H h_H`` (kg m), the coupling of pivot acceleration into head torque."""
        return self.mass_kg * self.com_height_m


@dataclass(frozen=True)
class NeckParams:
    """Neck-controller parameters in SI units.

    Attributes
    ----------
    K_P, K_D
        Active PD gains (N m/rad, N m s/rad), eq. (1).
    K_PP, K_PD
        Passive stiffness and damping (N m/rad, N m s/rad), eq. (2).
    K_G
        Gravity-compensation gain (-), eq. (3).
    delay_s
        Lumped delay of the active path (s).
    theta_G_rad
        Gravity dead-zone threshold (rad), eq. (5).
    """

    K_P: float
    K_D: float
    K_PP: float
    K_PD: float
    K_G: float
    delay_s: float
    theta_G_rad: float = 0.0

    @classmethod
    def from_edge(cls, values: Mapping[str, float]) -> NeckParams:
        """Build from edge values (``theta_G_deg`` in degrees); missing keys are errors."""
        missing = [k for k in PARAM_NAMES if k not in values]
        if missing:
            raise KeyError(f"parameter values lack {missing}; expected all of {PARAM_NAMES}")
        return cls(
            K_P=float(values["K_P"]),
            K_D=float(values["K_D"]),
            K_PP=float(values["K_PP"]),
            K_PD=float(values["K_PD"]),
            K_G=float(values["K_G"]),
            delay_s=float(values["delay_s"]),
            theta_G_rad=math.radians(float(values["theta_G_deg"])),
        )

    def to_edge(self) -> dict[str, float]:
        """Edge values keyed by :data:`PARAM_NAMES` (``theta_G_deg`` in degrees)."""
        return {
            "K_P": self.K_P,
            "K_D": self.K_D,
            "K_PP": self.K_PP,
            "K_PD": self.K_PD,
            "K_G": self.K_G,
            "delay_s": self.delay_s,
            "theta_G_deg": math.degrees(self.theta_G_rad),
        }


#: Every parameter's bounds (edge units) and why (a variant's ``bounds`` may narrow
#: them).  A fit on a bound is a constrained estimate, kept in the statistics; one on
#: an upper bound is listed in the report.
BOUND_REASONS: dict[str, tuple[float, float, str]] = {
    "K_P": (0.0, math.inf, "a stiffness cannot be negative (physics); no upper bound: "
            "the loop's stability and the data bound it"),
    "K_D": (0.0, math.inf, "a damping cannot be negative (physics); no upper bound: the "
            "data bound it"),
    "K_PP": (0.0, math.inf, "a passive stiffness cannot be negative (physics); no upper "
             "bound: the data bound it"),
    "K_PD": (0.0, math.inf, "a passive damping cannot be negative (physics); no upper "
             "bound: the data bound it"),
    "K_G": (0.0, 10.0, "a gravity gain cannot be negative (physics); at most 10 (ten "
            "times the head's gravity torque, against about 1 measured): beyond it the "
            "data determine only K_P (1 + K_G) and K_D (1 + K_G), and K_G ran off to 1e8 "
            "(identifiability)"),
    "delay_s": (0.0, 0.3, "a delay cannot be negative (physics); at most 0.3 s, the "
                "longest neck-reflex and voluntary latencies (physiology; the paper's "
                "search bound)"),
    "theta_G_deg": (0.0, 5.0, "a dead zone cannot be negative (physics); at most 5 deg, "
                    "larger than any head sway in the trials, where it would switch the "
                    "gravity estimate off (identifiability)"),
}  # fmt: skip
