"""MATLAB files (format 5, ``scipy.io.savemat``): a cohort's results for the lab's own
MATLAB tools, one writer (:func:`write_mat`; MATLAB's ``load`` and ``scipy.io.loadmat``
read it).

A row table becomes a struct of columns (:func:`table_struct`): a column whose cells are
all numbers (an empty cell is NaN) is a double column vector, ``true``/``false`` a logical
one, any other a cell array of strings.  Names that are not MATLAB identifiers (a variant
``my-variant``) become fields by :func:`field_name`.  The file's 116-byte header text
names the writer instead of the time of writing, so a rerun writes the same bytes.  Its
layout is in docs/data-dictionary.md.
"""

from __future__ import annotations

import io
import os
import re
from collections.abc import Mapping, Sequence

import numpy as np
from scipy.io import savemat

from .files import atomic_write

__all__ = ["TEXT_COLUMNS", "field_name", "table_struct", "write_mat"]

#: Columns that are names even where they look like numbers (subject ``007``).
TEXT_COLUMNS = frozenset({"cohort", "subject", "vision", "trial_id", "parameter", "variant"})

#: The header text's size in a MAT-file of format 5 (the rest of its 128 bytes: version
#: and byte order).
_HEADER_TEXT = 116
_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?|[-+]?(inf|nan)", re.IGNORECASE)


def field_name(name: str) -> str:
    """A MATLAB field name for ``name``: other characters than letters, digits and ``_``
    become ``_``, and a name that does not start with a letter gets ``x_`` before it."""
    out = re.sub(r"\W", "_", str(name), flags=re.ASCII)
    return out if re.match(r"[A-Za-z]", out) else f"x_{out}"


def _column(cells: Sequence[str], text: bool = False) -> np.ndarray:
    filled = [c for c in cells if c != ""]
    if text:
        filled = []
    if filled and all(c in ("true", "false") for c in filled) and len(filled) == len(cells):
        return np.array([c == "true" for c in cells], dtype=bool).reshape(-1, 1)
    if filled and all(_NUMBER.fullmatch(c) for c in filled):
        return np.array([float(c) if c else np.nan for c in cells], dtype=float).reshape(-1, 1)
    out = np.empty((len(cells), 1), dtype=object)
    for i, c in enumerate(cells):
        out[i, 0] = str(c)
    return out


def table_struct(
    rows: Sequence[Mapping[str, str]], columns: Sequence[str], text=TEXT_COLUMNS
) -> dict:
    """A row table (cells as strings, :func:`headsway.formats.rows.read_rows`) as a struct
    of its columns, in ``columns`` order; the columns in ``text`` stay strings."""
    return {field_name(c): _column([str(r.get(c, "")) for r in rows], c in text) for c in columns}


def write_mat(path: str | os.PathLike, content: Mapping, header: str) -> None:
    """Write ``content`` (field -> array, string or nested mapping) as a MAT-file of
    format 5, compressed, atomically; ``header`` is its descriptive text (at most 116
    characters, ASCII)."""
    text = f"MATLAB 5.0 MAT-file, {header}".encode("ascii")
    if len(text) > _HEADER_TEXT:
        raise ValueError(f"{path}: header text longer than {_HEADER_TEXT} bytes: {header!r}")
    buf = io.BytesIO()
    savemat(buf, dict(content), do_compression=True, oned_as="column")
    data = buf.getvalue()
    with atomic_write(path, "wb") as f:
        f.write(text.ljust(_HEADER_TEXT, b" ") + data[_HEADER_TEXT:])
