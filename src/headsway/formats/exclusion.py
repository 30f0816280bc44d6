"""Exclusion records, which stand in for a stage's output when a trial is excluded: the
stage and the reason, in two comment lines."""

from __future__ import annotations

import os
from pathlib import Path

from .files import atomic_write, open_text

__all__ = ["EXCLUDED_PREFIX", "read_exclusion", "write_exclusion"]


#: First line of an exclusion record: a stage output standing for an excluded trial.
EXCLUDED_PREFIX = "# excluded: "


_STAGE_PREFIX = "# stage: "


def write_exclusion(path: str | os.PathLike, stage: str, reason: str) -> None:
    """Write an exclusion record in place of a stage's output (text, gzip for ``.gz``)."""
    with atomic_write(path) as f:
        f.write(f"{EXCLUDED_PREFIX}{' '.join(reason.split())}\n{_STAGE_PREFIX}{stage}\n")


def read_exclusion(path: str | os.PathLike) -> tuple[str, str] | None:
    """``(stage, reason)`` if ``path`` is an exclusion record, else None.

    A record is exactly the two lines :func:`write_exclusion` writes and nothing after
    them: a stage output is a table below its header lines, so no header line (a raw
    file's ``# excluded: no``, copied by ingestion) can make a trial's data a record.
    """
    path = Path(path)
    with open_text(path) as f:
        first = f.readline()
        if not first.startswith(EXCLUDED_PREFIX):
            return None
        second = f.readline()
        if not second.startswith(_STAGE_PREFIX) or f.read(1):
            return None
    return second[len(_STAGE_PREFIX) :].strip(), first[len(EXCLUDED_PREFIX) :].strip()
