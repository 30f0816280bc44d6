"""Readers and writers of the interchange formats (no science here).

* Two-column CSV (``time, value``), as the lab's ``prtsShort_1.csv``: fields may be
  padded with spaces; an optional non-numeric header line.
* The **angles table**, the interchange between the data stage and the model stage:
  TSV (optionally gzipped), leading comment lines ``# key: value`` (at least ``fs_hz``
  and ``amplitude_deg``; optionally ``subject``, ``cohort``, ``vision``, ``trial``,
  ``onset_s`` and others), a header row, then the columns ``time_s, stimulus_deg,
  legs_deg, trunk_deg, head_deg`` and optionally ``platform_deg``.
* A trial's **FRF table** (:data:`FRF_COLUMNS`, one row per segment and band).
* A trial's **fit JSON** (one variant's fit), and the **fit table** of a cohort and
  variant (:data:`FIT_COLUMNS`, one row per fitted trial).
* Row tables (TSV with a header, ``#`` comment lines): the statistics tables, a
  synthetic cohort's truth, the excluded trials.
* **Exclusion records**, which stand in for a stage's output when a trial is excluded.

Each format has its writer and its reader here and nowhere else; a float is written as
its shortest round-trip ``repr`` (:func:`format_cell`), exact and identical across runs
and machines.  Every writer writes to a temporary file in the target directory and
renames it, so a failure never leaves a partial output behind.  :func:`trial_id` and
:func:`subject_id` make the identifiers used in file names.
"""

from __future__ import annotations

import contextlib
import fcntl
import gzip
import io
import json
import math
import os
import tempfile
import zlib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "ANGLE_COLUMNS",
    "FIT_COLUMNS",
    "FRF_COLUMNS",
    "RESPONSE_FRF_COLUMNS",
    "SEGMENTS",
    "SHEET_COLUMNS",
    "TRUTH_COLUMNS",
    "AnglesTable",
    "SheetRow",
    "atomic_write",
    "converged",
    "fit_row",
    "format_cell",
    "on_bound",
    "read_angles_table",
    "read_comments",
    "read_exclusion",
    "read_fit_json",
    "read_fit_table",
    "read_frf_table",
    "read_population_model",
    "read_rows",
    "read_sample_sheet",
    "read_table",
    "read_truth_table",
    "read_two_column_csv",
    "subject_id",
    "trial_id",
    "write_angles_table",
    "write_exclusion",
    "write_fit_json",
    "write_fit_table",
    "write_frf_table",
    "write_population_model",
    "write_response_frf",
    "write_rows",
    "write_sample_sheet",
    "write_truth_table",
    "write_two_column_csv",
]

#: Required columns of the angles table, in order; ``platform_deg`` is optional.
ANGLE_COLUMNS: tuple[str, ...] = ("time_s", "stimulus_deg", "legs_deg", "trunk_deg", "head_deg")
_OPTIONAL_COLUMNS = ("platform_deg",)
_REQUIRED_KEYS = ("fs_hz", "amplitude_deg")
_FLOAT_KEYS = ("fs_hz", "amplitude_deg", "onset_s")


#: What a subject, cohort or variant name may be: it becomes part of file paths.
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"
#: Longest name: a trial id and the suffixes of its files stay far below the 255 bytes
#: of a file name.
MAX_NAME_LENGTH = 64
#: Endings of the project's own file names: a cohort or variant name ending in one would
#: be another file's name (variant ``ii.ci`` writes ``ii.ci.tsv``, variant ``ii``'s
#: intervals), compared without regard to case.
RESERVED_SUFFIXES = (
    ".ci",
    ".contrasts",
    ".subjects",
    ".tsv",
    ".json",
    ".gz",
    ".png",
    ".svg",
    ".html",
    ".log",
    ".tmp",
)


