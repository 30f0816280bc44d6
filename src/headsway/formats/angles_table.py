"""The angles table, the interchange between the data stage and the model stage: TSV
(optionally gzipped), leading comment lines ``# key: value`` (at least ``fs_hz`` and
``amplitude_deg``; optionally ``subject``, ``cohort``, ``vision``, ``trial``, ``onset_s``
and others), a header row, then the columns ``time_s, stimulus_deg, legs_deg, trunk_deg,
head_deg`` and optionally ``platform_deg``."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .files import atomic_write, open_text
from .rows import parse_header, write_header

__all__ = ["ANGLE_COLUMNS", "AnglesTable", "read_angles_table", "write_angles_table"]

#: Required columns of the angles table, in order; ``platform_deg`` is optional.
ANGLE_COLUMNS: tuple[str, ...] = ("time_s", "stimulus_deg", "legs_deg", "trunk_deg", "head_deg")
_OPTIONAL_COLUMNS = ("platform_deg",)
_REQUIRED_KEYS = ("fs_hz", "amplitude_deg")
_FLOAT_KEYS = ("fs_hz", "amplitude_deg", "onset_s")


@dataclass(frozen=True)
class AnglesTable:
    """Segment angles of one trial on a uniform time base (deg), with header keys.

    Attributes
    ----------
    meta
        Header keys (``fs_hz`` and ``amplitude_deg`` as floats, ``onset_s`` as float when
        present, the others as strings).
    columns
        Column name -> array.
    source
        Where the table was read from (for messages).
    """

    meta: dict
    columns: dict[str, np.ndarray]
    source: str = ""

    @property
    def fs_hz(self) -> float:
        return float(self.meta["fs_hz"])

    @property
    def amplitude_deg(self) -> float:
        return float(self.meta["amplitude_deg"])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def n(self) -> int:
        return self.columns["time_s"].size

    def onset_s(self) -> float:
        """Stimulus onset relative to the first sample (header ``onset_s`` is absolute).

        A table without ``onset_s`` gets the sample just before the first non-zero
        stimulus sample.
        """
        t = self.columns["time_s"]
        if "onset_s" in self.meta:
            return float(self.meta["onset_s"]) - float(t[0])
        nz = np.flatnonzero(self.columns["stimulus_deg"] != 0)
        if nz.size == 0:
            raise ValueError(f"{self.source}: stimulus_deg is zero everywhere; no onset")
        return float(t[max(nz[0] - 1, 0)] - t[0])


def read_angles_table(path: str | os.PathLike) -> AnglesTable:
    """Read and validate an angles table.

    Raises
    ------
    ValueError
        Naming the file (and line where it applies) for missing keys or columns,
        non-numeric or non-finite values, or a time column that is not uniform at
        ``fs_hz``.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        with open_text(path) as f:
            lines = f.read().splitlines()
    except (OSError, UnicodeDecodeError, EOFError) as exc:
        raise ValueError(f"{path}: cannot be read as UTF-8 text ({exc})") from exc
    meta, i = parse_header(lines)
    for k in _REQUIRED_KEYS:
        if k not in meta:
            raise ValueError(f"{path}: header key '# {k}: ...' is missing")
    for k in _FLOAT_KEYS:
        if k in meta:
            try:
                meta[k] = float(meta[k])
            except ValueError:
                raise ValueError(f"{path}: header key {k} = {meta[k]!r} is not a number") from None
    if not (math.isfinite(meta["fs_hz"]) and meta["fs_hz"] > 0):
        raise ValueError(f"{path}: fs_hz must be positive, got {meta['fs_hz']}")
    if not (math.isfinite(meta["amplitude_deg"]) and meta["amplitude_deg"] > 0):
        raise ValueError(
            f"{path}: header key amplitude_deg (the stimulus' peak-to-peak, deg) must be a "
            f"positive number, got {meta['amplitude_deg']}"
        )
    if "onset_s" in meta and not math.isfinite(meta["onset_s"]):
        raise ValueError(f"{path}: header key onset_s must be a finite time, got {meta['onset_s']}")
    if i >= len(lines):
        raise ValueError(f"{path}: no header row after the comment lines")
    header = lines[i].split("\t")
    missing = [c for c in ANGLE_COLUMNS if c not in header]
    if missing:
        raise ValueError(f"{path}: missing column(s) {missing}; found {header}")
    rows = [ln for ln in lines[i + 1 :] if ln.strip()]
    if len(rows) < 2:
        raise ValueError(f"{path}: fewer than 2 data rows")
    try:  # C speed for the ordinary file; the loop below explains an unusual one
        data = np.loadtxt(rows, delimiter="\t", ndmin=2, dtype=float)
        if data.shape != (len(rows), len(header)):
            raise ValueError
    except ValueError:
        data = np.empty((len(rows), len(header)))
        for j, ln in enumerate(rows):
            parts = ln.split("\t")
            if len(parts) != len(header):
                raise ValueError(
                    f"{path}:{i + 2 + j}: {len(parts)} fields, the header has {len(header)}"
                ) from None
            try:
                data[j] = [float(p) for p in parts]
            except ValueError:
                raise ValueError(f"{path}:{i + 2 + j}: non-numeric field in {ln!r}") from None
    bad = ~np.isfinite(data)
    if bad.any():
        j, c = np.argwhere(bad)[0]
        raise ValueError(
            f"{path}:{i + 2 + j}: column {header[c]} is NaN or infinite; the angles table "
            "must be gap-free"
        )
    cols = {h: data[:, k] for k, h in enumerate(header) if h in ANGLE_COLUMNS + _OPTIONAL_COLUMNS}
    t = cols["time_s"]
    dt = np.diff(t)
    if np.any(dt <= 0):
        j = int(np.flatnonzero(dt <= 0)[0])
        raise ValueError(f"{path}:{i + 3 + j}: time_s does not increase")
    if np.max(np.abs(dt * meta["fs_hz"] - 1.0)) > 1e-3:
        raise ValueError(f"{path}: time_s is not uniform at fs_hz = {meta['fs_hz']}")
    return AnglesTable(meta, cols, str(path))


def write_angles_table(
    path: str | os.PathLike,
    meta: Mapping,
    columns: Mapping[str, np.ndarray],
) -> None:
    """Write an angles table (``.tsv`` or ``.tsv.gz``), atomically and byte-reproducibly."""
    missing = [c for c in ANGLE_COLUMNS if c not in columns]
    if missing:
        raise ValueError(f"angles table for {path} lacks column(s) {missing}")
    for k in _REQUIRED_KEYS:
        if k not in meta:
            raise ValueError(f"angles table for {path} lacks header key {k}")
    names = [*ANGLE_COLUMNS, *(c for c in _OPTIONAL_COLUMNS if c in columns)]
    arr = np.column_stack([np.asarray(columns[c], dtype=float) for c in names])
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"angles table for {path} has NaN or infinite values")
    with atomic_write(path) as f:
        write_header(f, meta)
        f.write("\t".join(names) + "\n")
        # %r of a Python float is its shortest round-trip repr, as format_cell writes it
        row = "\t".join(["%r"] * len(names))
        f.write("".join([row % tuple(r) + "\n" for r in arr.tolist()]))


# ------------------------------------------------------------------ FRF table


# ------------------------------------------------------------------ fits


# ------------------------------------------------------------------ cohorts


# ------------------------------------------------------------------ recordings
