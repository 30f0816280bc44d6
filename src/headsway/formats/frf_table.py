"""A trial's FRF table (:data:`FRF_COLUMNS`, one row per segment and band) and a single
response's FRF (the ``headsway frf`` command's output)."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .files import atomic_write
from .rows import parse_header, write_header

__all__ = [
    "FRF_COLUMNS",
    "RESPONSE_FRF_COLUMNS",
    "SEGMENTS",
    "read_frf_table",
    "write_frf_table",
    "write_response_frf",
]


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
    :func:`headsway.experiment.noise.band_noise_var`; its real and imaginary parts each have
    ``noise_sd / sqrt(2)``)."""
    with atomic_write(path) as f:
        write_header(f, meta)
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
