"""Rule figure_parameters: one variant's parameter distributions per condition."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages_summary import figure_parameters  # noqa: E402

w = snakemake.wildcards  # noqa: F821
figure_parameters(
    w.cohort,
    w.variant,
    snakemake.input[0],  # noqa: F821
    snakemake.output.png[: -len(".png")],  # noqa: F821
    spec=snakemake.params.spec,  # noqa: F821
)
