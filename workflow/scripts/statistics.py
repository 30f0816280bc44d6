"""Rule statistics: the statistics tables of one cohort."""

import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages_summary import statistics_cohort  # noqa: E402

p = snakemake.params  # noqa: F821
i = snakemake.input  # noqa: F821
statistics_cohort(
    p.fits,
    str(Path(snakemake.output[0]).parent),  # noqa: F821
    variants=p.variants,
    truth=i.get("truth"),
    synthetic=p.synthetic,
    refits=i.get("refits"),
    recovery=p.recovery,
    statistics=p.statistics,
)
