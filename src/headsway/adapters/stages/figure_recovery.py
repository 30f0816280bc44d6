"""The workflow rule ``figure_recovery``: :func:`figure_recovery`."""

from __future__ import annotations

from collections.abc import Mapping

from ...figures.parameters import recovery_figure
from ...figures.style import save
from ...formats.fits import converged, on_bound, read_fit_table
from ...formats.rows import read_rows
from ...formats.sheets import read_truth_table
from ...model.variants import Variants
from ...statistics.trials import trial_key, with_combinations


def figure_recovery(
    cohort: str,
    fits: Mapping[str, str],
    truth: str,
    refits: str,
    out_stems: Mapping[str, str],
    *,
    variants: Variants,
) -> None:
    """Rule ``figure_recovery``: true against fitted parameters of every variant
    (``fits``, ``out_stems`` and ``variants`` keyed by variant) at every noise level it
    was fitted at (the cohort's own fits are level x1)."""
    true_by = {trial_key(r): r for r in with_combinations(read_truth_table(truth))}
    refit_rows = read_rows(refits)
    for variant, path in fits.items():
        reported = [k for k in variants[variant].reported_parameters()[0] if k != "theta_G_deg"]
        levels = {1.0: read_fit_table(path)}
        for r in refit_rows:
            if r["variant"] == variant and not r.get("excluded"):
                levels.setdefault(float(r["noise_factor"]), []).append(r)
        pairs, marks = {}, {}
        for f in sorted(levels):
            lr = with_combinations(levels[f])
            keys = [trial_key(r) for r in lr]
            lab = "noiseless" if f == 0 else f"noise x{f:g}" + (" (own)" if f == 1 else "")
            pairs[lab] = (
                {k: [float(true_by[t][k]) for t in keys] for k in reported},
                {k: [float(r[k]) for r in lr] for k in reported},
            )
            marks[lab] = {
                k: [
                    "left out" if not converged(r) else "bound" if k in on_bound(r) else ""
                    for r in lr
                ]
                for k in reported
            }
        title = f"Cohort {cohort}, variant {variant}: true against fitted"
        save(recovery_figure(pairs, reported, title, marks), out_stems[variant])
