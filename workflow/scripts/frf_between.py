"""Rule frf_between: every FRF test in one table, and the between-cohort ones."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.adapters.stages.frf_between import frf_between  # noqa: E402

sm = snakemake  # noqa: F821
p = sm.params
frf_between(
    p.records,
    list(sm.input.tests),
    sm.output.tests,
    sm.output.differences,
    reference=p.reference,
    settings=p.settings,
    statistics=p.statistics,
)
