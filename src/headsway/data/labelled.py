"""Readers of labelled-marker exports: Vicon Nexus CSV, Qualisys (QTM) TSV and C3D.

Each file holds any number of labelled points; ``raw_format.markers`` maps the project's
nine marker roles (1-3 head, 4-6 upper chest, 7 hip, 8-9 knees) to the file's labels
(default ``m1`` ... ``m9``; a Vicon label ``Subject:LFHD`` matches ``LFHD``).  The platform
tilt comes from an analog channel of a C3D file (``c3d_platform``, low-pass filtered and
sampled at the frame times: :func:`resample_analog`) or from two or more markers on the
platform (``platform_markers``: :func:`platform_from_markers`).  Units and axes follow
:class:`headsway.data.raw.RawFormat` as for a format-v1 file.

* **Vicon Nexus CSV** (a "Trajectories" block): the block's name, the frame rate, a row of
  labels (each over its X, Y, Z columns), ``Frame,Sub Frame,X,Y,Z,...``, a row of units,
  then one row per frame; a missing sample is an empty field.  Other blocks (``Devices``,
  ``Model Outputs``) are skipped.
* **Qualisys TSV** (QTM's 3D export): ``KEY<TAB>value`` lines (``FREQUENCY``,
  ``MARKER_NAMES``, ...), an optional ``Frame Time <label> X ...`` row, one row per frame;
  QTM writes a missing sample as ``0, 0, 0`` (or empty, or NaN), read as missing.
* **C3D** (ezc3d): POINT:LABELS, POINT:RATE and POINT:UNITS; ANALOG channels.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..formats.files import open_text
from .raw import AXES, MARKERS, RawFormat, RawTrial, check_overflow

__all__ = [
    "platform_from_markers",
    "read_c3d",
    "read_qualisys_tsv",
    "read_vicon_csv",
    "resample_analog",
]


#: How long the platform is taken to be at rest at a record's start (s): the reference of
#: a marker-tracked tilt (the lab's trials start with 2 s of rest).
REST_S = 0.25

#: The default raw format (frozen: safe as a default argument).
DEFAULT_FORMAT = RawFormat()


def _find(path: Path, labels: Sequence[str], want: str, what: str) -> int:
    """Index of label ``want`` (or of ``Subject:want``) among the file's ``labels``."""
    hits = [i for i, lab in enumerate(labels) if lab == want or lab.rsplit(":", 1)[-1] == want]
    if len(hits) != 1:
        shown = list(labels[:20]) + (["..."] if len(labels) > 20 else [])
        say = "not among" if not hits else f"{len(hits)} times among"
        raise ValueError(
            f"{path}: {what} (label {want!r}) {say} the file's labels {shown}; map the roles "
            "to your labels in raw_format.markers"
        )
    return hits[0]


def platform_from_markers(
    points_mm: np.ndarray, t_s: np.ndarray, rest_s: float = REST_S
) -> np.ndarray:
    """The platform's tilt (deg; positive tips the body forward: the front edge down)
    from markers on it, shape (frames, markers >= 2, 3) in the lab frame, at times ``t_s``.

    The platform turns about the lab's y axis, so its markers' x-z positions lie on a line
    whose inclination changes by the tilt: per frame, the principal direction of the
    markers' x-z positions, ``theta = atan2(2 c_xz, c_xx - c_zz) / 2``, and the tilt is
    ``-(theta - theta_0)``, ``theta_0`` the median over the record's first ``rest_s``
    seconds (the platform at rest before the stimulus, as in the lab's protocol; its
    markers need not be level).  NaN where a marker is missing."""
    xz = points_mm[..., [0, 2]]
    c = xz - np.nanmean(xz, axis=1, keepdims=True)
    cxx = np.sum(c[..., 0] ** 2, axis=1)
    czz = np.sum(c[..., 1] ** 2, axis=1)
    cxz = np.sum(c[..., 0] * c[..., 1], axis=1)
    theta = 0.5 * np.arctan2(2.0 * cxz, cxx - czz)
    theta[np.any(np.isnan(xz), axis=(1, 2))] = np.nan
    rest = theta[(t_s <= t_s[0] + rest_s) & np.isfinite(theta)]
    if rest.size == 0:
        return np.full(theta.shape, np.nan)
    return -np.degrees(theta - np.median(rest))


