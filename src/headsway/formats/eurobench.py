"""Eurobench performance-indicator files (``pi_*.yaml``), as the Freiburg lab's COMTEST
code writes them: a ``type``, a ``label`` list and a ``value`` list; a complex FRF is a
``vector`` of values written ``re+imj`` with six significant digits per part (the lab's
``pi_prts_frf.yaml`` in ``tests/data/comtest/``)."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence

from .files import atomic_write

__all__ = ["format_complex", "write_pi_vector"]


def format_complex(z: complex) -> str:
    """``-0.228463-0.186659j``: each part to six significant digits, as the lab's files."""
    re_, im = float(z.real), float(z.imag)
    if not (math.isfinite(re_) and math.isfinite(im)):
        raise ValueError(f"a performance indicator must be finite, got {z}")
    return f"{re_:.6g}{im:+.6g}j"


def write_pi_vector(path: str | os.PathLike, label: str, values: Sequence[complex]) -> None:
    """Write a vector indicator (``type: 'vector'``) of complex ``values`` under ``label``,
    atomically."""
    with atomic_write(path) as f:
        f.write("type: 'vector'\n")
        f.write(f"label: [{label}]\n")
        f.write(f"value: [{', '.join(format_complex(v) for v in values)}]\n")
