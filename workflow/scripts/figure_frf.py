"""Rule figure_frf: a cohort's Fig. 6 analogue (mean head FRF per condition)."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages_summary import figure_frf  # noqa: E402

figure_frf(
    snakemake.wildcards.cohort,  # noqa: F821
    list(snakemake.input),  # noqa: F821
    snakemake.output.png[: -len(".png")],  # noqa: F821
)
