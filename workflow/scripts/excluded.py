"""Rule excluded: every excluded trial with its stage and reason."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.adapters.plain import call  # noqa: E402
from headsway.adapters.stages.excluded import excluded  # noqa: E402

call(excluded, snakemake.params.records, snakemake.output[0])  # noqa: F821
