"""Rule figure_recovery: true against fitted parameters at every noise level."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages_summary import figure_recovery  # noqa: E402

w = snakemake.wildcards  # noqa: F821
i = snakemake.input  # noqa: F821
figure_recovery(
    w.cohort,
    w.variant,
    i.fits,
    i.truth,
    i.refits,
    snakemake.output.png[: -len(".png")],  # noqa: F821
    spec=snakemake.params.spec,  # noqa: F821
)
