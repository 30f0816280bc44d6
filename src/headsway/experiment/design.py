"""A cohort's study design: its vision levels and stimulus amplitudes, from its sample sheet.

The paper's design is eyes closed and open (``EC``, ``EO``) at 0.5 and 1 deg peak to peak
(:data:`PAPER_DESIGN`); a cohort recorded with eyes closed only, or at one amplitude, has
a design with fewer levels, and the tests that need a level it lacks do not apply to it
(:meth:`Design.does_not_apply` says why, in words a table or the report can show).
Conditions are in the paper's Table 2 order: vision (EC before EO), then amplitude,
ascending.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

__all__ = ["PAPER_DESIGN", "VISIONS", "Design"]

#: The vision levels, in table order.
VISIONS: tuple[str, ...] = ("EC", "EO")


@dataclass(frozen=True)
class Design:
    """The levels of a cohort's two within-subject factors.

    Attributes
    ----------
    visions
        Vision levels, a subset of :data:`VISIONS` in its order.
    amplitudes_deg
        Stimulus amplitudes (deg, peak to peak), ascending.
    """

    visions: tuple[str, ...]
    amplitudes_deg: tuple[float, ...]

    def __post_init__(self) -> None:
        bad = [v for v in self.visions if v not in VISIONS]
        if bad or not self.visions:
            raise ValueError(f"a design's visions must be some of {list(VISIONS)}, got {bad}")
        if tuple(v for v in VISIONS if v in self.visions) != tuple(self.visions):
            raise ValueError(f"a design's visions must be in the order {list(VISIONS)}")
        amps = tuple(float(a) for a in self.amplitudes_deg)
        if not amps or any(not a > 0 for a in amps) or tuple(sorted(set(amps))) != amps:
            raise ValueError(f"a design's amplitudes must be positive and ascending, got {amps}")
        object.__setattr__(self, "amplitudes_deg", amps)

    @classmethod
    def of_conditions(cls, conditions: Iterable[tuple[str, float]]) -> Design:
        """The design whose levels are those of ``conditions`` (vision, amplitude)."""
        conds = [(str(v), float(a)) for v, a in conditions]
        if not conds:
            raise ValueError("a design needs at least one condition")
        return cls(tuple(v for v in VISIONS if any(c[0] == v for c in conds)),
                   tuple(sorted({a for _, a in conds})))  # fmt: skip

    @classmethod
    def from_mapping(cls, spec: Mapping) -> Design:
        """From the plain form of :meth:`plain`."""
        return cls(tuple(spec["visions"]), tuple(float(a) for a in spec["amplitudes_deg"]))

    def plain(self) -> dict:
        return {"visions": list(self.visions), "amplitudes_deg": list(self.amplitudes_deg)}

    @property
    def conditions(self) -> tuple[tuple[str, float], ...]:
        """Every (vision, amplitude) of the design, in Table 2 order."""
        return tuple((v, a) for v in self.visions for a in self.amplitudes_deg)

    def describe(self) -> str:
        """``EC and EO at 0.5 and 1 deg``."""
        amps = " and ".join(f"{a:g}" for a in self.amplitudes_deg)
        return f"{' and '.join(self.visions)} at {amps} deg"

    def does_not_apply(self, test: str) -> str:
        """Why a test does not apply to this design ("" where it does): ``vision``,
        ``vision:amplitude``, ``amplitude`` and ``amplitude within V``."""
        one_vision = len(self.visions) < 2
        one_amp = len(self.amplitudes_deg) < 2
        vis = f"one vision level ({self.visions[0]})"
        amp = f"one amplitude ({self.amplitudes_deg[0]:g} deg)"
        needs = {
            "vision": [vis] if one_vision else [],
            "vision:amplitude": [vis] * one_vision + [amp] * one_amp,
            "amplitude": [amp] if one_amp else [],
        }
        if test.startswith("amplitude within "):
            v = test.rsplit(" ", 1)[1]
            why = [amp] if one_amp else []
            if v not in self.visions:
                why = [f"no {v} trials"]
            needs[test] = why
        why = needs.get(test)
        if why is None:
            raise ValueError(f"unknown test {test!r}")
        return f"does not apply: the design has {' and '.join(why)}" if why else ""


#: The paper's design.
PAPER_DESIGN = Design(VISIONS, (0.5, 1.0))
