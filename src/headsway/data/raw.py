"""Raw trial files: format v1, and the dispatch to the labelled exports.

Raw trial format v1 (one file per trial, UTF-8 TSV, optionally gzipped)::

    # subject: S01            optional leading comment lines "# key: value"
    # vision: EO              (subject, vision, amplitude_deg, units; others kept)
    # amplitude_deg: 1.0
    # units: mm               mm (default) or m
    time_s  platform_deg  m1_x  m1_y  m1_z  ...  m9_x  m9_y  m9_z  [command_deg]

``time_s`` strictly increasing (may be irregular), ``platform_deg`` the measured platform
tilt, ``m{k}_{x,y,z}`` marker k = 1..9 (1-3 head, 4-6 upper chest, 7 hip, 8-9 knees) in
the lab frame: x anterior, y left, z up, origin on the platform's rotation axis in the
mid-sagittal plane.  A missing sample is an empty field or ``NaN``.  An optional
``command_deg`` column (the platform's command, as logged) lets the platform's lag be
measured.  :class:`RawFormat` renames columns, converts units and permutes or flips axes,
so another lab's export reads without conversion.  Vicon Nexus CSV, Qualisys TSV and C3D
files are read by :mod:`headsway.data.labelled` (:func:`raw_kind` tells them apart); the
sample sheet is :mod:`headsway.formats.sheets`'.
"""

from __future__ import annotations

import math
import os
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..formats.files import open_text
from ..formats.rows import parse_header
from .time_units import check_time_unit

__all__ = [
    "MARKERS",
    "RawFormat",
    "RawTrial",
    "check_format",
    "check_overflow",
    "raw_kind",
    "read_raw_trial",
    "write_raw_trial",
]

#: Marker numbers and their places (paper Fig. 4).
MARKERS = {
    1: "head",
    2: "head",
    3: "head",
    4: "chest",
    5: "chest",
    6: "chest",
    7: "hip",
    8: "knee",
    9: "knee",
}
AXES = ("x", "y", "z")


def _canonical_columns() -> list[str]:
    cols = ["time_s", "platform_deg"]
    for k in MARKERS:
        cols += [f"m{k}_{a}" for a in AXES]
    return cols


@dataclass(frozen=True)
class RawFormat:
    """How to read another lab's raw export as format v1.

    Attributes
    ----------
    rename
        Canonical column name -> the file's column name (e.g. ``{"m1_x": "HEAD1_X"}``).
    units
        ``"mm"`` or ``"m"``; ``None`` takes the file's ``# units:`` key (default mm).
    axes
        Lab axis -> file axis with an optional sign, e.g. ``{"x": "-y", "y": "x", "z": "z"}``.
    markers
        For the labelled formats (Vicon CSV, Qualisys TSV, C3D): marker number -> the
        file's label (default ``m1`` ... ``m9``).
    platform_markers
        For the labelled formats: the labels of two or more markers on the platform, whose
        geometry gives its tilt (:func:`headsway.data.labelled.platform_from_markers`).
    c3d_platform
        For C3D: analog channel label of the platform tilt (degrees x ``c3d_platform_scale``).
    c3d_platform_scale
        Scale of that channel to degrees.
    """

    rename: Mapping[str, str] = field(default_factory=dict)
    units: str | None = None
    axes: Mapping[str, str] = field(default_factory=lambda: {"x": "x", "y": "y", "z": "z"})
    markers: Mapping[int, str] = field(default_factory=dict)
    platform_markers: tuple[str, ...] = ()
    c3d_platform: str | None = None
    c3d_platform_scale: float = 1.0

    def __post_init__(self) -> None:
        if self.units not in (None, "mm", "m"):
            raise ValueError(f"raw format units must be 'mm' or 'm', got {self.units!r}")
        src = [a.lstrip("+-") for a in self.axes.values()]
        if sorted(self.axes) != list(AXES) or sorted(src) != list(AXES):
            raise ValueError(
                f"raw format axes must map each of x, y, z to one of x, y, z (with an "
                f"optional sign), got {dict(self.axes)}"
            )
        unknown = sorted(set(self.rename) - set(_canonical_columns()) - {"command_deg"})
        if unknown:
            raise ValueError(f"raw format rename: unknown canonical column(s) {unknown}")
        roles = sorted(set(self.markers) - set(MARKERS))
        if roles:
            raise ValueError(f"raw format markers: no marker {roles}; the roles are 1-9")
        if len(self.platform_markers) == 1:
            raise ValueError("raw format platform_markers: name two or more markers")

    @classmethod
    def from_mapping(cls, spec: Mapping | None) -> RawFormat:
        spec = dict(spec or {})
        allowed = {
            "rename", "units", "axes", "markers", "platform_markers", "c3d_platform",
            "c3d_platform_scale",
        }  # fmt: skip
        if "c3d_labels" in spec:
            raise ValueError("raw format: c3d_labels is now called markers (any labelled format)")
        unknown = sorted(set(spec) - allowed)
        if unknown:
            raise ValueError(f"raw format: unknown key(s) {unknown}; allowed {sorted(allowed)}")
        if "markers" in spec:
            spec["markers"] = {int(k): str(v) for k, v in spec["markers"].items()}
        if "platform_markers" in spec:
            spec["platform_markers"] = tuple(str(m) for m in spec["platform_markers"])
        return cls(**spec)

    def to_lab(self, xyz_file: np.ndarray) -> np.ndarray:
        """Permute and flip the last axis (file x, y, z) into the lab frame."""
        out = np.empty_like(xyz_file)
        for i, a in enumerate(AXES):
            src = self.axes[a]
            sign = -1.0 if src.startswith("-") else 1.0
            out[..., i] = sign * xyz_file[..., AXES.index(src.lstrip("+-"))]
        return out


