"""The figures' common style: the Okabe-Ito colours, a figure of a given size in inches
(every text at least 8 pt as shown), saving without metadata (identical bytes across
runs), log axes, phase branches, the legend of point marks, and warming matplotlib up."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..formats.files import atomic_write

__all__ = ["AMP_COLOURS", "COLOUR_NAMES", "OKABE_ITO", "amp_colour", "save", "warm"]


#: Okabe & Ito (2008) colour-blind-safe palette.
OKABE_ITO = (
    "#0072B2",  # blue
    "#D55E00",  # vermillion
    "#009E73",  # bluish green
    "#CC79A7",  # reddish purple
    "#E69F00",  # orange
    "#56B4E9",  # sky blue
    "#F0E442",  # yellow
    "#000000",
)


AMP_COLOURS = {0.5: OKABE_ITO[0], 1.0: OKABE_ITO[1]}
#: The colours' names, for captions.
_NAMES = ("blue", "vermillion", "bluish green", "reddish purple", "orange", "sky blue", "yellow",
          "black")  # fmt: skip
COLOUR_NAMES = dict(zip(OKABE_ITO, _NAMES, strict=True))


def amp_colour(amplitude_deg: float) -> str:
    """The colour of an amplitude: the paper's two as :data:`AMP_COLOURS`, larger ones the
    next Okabe-Ito colours by octave (2 deg bluish green, 4 deg reddish purple, ...),
    others sky blue."""
    a = float(amplitude_deg)
    if a in AMP_COLOURS:
        return AMP_COLOURS[a]
    if a > 1.0:
        return OKABE_ITO[min(1 + max(round(math.log2(a)), 1), len(OKABE_ITO) - 1)]
    return OKABE_ITO[5]


def _figure(w_in: float, h_in: float, constrained: bool = True):
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    matplotlib.rcParams.update(
        {
            "svg.hashsalt": "headsway",
            "svg.fonttype": "none",
            "font.size": 9,
            "axes.titlesize": 9,
            "axes.labelsize": 9,
            "legend.fontsize": 8,
            "axes.spines.top": False,
            "axes.spines.right": False,
        }
    )
    return Figure(figsize=(w_in, h_in), layout="constrained" if constrained else None)


_METADATA = {"png": {"Software": None}, "svg": {"Date": None, "Creator": None}}


def warm() -> None:
    """Import what the figures draw with and draw once, into memory: the fonts, the
    text layout and the backends load on a process's first figure (about 1 s).  The
    workflow's stage server calls it, so that its figure jobs fork warm."""
    import io

    fig = _figure(2.0, 1.5)
    ax = fig.subplots()
    ax.plot([1.0, 2.0], [1.0, 2.0], "o-", label="x")
    _log(ax, "x")
    ax.set_title("warm-up 1°")
    ax.legend()
    for ext in ("png", "svg"):
        fig.savefig(io.BytesIO(), format=ext, dpi=80, metadata=_METADATA[ext])


def save(
    fig, stem: str | os.PathLike, dpi: int = 110, formats: tuple[str, ...] = ("png", "svg")
) -> list[Path]:
    """Write ``stem.png`` and ``stem.svg`` (``formats``; atomically, no time stamps)."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for ext in formats:
        meta = _METADATA[ext]
        if out:  # the layout of the first format holds for the second: do not redo it
            fig.set_layout_engine("none")
        path = stem.with_name(stem.name + "." + ext)
        with atomic_write(path, "wb") as f:
            fig.savefig(f, format=ext, dpi=dpi, metadata=meta)
        out.append(path)
    return out


def _unwrap_deg(H: np.ndarray) -> np.ndarray:
    """Phase in degrees, unwrapped along frequency, starting within (-180, 180]."""
    return np.degrees(np.unwrap(np.angle(H)))


def _phase_branches(
    f_band: np.ndarray, H_band: np.ndarray, f_harmonic: np.ndarray, H_harmonic: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Band phases (deg) unwrapped along frequency, and each harmonic's phase on the band
    curve's branch: the multiple of 360 deg nearest the band phase interpolated (in log
    frequency) at the harmonic.  Unwrapping the noisy harmonics on their own can run
    whole turns away from the band averages they make up."""
    band = _unwrap_deg(H_band)
    ref = np.interp(np.log(f_harmonic), np.log(f_band), band)
    return band, _on_branch(H_harmonic, ref)


def _on_branch(H: np.ndarray, ref_deg: np.ndarray) -> np.ndarray:
    """Phases of ``H`` (deg), each the multiple of 360 deg nearest ``ref_deg``."""
    ph = np.degrees(np.angle(H))
    return ph + 360.0 * np.round((ref_deg - ph) / 360.0)


def _log(ax, which: str = "x", subs: tuple[float, ...] = (1.0, 2.0, 5.0)) -> None:
    """A log axis with plain ``%g`` labels (the default scientific labels go through
    mathtext, which costs most of a figure's drawing time); ``subs=(1.0,)``: decades
    only, for wide ranges."""
    from matplotlib.ticker import FormatStrFormatter, LogLocator, NullLocator

    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    axis.set_major_locator(LogLocator(base=10.0, subs=subs, numticks=12))
    axis.set_major_formatter(FormatStrFormatter("%g"))
    axis.set_minor_locator(NullLocator())


def _log_freq(ax, f: np.ndarray) -> None:
    _log(ax, "x")
    ax.set_xlim(f.min() / 1.25, f.max() * 1.25)
    ax.grid(True, which="major", alpha=0.25, lw=0.5)


def _marks_legend(fig, marks: Sequence[tuple[str, bool, str]]) -> None:
    """A legend of point marks ``(marker, filled, label)`` in grey, below the panels."""
    from matplotlib.lines import Line2D

    grey = "#555555"
    handles = [
        Line2D([], [], ls="", marker=m, ms=4, color=grey, mfc=grey if filled else "none", label=lab)
        for m, filled, lab in marks
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), frameon=False)


def _message_figure(text: str, title: str):
    """A small figure that says why there is nothing to draw."""
    fig = _figure(4.0, 1.5)
    fig.text(0.5, 0.5, text, ha="center")
    fig.suptitle(title)
    return fig


def _panel_grid(n: int, ncol: int, w_in: float, h_in: float):
    """``n`` panels in rows of ``ncol``, each ``w_in`` x ``h_in``; the unused ones hidden."""
    nrow = math.ceil(n / ncol)
    fig = _figure(w_in * ncol + 0.5, (h_in + 0.9) * nrow + 0.4)
    axs = np.atleast_1d(fig.subplots(nrow, ncol)).ravel()
    for a in axs[n:]:
        a.set_visible(False)
    return fig, axs[:n]