def check_name(name: str, what: str, *, file_stem: bool = False) -> str:
    """``name`` if it is a safe file-name component (:data:`NAME_PATTERN`: no path
    separator, no leading dot, no wildcard braces; at most :data:`MAX_NAME_LENGTH`
    characters), else a ValueError naming ``what``.  A ``file_stem`` (cohort and variant
    names, which stand alone before a file's suffix) must not end in one of
    :data:`RESERVED_SUFFIXES`."""
    import re

    if not isinstance(name, str) or not re.fullmatch(NAME_PATTERN, name):
        raise ValueError(
            f"{what} {name!r} is not a valid name: use letters, digits, '_', '.', '-', "
            "starting with a letter or digit (it becomes part of file paths)"
        )
    if len(name) > MAX_NAME_LENGTH:
        raise ValueError(
            f"{what} {name[:12]!r}... has {len(name)} characters; a name has at most "
            f"{MAX_NAME_LENGTH} characters (it becomes part of file names)"
        )
    if file_stem:
        end = next((s for s in RESERVED_SUFFIXES if name.lower().endswith(s)), None)
        if end is not None:
            raise ValueError(
                f"{what} {name!r} ends in {end!r}, the ending of the project's own files "
                f"(its files would be another name's); choose a name without it"
            )
    return name


def check_unique_names(names: Iterable[str], what: str) -> None:
    """Names that differ only in case would share their files on a case-insensitive file
    system (macOS, Windows, SMB shares): a ValueError naming both."""
    seen: dict[str, str] = {}
    for n in names:
        k = str(n).casefold()
        if k in seen and seen[k] != n:
            raise ValueError(
                f"{what} names {seen[k]!r} and {n!r} differ only in case; on a "
                "case-insensitive file system their files would overwrite each other"
            )
        seen.setdefault(k, n)


def subject_id(index: int) -> str:
    """A synthetic subject's identifier from its 0-based index: ``S01``, ``S02``, ..."""
    return f"S{index + 1:02d}"


def trial_id(subject: str, vision: str, amplitude_deg: float, trial: int) -> str:
    """A trial's identifier, used in file names: ``S01_EO_0.5_1``."""
    return f"{subject}_{vision}_{float(amplitude_deg):g}_{int(trial)}"


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w") -> Iterator[io.IOBase]:
    """Open a temporary sibling of ``path`` for writing; rename it onto ``path`` on success.

    A ``.gz`` path is written gzip-compressed (deterministically: no time stamp).  The
    file is on the disk before the rename and the rename is on the disk after it (fsync
    of the file and of its folder), so "whole or absent" holds after a power loss too.
    The writer holds a lock on its temporary file; a temporary file of ``path`` whose
    writer has died (killed, the machine lost) is removed by the next write of ``path``.
    An OS error while writing (a full disk) names ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_dead_temporaries(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=_TMP_SUFFIX, dir=path.parent)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # alive while locked
        # mkstemp creates the file 0600; give it the mode a plain open() would (umask applied)
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)
        raw = os.fdopen(fd, "wb", closefd=False)
        try:
            if path.suffix == ".gz":
                gz = gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0, compresslevel=1)
                f = io.TextIOWrapper(gz, encoding="utf-8", newline="") if "b" not in mode else gz
                try:
                    yield f
                finally:
                    f.close()
                    if f is not gz:
                        gz.close()
            elif "b" in mode:
                yield raw
            else:
                f = io.TextIOWrapper(raw, encoding="utf-8", newline="")
                try:
                    yield f
                finally:
                    f.detach()
        finally:
            raw.flush()
            raw.close()
        _written(path, fd, tmp)
    except OSError as exc:
        _discard(fd, tmp)
        if exc.filename is None:  # a write error: say which file
            raise OSError(exc.errno, exc.strerror, str(path)) from exc
        raise
    except BaseException:
        _discard(fd, tmp)
        raise


_TMP_SUFFIX = ".tmp"


def _written(path: Path, fd: int, tmp: str) -> None:
    """Make a finished temporary file ``path``: on the disk, renamed, the rename on the disk."""
    os.fsync(fd)
    os.replace(tmp, path)
    os.close(fd)  # the lock goes with it
    d = os.open(path.parent, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(d)
    finally:
        os.close(d)


def _discard(fd: int, tmp: str) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(tmp)
    with contextlib.suppress(OSError):
        os.close(fd)


def _remove_dead_temporaries(path: Path) -> None:
    """Remove temporary files of ``path`` left by writers that died: a live writer holds
    the lock on its file (:func:`atomic_write`), a dead one's lock is gone with it."""
    import glob

    for tmp in glob.glob(glob.escape(str(path.parent / f".{path.name}.")) + "*" + _TMP_SUFFIX):
        try:
            fd = os.open(tmp, os.O_RDONLY)
        except OSError:
            continue  # gone meanwhile
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue  # its writer is alive
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        os.close(fd)


