"""Rule frf_between: every FRF test in one table, and the between-cohort ones."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.adapters.plain import call  # noqa: E402
from headsway.adapters.stages.frf_between import frf_between  # noqa: E402

sm = snakemake  # noqa: F821
p = sm.params
call(
    frf_between,
    p.records,
    list(sm.input.tests),
    sm.output.tests,
    sm.output.differences,
    reference=p.reference,
    frf_statistics=p.frf_statistics,
    statistics=p.statistics,
)
