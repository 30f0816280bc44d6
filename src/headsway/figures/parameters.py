"""Parameter figures: the fitted parameters per condition (boxes of Table 2's fits, marks
for a bound and for fits left out), the variants' paired errors, and the recovery of a
synthetic cohort's truth."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..experiment.design import VISIONS
from ..formats.fits import on_bound
from ..model.parameters import UNITS
from .style import (
    OKABE_ITO,
    _figure,
    _marks_legend,
    amp_colour,
)

__all__ = ["paired_error_figure", "parameter_figure", "recovery_figure"]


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
    # the conditions the fits have (the cohort's design), in Table 2 order
    conds = {(str(r["vision"]), float(r["amplitude_deg"])) for r in [*rows, *left_out]}
    order = [f"{v} {a:g}" for v, a in sorted(conds, key=lambda c: (VISIONS.index(c[0]), c[1]))]

    def frame(rs):
        return pd.DataFrame(
            {
                "condition": [f"{r['vision']} {float(r['amplitude_deg']):g}" for r in rs],
                "at_bound": [on_bound(r) for r in rs],
                **{p: [float(r[p]) for r in rs] for p in parameters},
            },
            columns=["condition", "at_bound", *parameters],
        )

    colours = [amp_colour(float(c.split()[1])) for c in order]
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
