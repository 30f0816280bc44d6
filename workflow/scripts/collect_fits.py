"""Rule collect_fits: one row per fitted trial of a cohort and variant."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.adapters.plain import call  # noqa: E402
from headsway.adapters.stages.collect_fits import collect_fits  # noqa: E402

sm = snakemake  # noqa: F821
call(
    collect_fits,
    list(sm.input),
    sm.output.fits,
    sm.output.ci,
    variant=sm.wildcards.variant,
    variants=sm.params.variants,
)
