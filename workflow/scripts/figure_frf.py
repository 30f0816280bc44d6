"""Rule figure_frf: a cohort's Fig. 6 analogue (mean head FRF per condition, with its
confidence bands) and its paired PIR difference bands."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import figure_frf  # noqa: E402

sm = snakemake  # noqa: F821
figure_frf(
    sm.wildcards.cohort,
    list(sm.input.frfs),
    sm.output.png[: -len(".png")],
    bands=sm.input.bands,
    differences=sm.input.differences,
    out_differences=sm.output.diff_png[: -len(".png")],
)
