"""Rule collect_recovery: the recovery refits of every noise level in one table."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.adapters.plain import call  # noqa: E402
from headsway.adapters.stages.collect_recovery import collect_recovery  # noqa: E402

call(collect_recovery, list(snakemake.input), snakemake.output[0])  # noqa: F821
