"""Model variants as data (``Variant``: which parameters are fitted, their bounds,
starts and zero steps, which variant a variant nests), the built-in i, ii, iii and
ii_ht, and the order in which nesting variants are fitted."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from itertools import pairwise

from .parameters import (
    BOUND_REASONS,
    COMBINATIONS,
    CONTROLLED_VARIABLES,
    FITTED_PARAMS,
    PARAM_NAMES,
)

__all__ = [
    "BUILTIN_VARIANTS",
    "Variant",
    "Variants",
    "builtin_variant",
    "nesting_chain",
    "variant_order",
]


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


class Variants(dict):
    """Variants by name (``name -> Variant``), every nested variant among them: the
    ``variants`` config section as a stage takes it.  :meth:`from_mapping` builds it
    from the section's plain form (each variant without its name)."""

    @classmethod
    def from_mapping(cls, spec: Mapping) -> Variants:
        """From ``{name: variant settings}``; the nesting checked (:func:`variant_order`).

        Raises
        ------
        ValueError
            Naming the variant whose settings are wrong, or the nesting.
        """
        out = cls()
        for name, v in spec.items():
            try:
                out[str(name)] = Variant.from_mapping(str(name), v or {})
            except (TypeError, ValueError) as exc:
                raise ValueError(f"variant {name}: {exc}") from exc
        variant_order(out)
        return out


def nesting_chain(variants: Mapping[str, Variant], name: str) -> list[str]:
    """``name`` and the variants it nests, outermost first (``["iii", "ii"]``): every
    variant whose fit the fit of ``name`` starts from.

    Raises
    ------
    ValueError
        For a variant that nests an unknown variant, or a cycle.
    """
    chain = [name]
    while variants[chain[-1]].nests is not None:
        inner = variants[chain[-1]].nests
        if inner not in variants:
            raise ValueError(f"variant {chain[-1]!r} nests unknown variant {inner!r}")
        if inner in chain:
            raise ValueError(f"variants nest each other in a cycle: {' -> '.join((*chain, inner))}")
        chain.append(inner)
    return chain


def variant_order(variants: Mapping[str, Variant]) -> list[str]:
    """Variant names ordered so that each nested variant comes before its nester.

    Raises
    ------
    ValueError
        For a variant that nests an unknown variant, a cycle, or a nesting whose inner
        optima are not points of the outer variant.
    """
    order: list[str] = []
    for n in variants:
        chain = nesting_chain(variants, n)
        for outer, inner in pairwise(chain):
            _check_nesting(variants[outer], variants[inner])
        order += [m for m in reversed(chain) if m not in order]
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
