"""Rule simulate_cohort: the digital twin writes a synthetic cohort."""

import os
import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821
# this job's threads are worker processes: one BLAS thread each, so that the numbers do
# not depend on the core count (Snakemake sets OPENBLAS_NUM_THREADS to the job's threads)
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

from headsway.stages import simulate_cohort  # noqa: E402

simulate_cohort(
    snakemake.params.synthetic,  # noqa: F821
    snakemake.params.stimulus,  # noqa: F821
    snakemake.output.sheet,  # noqa: F821
    snakemake.output.truth,  # noqa: F821
    snakemake.output.raw,  # noqa: F821
    threads=snakemake.threads,  # noqa: F821
)
