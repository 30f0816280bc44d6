"""Rule collect_fits: one row per fitted trial of a cohort and variant."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import collect_fits  # noqa: E402

collect_fits(list(snakemake.input), snakemake.output[0])  # noqa: F821
