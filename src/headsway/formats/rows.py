"""Row tables: TSV with a header and ``#`` comment lines, one writer and one reader; a
float is written as its shortest round-trip ``repr`` (:func:`format_cell`), exact and
identical across runs and machines."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from .files import atomic_write

__all__ = [
    "format_cell",
    "parse_header",
    "read_columns",
    "read_comments",
    "read_rows",
    "read_table",
    "write_header",
    "write_rows",
]


def write_header(f, meta: Mapping) -> None:
    """Leading ``# key: value`` lines of a table (the reader is :func:`parse_header`)."""
    for k, v in meta.items():
        f.write(f"# {k}: {format_cell(v)}\n")


def parse_header(lines: list[str]) -> tuple[dict, int]:
    """Leading ``# key: value`` lines: the keys and the index of the first other line."""
    meta: dict = {}
    i = 0
    while i < len(lines) and lines[i].startswith("#"):
        body = lines[i][1:].strip()
        if ":" in body:
            k, v = body.split(":", 1)
            meta[k.strip()] = v.strip()
        i += 1
    return meta, i


def format_cell(v) -> str:
    """A table cell: floats as ``repr`` (exact, reproducible), booleans as true/false,
    None as empty; tabs and newlines in text replaced by spaces."""
    if isinstance(v, bool | np.bool_):
        return "true" if v else "false"
    if isinstance(v, float | np.floating):
        return repr(float(v))
    if v is None:
        return ""
    return str(v).replace("\t", " ").replace("\n", " ")


def write_rows(
    path: str | os.PathLike,
    columns: Sequence[str],
    rows: Iterable[Mapping],
    comments: Sequence[str] = (),
) -> None:
    """Write rows (mappings) as a TSV with a header, atomically; ``# `` comment lines
    first.  Missing keys are empty cells."""
    with atomic_write(path) as f:
        for c in comments:
            f.write(f"# {c}\n")
        f.write("\t".join(columns) + "\n")
        for r in rows:
            f.write("\t".join(format_cell(r.get(c)) for c in columns) + "\n")


def read_rows(path: str | os.PathLike) -> list[dict[str, str]]:
    """A TSV (header row, ``#`` comment lines skipped) as row dicts of strings.

    Raises
    ------
    ValueError
        If a row's number of fields differs from the header's (names file and line).
    """
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    body = [(i + 1, ln) for i, ln in enumerate(lines) if ln and not ln.startswith("#")]
    if not body:
        return []
    head = body[0][1].split("\t")
    out = []
    for no, ln in body[1:]:
        cells = ln.split("\t")
        if len(cells) != len(head):
            raise ValueError(f"{path}, line {no}: {len(cells)} fields, the header has {len(head)}")
        out.append(dict(zip(head, cells, strict=True)))
    return out


def read_comments(path: str | os.PathLike) -> list[str]:
    """The ``# `` comment lines of a TSV, without the marker."""
    return [
        ln[2:] if ln.startswith("# ") else ln[1:]
        for ln in Path(path).read_text(encoding="utf-8").splitlines()
        if ln.startswith("#")
    ]


def read_columns(path: str | os.PathLike) -> list[str]:
    """A row table's header row: its column names (``[]`` for an empty file)."""
    with open(path, encoding="utf-8") as f:
        line = next((ln for ln in f if not ln.startswith("#")), "")
    return line.rstrip("\n").split("\t") if line.strip() else []


def read_table(path: str | os.PathLike, columns: Sequence[str]) -> list[dict[str, str]]:
    """A row table's rows (strings, as :func:`read_rows`) after checking that its header
    is ``columns``.

    Raises
    ------
    ValueError
        Naming the file, the columns found and those expected.
    """
    head = read_columns(path)
    if tuple(head) != tuple(columns):
        raise ValueError(f"{path}: columns {head}, expected {list(columns)}")
    return read_rows(path)
