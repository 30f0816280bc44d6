"""The workflow rule ``figure_errors``: :func:`figure_errors`."""

from __future__ import annotations

from collections.abc import Mapping

from ...figures.parameters import paired_error_figure
from ...figures.style import save
from ...formats.fits import read_fit_table
from ...statistics.trials import trial_key


def figure_errors(cohort: str, fits: Mapping[str, str], out_stem: str) -> None:
    """Rule ``figure_errors``: each trial's fit error under every variant."""
    errors = {
        v: {trial_key(r): float(r["error"]) for r in read_fit_table(p)} for v, p in fits.items()
    }
    save(paired_error_figure(errors, f"Cohort {cohort}: fit error per variant"), out_stem)
