"""Rule statistics: the statistics tables of one cohort."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from pathlib import Path  # noqa: E402

from headsway.adapters.plain import call  # noqa: E402
from headsway.adapters.stages.statistics import statistics  # noqa: E402

sm = snakemake  # noqa: F821
p = sm.params
call(
    statistics,
    p.fits,
    str(Path(sm.output[0]).parent),
    variants=p.variants,
    truth=sm.input.get("truth"),
    synthetic=p.synthetic,
    refits=sm.input.get("refits"),
    intervals=p.intervals,
    recovery=p.recovery,
    statistics=p.statistics,
    design=p.design,
)
