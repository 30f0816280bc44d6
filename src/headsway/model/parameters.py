"""The DEC neck model: anthropometrics, parameters and model variants as plain data.

Equations (MODEL_NOTES section 3, explicit signs)::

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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

__all__ = [
    "BUILTIN_VARIANTS",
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
    "Variant",
    "builtin_variant",
    "variant_order",
]

#: Parameter names at the edges, in table order.
PARAM_NAMES: tuple[str, ...] = ("K_P", "K_D", "K_PP", "K_PD", "K_G", "delay_s", "theta_G_deg")

#: The six parameters every variant of the paper fits (theta_G only in variant iii).
FITTED_PARAMS: tuple[str, ...] = PARAM_NAMES[:6]

#: The experiment's conditions (vision, nominal peak-to-peak amplitude in deg), in the
#: paper's Table 2 column order.
CONDITIONS: tuple[tuple[str, float], ...] = (("EC", 0.5), ("EC", 1.0), ("EO", 0.5), ("EO", 1.0))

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
#: ``D (1 + K_G)`` (MODEL_NOTES, Identifiability).  Name -> (gain, K_G).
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
_DEFAULT_BOUNDS: dict[str, tuple[float, float]] = {
    k: (lo, hi) for k, (lo, hi, _) in BOUND_REASONS.items()
}

#: Start values: the grand mean of the paper's Table 2 (variant ii), theta_G = 0.
_DEFAULT_START: dict[str, float] = {
    "K_P": 8.07,
    "K_D": 1.43,
    "K_PP": 10.76,
    "K_PD": 3.0,
    "K_G": 0.94,
    "delay_s": 0.059,
    "theta_G_deg": 0.0,
}

#: Initial simplex steps for parameters whose start value is 0 (edge units).
_DEFAULT_ZERO_STEP: dict[str, float] = {
    "K_P": 1.0,
    "K_D": 0.2,
    "K_PP": 1.0,
    "K_PD": 0.3,
    "K_G": 0.1,
    "delay_s": 0.01,
    "theta_G_deg": 0.05,
}


@dataclass(frozen=True)
class Variant:
    """A model variant: which thresholds are used, what is controlled, what is fitted.

    Attributes
    ----------
    name
        Identifier (used in file names).
    theta_fs_deg_s
        Support-tilt velocity dead zone ``theta_FS`` (deg/s), fixed for the variant.
    controlled
        ``"head_space"`` (x = a_hatHS) or ``"head_trunk"`` (x = a_HT).
    free
        Names (from :data:`PARAM_NAMES`) fitted per trial.
    fixed
        Values of the parameters that are not free (edge units).
    bounds
        ``(low, high)`` per parameter (edge units); defaults: gains >= 0, delay 0-0.3 s.
    start
        Start values per free parameter (edge units).
    nests
        Name of a variant this one nests (e.g. iii nests ii): its fit is warm-started
        from that variant's optimum, so it can never end with a larger error.
    description
        Free text for reports.
    """

    name: str
    theta_fs_deg_s: float
    controlled: str = "head_space"
    free: tuple[str, ...] = FITTED_PARAMS
    fixed: Mapping[str, float] = field(default_factory=lambda: {"theta_G_deg": 0.0})
    bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    start: Mapping[str, float] = field(default_factory=dict)
    nests: str | None = None
    description: str = ""

    def __post_init__(self) -> None:
        if self.controlled not in CONTROLLED_VARIABLES:
            raise ValueError(
                f"variant {self.name!r}: controlled must be one of {CONTROLLED_VARIABLES}, "
                f"got {self.controlled!r}"
            )
        if not (math.isfinite(self.theta_fs_deg_s) and self.theta_fs_deg_s >= 0):
            raise ValueError(
                f"variant {self.name!r}: theta_fs_deg_s must be >= 0, got {self.theta_fs_deg_s}"
            )
        unknown = [
            k for k in (*self.free, *self.fixed, *self.bounds, *self.start) if k not in PARAM_NAMES
        ]
        if unknown:
            raise ValueError(
                f"variant {self.name!r}: unknown parameter(s) {unknown}; known: {PARAM_NAMES}"
            )
        if len(set(self.free)) != len(self.free):
            raise ValueError(f"variant {self.name!r}: a parameter is listed twice in free")
        both = sorted(set(self.free) & set(self.fixed))
        if both:
            raise ValueError(f"variant {self.name!r}: parameter(s) {both} are both free and fixed")
        missing = [k for k in PARAM_NAMES if k not in self.free and k not in self.fixed]
        if missing:
            raise ValueError(
                f"variant {self.name!r}: parameter(s) {missing} are neither free nor fixed"
            )
        for k in self.free:
            lo, hi = self.bound(k)
            if not lo < hi:
                raise ValueError(f"variant {self.name!r}: bounds of {k} must have low < high")
            s = self.start_value(k)
            if not lo <= s <= hi:
                raise ValueError(
                    f"variant {self.name!r}: start value {k} = {s} lies outside its bounds "
                    f"[{lo}, {hi}]"
                )
        for k, v in self.fixed.items():
            lo, hi = self.bound(k)
            if not lo <= v <= hi:
                raise ValueError(
                    f"variant {self.name!r}: fixed value {k} = {v} lies outside [{lo}, {hi}]"
                )

    def bound(self, name: str) -> tuple[float, float]:
        lo, hi = self.bounds.get(name, _DEFAULT_BOUNDS[name])
        return float(lo), float(hi)

    def reported_range(self, name: str) -> tuple[float, float]:
        """Where a reported quantity can lie: a free parameter's bounds, ``[0, inf)`` for
        an identifiable combination (``K_P(1+K_G)``, ...; products of gains >= 0)."""
        return self.bound(name) if name in self.free else (0.0, math.inf)

    def start_value(self, name: str) -> float:
        return float(self.start.get(name, _DEFAULT_START[name]))

    def zero_step(self, name: str) -> float:
        return _DEFAULT_ZERO_STEP[name]

    @property
    def theta_fs_rad_s(self) -> float:
        return math.radians(self.theta_fs_deg_s)

    @property
    def uses_time_domain(self) -> bool:
        """True when theta_G can be non-zero, which needs the time-domain simulator."""
        return "theta_G_deg" in self.free or self.fixed.get("theta_G_deg", 0.0) > 0

    @property
    def structurally_degenerate(self) -> bool:
        """Whether K_P, K_D and K_G are individually not identifiable.

        Without the tilt term (``theta_fs_deg_s = 0``, head in space) the model depends on
        them only through ``K_P (1 + K_G)`` and ``K_D (1 + K_G)`` (:data:`COMBINATIONS`).
        """
        return self.theta_fs_deg_s == 0.0 and self.controlled == "head_space"

    def reported_parameters(self) -> tuple[list[str], list[str]]:
        """The parameters a summary of this variant reports, and those it must not.

        Returns ``(reported, not_identifiable)``: the free parameters and the
        identifiable combinations :data:`COMBINATIONS` (``K_P (1 + K_G)``,
        ``K_D (1 + K_G)``: what the closed loop's denominator sees, and what the data
        determine best) where their parameters are free; a structurally degenerate
        variant's K_P, K_D and K_G replaced by them.
        """
        free = list(self.free)
        combos = [c for c, (a, g) in COMBINATIONS.items() if a in free and g in free]
        if not self.structurally_degenerate:
            return free + combos, []
        bad = [k for k in free if k in ("K_P", "K_D", "K_G")]
        return [k for k in free if k not in bad] + combos, bad

    def full(self, free_values: Mapping[str, float]) -> dict[str, float]:
        """All edge parameter values: the fixed ones plus ``free_values``."""
        out = {k: float(v) for k, v in self.fixed.items()}
        out.update({k: float(free_values[k]) for k in self.free})
        return {k: out[k] for k in PARAM_NAMES}

    @classmethod
    def from_mapping(cls, name: str, spec: Mapping) -> Variant:
        """Build from a config mapping (keys as the attributes; lists become tuples).

        Raises
        ------
        ValueError
            Naming the variant and key, and what that key takes, for an unknown key or
            a value of the wrong kind (a number where a list is expected, ...).
        """
        allowed = {
            "theta_fs_deg_s",
            "controlled",
            "free",
            "fixed",
            "bounds",
            "start",
            "nests",
            "description",
        }
        if not isinstance(spec, Mapping):
            raise ValueError(
                f"variant {name!r}: expected a mapping of its keys {sorted(allowed)}, got {spec!r}"
            )
        unknown = sorted(set(spec) - allowed)
        if unknown:
            raise ValueError(
                f"variant {name!r}: unknown key(s) {unknown}; allowed: {sorted(allowed)}"
            )
        if "theta_fs_deg_s" not in spec:
            raise ValueError(f"variant {name!r}: key theta_fs_deg_s is required")

        def wrong(key: str, takes: str) -> ValueError:
            return ValueError(f"variant {name!r}: {key} takes {takes}, got {spec[key]!r}")

        def number(x) -> bool:
            return isinstance(x, int | float) and not isinstance(x, bool)

        kw = dict(spec)
        if not number(kw["theta_fs_deg_s"]):
            raise wrong("theta_fs_deg_s", "a number of deg/s")
        for key in ("controlled", "description"):
            if key in kw and not isinstance(kw[key], str):
                raise wrong(key, "a text")
        if kw.get("nests") is not None and not isinstance(kw["nests"], str):
            raise wrong("nests", "the name of another variant")
        if "free" in kw:
            if isinstance(kw["free"], str | bytes) or not isinstance(kw["free"], Sequence):
                raise wrong("free", "a list of parameter names")
            kw["free"] = tuple(kw["free"])
        for key, takes in (("fixed", "parameter: value"), ("start", "parameter: value")):
            if key in kw:
                v = kw[key]
                if not isinstance(v, Mapping) or not all(number(x) for x in v.values()):
                    raise wrong(key, f"a mapping {takes} (numbers)")
                kw[key] = dict(v)
        if "bounds" in kw:
            v = kw["bounds"]
            if not isinstance(v, Mapping) or not all(
                isinstance(b, Sequence) and len(b) == 2 and all(number(x) for x in b)
                for b in v.values()
            ):
                raise wrong("bounds", "a mapping parameter: [low, high] (numbers)")
            kw["bounds"] = {k: tuple(b) for k, b in v.items()}
        return cls(name=name, **kw)


BUILTIN_VARIANTS: dict[str, Variant] = {
    "i": Variant("i", 0.0, description="linear: no dead zones"),
    "ii": Variant("ii", 0.065, description="tilt dead zone theta_FS = 0.065 deg/s (paper's model)"),
    "iii": Variant(
        "iii",
        0.065,
        free=PARAM_NAMES,
        fixed={},
        nests="ii",
        description="variant ii plus a fitted gravity dead zone theta_G",
    ),
    "ii_ht": Variant(
        "ii_ht",
        0.065,
        controlled="head_trunk",
        description="variant ii controlling the head-to-trunk angle",
    ),
}


def builtin_variant(name: str) -> Variant:
    """One of the built-in variants ``i``, ``ii``, ``iii``, ``ii_ht``."""
    try:
        return BUILTIN_VARIANTS[name]
    except KeyError:
        raise ValueError(
            f"unknown variant {name!r}; built-in variants are {sorted(BUILTIN_VARIANTS)}"
        ) from None


def variant_order(variants: Mapping[str, Variant]) -> list[str]:
    """Variant names ordered so that each nested variant comes before its nester.

    Raises
    ------
    ValueError
        For a variant that nests an unknown variant, a cycle, or a nesting whose inner
        optima are not points of the outer variant.
    """
    order: list[str] = []
    seen: set[str] = set()

    def visit(name: str, stack: tuple[str, ...]) -> None:
        if name in seen:
            return
        if name in stack:
            raise ValueError(f"variants nest each other in a cycle: {' -> '.join((*stack, name))}")
        v = variants[name]
        if v.nests is not None:
            if v.nests not in variants:
                raise ValueError(f"variant {name!r} nests unknown variant {v.nests!r}")
            _check_nesting(v, variants[v.nests])
            visit(v.nests, (*stack, name))
        seen.add(name)
        order.append(name)

    for n in variants:
        visit(n, ())
    return order


def _check_nesting(outer: Variant, inner: Variant) -> None:
    """The inner variant's optima must be points of the outer variant."""
    where = f"variant {outer.name!r} nests {inner.name!r}, but"
    if outer.theta_fs_deg_s != inner.theta_fs_deg_s or outer.controlled != inner.controlled:
        raise ValueError(f"{where} their theta_fs_deg_s or controlled variable differ")
    missing = [k for k in inner.free if k not in outer.free]
    if missing:
        raise ValueError(f"{where} {missing} are free in {inner.name!r} only")
    for k, val in outer.fixed.items():
        if inner.fixed.get(k) != val:
            raise ValueError(f"{where} {k} is fixed to {val} in {outer.name!r} only")
