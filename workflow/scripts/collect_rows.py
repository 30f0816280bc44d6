"""Rules collecting per-part TSVs of the same columns into one table."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages_summary import collect_rows  # noqa: E402

collect_rows(list(snakemake.input), snakemake.output[0])  # noqa: F821
