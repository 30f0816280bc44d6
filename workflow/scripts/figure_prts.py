"""Rule figure_prts: the Fig. 5 analogue (stimulus spectrum, raw and band FRF)."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages_summary import figure_prts  # noqa: E402

p = snakemake.params  # noqa: F821
figure_prts(
    list(snakemake.input),  # noqa: F821
    snakemake.output.png[: -len(".png")],  # noqa: F821
    stimulus=p.stimulus,
    frf=p.frf,
)
