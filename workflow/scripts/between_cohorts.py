"""Rule between_cohorts: mixed models of every parameter across the cohorts."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages_summary import statistics_between  # noqa: E402

p = snakemake.params  # noqa: F821
statistics_between(
    p.fits,
    snakemake.output[0],  # noqa: F821
    variants=p.variants,
    reference=p.reference,
)
