"""The workflow rule ``figure_parameters``: :func:`figure_parameters`."""

from __future__ import annotations

from collections.abc import Mapping

from ...figures.parameters import parameter_figure
from ...figures.style import save
from ...formats.fits import read_fit_table
from ...model.variants import Variants
from ...statistics.tables import usable_fits
from ...statistics.trials import with_combinations


def figure_parameters(
    cohort: str,
    fits: Mapping[str, str],
    out_stems: Mapping[str, str],
    *,
    variants: Variants,
    include_unconverged: bool,
) -> None:
    """Rule ``figure_parameters``: parameter distributions per condition of every variant
    (``fits``, ``out_stems`` and ``variants`` keyed by variant) and the identifiable
    combinations; a structurally degenerate variant shows its raw K_P, K_D, K_G
    (marked) beside them.  The boxes are of the fits Table 2 uses
    (:func:`headsway.statistics.tables.usable_fits`, all with ``include_unconverged``), the others
    marked as left out."""
    for variant, path in fits.items():
        rows = read_fit_table(path)
        used, gone = (
            (rows, []) if include_unconverged else usable_fits(rows, variants[variant], variants)
        )
        reported, bad = variants[variant].reported_parameters()
        shown = list(dict.fromkeys([*bad, *reported]))
        title = f"Cohort {cohort}, variant {variant}: parameters per condition"
        fig = parameter_figure(with_combinations(used), shown, title, bad, with_combinations(gone))
        save(fig, out_stems[variant])