def open_text(path: Path):
    """A text file for reading, gzip-decompressed for ``.gz`` (UTF-8; a byte-order mark,
    which spreadsheets write, is accepted and dropped)."""
    if path.suffix == ".gz":
        return io.TextIOWrapper(gzip.open(path, "rb"), encoding="utf-8-sig")
    return open(path, encoding="utf-8-sig")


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
        _write_header(f, meta)
        f.write("\t".join(names) + "\n")
        # %r of a Python float is its shortest round-trip repr, as format_cell writes it
        row = "\t".join(["%r"] * len(names))
        f.write("".join([row % tuple(r) + "\n" for r in arr.tolist()]))


def _write_header(f, meta: Mapping) -> None:
    for k, v in meta.items():
        f.write(f"# {k}: {format_cell(v)}\n")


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


# ------------------------------------------------------------------ FRF table
#: Segments of a trial's FRF table, in order.
SEGMENTS: tuple[str, ...] = ("legs", "trunk", "head", "head_trunk")
#: Columns of a trial's FRF table (``results/trials/{cohort}/frf/{trial}.tsv``).
FRF_COLUMNS: tuple[str, ...] = (
    "segment",
    "freq_hz",
    "re",
    "im",
    "gain",
    "phase_deg",
    "coherence",
    "gain_ci95",
    "phase_ci95_deg",
    "noise_sd",
)


def write_frf_table(path: str | os.PathLike, meta: Mapping, frfs: Mapping) -> None:
    """Write a trial's FRF table: header keys ``meta``, then per segment (``frfs``:
    segment -> :class:`headsway.experiment.frf.FRFResult`, in :data:`SEGMENTS` order) one row per
    band with the 95% bounds of gain and phase and the standard deviation of the complex
    band value from the record's own noise (``noise_sd``, the FRF's unit:
    :func:`headsway.experiment.frf.band_noise_var`; its real and imaginary parts each have
    ``noise_sd / sqrt(2)``)."""
    with atomic_write(path) as f:
        _write_header(f, meta)
        f.write("\t".join(FRF_COLUMNS) + "\n")
        for seg in SEGMENTS:
            r = frfs[seg]
            ph = np.degrees(r.phase_rad)
            sd = r.noise_sd
            for b in range(r.H.size):
                vals = (
                    r.freq_hz[b],
                    r.H[b].real,
                    r.H[b].imag,
                    r.gain[b],
                    ph[b],
                    r.coherence[b],
                    r.gain_bound[b],
                    math.degrees(r.phase_bound_rad[b]),
                    sd[b],
                )
                f.write(seg + "\t" + "\t".join(repr(float(x)) for x in vals) + "\n")


