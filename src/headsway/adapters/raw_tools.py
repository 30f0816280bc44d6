"""The ``headsway check`` and ``headsway angles`` commands: one raw trial from a shell.

Both run a raw file through the workflow's own chain, with the settings of a config file
(the workflow's defaults without one): the reader and the config's ``raw_format``
(:func:`headsway.data.raw.read_raw_trial`), ingestion onto a uniform time base with its
quality checks (:func:`headsway.data.ingest.ingest_file`, written as the ``ingest`` rule
writes it) and the angles with the stimulus aligned to the platform track
(:func:`headsway.data.angles.angles_file`).  ``check`` says what it found, or why the
workflow would refuse or exclude the trial; ``angles`` writes the angles table the
workflow's ``angles`` rule writes for it (its header carries the file's own identity
keys, the workflow's the sample sheet's).
"""

from __future__ import annotations

import itertools
import json
import math
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from ..data.angles import AnglesResult, angles_file
from ..data.ingest import QualityError, ingest_file
from ..data.raw import MARKERS, RawFormat
from ..formats.files import open_text
from ..formats.rows import parse_header
from .config import Settings

__all__ = ["TrialCheck", "check_trial", "trial_angles_file"]


@dataclass(frozen=True)
class TrialCheck:
    """What ``headsway check`` found in one raw file (its angles and quality record)."""

    path: str
    amplitude_deg: float
    quality: dict
    angles: AnglesResult

    def lines(self) -> list[str]:
        """The summary, one fact per line."""
        q = self.quality
        gaps = {k: v for k, v in q["filled_gaps"].items() if v}
        gap_text = (
            "none"
            if not gaps
            else ", ".join(
                f"{k} {v} sample{'s' * (v != 1)} (longest {q['longest_gap_s'][k]:.3f} s)"
                for k, v in sorted(gaps.items())
            )
        )
        noise = list(q["marker_noise_mm"].values())
        m = self.angles.meta
        lag = self.angles.platform_lag_s
        out = [
            f"{self.path}: ok",
            f"  markers: {len(MARKERS)} ({_places()})",
            f"  samples: {q['raw_samples']} at {q['raw_rate_hz']:.2f} Hz -> {q['samples']} "
            f"at {float(m['fs_hz']):g} Hz, {q['duration_s']:.2f} s",
            f"  gaps filled: {gap_text}",
            f"  platform: {q['platform_pp_deg']:.3f} deg peak to peak, stimulus "
            f"{self.amplitude_deg:g} deg, onset {float(m['onset_s']):.3f} s"
            + ("" if lag is None else f", {1000 * lag:.1f} ms behind its command"),
            f"  body: legs {q['leg_length_m']:.3f} m, trunk {q['trunk_length_m']:.3f} m, "
            f"marker noise {min(noise):.2f}-{max(noise):.2f} mm",
        ]
        return out + [f"  note: {n}" for n in q.get("notes", [])]


def _places() -> str:
    """``head m1-m3, chest m4-m6, ...``: the markers by place."""
    by: dict[str, list[int]] = {}
    for k, place in MARKERS.items():
        by.setdefault(place, []).append(k)
    return ", ".join(
        f"{place} m{ks[0]}" + (f"-m{ks[-1]}" if len(ks) > 1 else "") for place, ks in by.items()
    )


def _amplitude(path: str, header: Mapping, given: float | None) -> float:
    """The trial's stimulus amplitude: ``--amplitude-deg``, or the header's
    ``amplitude_deg``; both must agree where both are given."""
    text = header.get("amplitude_deg")
    own = None
    if text not in (None, ""):
        try:
            own = float(text)
        except ValueError:
            raise ValueError(f"{path}: header amplitude_deg {text!r} is not a number") from None
    if given is not None and own is not None and not math.isclose(given, own):
        raise ValueError(
            f"{path}: its header says amplitude_deg {own:g}, --amplitude-deg {given:g}"
        )
    amp = given if given is not None else own
    if amp is None:
        raise ValueError(f"{path}: no amplitude_deg in its header; give --amplitude-deg")
    if not (math.isfinite(amp) and amp > 0):
        raise ValueError(f"{path}: the stimulus amplitude must be > 0 deg, got {amp:g}")
    return float(amp)


def _run(path: str, out_angles: str, cfg: Settings, amplitude_deg: float | None):
    """The workflow's ingest and angles of one raw file; (amplitude, quality record,
    angles).  A quality failure is raised (the workflow would exclude the trial)."""
    fmt: RawFormat = cfg.raw_format
    with tempfile.TemporaryDirectory(prefix="headsway-") as tmp:
        uniform, quality = Path(tmp) / "uniform.tsv.gz", Path(tmp) / "quality.json"
        ingest_file(path, str(uniform), str(quality), fmt, cfg.ingest)
        # the ingested file keeps the raw file's header keys (its amplitude, its identity,
        # which the angles table copies): the raw file is read once
        with open_text(uniform) as f:
            head = list(itertools.takewhile(lambda ln: ln.startswith("#"), f))
        amp = _amplitude(path, parse_header([ln.rstrip("\n") for ln in head])[0], amplitude_deg)
        try:
            res = angles_file(str(uniform), out_angles, cfg.stimulus, amp)
        except ValueError as exc:  # it names the ingested file: say the user's
            raise type(exc)(str(exc).replace(str(uniform), path)) from None
        record = json.loads(quality.read_text())
    return amp, record, res


def check_trial(path: str, cfg: Settings, amplitude_deg: float | None = None) -> TrialCheck:
    """Read, ingest and align one raw file as the workflow would.

    Raises
    ------
    ValueError
        Naming the file: what the workflow would refuse (an unreadable file, missing
        columns, a header that names another format) or exclude (a quality failure:
        the reason, prefixed "excluded:").
    """
    with tempfile.TemporaryDirectory(prefix="headsway-") as tmp:
        try:
            amp, record, res = _run(path, str(Path(tmp) / "angles.tsv.gz"), cfg, amplitude_deg)
        except QualityError as exc:
            raise ValueError(f"excluded: {exc}") from None
    return TrialCheck(path, amp, record, res)


def trial_angles_file(
    path: str, out_angles: str, cfg: Settings, amplitude_deg: float | None = None
) -> AnglesResult:
    """Write the angles table of one raw file (atomically, only on success)."""
    try:
        return _run(path, out_angles, cfg, amplitude_deg)[2]
    except QualityError as exc:
        raise ValueError(f"excluded: {exc}") from None
