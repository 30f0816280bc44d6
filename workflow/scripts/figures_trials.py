"""Rule figures_trials: one figure per trial, data FRF against every variant's fit."""

import os
import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821
# this job's threads are worker processes: one BLAS thread each, so that the numbers do
# not depend on the core count (Snakemake sets OPENBLAS_NUM_THREADS to the job's threads)
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

from headsway.stages_summary import figures_trials  # noqa: E402

p = snakemake.params  # noqa: F821
figures_trials(
    p.trials,
    p.frfs,
    snakemake.output[0],  # noqa: F821
    threads=snakemake.threads,  # noqa: F821
)