def read_frf_table(path: str | os.PathLike) -> tuple[dict, dict[str, dict[str, np.ndarray]]]:
    """A trial's FRF table: its header keys and segment -> column -> values (plus ``H``,
    complex).

    Raises
    ------
    ValueError
        Naming the file for other columns than :data:`FRF_COLUMNS`.
    """
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    meta, i = parse_header(lines)
    head = lines[i].split("\t") if i < len(lines) else []
    if tuple(head) != FRF_COLUMNS:
        raise ValueError(f"{path}: columns {head}, expected {list(FRF_COLUMNS)}")
    segs: dict[str, dict[str, list]] = {}
    for ln in lines[i + 1 :]:
        cells = ln.split("\t")
        d = segs.setdefault(cells[0], {k: [] for k in head[1:]})
        for k, c in zip(head[1:], cells[1:], strict=True):
            d[k].append(float(c))
    out = {}
    for s, d in segs.items():
        arr = {k: np.array(v) for k, v in d.items()}
        arr["H"] = arr["re"] + 1j * arr["im"]
        out[s] = arr
    return meta, out


#: Columns of a single response's FRF (``headsway frf``); ``gain_ci95`` and
#: ``phase_ci95_deg`` follow with its ``--bounds``.
RESPONSE_FRF_COLUMNS: tuple[str, ...] = FRF_COLUMNS[1:7]


def write_response_frf(path: str | os.PathLike, r, bounds: bool = False) -> None:
    """Write one response's FRF (:class:`headsway.experiment.frf.FRFResult`): a row per band,
    :data:`RESPONSE_FRF_COLUMNS` (and the 95% bounds with ``bounds``)."""
    cols = list(RESPONSE_FRF_COLUMNS) + (list(FRF_COLUMNS[7:9]) if bounds else [])
    ph = np.degrees(r.phase_rad)
    with atomic_write(path) as f:
        f.write("\t".join(cols) + "\n")
        for b in range(r.H.size):
            vals = [r.freq_hz[b], r.H[b].real, r.H[b].imag, r.gain[b], ph[b], r.coherence[b]]
            if bounds:
                vals += [r.gain_bound[b], math.degrees(r.phase_bound_rad[b])]
            f.write("\t".join(repr(float(v)) for v in vals) + "\n")


# ------------------------------------------------------------------ fits
#: Columns of a fit table (``results/fits/{cohort}/{variant}.tsv``).
FIT_COLUMNS: tuple[str, ...] = (
    "subject",
    "vision",
    "amplitude_deg",
    "trial",
    "K_P",
    "K_D",
    "K_PP",
    "K_PD",
    "K_G",
    "delay_s",
    "theta_G_deg",
    "error",
    "chi2",
    "dof",
    "n_evals",
    "converged",
    "at_bound",
    "cross_amplitude_error",
)


def _write_json(path: str | os.PathLike, obj: Mapping) -> None:
    """A JSON object, strict (no NaN), atomically."""
    with atomic_write(path) as f:
        json.dump(obj, f, indent=1, allow_nan=False)
        f.write("\n")


def _read_json_object(path: str | os.PathLike, what: str, keys: Sequence[str], need: str):
    """A JSON object that has ``keys``; ValueError naming the file and ``what`` (``need``:
    the keys as the message says them) otherwise."""
    try:
        with open(path, encoding="utf-8") as f:
            d = json.load(f)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a {what} JSON ({exc})") from None
    if not isinstance(d, dict) or any(k not in d for k in keys):
        raise ValueError(f"{path}: not a {what} JSON (no {need})")
    return d


def write_fit_json(path: str | os.PathLike, record: Mapping) -> None:
    """Write one fit (a JSON object: ``variant``, ``params``, ``error``, ``n_evals``,
    ``converged``, the FRFs, ``trial``, ...), strict JSON (no NaN)."""
    _write_json(path, record)


def read_fit_json(path: str | os.PathLike) -> dict:
    """One fit as written by :func:`write_fit_json`.

    Raises
    ------
    ValueError
        Naming the file if it is not a JSON object with ``params`` and ``error``.
    """
    return _read_json_object(path, "fit", ("params", "error"), "'params' and 'error'")


def write_population_model(path: str | os.PathLike, model: Mapping) -> None:
    """Write a fitted population model (:meth:`headsway.statistics.population.Hierarchical.to_json_dict`
    and the two-stage reference's values), strict JSON (no NaN: a missing cell is null)."""
    _write_json(path, model)


