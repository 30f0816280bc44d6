"""Rule excluded: every excluded trial with its stage and reason."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import collect_excluded  # noqa: E402

collect_excluded(snakemake.params.records, snakemake.output[0])  # noqa: F821