@dataclass(frozen=True)
class RawTrial:
    """A raw trial in the lab frame.

    Attributes
    ----------
    t_s
        Sample times (strictly increasing, possibly irregular).
    platform_deg
        Measured platform tilt (NaN where missing).
    markers_mm
        Marker positions, shape (samples, 9, 3), mm, NaN where missing.
    command_deg
        The platform's logged command, or None.
    meta
        Header keys.
    source
        The file it came from.
    """

    t_s: np.ndarray
    platform_deg: np.ndarray
    markers_mm: np.ndarray
    command_deg: np.ndarray | None
    meta: dict
    source: str


def _header(path: Path, lines: list[str], i: int, fmt: RawFormat) -> tuple[list[str], dict]:
    """The header row ``lines[i]`` and the file's name of each canonical column, checked:
    every column ``fmt`` names is there, none twice (ValueError naming the file)."""
    if i >= len(lines):
        raise ValueError(f"{path}: no header row")
    header = [h.strip() for h in lines[i].rstrip("\r").split("\t")]
    want = {c: fmt.rename.get(c, c) for c in _canonical_columns()}
    missing = [
        f"{c}" + (f" (as {w!r})" if w != c else "") for c, w in want.items() if w not in header
    ]
    if missing:
        raise ValueError(
            f"{path}: missing column(s) {', '.join(missing)}; the header has "
            f"{header[:12]}{' ...' if len(header) > 12 else ''}"
        )
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise ValueError(f"{path}: duplicate column(s) {dup}")
    return header, want


