"""Ingestion: a raw trial onto a uniform time base, gaps filled and counted.

Each channel's missing samples are filled by shape-preserving (PCHIP) interpolation
through its valid raw samples, provided no gap is longer than the limit (default 0.1 s);
the filled, possibly irregular series is then resampled to the uniform rate (default
100 Hz) by local cubic interpolation, accurate to ~1e-5 at the stimulated frequencies.  A gap
longer than the limit, or too little data, is a :class:`QualityError`: the trial is
excluded with that reason, not the run stopped.  Coordinates plainly in the wrong unit
are a :class:`DataError` (a wrong setting, which would hit every trial).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from itertools import pairwise

import numpy as np

from .raw import MARKERS, RawTrial
from .time_units import MIN_RECORD_S, TIME_RATE_RANGE_HZ, check_time_unit, short_record_hint

__all__ = [
    "DataError",
    "IngestSettings",
    "Quality",
    "QualityError",
    "UniformTrial",
    "ingest",
    "marker_noise_mm",
]


class DataError(ValueError):
    """Input that cannot be right (wrong units, impossible geometry): fix the setting."""


class QualityError(ValueError):
    """A trial that fails a data-quality check; the workflow excludes it with the reason."""


@dataclass(frozen=True)
class IngestSettings:
    """Ingestion settings.

    Attributes
    ----------
    fs_hz
        Uniform output rate.
    max_gap_s
        Longest gap (time without a valid sample of a channel) that is filled.
    leg_length_range_m, trunk_length_range_m
        Plausible ankle-to-hip and hip-to-chest distances; outside them the units are
        reported as wrong.
    outlier_sigma, outlier_floor_mm, outlier_floor_deg
        A sample whose local cubic-fit residual exceeds ``outlier_sigma`` robust noise
        levels and the floor (mm for markers, deg for the platform) is an outlier: a
        damaged value, which is never passed on silently.
    """

    fs_hz: float = 100.0
    max_gap_s: float = 0.1
    leg_length_range_m: tuple[float, float] = (0.55, 1.25)
    trunk_length_range_m: tuple[float, float] = (0.15, 0.8)
    outlier_sigma: float = 10.0
    outlier_floor_mm: float = 0.5
    outlier_floor_deg: float = 0.02

    def __post_init__(self) -> None:
        if not (math.isfinite(self.fs_hz) and self.fs_hz > 0):
            raise ValueError(f"ingest fs_hz must be positive, got {self.fs_hz}")
        if self.fs_hz > TIME_RATE_RANGE_HZ[1]:
            raise ValueError(
                f"ingest fs_hz must be at most {TIME_RATE_RANGE_HZ[1]:g} Hz (a motion-capture "
                f"rate), got {self.fs_hz:g}"
            )
        if not self.max_gap_s >= 0:
            raise ValueError(f"ingest max_gap_s must be >= 0, got {self.max_gap_s}")


@dataclass(frozen=True)
class UniformTrial:
    """A trial on a uniform time base, gap-free (lab frame, mm, deg)."""

    t_s: np.ndarray
    platform_deg: np.ndarray
    markers_mm: np.ndarray
    command_deg: np.ndarray | None
    meta: dict
    source: str

    @property
    def fs_hz(self) -> float:
        return float(self.meta["fs_hz"])


@dataclass(frozen=True)
class Quality:
    """Per-trial quality record (JSON-friendly)."""

    source: str
    raw_samples: int
    samples: int
    duration_s: float
    raw_rate_hz: float
    filled_gaps: dict[str, int]
    longest_gap_s: dict[str, float]
    marker_noise_mm: dict[str, float]
    platform_pp_deg: float
    leg_length_m: float
    trunk_length_m: float
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open index runs where ``mask`` is True."""
    if not mask.any():
        return []
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def _channel_gaps(t: np.ndarray, x: np.ndarray) -> list[tuple[int, int, float]]:
    """Gaps of one channel: (first missing, one past last missing, duration in s).

    The duration is the time between the valid samples around the gap (to the record's
    end for a gap at an end)."""
    out = []
    for a, b in _runs(~np.isfinite(x)):
        lo = t[a - 1] if a > 0 else t[a]
        hi = t[b] if b < t.size else t[b - 1]
        out.append((int(a), int(b), float(hi - lo)))
    return out