def resample_analog(analog: np.ndarray, per_frame: int, n_frames: int) -> np.ndarray:
    """An analog channel recorded ``per_frame`` samples per point frame, at the frames:
    a linear-phase low-pass (Hann-windowed sinc, cut-off at 0.4 of the frame rate) so that
    nothing above the frames' Nyquist frequency folds into the tilt, then the sample at
    each frame's time (C3D: a frame's first analog sample)."""
    x = np.asarray(analog, float)
    if per_frame <= 1:
        return x[:n_frames].copy()
    half = 4 * per_frame
    k = np.arange(-half, half + 1)
    cut = 0.4 / per_frame  # cycles per analog sample
    h = 2 * cut * np.sinc(2 * cut * k) * np.hanning(2 * half + 3)[1:-1]
    h /= h.sum()
    padded = np.concatenate([np.full(half, x[0]), x, np.full(half, x[-1])])
    y = np.convolve(padded, h, mode="valid")
    return y[::per_frame][:n_frames]


def _assemble(
    path: Path,
    fmt: RawFormat,
    labels: Sequence[str],
    points: np.ndarray,
    t_s: np.ndarray,
    unit: str,
    platform: np.ndarray | None,
) -> RawTrial:
    """A labelled file's points (frames, labels, 3; file units and axes) as a raw trial."""
    scale = {"mm": 1.0, "m": 1000.0}
    unit = fmt.units or unit
    if unit not in scale:
        raise ValueError(f"{path}: point units {unit!r}; set raw_format.units to mm or m")
    roles = [_find(path, labels, fmt.markers.get(k, f"m{k}"), f"marker {k}") for k in MARKERS]
    with np.errstate(over="ignore"):
        scaled = points * scale[unit]
    check_overflow(
        path, points[:, roles], scaled[:, roles], unit,
        lambda mi, ai: f"{labels[roles[mi]]} {AXES[ai]}",
    )  # fmt: skip
    lab = fmt.to_lab(scaled)
    if fmt.platform_markers:
        on = [_find(path, labels, m, "platform marker") for m in fmt.platform_markers]
        platform = platform_from_markers(lab[:, on], t_s)
    elif platform is None:
        raise ValueError(
            f"{path}: no platform tilt: name two or more markers on the platform "
            "(raw_format.platform_markers) or, in a C3D file, its analog channel "
            "(raw_format.c3d_platform)"
        )
    return RawTrial(t_s, platform, lab[:, roles], None, {"units": "mm"}, str(path))


def _floats(cells: Sequence[str], path: Path, line: int) -> np.ndarray:
    out = np.empty(len(cells))
    for j, c in enumerate(cells):
        c = c.strip()
        try:
            out[j] = float(c) if c else np.nan
        except ValueError:
            raise ValueError(f"{path}:{line}: {c!r} is not a number") from None
    return out


