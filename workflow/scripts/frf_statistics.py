"""Rule frf_statistics: a cohort's model-free FRF statistics."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.adapters.plain import call  # noqa: E402
from headsway.adapters.stages.frf_statistics import frf_statistics  # noqa: E402

sm = snakemake  # noqa: F821
p = sm.params
call(
    frf_statistics,
    p.records,
    p.reference_records,
    dict(sm.output.items()),
    cohort=sm.wildcards.cohort,
    reference=p.reference,
    frf_statistics=p.frf_statistics,
    statistics=p.statistics,
    design=p.design,
)