def _window_projectors(t: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray]:
    """Windows of ``window`` consecutive samples and the residual projectors of local
    cubic fits at their real times: ``r = P @ y`` is the fit's residual."""
    n = t.size - window + 1
    idx = np.arange(window)[None, :] + np.arange(n)[:, None]
    tw = t[idx] - t[idx].mean(axis=1, keepdims=True)
    u = tw / np.maximum(np.abs(tw).max(axis=1, keepdims=True), 1e-12)
    V = np.stack([np.ones_like(u), u, u**2, u**3], axis=2)  # (n, w, 4)
    Q, _ = np.linalg.qr(V)  # (n, w, 4) orthonormal basis of the fit
    P = np.eye(window)[None] - np.einsum("nwk,nvk->nwv", Q, Q)
    return idx, P


def marker_noise_mm(
    t: np.ndarray,
    X: np.ndarray,
    window: int = 7,
    max_windows: int = 2000,
    projectors: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Measurement-noise estimates (mm) of coordinates ``X`` (samples x channels).

    Local cubic fits over ``window`` consecutive samples at their real times remove the
    body's motion (to ~0.01 mm for 1 deg sway at 1 Hz); the median residual sum of
    squares over windows without missing samples, divided by the median of chi-square
    with ``window - 4`` degrees of freedom, estimates the noise variance robustly.  At
    most ``max_windows`` evenly spread windows are used.  ``projectors`` are those of
    :func:`_window_projectors` for ``t`` when the caller has them already.
    """
    from ..numerics.core import CHI2_MEDIAN_3, nanmedian

    if window != 7:
        raise ValueError("the noise estimate uses windows of 7 samples (3 residual dof)")
    step = max(1, (t.size - window + 1) // max_windows)
    idx, P = projectors if projectors is not None else _window_projectors(t, window)
    idx, P = idx[::step], P[::step]
    Y = X[idx]  # (n, w, c)
    ok = np.all(np.isfinite(Y), axis=1)  # (n, c)
    R = np.einsum("nwv,nvc->nwc", P, np.where(np.isfinite(Y), Y, 0.0))
    rss = np.where(ok, np.sum(R**2, axis=1), np.nan)
    med = nanmedian(rss, axis=0) if ok.any() else np.full(X.shape[1], np.nan)
    return np.sqrt(med / CHI2_MEDIAN_3)


def ingest(
    raw: RawTrial, settings: IngestSettings = IngestSettings()
) -> tuple[UniformTrial, Quality]:
    """Resample a raw trial to a uniform rate, filling gaps up to ``max_gap_s``.

    Raises
    ------
    QualityError
        A gap longer than the limit (names the file, channel and time range) or too
        short a record.
    DataError
        Segment lengths implausible for the declared units (names both numbers); a time
        column that is not in seconds (``TIME_RATE_RANGE_HZ``, ``MAX_RECORD_S``).
    """
    from ..numerics.core import cubic_interp, median, pchip_interp

    src = raw.source
    t = raw.t_s
    fs = settings.fs_hz
    n_raw = t.size
    try:
        check_time_unit(src, t)
    except ValueError as exc:
        raise DataError(str(exc)) from None
    if t[-1] - t[0] < MIN_RECORD_S:
        raise QualityError(
            f"{src}: the record lasts {t[-1] - t[0]:.4g} s, too short for a trial (at least "
            f"{MIN_RECORD_S:g} s){short_record_hint(t)}"
        )
    channels: dict[str, np.ndarray] = {"platform_deg": raw.platform_deg.copy()}
    for mi, k in enumerate(MARKERS):
        for ai, a in enumerate("xyz"):
            channels[f"m{k}_{a}"] = raw.markers_mm[:, mi, ai].copy()
    if raw.command_deg is not None:
        channels["command_deg"] = raw.command_deg.copy()

    longest = {f"m{k}": 0.0 for k in MARKERS} | {"platform": 0.0}
    gap_runs: dict[str, set] = {g: set() for g in longest}
    for name, x in channels.items():
        group = "platform" if name == "platform_deg" else name.split("_")[0]
        gaps = _channel_gaps(t, x)
        valid = np.isfinite(x)
        if valid.sum() < 4:
            raise QualityError(f"{src}: channel {name} has fewer than 4 valid samples")
        for a, b, dur in gaps:
            if dur > settings.max_gap_s + 1e-9:
                where = f"marker {group[1:]}" if group.startswith("m") else group
                raise QualityError(
                    f"{src}: {where} ({name}) is missing from {t[max(a - 1, 0)]:.3f} to "
                    f"{t[min(b, n_raw - 1)]:.3f} s ({dur:.3f} s, longer than the gap "
                    f"limit {settings.max_gap_s:g} s)"
                )
        if gaps and group in longest:
            longest[group] = max(longest[group], max(g[2] for g in gaps))
            # a marker's coordinates go missing together: count each run once
            gap_runs[group].update((g[0], g[1]) for g in gaps)
        if gaps:
            x[~valid] = pchip_interp(t[valid], x[valid], t[~valid])
    filled = {g: len(r) for g, r in gap_runs.items()}
    dt = np.diff(t)
    if dt.size and dt.max() > settings.max_gap_s + 1e-9:
        j = int(np.argmax(dt))
        raise QualityError(
            f"{src}: no samples from {t[j]:.3f} to {t[j + 1]:.3f} s ({dt[j]:.3f} s, longer "
            f"than the gap limit {settings.max_gap_s:g} s)"
        )
    projectors = _window_projectors(t, 7)  # shared by the outlier check and the noise estimate
    _check_outliers(src, t, channels, settings, projectors)

    i0 = math.ceil(t[0] * fs - 1e-9)
    i1 = math.floor(t[-1] * fs + 1e-9)
    if i1 - i0 + 1 < 10:
        raise QualityError(f"{src}: record of {t[-1] - t[0]:.3f} s is too short")
    grid = np.arange(i0, i1 + 1) / fs
    names = list(channels)
    Y = np.column_stack([channels[c] for c in names])
    res = cubic_interp(t, Y, grid)
    out = dict(zip(names, res.T, strict=True))
    markers = np.empty((grid.size, len(MARKERS), 3))
    for mi, k in enumerate(MARKERS):
        for ai, a in enumerate("xyz"):
            markers[:, mi, ai] = out[f"m{k}_{a}"]

    hip = markers[:, list(MARKERS).index(7), :]
    chest = markers[:, [list(MARKERS).index(k) for k in (4, 5, 6)], :].mean(axis=1)
    leg_m = median(np.hypot(hip[:, 0], hip[:, 2])) / 1000.0
    trunk_m = median(np.linalg.norm(chest - hip, axis=1)) / 1000.0
    _check_units(src, raw.meta.get("units", "mm"), leg_m, trunk_m, settings)
    per_coord = marker_noise_mm(
        t, raw.markers_mm.reshape(n_raw, -1), projectors=projectors
    ).reshape(len(MARKERS), 3)
    noise = {f"m{k}": float(np.sqrt(np.mean(per_coord[mi] ** 2))) for mi, k in enumerate(MARKERS)}
    _check_body(src, markers, hip, chest, noise)
    q = Quality(
        source=src,
        raw_samples=int(n_raw),
        samples=int(grid.size),
        duration_s=float(t[-1] - t[0]),
        raw_rate_hz=float((n_raw - 1) / (t[-1] - t[0])),
        filled_gaps=filled,
        longest_gap_s=longest,
        marker_noise_mm=noise,
        platform_pp_deg=float(np.nanmax(raw.platform_deg) - np.nanmin(raw.platform_deg)),
        leg_length_m=leg_m,
        trunk_length_m=trunk_m,
    )
    meta = dict(raw.meta)
    meta["fs_hz"] = fs
    uni = UniformTrial(grid, out["platform_deg"], markers, out.get("command_deg"), meta, src)
    return uni, q


def _check_outliers(
    src: str,
    t: np.ndarray,
    channels: dict[str, np.ndarray],
    s: IngestSettings,
    projectors: tuple[np.ndarray, np.ndarray],
    window: int = 7,
) -> None:
    """Raise QualityError at the first sample that leaves the local cubic fit by far."""
    from ..numerics.core import CHI2_MEDIAN_3, median

    names = list(channels)
    X = np.column_stack([channels[c] for c in names])
    idx, P = projectors
    R = np.einsum("nwv,nvc->nwc", P, X[idx])  # residual of each sample in each window
    # robust noise level per channel from the windows' residual sums of squares
    sigma = np.sqrt(median(np.sum(R**2, axis=1), axis=0) / CHI2_MEDIAN_3)
    centre = window // 2
    r = np.abs(R[:, centre, :])  # each sample judged in the window centred on it
    for c, name in enumerate(names):
        floor = s.outlier_floor_deg if name.endswith("_deg") else s.outlier_floor_mm
        lim = max(s.outlier_sigma * sigma[c], floor)
        bad = np.flatnonzero(r[:, c] > lim)
        if bad.size:
            j = int(bad[np.argmax(r[bad, c])]) + centre
            unit = "deg" if name.endswith("_deg") else "mm"
            what = f"marker {name[1:].split('_')[0]} ({name})" if name.startswith("m") else name
            raise QualityError(
                f"{src}: {what} jumps {r[j - centre, c]:.3g} {unit} off its neighbours at "
                f"t = {t[j]:.3f} s (limit {lim:.3g} {unit}): a damaged value"
            )


def ingest_file(
    raw_path: str,
    out_trial: str,
    out_quality: str,
    fmt=None,
    settings: IngestSettings = IngestSettings(),
    extra_meta: dict | None = None,
) -> Quality:
    """Read, ingest and write one trial (uniform format-v1 TSV and a JSON quality record).

    Outputs are written atomically and only on success.
    """
    import json

    from ..formats.files import atomic_write
    from .raw import RawFormat, read_raw_trial, write_raw_trial

    raw = read_raw_trial(raw_path, fmt or RawFormat())
    _check_identity(raw_path, raw.meta, extra_meta or {})
    uni, q = ingest(raw, settings)
    meta = {**uni.meta, **(extra_meta or {})}
    write_raw_trial(
        out_trial,
        uni.t_s,
        uni.platform_deg,
        uni.markers_mm,
        meta,
        command_deg=uni.command_deg,
        decimals=6,
    )
    with atomic_write(out_quality) as f:
        json.dump(q.to_dict(), f, indent=1, sort_keys=True)
        f.write("\n")
    return q


def _check_identity(path, header: dict, sheet: dict) -> None:
    """A file whose header names another trial than its sheet row is another trial's
    file: a quality failure naming both (the sheet must not silently override it)."""
    for k in ("subject", "vision"):
        h, s = header.get(k), sheet.get(k)
        if h not in (None, "") and s not in (None, "") and str(h) != str(s):
            raise QualityError(
                f"{path}: the file's header says {k} {h!r}, its sample-sheet row {s!r}: "
                "is it this trial's file?"
            )


#: Largest mean lean of the legs or the trunk from vertical in an upright stance (deg).
MAX_LEAN_DEG = 45.0
#: Largest relative spread of a rigid segment's length over a trial.
MAX_LENGTH_CV = 0.05
#: Head markers whose positions spread less than this over a trial are frozen (mm).
MIN_HEAD_MOTION_MM = 0.01
#: A rigid group's markers (head 1-3, chest 4-6) keep their distances: the spread (std)
#: of a distance over a trial may be at most this many times what the two markers'
#: noise gives, and at least a floor (mm): a head band is rigid, skin markers on the
#: chest move a few mm with breathing.
MAX_RIGID_SPREAD_NOISE = 5.0
MIN_RIGID_SPREAD_MM = {"head": 1.0, "chest": 3.0}


def _check_body(
    src: str,
    markers: np.ndarray,
    hip: np.ndarray,
    chest: np.ndarray,
    noise_mm: dict[str, float] | None = None,
) -> None:
    """Plausibility of the reconstructed body: a swapped axis or marker assignment gives
    numbers that no standing person gives, and would be fitted without a word.

    Checks (each a :class:`QualityError` naming the file and the numbers): markers in the
    vertical order of a standing body (every head marker above every chest marker, those
    above the hip, the hip above both knee markers), legs and
    trunk within ``MAX_LEAN_DEG`` of vertical on average, hip-to-ankle and hip-to-chest
    distances constant over the trial (``MAX_LENGTH_CV``), head markers that move
    (``MIN_HEAD_MOTION_MM``), head and chest markers that keep their distances
    (``MAX_RIGID_SPREAD_NOISE`` times their noise, at least ``MIN_RIGID_SPREAD_MM``: a
    head marker's coordinate column exchanged with a knee marker's is caught so).  Not detectable
    here: a flipped anterior axis and swapped
    horizontal axes keep every one of these (:func:`headsway.data.angles.check_sagittal_response`
    sees them).  ``hip`` and
    ``chest`` (its markers' centroid) are the positions :func:`ingest` has computed.
    """
    idx = {k: i for i, k in enumerate(MARKERS)}
    head = markers[:, [idx[k] for k in (1, 2, 3)], :]
    # each marker on its own, so that one head and one chest marker exchanged (the group
    # means keep their order) is seen too
    z = {k: float(np.mean(markers[:, idx[k], 2])) for k in MARKERS}
    groups = [("head", (1, 2, 3)), ("chest", (4, 5, 6)), ("hip", (7,)), ("knee", (8, 9))]
    for (upper, a), (lower, b) in pairwise(groups):
        if not min(z[k] for k in a) > max(z[k] for k in b):
            heights = ", ".join(f"{k} {z[k]:.0f}" for k in MARKERS)
            raise QualityError(
                f"{src}: the markers are not in the vertical order of a standing body (a "
                f"{lower} marker not below every {upper} marker; mean heights in mm of "
                f"markers {heights}): check the marker numbers and the vertical axis "
                "(raw_format)"
            )
    legs = float(np.degrees(np.arctan2(np.mean(hip[:, 0]), np.mean(hip[:, 2]))))
    d = chest - hip
    trunk = float(np.degrees(np.arctan2(np.mean(d[:, 0]), np.mean(d[:, 2]))))
    if max(abs(legs), abs(trunk)) > MAX_LEAN_DEG:
        raise QualityError(
            f"{src}: legs at {legs:.0f} deg and trunk at {trunk:.0f} deg from vertical: not "
            f"an upright stance (expected within {MAX_LEAN_DEG:g} deg): check the axes "
            "(raw_format.axes)"
        )
    for name, length in (
        ("hip-to-ankle", np.linalg.norm(hip, axis=1)),
        ("hip-to-chest", np.linalg.norm(d, axis=1)),
    ):
        cv = float(np.std(length) / np.mean(length))
        if cv > MAX_LENGTH_CV:
            raise QualityError(
                f"{src}: the {name} distance varies by {100 * cv:.1f}% over the trial (a "
                f"rigid segment: at most {100 * MAX_LENGTH_CV:g}%): check the marker numbers"
            )
    noise_mm = noise_mm or {}
    for group, members in (("head", (1, 2, 3)), ("chest", (4, 5, 6))):
        for a, b in ((members[0], members[1]), (members[0], members[2]), (members[1], members[2])):
            dist = np.linalg.norm(markers[:, idx[a]] - markers[:, idx[b]], axis=1)
            spread = float(np.std(dist))
            pair_noise = math.hypot(noise_mm.get(f"m{a}", 0.0), noise_mm.get(f"m{b}", 0.0))
            lim = max(MIN_RIGID_SPREAD_MM[group], MAX_RIGID_SPREAD_NOISE * pair_noise)
            if spread > lim:
                raise QualityError(
                    f"{src}: the {group} markers {a} and {b} do not move as one rigid body "
                    f"(their distance varies by {spread:.3g} mm, std, over the trial; at most "
                    f"{lim:.3g} mm): check the marker numbers and column names"
                )
    motion = float(np.max(np.std(head, axis=0)))
    if motion < MIN_HEAD_MOTION_MM:
        raise QualityError(
            f"{src}: the head markers 1-3 do not move (largest spread {motion:.3g} mm over "
            "the trial): frozen or constant values, no head sway to measure"
        )


def _check_units(src: str, units: str, leg_m: float, trunk_m: float, s: IngestSettings) -> None:
    lo, hi = s.leg_length_range_m
    if lo <= leg_m <= hi:
        tlo, thi = s.trunk_length_range_m
        if not tlo <= trunk_m <= thi:
            raise DataError(
                f"{src}: hip-to-chest distance {trunk_m:.3f} m is implausible (expected "
                f"{tlo}-{thi} m): check the marker assignment"
            )
        return
    other = "m" if units == "mm" else "mm"
    factor = 1000.0 if units == "mm" else 1e-3
    if lo <= leg_m * factor <= hi:
        hint = f"; the coordinates look like {other}, but {units} are declared"
    else:  # neither unit fits: the hip is not where a leg puts it (axes or markers)
        hint = (
            "; check the units, the axes (raw_format.axes: z must point up from the "
            "ankle axis) and the marker numbers"
        )
    raise DataError(
        f"{src}: ankle-to-hip distance is {leg_m * 1000:.4g} mm ({leg_m:.4g} m), "
        f"implausible for a leg (expected {lo}-{hi} m){hint}"
    )