def read_population_model(path: str | os.PathLike) -> dict:
    """A population model as written by :func:`write_population_model`.

    Raises
    ------
    ValueError
        Naming the file if it is not a JSON object with ``hierarchical`` and ``two_stage``.
    """
    keys = ("hierarchical", "two_stage")
    return _read_json_object(path, "population model", keys, "'hierarchical', 'two_stage'")


def fit_row(record: Mapping) -> dict:
    """A fit JSON's row of the fit table."""
    return {
        **record["trial"],
        **record["params"],
        "error": record["error"],
        "chi2": record.get("chi2"),
        "dof": record.get("dof"),
        "n_evals": record["n_evals"],
        "converged": record["converged"],
        "at_bound": " ".join(record.get("at_bound", ())),
        "cross_amplitude_error": (record.get("cross_amplitude") or {}).get("error"),
    }


def on_bound(row: Mapping) -> tuple[str, ...]:
    """The parameters a fit-table row has on a bound (its ``at_bound`` column, as
    :func:`fit_row` writes it)."""
    return tuple(str(row.get("at_bound") or "").split())


def converged(row: Mapping) -> bool:
    """Whether a fit-table row's fit converged (its ``converged`` column, a bool or its
    text)."""
    return str(row.get("converged")).lower() == "true"


def write_fit_table(path: str | os.PathLike, rows: Iterable[Mapping]) -> None:
    """Write a fit table (:data:`FIT_COLUMNS`), one row per fitted trial."""
    write_rows(path, FIT_COLUMNS, rows)


def read_fit_table(path: str | os.PathLike) -> list[dict[str, str]]:
    """A fit table's rows (strings, as :func:`read_rows`), its columns checked."""
    return read_table(path, FIT_COLUMNS)


def read_table(path: str | os.PathLike, columns: Sequence[str]) -> list[dict[str, str]]:
    """A row table's rows (strings, as :func:`read_rows`) after checking that its header
    is ``columns``.

    Raises
    ------
    ValueError
        Naming the file, the columns found and those expected.
    """
    with open(path, encoding="utf-8") as f:
        line = next((ln for ln in f if not ln.startswith("#")), "")
    head = line.rstrip("\n").split("\t") if line else []
    if tuple(head) != tuple(columns):
        raise ValueError(f"{path}: columns {head}, expected {list(columns)}")
    return read_rows(path)


# ------------------------------------------------------------------ cohorts
#: Columns of a synthetic cohort's ground truth (``results/cohorts/{cohort}/truth.tsv``);
#: the parameters are :data:`headsway.model.parameters.PARAM_NAMES` (a test checks).
TRUTH_COLUMNS: tuple[str, ...] = (
    "subject",
    "vision",
    "amplitude_deg",
    "trial",
    *FIT_COLUMNS[4:11],
    "onset_s",
    "platform_lag_s",
    "legs_rms_deg",
    "trunk_rms_deg",
    "head_rms_deg",
)


def write_truth_table(path: str | os.PathLike, rows: Iterable[Mapping]) -> None:
    """Write a synthetic cohort's ground truth, one row per trial."""
    write_rows(path, TRUTH_COLUMNS, rows)


def read_truth_table(path: str | os.PathLike) -> list[dict[str, str]]:
    """A ground-truth table's rows (strings), its columns checked."""
    return read_table(path, TRUTH_COLUMNS)


#: Two sample-sheet amplitudes on the same grid step of this size (deg) are one amplitude.
AMPLITUDE_TOL_DEG = 1e-6

#: Columns of a sample sheet as the generator writes it (a user's sheet may also have
#: ``exclude``, and needs only ``subject, vision, amplitude_deg, path``).
SHEET_COLUMNS: tuple[str, ...] = ("subject", "vision", "amplitude_deg", "trial", "path")
SHEET_OPTIONAL: tuple[str, ...] = ("trial", "exclude")


