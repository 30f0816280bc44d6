"""Rule frf: FRFs of every segment of one trial."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import frf  # noqa: E402

sm = snakemake  # noqa: F821
frf(sm.input[0], sm.output[0], stimulus=sm.params.stimulus, settings=sm.params.settings)
