"""Rule simulate_cohort: the digital twin writes a synthetic cohort."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821
from headsway.parallel import one_blas_thread  # noqa: E402

one_blas_thread()  # before numpy: the job's threads are worker processes

from headsway.stages import simulate_cohort  # noqa: E402

sm = snakemake  # noqa: F821
simulate_cohort(
    sm.params.synthetic,
    sm.params.stimulus,
    sm.output.sheet,
    sm.output.truth,
    sm.output.raw,
    threads=sm.threads,
)
