"""The workflow rule ``frf``: :func:`frf`."""

from __future__ import annotations

from ...experiment.frf import FRFPlan, FRFSettings
from ...experiment.stimulus import PRTSStimulus
from ...formats.angles_table import read_angles_table
from ...formats.exclusion import write_exclusion
from ...formats.frf_table import write_frf_table
from .common import excluded_inputs


def frf(angles_path: str, out_frf: str, *, stimulus: PRTSStimulus, frf: FRFSettings) -> None:
    """Rule ``frf``: FRFs of legs, trunk, head and head-to-trunk with coherence and 95%
    bounds (:func:`headsway.formats.frf_table.write_frf_table`)."""
    rec = excluded_inputs(angles_path)
    if rec is not None:
        write_exclusion(out_frf, *rec)
        return
    tab = read_angles_table(angles_path)
    plan = FRFPlan.of_table(tab, stimulus, frf.discard_cycles)
    sig = {
        "legs": tab["legs_deg"],
        "trunk": tab["trunk_deg"],
        "head": tab["head_deg"],
        "head_trunk": tab["head_deg"] - tab["trunk_deg"],
    }
    # a head band's noise is what the legs' and trunk's own sway do not explain: they
    # drive the head through the neck, and a model driven by them has that part
    body = (tab["legs_deg"], tab["trunk_deg"])
    reg = {"legs": (), "trunk": (), "head": body, "head_trunk": body}
    write_frf_table(out_frf, tab.meta, {k: plan.frf(v, reg[k]) for k, v in sig.items()})
