"""Rule frf: FRFs of every segment of one trial."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import frf_trial  # noqa: E402

p = snakemake.params  # noqa: F821
frf_trial(snakemake.input[0], snakemake.output[0], stimulus=p.stimulus, frf=p.frf)  # noqa: F821
