"""The population estimators' coordinates: each quantity's scale (``log(x + s)`` of a gain
with its zero step ``s``, seconds for the delay), a variant's pooling coordinates (the
identifiable combinations K_P(1+K_G), K_D(1+K_G), then K_PP, K_PD, K_G where the variant
identifies it, theta_G where fitted, the delay), a trial as the estimators see it, and a
synthetic cohort's true condition values on the same scales."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..model.objective import TrialObjective
from ..model.parameters import COMBINATIONS
from ..model.variants import Variant
from .trials import with_combinations

__all__ = [
    "Coordinates",
    "PopulationTrial",
    "Scale",
    "coordinates",
    "quantity_scale",
    "true_condition_values",
]


@dataclass(frozen=True)
class Coordinates:
    """A variant's pooling coordinates: each reported quantity on its :class:`Scale`.

    Attributes
    ----------
    variant
        The variant.
    names
        One quantity per coordinate (:data:`headsway.model.parameters.COMBINATIONS` in place of
        K_P and K_D where K_G is free; a structurally degenerate variant fits the
        combinations with K_G = 0).
    scales
        The scale of each (:func:`quantity_scale`).
    low, high
        Limits of each coordinate: the value 0 and the variant's upper bound.
    """

    variant: Variant
    names: tuple[str, ...]
    scales: tuple[Scale, ...]
    low: np.ndarray
    high: np.ndarray

    def values(self, u: np.ndarray) -> dict[str, float]:
        """The quantities of coordinates ``u`` (0 at and below the lower limit)."""
        out = {}
        for n, p, sc, lo in zip(self.names, u, self.scales, self.low, strict=True):
            p = float(p)
            if p <= lo:
                out[n] = 0.0
            elif sc.shift is None:
                out[n] = p
            else:  # (an overflow is a coordinate far beyond any bound: infinity)
                out[n] = math.exp(p) - sc.shift if p < 709.0 else math.inf
        return out

    def to_edge(self, u: np.ndarray) -> dict[str, float]:
        """Edge parameters (all of :data:`headsway.model.parameters.PARAM_NAMES`) of coordinates."""
        v = self.variant
        e = {k: float(x) for k, x in v.fixed.items()}
        x = self.values(u)
        kg = x.get("K_G", e.get("K_G", 0.0))
        for n, val in x.items():
            if n in COMBINATIONS:
                e[COMBINATIONS[n][0]] = val / (1.0 + kg)
            else:
                e[n] = val
        if v.structurally_degenerate and "K_G" in v.free:
            e["K_G"] = 0.0
        return e

    def from_edge(self, edge: Mapping[str, float]) -> np.ndarray:
        """Coordinates of edge parameters, clipped to the limits."""
        kg = float(edge.get("K_G", 0.0))  # a degenerate variant's own K_G too
        out = np.empty(len(self.names))
        for i, n in enumerate(self.names):
            val = (
                float(edge[COMBINATIONS[n][0]]) * (1.0 + kg)
                if n in COMBINATIONS
                else float(edge[n])
            )
            out[i] = float(self.scales[i].fwd(val))
        return np.clip(out, self.low, self.high)


@dataclass(frozen=True)
class Scale:
    """The scale ``u`` a quantity ``x`` is pooled and averaged on: ``log(x + shift)``,
    or ``x`` itself where ``shift`` is None (the delay)."""

    shift: float | None

    def fwd(self, x):
        x = np.maximum(x, 0.0)
        return x if self.shift is None else np.log(x + self.shift)

    def inv(self, u):
        if self.shift is None:
            return np.maximum(u, 0.0)
        with np.errstate(over="ignore"):  # infinity: an interval nothing bounds
            return np.maximum(np.exp(u) - self.shift, 0.0)

    def dlog_du(self, u):
        """``d log x / d u``: the delta method's factor from ``u`` to ``log x``."""
        x = np.maximum(self.inv(u), 1e-300)
        if self.shift is None:
            return 1.0 / x
        with np.errstate(over="ignore", invalid="ignore"):
            return np.where(np.isfinite(x), np.exp(u) / x, 1.0)


def quantity_scale(variant: Variant, name: str) -> Scale:
    """A reported quantity's :class:`Scale`: the delay linear (its information hardly
    depends on its value, where a log's falls to nothing at a delay of 0), a gain or
    combination ``log(x + s)`` with ``s`` its zero step
    (:meth:`headsway.model.variants.Variant.zero_step`; a combination's
    :data:`headsway.model.intervals.BAND_SHIFT`), so that a gain at its bound of 0 has a finite
    place where the trial's likelihood still has a slope."""
    from ..model.intervals import log_shift

    return Scale(None) if name == "delay_s" else Scale(log_shift(name, variant))


def coordinates(variant: Variant) -> Coordinates:
    """The pooling coordinates of a variant (:class:`Coordinates`)."""
    names, scales, high = [], [], []
    free = variant.free
    for k in free:
        if variant.structurally_degenerate and k == "K_G":
            continue
        if k in ("K_P", "K_D") and ("K_G" in free or variant.structurally_degenerate):
            name = next(c for c, (a, _) in COMBINATIONS.items() if a == k)
            hi = math.inf
        else:
            name, hi = k, variant.bound(k)[1]
        sc = quantity_scale(variant, name)
        names.append(name)
        scales.append(sc)
        high.append(float(sc.fwd(hi)) if math.isfinite(hi) else math.inf)
    low = np.array([float(sc.fwd(0.0)) for sc in scales])
    return Coordinates(variant, tuple(names), tuple(scales), low, np.array(high))


@dataclass(frozen=True)
class PopulationTrial:
    """One trial as the population model sees it.

    Attributes
    ----------
    subject, vision, amplitude_deg
        Who and in which condition.
    objective
        Its weighted least-squares objective for the variant.
    start
        Its constrained per-trial fit (edge parameters): the first linearisation point.
    trial
        Its number within the subject and condition.
    """

    subject: str
    vision: str
    amplitude_deg: float
    objective: TrialObjective
    start: Mapping[str, float]
    trial: int = 1

    @property
    def condition(self) -> tuple[str, float]:
        return (self.vision, float(self.amplitude_deg))


def _quantities(variant: Variant) -> list[str]:
    """The reported quantities of a variant's population values, in table order: its
    reported parameters (:meth:`headsway.model.variants.Variant.reported_parameters`)."""
    return list(variant.reported_parameters()[0])


def true_condition_values(
    truths: Sequence[tuple[str, float, Mapping]], variant: Variant
) -> dict[tuple[str, float, str], float]:
    """A cohort's true condition values (what the estimates estimate): per condition and
    quantity the mean of its trials' true values on the quantity's scale
    (:func:`quantity_scale`).  ``truths``: ``(vision, amplitude_deg, edge parameters)``
    per trial, as a generator's truth table has them."""
    acc: dict[tuple[str, float, str], list[float]] = {}
    for vision, amp, edge in truths:
        x = with_combinations([{k: float(edge[k]) for k in _EDGE}])[0]
        for q, v in x.items():
            acc.setdefault((vision, float(amp), q), []).append(
                float(quantity_scale(variant, q).fwd(float(v)))
            )
    return {k: float(np.mean(v)) for k, v in acc.items()}


_EDGE = ("K_P", "K_D", "K_PP", "K_PD", "K_G", "delay_s")
