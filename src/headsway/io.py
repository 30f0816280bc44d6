"""Readers and writers of the interchange formats (no science here).

* Two-column CSV (``time, value``), as the lab's ``prtsShort_1.csv``: fields may be
  padded with spaces; an optional non-numeric header line.
* The **angles table**, the interchange between the data stage and the model stage:
  TSV (optionally gzipped), leading comment lines ``# key: value`` (at least ``fs_hz``
  and ``amplitude_deg``; optionally ``subject``, ``cohort``, ``vision``, ``trial``,
  ``onset_s`` and others), a header row, then the columns ``time_s, stimulus_deg,
  legs_deg, trunk_deg, head_deg`` and optionally ``platform_deg``.

Every writer writes to a temporary file in the target directory and renames it, so a
failure never leaves a partial output behind.
"""

from __future__ import annotations

import contextlib
import gzip
import io
import math
import os
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "ANGLE_COLUMNS",
    "AnglesTable",
    "atomic_write",
    "format_cell",
    "read_angles_table",
    "read_comments",
    "read_rows",
    "read_two_column_csv",
    "write_angles_table",
    "write_rows",
    "write_two_column_csv",
]

#: Required columns of the angles table, in order; ``platform_deg`` is optional.
ANGLE_COLUMNS: tuple[str, ...] = ("time_s", "stimulus_deg", "legs_deg", "trunk_deg", "head_deg")
_OPTIONAL_COLUMNS = ("platform_deg",)
_REQUIRED_KEYS = ("fs_hz", "amplitude_deg")
_FLOAT_KEYS = ("fs_hz", "amplitude_deg", "onset_s")


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w", **kw) -> Iterator[io.IOBase]:
    """Open a temporary sibling of ``path`` for writing; rename it onto ``path`` on success.

    A ``.gz`` path is written gzip-compressed (deterministically: no time stamp).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    # mkstemp creates the file 0600; give it the mode a plain open() would (umask applied)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        if path.suffix == ".gz":
            raw = open(tmp, "wb")
            gz = gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0, compresslevel=1)
            f = io.TextIOWrapper(gz, encoding="utf-8", newline="") if "b" not in mode else gz
            try:
                yield f
            finally:
                f.close()
                if f is not gz:
                    gz.close()
                raw.close()
        else:
            enc = {} if "b" in mode else {"encoding": "utf-8", "newline": ""}
            with open(tmp, mode, **enc, **kw) as f:
                yield f
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def open_text(path: Path):
    """A text file for reading, gzip-decompressed for ``.gz`` (UTF-8)."""
    if path.suffix == ".gz":
        return io.TextIOWrapper(gzip.open(path, "rb"), encoding="utf-8")
    return open(path, encoding="utf-8")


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
        for k, v in meta.items():
            f.write(f"# {k}: {_fmt(v)}\n")
        f.write("\t".join(names) + "\n")
        # %r of a Python float is its shortest round-trip repr, as _fmt writes it
        row = "\t".join(["%r"] * len(names))
        f.write("".join([row % tuple(r) + "\n" for r in arr.tolist()]))


def _fmt(v) -> str:
    # shortest round-trip repr: exact and identical across runs and machines
    return repr(float(v)) if isinstance(v, float | np.floating) else str(v)


#: First line of an exclusion record: a stage output standing for an excluded trial.
EXCLUDED_PREFIX = "# excluded: "


def write_exclusion(path: str | os.PathLike, stage: str, reason: str) -> None:
    """Write an exclusion record in place of a stage's output (text, gzip for ``.gz``)."""
    with atomic_write(path) as f:
        f.write(f"{EXCLUDED_PREFIX}{' '.join(reason.split())}\n# stage: {stage}\n")


def read_exclusion(path: str | os.PathLike) -> tuple[str, str] | None:
    """``(stage, reason)`` if ``path`` is an exclusion record, else None."""
    path = Path(path)
    with open_text(path) as f:
        first = f.readline()
        if not first.startswith(EXCLUDED_PREFIX):
            return None
        second = f.readline()
    stage = second.split(":", 1)[1].strip() if second.startswith("# stage:") else "?"
    return stage, first[len(EXCLUDED_PREFIX) :].strip()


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
