"""The report's format helpers: numbers, p-values and intervals as text (a missing value
says so, never a silent blank), a condition's label, the words of the FRF roles, and the
two kinds of evidence a report section is made of: a ``Sentence`` (its text and the
table it comes from) and a ``Table``."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

__all__ = ["ROLE_WORDS", "Sentence", "Table"]


def _num(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def _f(x, digits: int = 4) -> str:
    v = _num(x)
    return f"{v:.{digits}g}" if math.isfinite(v) else "–"


def _p(x) -> str:
    v = _num(x)
    if not math.isfinite(v):
        return "–"
    return "< 0.001" if v < 0.001 else f"{v:.3f}"


def _peq(x) -> str:
    """``p = 0.012`` or ``p < 0.001``."""
    v = _num(x)
    if not math.isfinite(v):
        return "p = –"
    return "p < 0.001" if v < 0.001 else f"p = {v:.3f}"


def _true(x) -> bool:
    return str(x).lower() == "true"


def _cond(vision: str, amplitude) -> str:
    return f"{vision} {_num(amplitude):g}°"


@dataclass(frozen=True)
class Sentence:
    """One statement of "what the data say": its kind, its text (plain), and the values
    it rests on (from the tables), so that a test can hold the words against them."""

    kind: str
    text: str
    values: Mapping = field(default_factory=dict)


@dataclass(frozen=True)
class Table:
    """A table for the template: header cells and rows of cells.  A cell is a string, or
    a ``{"text": ..., "cls": ...}`` mapping, or a list of those (spans in one cell)."""

    head: Sequence[str]
    rows: Sequence[Sequence]
    cls: str = ""


def _share(x) -> str:
    """A share as a percentage ('' for none)."""
    v = _num(x)
    return f"{100 * v:.0f}%" if math.isfinite(v) else ""


def _level_label(f: float, mm: float) -> str:
    return "noiseless" if f == 0 else f"x{f:g} ({mm:g} mm)" + (", own" if f == 1 else "")


def _interval(r: Mapping, digits: int = 3, key: str = "estimate") -> str:
    return f"{_f(r[key], digits)} [{_f(r['ci_low'], digits)}, {_f(r['ci_high'], digits)}]"


def _pir_points(bands: str) -> int:
    """How many PIR time points a ``significant_bands`` text of the PIR domain names
    (spans ``a-b`` per segment)."""
    return sum(part.count("-") for part in bands.split(";")) if bands else 0


#: How the report names a segment role (:data:`headsway.statistics.frftrials.ROLES`).
ROLE_WORDS = {
    "head": "head (head in space and on the trunk, the controlled output)",
    "body": "body segments (legs and trunk, the model's inputs)",
    "other": "other segments",
}


def _by_role(rows) -> list[Mapping]:
    """Rows in the order of :data:`ROLE_WORDS` (the head first), stable within a role."""
    order = {role: k for k, role in enumerate(ROLE_WORDS)}
    return sorted(rows, key=lambda r: order.get(r.get("role", ""), len(order)))


def _effects(anova: Sequence[Mapping], alpha: float) -> set[tuple[str, str]]:
    """``(parameter, test)`` of the ANOVA rows significant after Holm (below ``alpha``)."""
    return {(r["parameter"], r["test"]) for r in anova if _num(r["p_holm"]) < alpha}


def _recovery_level(recovery: Sequence[Mapping], variant: str, factor: float) -> list[Mapping]:
    """The recovery audit's rows of ``variant`` over all trials at noise ``factor``."""
    return [
        r
        for r in recovery
        if r["variant"] == variant and _num(r["noise_factor"]) == factor and r["subset"] == "all"
    ]