def check_format(path: str | os.PathLike, fmt: RawFormat = RawFormat(), rows: int = 200) -> None:
    """Check a raw file's header and first ``rows`` data rows against ``fmt`` (the
    columns it names, no duplicates, a time column in seconds) without reading the rest:
    the workflow runs it on the first file of each cohort at start-up, so that a wrong
    ``raw_format`` stops the run before any job instead of failing (or excluding) every
    trial.  Damage further into a file is the trial's own business (ingestion).

    Raises
    ------
    ValueError
        Naming the file and what does not match.
    """
    path = Path(path)
    if raw_kind(path) != "v1":  # a labelled export: read it whole (its labels, its units)
        read_raw_trial(path, fmt)
        return
    lines: list[str] = []
    try:
        with open_text(path) as f:
            for line in f:
                lines.append(line.rstrip("\n"))
                if not line.startswith("#"):
                    break
            for _ in range(rows):
                line = f.readline()
                if not line:
                    break
                lines.append(line.rstrip("\n"))
    except (OSError, EOFError, zlib.error, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot be read as (gzipped) UTF-8 text: {exc}") from exc
    _, i = parse_header(lines)
    header, want = _header(path, lines, i, fmt)
    k = header.index(want["time_s"])
    t = []
    for ln in lines[i + 1 :]:
        cells = ln.split("\t")
        try:
            t.append(float(cells[k]))
        except (IndexError, ValueError):
            break  # damage: ingestion names it
    if len(t) >= 2:
        check_time_unit(str(path), np.asarray(t), whole=False)


#: The reader of each labelled format (:mod:`headsway.data.labelled`).
_READERS = {"c3d": "read_c3d", "vicon": "read_vicon_csv", "qualisys": "read_qualisys_tsv"}


def raw_kind(path: str | os.PathLike) -> str:
    """Which raw format a file is: ``c3d`` (by its suffix), ``vicon`` (a Nexus CSV: a
    ``Trajectories`` or ``Devices`` block), ``qualisys`` (a QTM TSV: ``NO_OF_FRAMES``
    first) or ``v1``, from its first line."""
    path = Path(path)
    if path.suffix.lower() == ".c3d":
        return "c3d"
    try:
        with open_text(path) as f:
            first = f.readline()
    except (OSError, EOFError, zlib.error, UnicodeDecodeError):
        return "v1"  # the v1 reader says what is wrong with it
    word = first.lstrip("\ufeff").split(",")[0].split("\t")[0].strip()
    if word in ("Trajectories", "Devices"):
        return "vicon"
    if word == "NO_OF_FRAMES":
        return "qualisys"
    return "v1"


def read_raw_trial(path: str | os.PathLike, fmt: RawFormat = RawFormat()) -> RawTrial:
    """Read a raw trial file: format v1 (TSV/TSV.gz), or a labelled export (Vicon Nexus
    CSV, Qualisys TSV, C3D: :mod:`headsway.data.labelled`), recognised by
    :func:`raw_kind`.

    Raises
    ------
    ValueError
        Naming the file, and the line, column or time where it applies: unreadable or
        truncated file, missing or renamed columns, non-numeric fields, a time column
        that does not increase.
    FileNotFoundError
        If the file does not exist.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    kind = raw_kind(path)
    if kind != "v1":
        from . import labelled  # the labelled formats' module: it builds on this one

        return getattr(labelled, _READERS[kind])(path, fmt)
    try:
        with open_text(path) as f:
            text = f.read()
    except (OSError, EOFError, zlib.error, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot be read as (gzipped) UTF-8 text: {exc}") from exc
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    elif lines:
        raise ValueError(
            f"{path}:{len(lines)}: the last line has no line end: the file is truncated"
        )
    meta, i = parse_header(lines)
    header, want = _header(path, lines, i, fmt)
    cmd_name = fmt.rename.get("command_deg", "command_deg")
    rows = lines[i + 1 :]
    if len(rows) < 2:
        raise ValueError(f"{path}: fewer than 2 data rows")
    n_col = len(header)
    data = _parse_fast(rows, n_col)
    if data is None:  # something unusual: the careful parser says what and where
        data = _parse_careful(rows, header, path, i)
    col = {h: data[:, k] for k, h in enumerate(header)}
    t = col[want["time_s"]]
    if np.any(np.isnan(t)):
        j = int(np.flatnonzero(np.isnan(t))[0])
        raise ValueError(f"{path}:{i + 2 + j}: time_s is missing")
    dt = np.diff(t)
    if np.any(dt <= 0):
        j = int(np.flatnonzero(dt <= 0)[0])
        raise ValueError(
            f"{path}:{i + 3 + j}: time_s does not increase ({t[j]:.6f} then {t[j + 1]:.6f} s)"
        )
    markers = np.empty((t.size, len(MARKERS), 3))
    for mi, k in enumerate(MARKERS):
        for ai, a in enumerate(AXES):
            markers[:, mi, ai] = col[want[f"m{k}_{a}"]]
    units = fmt.units or meta.get("units", "mm")
    if units not in ("mm", "m"):
        raise ValueError(f"{path}: units {units!r} must be mm or m")
    scale = 1000.0 if units == "m" else 1.0
    with np.errstate(over="ignore"):
        scaled = markers * scale
    column = lambda mi, ai: want[f"m{MARKERS_LIST[mi]}_{AXES[ai]}"]  # noqa: E731
    check_overflow(path, markers, scaled, units, column, first_line=i + 2)
    markers = fmt.to_lab(scaled)
    meta["units"] = units
    return RawTrial(
        t_s=t,
        platform_deg=col[want["platform_deg"]],
        markers_mm=markers,
        command_deg=col.get(cmd_name),
        meta=meta,
        source=str(path),
    )


MARKERS_LIST = tuple(MARKERS)


def check_overflow(path, markers, scaled, units, column, first_line: int | None = None) -> None:
    """A coordinate that becomes infinite in mm (1e307 m) is a damaged value, never a gap
    to fill: a ValueError naming the file, line and column."""
    bad = np.isinf(scaled) & np.isfinite(markers)
    if bad.any():
        j, mi, ai = (int(x) for x in np.argwhere(bad)[0])
        line = f":{first_line + j}" if first_line is not None else f" (frame {j + 1})"
        raise ValueError(
            f"{path}{line}: column {column(mi, ai)}: {markers[j, mi, ai]:g} {units} overflows "
            "when converted to mm (beyond any float): a damaged value"
        )


def _parse_fast(rows: list[str], n_col: int) -> np.ndarray | None:
    """All rows at C speed (numpy's loadtxt), or None if any row is unusual."""
    try:
        data = np.loadtxt(rows, delimiter="\t", ndmin=2, dtype=float)
    except ValueError:
        return None
    if data.shape != (len(rows), n_col) or np.isinf(data).any():
        return None
    return data


def _parse_careful(rows: list[str], header: list[str], path: Path, i: int) -> np.ndarray:
    n_col = len(header)
    data = np.empty((len(rows), n_col))
    for j, ln in enumerate(rows):
        parts = ln.rstrip("\r").split("\t")
        if len(parts) != n_col:
            raise ValueError(
                f"{path}:{i + 2 + j}: {len(parts)} fields, the header has {n_col}"
                + (" (truncated file?)" if j == len(rows) - 1 else "")
            )
        for c, p in enumerate(parts):
            p = p.strip()
            if p == "" or p.lower() == "nan":
                data[j, c] = np.nan
                continue
            try:
                data[j, c] = float(p)
            except ValueError:
                raise ValueError(
                    f"{path}:{i + 2 + j}: column {header[c]}: {p!r} is not a number"
                ) from None
            if not math.isfinite(data[j, c]):
                raise ValueError(f"{path}:{i + 2 + j}: column {header[c]}: {p!r} is infinite")
    return data


def write_raw_trial(
    path: str | os.PathLike,
    t_s: np.ndarray,
    platform_deg: np.ndarray,
    markers_mm: np.ndarray,
    meta: Mapping,
    command_deg: np.ndarray | None = None,
    decimals: int = 4,
) -> None:
    """Write a raw trial in format v1 (a missing sample as ``nan``), atomically."""
    from ..formats.files import atomic_write

    cols = _canonical_columns() + (["command_deg"] if command_deg is not None else [])
    parts = [t_s[:, None], platform_deg[:, None], markers_mm.reshape(markers_mm.shape[0], -1)]
    fmt = ["%.6f", "%.5f"] + [f"%.{decimals}f"] * (3 * len(MARKERS))
    if command_deg is not None:
        parts.append(command_deg[:, None])
        fmt.append("%.5f")
    data = np.hstack(parts)
    with atomic_write(path) as f:
        for k, v in meta.items():
            f.write(f"# {k}: {v}\n")
        f.write("\t".join(cols) + "\n")
        # one %-format per row: the bytes of np.savetxt, in half its time
        row = "\t".join(fmt)
        f.write("".join([row % tuple(r) + "\n" for r in data.tolist()]))


def _num(v: float, d: int) -> str:
    return "" if not math.isfinite(v) else f"{v:.{d}f}"