def _text_lines(path: Path) -> list[str]:
    try:
        with open_text(path) as f:
            return f.read().splitlines()
    except (OSError, EOFError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot be read as (gzipped) UTF-8 text: {exc}") from exc


def read_vicon_csv(path: str | os.PathLike, fmt: RawFormat = DEFAULT_FORMAT) -> RawTrial:
    """Read the "Trajectories" block of a Vicon Nexus CSV export (module docstring)."""
    path = Path(path)
    lines = _text_lines(path)
    try:
        i = next(j for j, ln in enumerate(lines) if ln.split(",")[0].strip() == "Trajectories")
    except StopIteration:
        raise ValueError(f"{path}: no 'Trajectories' block (a Vicon Nexus CSV export)") from None
    if len(lines) < i + 6:
        raise ValueError(f"{path}: the Trajectories block ends before its first frame")
    try:
        rate = float(lines[i + 1].split(",")[0])
    except ValueError:
        raise ValueError(
            f"{path}:{i + 2}: the frame rate {lines[i + 1]!r} is not a number"
        ) from None
    names = lines[i + 2].split(",")
    head = [h.strip() for h in lines[i + 3].split(",")]
    if head[:2] != ["Frame", "Sub Frame"]:
        raise ValueError(f"{path}:{i + 4}: expected 'Frame,Sub Frame,X,Y,Z,...', got {head[:5]}")
    starts = [c for c in range(2, len(names)) if names[c].strip()]
    labels = [names[c].strip() for c in starts]
    units = [u.strip() for u in lines[i + 4].split(",")]
    rows = []
    for j in range(i + 5, len(lines)):
        if not lines[j].strip(","):
            break  # the block's end: a blank line before the next block
        cells = lines[j].split(",")
        if len(cells) < len(head):
            raise ValueError(f"{path}:{j + 1}: {len(cells)} fields, the block has {len(head)}")
        rows.append(_floats(cells[: len(head)], path, j + 1))
    if len(rows) < 2:
        raise ValueError(f"{path}: fewer than 2 frames in the Trajectories block")
    data = np.array(rows)
    points = np.stack([data[:, c : c + 3] for c in starts], axis=1)
    t = (data[:, 0] - 1.0) / rate  # frames count from 1; a trajectory's sub frame is 0
    unit = units[starts[0]] if starts and starts[0] < len(units) else "mm"
    return _assemble(path, fmt, labels, points, t, unit, None)


def read_qualisys_tsv(path: str | os.PathLike, fmt: RawFormat = DEFAULT_FORMAT) -> RawTrial:
    """Read a Qualisys QTM 3D TSV export (module docstring)."""
    path = Path(path)
    lines = _text_lines(path)
    keys: dict[str, list[str]] = {}
    i = 0
    while i < len(lines):
        cells = lines[i].split("\t")
        first = cells[0].strip()
        if not first or first == "Frame" or first[0] in "+-.0123456789":
            break
        keys[first] = [c.strip() for c in cells[1:]]
        i += 1
    try:
        rate = float(keys["FREQUENCY"][0])
        labels = [m for m in keys["MARKER_NAMES"] if m]
    except (KeyError, IndexError, ValueError):
        raise ValueError(
            f"{path}: a Qualisys TSV export needs its FREQUENCY and MARKER_NAMES lines"
        ) from None
    head = lines[i].split("\t") if i < len(lines) and lines[i].startswith("Frame") else None
    body = lines[i + (head is not None) :]
    rows = [_floats(ln.split("\t"), path, i + 1 + (head is not None) + j)
            for j, ln in enumerate(body) if ln.strip()]  # fmt: skip
    if len(rows) < 2 or len({r.size for r in rows}) != 1:
        raise ValueError(f"{path}: fewer than 2 frames, or frames of different lengths")
    data = np.array(rows)
    lead = data.shape[1] - 3 * len(labels)
    if lead not in (0, 1, 2):
        raise ValueError(f"{path}: {data.shape[1]} columns for {len(labels)} markers")
    points = data[:, lead:].reshape(len(data), len(labels), 3)
    points[np.all(points == 0.0, axis=2)] = np.nan  # QTM's missing sample
    t = data[:, 1] if lead == 2 else np.arange(len(data)) / rate
    return _assemble(path, fmt, labels, points, t, "mm", None)


def read_c3d(path: str | os.PathLike, fmt: RawFormat = DEFAULT_FORMAT) -> RawTrial:
    """Read a C3D file with ezc3d (module docstring); point units from POINT:UNITS."""
    path = Path(path)
    import ezc3d  # a declared dependency, loaded by the trials that are C3D only

    try:
        c = ezc3d.c3d(str(path))
    except Exception as exc:  # ezc3d raises plain RuntimeError/IOError for bad files
        raise ValueError(f"{path}: not a readable C3D file: {exc}") from exc
    par = c["parameters"]
    labels = [str(s).strip() for s in par["POINT"]["LABELS"]["value"]]
    pts = np.asarray(c["data"]["points"], float)  # (4, points, frames)
    rate = float(par["POINT"]["RATE"]["value"][0])
    n = pts.shape[2]
    points = np.transpose(pts[:3], (2, 1, 0)).copy()
    if pts.shape[0] > 3:  # ezc3d marks a missing point NaN; a residual < 0 says so too
        points[np.transpose(pts[3], (1, 0)) < 0] = np.nan
    units = par["POINT"].get("UNITS", {"value": []})["value"]
    unit = str(units[0]).strip() if len(units) else "mm"
    platform = None
    if fmt.c3d_platform is not None and not fmt.platform_markers:
        alab = [str(s).strip() for s in par["ANALOG"]["LABELS"]["value"]]
        if fmt.c3d_platform not in alab:
            raise ValueError(f"{path}: analog channel {fmt.c3d_platform!r} not among {alab}")
        analog = np.asarray(c["data"]["analogs"], float)[0, alab.index(fmt.c3d_platform), :]
        per_frame = max(round(analog.size / n), 1)
        platform = resample_analog(analog, per_frame, n) * fmt.c3d_platform_scale
    return _assemble(path, fmt, labels, points, np.arange(n) / rate, unit, platform)