def write_sample_sheet(path: str | os.PathLike, rows: Iterable[Mapping]) -> None:
    """Write a sample sheet (:data:`SHEET_COLUMNS`); paths relative to the sheet."""
    write_rows(path, SHEET_COLUMNS, rows)


#: ``exclude`` values that mean "not excluded" and "excluded, no reason given" (compared
#: without regard to case); any other text excludes the trial with that text as reason.
NOT_EXCLUDED = ("", "no", "false", "0", "n", "off")
EXCLUDED_WITHOUT_REASON = ("yes", "true", "1", "y", "on")


def exclusion_of(value: str) -> str:
    """A sheet's ``exclude`` cell as the trial's exclusion: ``""`` (not excluded),
    ``"yes"`` (excluded, no reason given) or the reason."""
    v = " ".join(str(value).split())
    if v.lower() in NOT_EXCLUDED:
        return ""
    if v.lower() in EXCLUDED_WITHOUT_REASON:
        return "yes"
    return v


@dataclass(frozen=True)
class SheetRow:
    """One row of a sample sheet.

    ``exclude`` is ``""`` (not excluded), ``"yes"`` (excluded without a reason) or the
    reason (:func:`exclusion_of`); ``where`` is ``sheet:line``, for messages."""

    subject: str
    vision: str
    amplitude_deg: float
    path: Path
    trial: int
    exclude: str
    where: str = ""

    @property
    def trial_id(self) -> str:
        """Stable identifier used in file names (:func:`trial_id`)."""
        return trial_id(self.subject, self.vision, self.amplitude_deg, self.trial)


