"""Rule between_cohorts: mixed models of every parameter across the cohorts."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.adapters.plain import call  # noqa: E402
from headsway.adapters.stages.between_cohorts import between_cohorts  # noqa: E402

sm = snakemake  # noqa: F821
p = sm.params
call(
    between_cohorts,
    p.fits,
    sm.output[0],
    variants=p.variants,
    reference=p.reference,
    statistics=p.statistics,
)
