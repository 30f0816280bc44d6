"""Population figures: forest plots of the condition values and of the contrasts, with
the two-stage reference beside the hierarchical estimate."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ..model.parameters import UNITS
from .style import (
    OKABE_ITO,
    _log,
    _message_figure,
    _panel_grid,
    amp_colour,
)

__all__ = ["population_contrast_figure", "population_figure"]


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
            c = amp_colour(float(r["amplitude_deg"]))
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