def read_sample_sheet(path: str | os.PathLike, check_paths: bool = True) -> list[SheetRow]:
    """Read and validate a sample sheet.

    A row's ``path`` is relative to the sheet and must stay inside the sheet's folder as
    written (a folder there may be a symbolic link to the data elsewhere); it is returned
    as given, not resolved.

    Raises
    ------
    ValueError
        Naming the sheet and row: missing columns, a vision other than EO/EC, a
        non-positive or non-numeric amplitude, a non-integer trial, duplicate
        (subject, vision, amplitude, trial), subjects that differ only in case, a name
        that cannot be a file name, a path outside the sheet's folder or that does not
        exist.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: sample sheet does not exist")
    lines = [ln.rstrip("\r") for ln in path.read_text(encoding="utf-8-sig").split("\n")]
    numbered = [(i, ln) for i, ln in enumerate(lines, 1) if ln.strip() and not ln.startswith("#")]
    if not numbered:
        raise ValueError(f"{path}: empty sample sheet")
    header = [h.strip() for h in numbered[0][1].split("\t")]
    need = [c for c in SHEET_COLUMNS if c not in SHEET_OPTIONAL]
    missing = [c for c in need if c not in header]
    if missing:
        raise ValueError(f"{path}: sample sheet lacks column(s) {missing}; found {header}")
    unknown = sorted(set(header) - {*need, *SHEET_OPTIONAL})
    if unknown:
        raise ValueError(f"{path}: unknown sample-sheet column(s) {unknown}")
    base = Path(os.path.abspath(path.parent))
    rows: list[SheetRow] = []
    seen: dict[tuple, int] = {}
    ids: dict[str, int] = {}
    spelled: dict[str, tuple[str, int]] = {}
    for ln_no, ln in numbered[1:]:
        parts = [p.strip() for p in ln.split("\t")]
        parts += [""] * (len(header) - len(parts))
        if len(parts) > len(header):
            raise ValueError(f"{path}:{ln_no}: {len(parts)} fields, the header has {len(header)}")
        r = dict(zip(header, parts, strict=True))
        where = f"{path}:{ln_no}"
        if not r["subject"]:
            raise ValueError(f"{where}: subject is empty")
        check_name(r["subject"], f"{where}: subject")
        first = spelled.setdefault(r["subject"].casefold(), (r["subject"], ln_no))
        if first[0] != r["subject"]:
            raise ValueError(
                f"{where}: subject {r['subject']!r} differs only in case from {first[0]!r} "
                f"of row {first[1]}; on a case-insensitive file system their files would "
                "overwrite each other (spell a subject one way)"
            )
        if r["vision"] not in ("EO", "EC"):
            raise ValueError(f"{where}: vision must be EO or EC, got {r['vision']!r}")
        try:
            amp = float(r["amplitude_deg"])
        except ValueError:
            raise ValueError(
                f"{where}: amplitude_deg {r['amplitude_deg']!r} is not a number"
            ) from None
        if not (math.isfinite(amp) and amp > 0):
            raise ValueError(f"{where}: amplitude_deg must be positive, got {amp}")
        tr = r.get("trial", "") or "1"
        try:
            trial = int(tr)
        except ValueError:
            raise ValueError(f"{where}: trial {tr!r} is not an integer") from None
        # amplitudes within AMPLITUDE_TOL_DEG are one amplitude (1 and 1.0000001)
        key = (r["subject"], r["vision"], round(amp / AMPLITUDE_TOL_DEG), trial)
        if key in seen:
            raise ValueError(
                f"{where}: duplicate of row {seen[key]} (subject {key[0]}, {key[1]}, "
                f"{amp:g} deg, trial {trial}; amplitudes within {AMPLITUDE_TOL_DEG:g} deg "
                "are the same)"
            )
        seen[key] = ln_no
        tid = trial_id(r["subject"], r["vision"], amp, trial)
        if tid in ids:  # a collision of the file names: never let one trial vanish
            raise ValueError(
                f"{where}: trial id {tid!r} is also that of row {ids[tid]}; the two rows would "
                "write the same files"
            )
        ids[tid] = ln_no
        if not r["path"]:
            raise ValueError(f"{where}: path is empty")
        # the path as written: a symbolic link below the sheet's folder is the user's own
        # layout; only a path that leaves the folder by its own words is refused
        p = Path(os.path.normpath(base / r["path"]))
        if not p.is_relative_to(base):
            raise ValueError(
                f"{where}: trial file {r['path']!r} lies outside the sample sheet's folder "
                f"{base}; put the trials beside or below their sheet"
            )
        if check_paths and not p.exists():
            raise ValueError(f"{where}: trial file {r['path']!r} does not exist (looked at {p})")
        excl = exclusion_of(r.get("exclude", ""))
        rows.append(SheetRow(r["subject"], r["vision"], amp, p, trial, excl, where))
    if not rows:
        raise ValueError(f"{path}: sample sheet has no rows")
    return rows


# ------------------------------------------------------------------ recordings
#: Rows after a raw file's ``#`` header (the column row included) that identify its
#: recording: two recordings are never alike to the micrometre for 5 s.
FINGERPRINT_ROWS = 500


@dataclass(frozen=True)
class Fingerprint:
    """Content hashes of a raw trial file: ``content`` of its bytes (what reruns its
    trial), ``data`` of its first :data:`FINGERPRINT_ROWS` rows after the ``#`` header
    lines, decompressed, a byte-order mark and CR line ends dropped (two files with the
    same ``data`` hold the same recording: a copy, with or without its header)."""

    content: str
    data: str


def fingerprint(path: str | os.PathLike) -> Fingerprint:
    """The :class:`Fingerprint` of a raw trial file (format v1, gzipped or not; a C3D
    file, or a file that cannot be decompressed, by its bytes alone: its reader names
    the damage).  Reads the file once and decompresses only its first rows."""
    import hashlib

    path = Path(path)
    raw = path.read_bytes()
    content = hashlib.sha256(raw).hexdigest()[:32]
    if path.suffix.lower() == ".c3d":
        return Fingerprint(content, content)
    head = _first_rows(raw) if path.suffix == ".gz" else raw
    if head is None:
        return Fingerprint(content, content)
    pos = _header_end(head)
    pos = len(head) if pos is None else pos
    rows = head[pos:].split(b"\n", FINGERPRINT_ROWS)[:FINGERPRINT_ROWS]
    body = b"\n".join(r[:-1] if r.endswith(b"\r") else r for r in rows)
    if not body.strip():  # no data to compare: the file is its own
        return Fingerprint(content, content)
    return Fingerprint(content, hashlib.sha256(body).hexdigest()[:32])


def _first_rows(gz: bytes, chunk: int = 1 << 16) -> bytes | None:
    """The decompressed start of a gzip stream (every member), up to the header and
    :data:`FINGERPRINT_ROWS` rows after it; None if it is not gzip."""
    out = bytearray()
    data = gz
    while data:
        d = zlib.decompressobj(wbits=31)
        try:
            for k in range(0, len(data), chunk):
                out += d.decompress(data[k : k + chunk])
                if d.eof or _enough_rows(out):
                    break
        except zlib.error:
            return None
        if _enough_rows(out) or not d.eof:
            break
        data = d.unused_data
    return bytes(out)


def _header_end(buf: bytes | bytearray) -> int | None:
    """Offset of the first line after the leading ``#`` lines (a byte-order mark
    skipped), or None while the header goes on past ``buf``."""
    pos = 3 if buf.startswith(b"\xef\xbb\xbf") else 0
    while buf.startswith(b"#", pos):
        nl = buf.find(b"\n", pos)
        if nl < 0:
            return None
        pos = nl + 1
    return pos if pos < len(buf) else None


def _enough_rows(buf: bytearray) -> bool:
    pos = _header_end(buf)
    return pos is not None and buf.count(b"\n", pos) >= FINGERPRINT_ROWS


def check_unique_recordings(rows: Iterable[tuple[str, str, Fingerprint]]) -> None:
    """One recording, one trial: ``rows`` are ``(where, path, fingerprint)`` of the
    trials to analyse (``where`` names the sheet row); two with the same file, or the
    same data after the header, are a ValueError naming both rows."""
    by_data: dict[str, tuple[str, str]] = {}
    for where, p, fp in rows:
        if fp.data in by_data:
            w0, p0 = by_data[fp.data]
            if os.path.realpath(p) == os.path.realpath(p0):
                how = f"the same file as {w0}"
            else:
                how = f"the same recording (the same data after the header) as {w0}"
            raise ValueError(
                f"{where}: trial file {p} is {how} ({p0}); one recording is one trial "
                "(a copy filed as another subject or condition would be counted twice)"
            )
        by_data[fp.data] = (where, p)


def check_output_path(
    out: str | os.PathLike, inputs: Iterable[str | os.PathLike], what: str
) -> None:
    """An output path must be a new or a regular file that is none of ``inputs``: a
    write goes to a temporary name renamed onto it, which would replace a symbolic link,
    a pipe or a device by a plain file (or overwrite an input).  ValueError naming
    ``what`` (the option or argument) and the path."""
    out = Path(out)
    if out.is_symlink():
        raise ValueError(f"{what} {out}: is a symbolic link; give the file itself")
    if out.exists() and not out.is_file():
        raise ValueError(f"{what} {out}: not a regular file (a directory, pipe or device)")
    for i in inputs:
        i = Path(i)
        if not i.exists():
            continue
        if (out.exists() and os.path.samefile(i, out)) or i.resolve() == out.resolve():
            raise ValueError(f"{what} {out}: is the input {i}; give another output")


def check_input_file(path: str | os.PathLike, what: str = "") -> None:
    """An input read whole must be a regular file: ``/dev/zero`` or a pipe would be
    read for ever (ValueError naming it)."""
    p = Path(path)
    if p.exists() and not p.is_file():
        raise ValueError(f"{what}{' ' if what else ''}{p}: not a regular file (a directory, "
                         "pipe or device)")  # fmt: skip
