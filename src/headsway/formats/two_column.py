"""The two-column CSV (``time, value``) of the lab's profiles, as ``prtsShort_1.csv``:
fields may be padded with spaces; an optional non-numeric header line."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from .files import atomic_write, open_text

__all__ = ["read_two_column_csv", "write_two_column_csv"]


def read_two_column_csv(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Read a ``time, value`` CSV (fields may be space-padded; optional header line).

    Raises
    ------
    ValueError
        Naming the file and line for a malformed row or a non-finite value.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    t, v = [], []
    with open_text(path) as f:
        for lineno, line in enumerate(f, 1):
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            parts = [p.strip() for p in s.split(",")]
            if len(parts) != 2:
                raise ValueError(
                    f"{path}:{lineno}: expected 2 comma-separated fields, got {len(parts)}"
                )
            try:
                a, b = float(parts[0]), float(parts[1])
            except ValueError:
                if not t and lineno == 1:
                    continue  # header
                raise ValueError(f"{path}:{lineno}: non-numeric field in {s!r}") from None
            if not (math.isfinite(a) and math.isfinite(b)):
                raise ValueError(f"{path}:{lineno}: non-finite value in {s!r}")
            t.append(a)
            v.append(b)
    if len(t) < 2:
        raise ValueError(f"{path}: fewer than 2 data rows")
    return np.array(t), np.array(v)


def write_two_column_csv(path: str | os.PathLike, t: np.ndarray, v: np.ndarray) -> None:
    """Write ``time, value`` in the layout of the lab's ``prtsShort_1.csv``."""
    with atomic_write(path) as f:
        for a, b in zip(t, v, strict=True):
            f.write(f"{a:12.3f} , {b + 0.0:12.5f} \n")
