"""Rule figures_trials: one figure per trial, data FRF against every variant's fit."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821
from headsway.parallel import one_blas_thread  # noqa: E402

one_blas_thread()  # before numpy: the job's threads are worker processes

from headsway.stages_summary import figures_trials  # noqa: E402

p = snakemake.params  # noqa: F821
figures_trials(
    p.trials,
    p.frfs,
    snakemake.output[0],  # noqa: F821
    threads=snakemake.threads,  # noqa: F821
)
