"""FRF figures: the stimulus (Fig. 5 analogue), a cohort's FRFs by condition (Fig. 6
analogue, the headline figure), difference bands, and one trial's fit."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..experiment.design import VISIONS
from .style import (
    OKABE_ITO,
    _figure,
    _log,
    _log_freq,
    _on_branch,
    _phase_branches,
    _unwrap_deg,
    amp_colour,
)

__all__ = ["cohort_frf_figure", "difference_band_figure", "prts_figure", "trial_fit_figure"]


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
    # a column per vision level of the cohort's design (both in the paper's)
    visions = [v for v in VISIONS if any(t["vision"] == v for t in trials)] or list(VISIONS)
    amps = sorted({float(t["amplitude_deg"]) for t in trials}) or [0.5, 1.0]
    axs = fig.subplots(3, len(visions), sharex=True, sharey="row", squeeze=False)
    f_all = None
    for j, vis in enumerate(visions):
        for amp in amps:
            sel = [t for t in trials if t["vision"] == vis and float(t["amplitude_deg"]) == amp]
            if not sel:
                continue
            col = amp_colour(amp)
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
