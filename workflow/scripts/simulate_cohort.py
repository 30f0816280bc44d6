"""Rule simulate_cohort: the digital twin writes a synthetic cohort."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821
from headsway.parallel import one_blas_thread  # noqa: E402

one_blas_thread()  # before numpy: the job's threads are worker processes

from headsway.stages import simulate_cohort  # noqa: E402

simulate_cohort(
    snakemake.params.synthetic,  # noqa: F821
    snakemake.params.stimulus,  # noqa: F821
    snakemake.output.sheet,  # noqa: F821
    snakemake.output.truth,  # noqa: F821
    snakemake.output.raw,  # noqa: F821
    threads=snakemake.threads,  # noqa: F821
)
