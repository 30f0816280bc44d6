"""What every stage shares: an input that is an exclusion record, and a list of paths from
a command line's ``NAME=PATH`` words."""

from __future__ import annotations

from collections.abc import Sequence

from ...formats.exclusion import read_exclusion


def excluded_inputs(*paths: str) -> tuple[str, str] | None:
    """``(stage, reason)`` of the first input that is an exclusion record, or None."""
    for p in paths:
        rec = read_exclusion(p)
        if rec is not None:
            return rec
    return None


def path_list(paths: str | Sequence[str]) -> list[str]:
    """A list of paths from a command line's ``NAME=PATH`` words (one word: a string)."""
    return [paths] if isinstance(paths, str) else list(paths)
