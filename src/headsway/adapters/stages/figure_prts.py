"""The workflow rule ``figure_prts``: :func:`figure_prts`."""

from __future__ import annotations

from collections.abc import Sequence

from ...experiment.frf import FRFPlan, FRFSettings
from ...experiment.stimulus import PRTSStimulus
from ...figures.frf import prts_figure
from ...figures.style import save
from ...formats.angles_table import read_angles_table
from ...formats.exclusion import read_exclusion
from .common import path_list


def figure_prts(
    angles_paths: str | Sequence[str], out_stem: str, *, stimulus: PRTSStimulus, frf: FRFSettings
) -> None:
    """Rule ``figure_prts``: the Fig. 5 analogue from the first trial that was not
    excluded."""
    for p in path_list(angles_paths):
        if read_exclusion(p) is None:
            tab = read_angles_table(p)
            break
    else:  # the stimulus alone: the report says why
        title = "Stimulus (no trial of the reference cohort is usable: every one is excluded)"
        fig = prts_figure(stimulus, stimulus.pp_deg, None, title)
        save(fig, out_stem)
        return
    res = FRFPlan.of_table(tab, stimulus, frf.discard_cycles).frf(tab["head_deg"])
    who = " ".join(str(tab.meta.get(k, "")) for k in ("cohort", "subject", "vision"))
    fig = prts_figure(stimulus, tab.amplitude_deg, res, f"Stimulus and FRF method ({who.strip()})")
    save(fig, out_stem)
