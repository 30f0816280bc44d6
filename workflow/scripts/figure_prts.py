"""Rule figure_prts: the Fig. 5 analogue (stimulus spectrum, raw and band FRF)."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import figure_prts  # noqa: E402

sm = snakemake  # noqa: F821
figure_prts(
    list(sm.input),
    sm.output.png[: -len(".png")],
    stimulus=sm.params.stimulus,
    frf=sm.params.frf,
)
