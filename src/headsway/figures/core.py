"""Figures of the report (matplotlib, object API, no pyplot state).

Every function takes plain arrays or table rows and returns a
:class:`matplotlib.figure.Figure`; :func:`save` writes it as PNG (for the report) and SVG
(vector), deterministically (no dates, a fixed SVG hash salt) and atomically.  Colours
are the Okabe-Ito palette, safe for colour-blind readers; FRF axes are log-frequency.

* :func:`prts_figure` -- the paper's Fig. 5: PRTS spectrum (power only at odd harmonics),
  one trial's raw FRF at every stimulated harmonic and its band averages (bands shaded).
* :func:`cohort_frf_figure` -- the paper's Fig. 6: mean head FRF per vision condition,
  averaged in the complex domain, 0.5 and 1 deg in two colours, every trial behind.
* :func:`trial_fit_figure` -- one trial's data FRF against each variant's fitted FRF.
* :func:`parameter_figure`, :func:`paired_error_figure`, :func:`recovery_figure` --
  parameter distributions per condition, per-trial errors per variant, true against
  fitted parameters.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ..formats.files import atomic_write
from ..formats.fits import on_bound
from ..model.parameters import CONDITIONS, UNITS

__all__ = [
    "OKABE_ITO",
    "cohort_frf_figure",
    "paired_error_figure",
    "parameter_figure",
    "prts_figure",
    "recovery_figure",
    "save",
    "trial_fit_figure",
]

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


# ------------------------------------------------------------------ Fig. 5
def prts_figure(stimulus, amplitude_deg: float, frf_result, title: str = ""):
    """Fig. 5 analogue.

    Parameters
    ----------
    stimulus
        The configured :class:`~headsway.experiment.stimulus.PRTSStimulus`.
    amplitude_deg
        The trial's peak-to-peak amplitude.
    frf_result
        The trial's head-in-space :class:`~headsway.experiment.frf.FRFResult` (its per-harmonic
        ``harmonic_H`` and band values), or None when no trial is usable: panels (b)
        and (c) then show the bands and say so.
    """
    st = stimulus.with_amplitude(amplitude_deg)
    cyc = st.cycle()
    n = cyc.size
    spec = np.abs(np.fft.rfft(cyc - cyc.mean())) * 2.0 / n
    f = np.arange(spec.size) * st.f0_hz
    top = int(np.searchsorted(f, 3.0))
    k = np.arange(top)
    fig = _figure(7.2, 6.2)
    axs = fig.subplots(3, 1)
    ax = axs[0]
    odd = (k % 2 == 1) & (k > 0)
    ax.vlines(f[k[odd]], 0, spec[k[odd]], color=OKABE_ITO[0], lw=1.2, label="odd harmonics")
    ax.plot(
        f[k[~odd & (k > 0)]],
        spec[k[~odd & (k > 0)]],
        "x",
        color=OKABE_ITO[1],
        ms=3,
        label="even harmonics (zero)",
    )
    ax.set_xlim(0, f[top - 1])
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("amplitude [deg]")
    ax.set_title(
        f"(a) PRTS tilt, {st.n_states} states x {st.state_duration_s:g} s "
        f"({st.period_s:g} s cycle), {amplitude_deg:g} deg peak-to-peak"
    )
    ax.legend(loc="upper right", frameon=False)
    fh = st.harmonic_freqs_hz() if frf_result is None else frf_result.harmonic_freq_hz
    groups = st.band_groups
    for a, label in ((axs[1], "gain [deg/deg]"), (axs[2], "phase [deg]")):
        for b, (lo, hi) in enumerate(groups):
            if b % 2 == 0:
                a.axvspan(fh[lo - 1] / 1.04, fh[hi - 1] * 1.04, color="#000000", alpha=0.07, lw=0)
        a.set_ylabel(label)
        _log_freq(a, fh)
    if frf_result is None:
        for a in axs[1:]:
            a.text(0.5, 0.5, "no usable trial: no FRF to show", transform=a.transAxes,
                   ha="center", va="center")  # fmt: skip
        axs[1].set_title("(b) head-in-space FRF of one trial: gain (bands shaded alternately)")
        axs[2].set_title("(c) phase")
        axs[2].set_xlabel("frequency [Hz]")
        if title:
            fig.suptitle(title)
        return fig
    fb = frf_result.freq_hz
    hh = frf_result.harmonic_H
    axs[1].plot(fh, np.abs(hh), "o", ms=3, color=OKABE_ITO[5], label="each stimulated harmonic")
    axs[1].plot(fb, np.abs(frf_result.H), "-o", ms=4, color=OKABE_ITO[0], label="band average")
    _log(axs[1], "y")
    axs[1].set_title("(b) head-in-space FRF of one trial: gain (bands shaded alternately)")
    axs[1].legend(loc="lower left", frameon=False)
    band_deg, harmonic_deg = _phase_branches(fb, frf_result.H, fh, hh)
    axs[2].plot(fh, harmonic_deg, "o", ms=3, color=OKABE_ITO[5])
    axs[2].plot(fb, band_deg, "-o", ms=4, color=OKABE_ITO[0])
    axs[2].set_title("(c) phase")
    axs[2].set_xlabel("frequency [Hz]")
    if title:
        fig.suptitle(title)
    return fig


# ------------------------------------------------------------------ Fig. 6
def cohort_frf_figure(trials: Sequence[Mapping], title: str = "", bands: Mapping | None = None):
    """Fig. 6 analogue: head-in-space gain, phase and coherence per vision condition.

    Parameters
    ----------
    trials
        One mapping per trial: ``vision``, ``amplitude_deg``, ``freq_hz``, ``H``
        (complex band FRF) and ``coherence``.  Means are taken in the complex domain
        (``|mean H|``, ``arg mean H``); coherence is averaged as a number.
    bands
        ``(vision, amplitude_deg)`` -> ``{"gain": (lower, upper), "phase_deg": (lower,
        upper)}``: the simultaneous confidence bands of the mean (shaded).
    """
    # the report's headline figure, beside the key findings on its first screen
    fig = _figure(5.6, 5.6)
    axs = fig.subplots(3, 2, sharex=True, sharey="row")
    visions = ("EC", "EO")
    f_all = None
    for j, vis in enumerate(visions):
        for amp in (0.5, 1.0):
            sel = [t for t in trials if t["vision"] == vis and float(t["amplitude_deg"]) == amp]
            if not sel:
                continue
            col = AMP_COLOURS[amp]
            f = np.asarray(sel[0]["freq_hz"])
            f_all = f
            H = np.array([t["H"] for t in sel])
            C = np.array([t["coherence"] for t in sel])
            m = H.mean(axis=0)
            m_deg = _unwrap_deg(m)
            for h, c in zip(H, C, strict=True):
                # each trial on the mean's branch: unwrapped alone, a noisy trial runs turns away
                axs[0, j].plot(f, np.abs(h), color=col, alpha=0.3, lw=0.6)
                axs[1, j].plot(f, _on_branch(h, m_deg), color=col, alpha=0.3, lw=0.6)
                axs[2, j].plot(f, c, color=col, alpha=0.3, lw=0.6)
            lab = f"{amp:g} deg (n = {len(sel)})"
            axs[0, j].plot(f, np.abs(m), "-o", color=col, ms=3.5, lw=1.6, label=lab)
            axs[1, j].plot(f, m_deg, "-o", color=col, ms=3.5, lw=1.6)
            axs[2, j].plot(f, C.mean(axis=0), "-o", color=col, ms=3.5, lw=1.6)
            b = (bands or {}).get((vis, amp))
            if b:
                for row, q in ((0, "gain"), (1, "phase_deg")):
                    if q in b:
                        axs[row, j].fill_between(f, *b[q], color=col, alpha=0.25, lw=0)
        axs[0, j].set_title(f"eyes {'closed' if vis == 'EC' else 'open'} ({vis})")
        axs[0, j].legend(loc="lower left", frameon=False)
        axs[2, j].set_xlabel("frequency [Hz]")
    if f_all is not None:
        for a in axs.ravel():
            _log_freq(a, f_all)
    _log(axs[0, 0], "y")
    axs[0, 0].set_ylabel("gain [deg/deg]")
    axs[1, 0].set_ylabel("phase [deg]")
    axs[2, 0].set_ylabel("coherence")
    axs[2, 0].set_ylim(0, 1.02)
    if title:
        fig.suptitle(title)
    return fig


def difference_band_figure(rows: Sequence[Mapping], title: str = ""):
    """Difference bands of tested comparisons: per comparison (rows) and segment
    (columns) the mean PIR difference, its simultaneous confidence band (shaded) and
    the time points where the test is significant (marked along zero).

    Parameters
    ----------
    rows
        ``frf_differences`` rows (:mod:`headsway.statistics.frftables`), numbers as strings or
        floats; rows with a ``status`` and no values are drawn as a note.
    """
    comps = list(dict.fromkeys(r["comparison"] for r in rows))
    segs = list(dict.fromkeys(r["segment"] for r in rows))
    fig = _figure(2.2 * max(len(segs), 1) + 1.0, 1.7 * max(len(comps), 1) + 0.8)
    if not comps:
        ax = fig.subplots()
        ax.text(0.5, 0.5, "no comparison", ha="center", va="center")
        ax.set_axis_off()
        return fig
    axs = np.atleast_2d(fig.subplots(len(comps), len(segs), sharex=True, squeeze=False))
    for i, c in enumerate(comps):
        for j, s in enumerate(segs):
            ax = axs[i, j]
            sel = [r for r in rows if r["comparison"] == c and r["segment"] == s]
            if not sel or str(sel[0].get("difference", "")) == "":
                ax.text(
                    0.5,
                    0.5,
                    (sel[0].get("status") if sel else "") or "no data",
                    ha="center",
                    va="center",
                    fontsize=8,
                    wrap=True,
                    transform=ax.transAxes,
                )
            else:
                t = np.array([float(r["t_s"]) for r in sel])
                d = np.array([float(r["difference"]) for r in sel])
                lo = np.array([float(r["lower"]) for r in sel])
                hi = np.array([float(r["upper"]) for r in sel])
                sig = np.array([str(r["significant"]).lower() == "true" for r in sel])
                ax.fill_between(t, lo, hi, color=OKABE_ITO[0], alpha=0.3, lw=0)
                ax.plot(t, d, color=OKABE_ITO[0], lw=1.2)
                ax.axhline(0.0, color="0.3", lw=0.6)
                if sig.any():
                    ax.plot(t[sig], np.zeros(sig.sum()), "|", color=OKABE_ITO[1], ms=6)
            if i == 0:
                ax.set_title(s, fontsize=8)
            if j == 0:  # the comparison names its row; the quantity and unit its axis
                ax.set_ylabel(f"{c}\nΔPIR [deg/deg]", fontsize=8)
            if i == len(comps) - 1:
                ax.set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    return fig


# ------------------------------------------------------------------ per trial
def trial_fit_figure(
    freq_hz: np.ndarray,
    H_data: np.ndarray,
    H_models: Mapping[str, np.ndarray],
    errors: Mapping[str, float],
    title: str,
    gain_ci: np.ndarray | None = None,
    noise_sd: np.ndarray | None = None,
    chi2_dof: Mapping[str, float] | None = None,
):
    """One trial: data FRF (with its 95% gain bound, and the band values' standard
    deviation from the record's own noise as error bars) against each variant's fit
    (its error and chi-square per degree of freedom in the legend)."""
    # fixed margins: one of these per trial, and constrained layout costs half the drawing;
    # 4.7 in: two side by side at the report's width show it at its natural size
    fig = _figure(4.7, 4.8, constrained=False)
    fig.subplots_adjust(left=0.14, right=0.98, top=0.93, bottom=0.27, hspace=0.1)
    axs = fig.subplots(2, 1, sharex=True)
    f = np.asarray(freq_hz)
    Hd = np.asarray(H_data)
    if gain_ci is not None:
        lo = np.maximum(np.abs(Hd) - gain_ci, np.abs(Hd) * 0.05)
        axs[0].fill_between(
            f, lo, np.abs(Hd) + gain_ci, color="#000000", alpha=0.1, lw=0, label="data 95% bound"
        )
    if noise_sd is not None and np.all(np.isfinite(noise_sd)):
        # each of the real and imaginary parts has sd / sqrt(2): so has the gain, and the
        # phase that over the gain (radians), where the noise is small against the gain
        sd = np.asarray(noise_sd) / math.sqrt(2.0)
        g = np.abs(Hd)
        lo = np.minimum(sd, 0.95 * g)
        axs[0].errorbar(f, g, yerr=[lo, sd], fmt="none", ecolor="#555555", elinewidth=0.8,
                        capsize=2, label="data noise (1 sd)")  # fmt: skip
        ph_sd = np.degrees(np.minimum(sd / np.maximum(g, 1e-12), np.pi))
        axs[1].errorbar(f, _unwrap_deg(Hd), yerr=ph_sd, fmt="none", ecolor="#555555",
                        elinewidth=0.8, capsize=2)  # fmt: skip
    axs[0].plot(f, np.abs(Hd), "o", color="#000000", ms=4, label="data")
    axs[1].plot(f, _unwrap_deg(Hd), "o", color="#000000", ms=4)
    styles = ("-", "--", "-.", ":")
    for i, (v, Hm) in enumerate(H_models.items()):
        col = OKABE_ITO[i % 6]
        lab = f"{v}: error {errors.get(v, math.nan):.3f}"
        c2 = (chi2_dof or {}).get(v)
        lab += f", chi2/dof {c2:.2f}" if c2 is not None and math.isfinite(c2) else ""
        axs[0].plot(f, np.abs(Hm), styles[i % 4], color=col, lw=1.3, label=lab)
        axs[1].plot(f, _unwrap_deg(np.asarray(Hm)), styles[i % 4], color=col, lw=1.3)
    for a in axs:
        _log_freq(a, f)
    _log(axs[0], "y")
    axs[0].set_ylabel("gain [deg/deg]")
    axs[1].set_ylabel("phase [deg]")
    axs[1].set_xlabel("frequency [Hz]")
    # below the panels: inside, it hides the data it explains
    h, lab = axs[0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=2, frameon=False, columnspacing=1.2,
               handlelength=1.8, bbox_to_anchor=(0.55, 0.0))  # fmt: skip
    fig.suptitle(title)
    return fig


# ------------------------------------------------------------------ distributions
def parameter_figure(
    rows: Sequence[Mapping],
    parameters: Sequence[str],
    title: str,
    not_identifiable=(),
    left_out: Sequence[Mapping] = (),
):
    """Box plus points per condition for every parameter (one panel each).

    ``rows`` are the fits the statistics use (Table 2's), the boxes theirs; a fit with
    the panel's parameter on a bound (its ``at_bound``) is an open point, kept as in the
    tables; ``left_out`` fits (not converged) are grey crosses beside the box, in no box.
    """
    import pandas as pd

    n = len(parameters)
    ncol = min(4, n)
    nrow = math.ceil(n / ncol)
    fig = _figure(1.9 * ncol + 0.6, 2.2 * nrow + 0.8)
    axs = np.atleast_1d(fig.subplots(nrow, ncol)).ravel()
    order = [f"{v} {a:g}" for v, a in CONDITIONS]

    def frame(rs):
        return pd.DataFrame(
            {
                "condition": [f"{r['vision']} {float(r['amplitude_deg']):g}" for r in rs],
                "at_bound": [on_bound(r) for r in rs],
                **{p: [float(r[p]) for r in rs] for p in parameters},
            },
            columns=["condition", "at_bound", *parameters],
        )

    colours = [AMP_COLOURS[float(c.split()[1])] for c in order]
    _parameter_panels(axs, frame(rows), frame(left_out), parameters, order, colours,
                      not_identifiable)  # fmt: skip
    for a in axs[n:]:
        a.set_visible(False)
    _parameter_legend(fig, rows, left_out, parameters)
    fig.suptitle(title)
    return fig


def _parameter_legend(fig, rows, left_out, parameters) -> None:
    """What the marks mean, with their counts, below the panels."""
    n_bound = sum(1 for r in rows if set(on_bound(r)) & set(parameters))
    _marks_legend(
        fig,
        [
            ("o", True, f"fit ({len(rows)} used)"),
            ("o", False, f"at a bound, kept ({n_bound} fits)"),
            ("x", True, f"left out: not converged ({len(left_out)})"),
        ],
    )


def _marks_legend(fig, marks: Sequence[tuple[str, bool, str]]) -> None:
    """A legend of point marks ``(marker, filled, label)`` in grey, below the panels."""
    from matplotlib.lines import Line2D

    grey = "#555555"
    handles = [
        Line2D([], [], ls="", marker=m, ms=4, color=grey, mfc=grey if filled else "none", label=lab)
        for m, filled, lab in marks
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), frameon=False)


def _parameter_panels(axs, df, gone, parameters, order, colours, not_identifiable) -> None:
    """A box (quartiles, whiskers to 1.5 IQR, no fliers) of the used fits and their
    points per condition (open where the parameter is on a bound), the left-out fits as
    crosses to the box's right; the jitter is seeded per panel, so a figure is the same
    in every run."""
    cond = df["condition"].to_numpy()
    gone_cond = gone["condition"].to_numpy()
    x = np.arange(len(order))
    for a, p in zip(axs, parameters, strict=False):
        y = df[p].to_numpy(dtype=float)
        bound = np.array([p in b for b in df["at_bound"]], dtype=bool)
        groups = [(cond == c) & np.isfinite(y) for c in order]
        shown = [i for i, g in enumerate(groups) if g.any()]
        if shown:
            box = a.boxplot(
                [y[groups[i]] for i in shown],
                positions=x[shown],
                widths=0.6,
                showfliers=False,
                patch_artist=True,
                medianprops={"color": "#333333", "lw": 0.8},
                whiskerprops={"lw": 0.8},
                capprops={"lw": 0.8},
                boxprops={"lw": 0.8},
            )
            for patch, i in zip(box["boxes"], shown, strict=True):
                patch.set_facecolor(colours[i])
                patch.set_alpha(0.35)
        rng = np.random.default_rng(0)
        yg = gone[p].to_numpy(dtype=float)
        for i, g in enumerate(groups):
            jitter = rng.uniform(-0.18, 0.18, int(g.sum()))
            xi, yi, bi = x[i] + jitter, y[g], bound[g]
            a.scatter(xi[~bi], yi[~bi], s=7, color=colours[i], alpha=0.85, lw=0)
            a.scatter(xi[bi], yi[bi], s=9, facecolors="none", edgecolors=colours[i], lw=0.7)
            k = (gone_cond == order[i]) & np.isfinite(yg)
            a.scatter(np.full(int(k.sum()), x[i] + 0.38), yg[k], s=12, marker="x",
                      color="#555555", lw=0.8)  # fmt: skip
        a.set_xticks(x, order)
        a.set_xlim(-0.6, len(order) - 0.3)
        a.set_xlabel("")
        a.set_ylabel(f"{p} [{UNITS.get(p, '')}]")
        a.tick_params(axis="x", labelrotation=30, labelsize=8)
        if p in not_identifiable:
            a.set_title("not identifiable here", color=OKABE_ITO[1], fontsize=8)


def paired_error_figure(errors: Mapping[str, Mapping[tuple, float]], title: str):
    """Each trial's fit error under every variant, joined by a faint line."""
    variants = list(errors)
    keys = sorted(set.intersection(*(set(e) for e in errors.values()))) if errors else []
    fig = _figure(1.3 * len(variants) + 2.0, 3.4)
    ax = fig.subplots()
    x = np.arange(len(variants))
    if keys:
        E = np.array([[errors[v][k] for v in variants] for k in keys])
        for row in E:
            ax.plot(x, row, "-", color="#777777", alpha=0.25, lw=0.6)
        ax.boxplot(
            E, positions=x, widths=0.45, showfliers=False, medianprops={"color": OKABE_ITO[1]}
        )
        ax.plot(x, np.median(E, axis=0), "D", color=OKABE_ITO[1], ms=4, label="median")
        ax.legend(frameon=False, loc="upper right")
    ax.set_xticks(x, variants)
    ax.set_xlabel("model variant")
    ax.set_ylabel("fit error ||H_data - H_model|| [deg/deg]")
    ax.set_title(f"{title} ({len(keys)} trials fitted by every variant)")
    return fig


def recovery_figure(
    pairs: Mapping[str, tuple[Mapping[str, np.ndarray], Mapping[str, np.ndarray]]],
    parameters: Sequence[str],
    title: str,
    marks: Mapping[str, Mapping[str, Sequence[str]]] | None = None,
):
    """True against fitted values per parameter, one colour per noise level.

    ``pairs`` maps a level's label to ``(true, fitted)``, each parameter -> values;
    ``marks`` a level's label to each parameter's mark per fit: ``"bound"`` (the
    parameter on a bound: an open point), ``"left out"`` (not converged: a cross; the
    recovery audit keeps every fit, it audits the estimator) or ``""``.
    """
    n = len(parameters)
    ncol = min(4, n)
    nrow = math.ceil(n / ncol)
    fig = _figure(1.9 * ncol + 0.6, 2.0 * nrow + 0.9)
    axs = np.atleast_1d(fig.subplots(nrow, ncol)).ravel()
    counts = {"bound": 0, "left out": 0}
    for a, p in zip(axs, parameters, strict=False):
        lo, hi = math.inf, -math.inf
        for i, (label, (tru, fit)) in enumerate(pairs.items()):
            t, f = np.asarray(tru[p], float), np.asarray(fit[p], float)
            if t.size == 0:
                continue
            m = np.asarray((marks or {}).get(label, {}).get(p, [""] * t.size), dtype=object)
            col = OKABE_ITO[i % 6]
            plain, bound, gone = m == "", m == "bound", m == "left out"
            a.plot(t[plain], f[plain], "o", ms=2.4, alpha=0.7, color=col, label=label)
            a.plot(t[bound], f[bound], "o", ms=3.0, mfc="none", mew=0.6, color=col)
            a.plot(t[gone], f[gone], "x", ms=3.5, mew=0.8, color=col)
            counts["bound"] += int(bound.sum())
            counts["left out"] += int(gone.sum())
            lo, hi = min(lo, t.min(), f.min()), max(hi, t.max(), f.max())
        if math.isfinite(lo):
            a.plot([lo, hi], [lo, hi], "-", color="#000000", lw=0.7)
        unit = UNITS.get(p, "") or "-"
        a.set_xlabel(f"true [{unit}]")
        a.set_ylabel(f"fitted [{unit}]")
        a.set_title(p)
    if n:
        axs[0].legend(frameon=False, fontsize=8, loc="upper left")
    if marks is not None:
        _marks_legend(
            fig,
            [
                ("o", False, f"the panel's parameter on a bound ({counts['bound']} points)"),
                ("x", True, f"not converged, left out of the tables ({counts['left out']})"),
            ],
        )
    for a in axs[n:]:
        a.set_visible(False)
    fig.suptitle(title)
    return fig


# ------------------------------------------------------------------ population values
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


def population_figure(rows: Sequence[Mapping], title: str = ""):
    """Forest plot of the population values (``results/population/{cohort}/{variant}.tsv``
    rows): a panel per quantity, a line per condition, the hierarchical estimate (filled)
    above the two-stage reference (open) with their 95% intervals."""
    qs = list(dict.fromkeys(r["parameter"] for r in rows))
    conds = list(dict.fromkeys((r["vision"], float(r["amplitude_deg"])) for r in rows))
    if not qs:
        return _message_figure("no population values: no fitted trials", title)
    fig, axs = _panel_grid(len(qs), min(4, len(qs)), 2.1, 0.35 * len(conds))
    styles = {"hierarchical": (-0.15, "full"), "two-stage": (0.15, "none")}
    for ax, q in zip(axs, qs, strict=True):
        log = q != "delay_s"  # a gain on a log axis, an interval cut at 100 x its estimate
        xs = []
        for r in rows:
            if r["parameter"] != q:
                continue
            y = conds.index((r["vision"], float(r["amplitude_deg"])))
            dy, fill = styles[r["method"]]
            c = AMP_COLOURS.get(float(r["amplitude_deg"]), OKABE_ITO[2])
            est, lo, hi = (float(r[k]) for k in ("estimate", "ci_low", "ci_high"))
            if not math.isfinite(est):
                continue
            if log:
                est = max(est, 1e-3)  # (a value at 0 drawn at 0.001)
                lo = min(max(lo, est / 100.0), est)
                hi = max(min(hi, est * 100.0), est)
            else:  # an interval nothing bounds (one subject): cut at the delay's range
                lo, hi = max(lo, 0.0) if math.isfinite(lo) else 0.0, min(hi, 0.3)
            ax.plot([lo, hi], [y + dy, y + dy], color=c, lw=1.2)
            ax.plot([est], [y + dy], marker="o", color=c, fillstyle=fill, ms=5, ls="")
            xs += [x for x in (lo, hi) if math.isfinite(x)]
        if log and xs:
            wide = max(xs) / min(xs) > 30.0
            _log(ax, "x", (1.0,) if wide else (1.0, 2.0, 5.0))
            ax.set_xlim(min(xs) / 1.3, max(xs) * 1.3)
        ax.set_yticks(range(len(conds)), [f"{v} {a:g}°" for v, a in conds])
        ax.set_ylim(len(conds) - 0.5, -0.5)
        ax.set_title(q)
        ax.set_xlabel(f"{q} [{UNITS.get(q, '') or '-'}]")
        ax.grid(True, axis="x", alpha=0.25, lw=0.5)
    fig.suptitle(
        title + "\nfilled: hierarchical, open: two-stage; lines: 95% intervals (a gain's cut at"
        " 100 x its estimate)"
    )
    return fig


def population_contrast_figure(rows: Sequence[Mapping], title: str = "", alpha: float = 0.05):
    """Forest plot of the population contrasts (``{variant}.contrasts.tsv`` rows): a panel
    per contrast, a line per quantity, the ratio (log axis) with its 95% interval, the
    hierarchical estimate (filled) above the two-stage reference (open); a ratio
    significant after Holm in black."""
    cons = list(dict.fromkeys(r["contrast"] for r in rows))
    qs = list(dict.fromkeys(r["parameter"] for r in rows))
    if not cons:
        return _message_figure("no contrast: the design has no pair of conditions", title)
    fig, axs = _panel_grid(len(cons), min(3, len(cons)), 2.6, 0.3 * len(qs))
    for ax, con in zip(axs, cons, strict=True):
        xs = [1.0]
        for r in rows:
            if r["contrast"] != con or not math.isfinite(float(r["ratio"])):
                continue
            y = qs.index(r["parameter"]) + (-0.15 if r["method"] == "hierarchical" else 0.15)
            sig = float(r["p_holm"]) < alpha
            c = "black" if sig else OKABE_ITO[0]
            lo = max(float(r["ci_low"]), 0.01)  # cut at a hundredfold either way
            hi = min(float(r["ci_high"]), 100.0)
            lo, hi = (lo if math.isfinite(lo) else 0.01), (hi if math.isfinite(hi) else 100.0)
            ax.plot([lo, hi], [y, y], color=c, lw=1.2)
            xs += [lo, hi]
            fill = "full" if r["method"] == "hierarchical" else "none"
            ax.plot([float(r["ratio"])], [y], "o", color=c, fillstyle=fill, ms=5)
        _log(ax, "x", (1.0,) if max(xs) / min(xs) > 30.0 else (1.0, 2.0, 5.0))
        ax.set_xlim(min(xs) / 1.3, max(xs) * 1.3)
        ax.axvline(1.0, color="grey", lw=0.8)
        ax.set_yticks(range(len(qs)), qs)
        ax.set_ylim(len(qs) - 0.5, -0.5)
        ax.set_title(con)
        ax.set_xlabel("ratio (dimensionless)")
    fig.suptitle(
        title + "\nfilled: hierarchical, open: two-stage; black: Holm p < alpha; intervals cut"
        " at 0.01 and 100"
    )
    return fig
