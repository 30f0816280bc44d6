"""A fitted trial as a row of the statistics: its key (subject, vision, amplitude, trial)
and its identifiable combinations K_P(1+K_G), K_D(1+K_G) beside the parameters."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ..model.parameters import COMBINATIONS

__all__ = ["trial_key", "with_combinations"]


def with_combinations(rows: Sequence[Mapping]) -> list[dict]:
    """Rows with the :data:`COMBINATIONS` columns added (floats)."""
    out = []
    for r in rows:
        d = dict(r)
        for name, (a, g) in COMBINATIONS.items():
            d[name] = float(r[a]) * (1.0 + float(r[g]))
        out.append(d)
    return out


def trial_key(r: Mapping) -> tuple[str, str, float, int]:
    """(subject, vision, amplitude_deg, trial) of a table row, normalised."""
    return (str(r["subject"]), str(r["vision"]), float(r["amplitude_deg"]), int(r["trial"]))
