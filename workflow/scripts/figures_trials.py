"""Rule figures_trials: one figure per trial, data FRF against every variant's fit."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821
from headsway.numerics.blas import one_blas_thread  # noqa: E402

one_blas_thread()  # before numpy: the job's threads are worker processes

from headsway.adapters.plain import call  # noqa: E402
from headsway.adapters.stages.figures_trials import figures_trials  # noqa: E402

sm = snakemake  # noqa: F821
call(figures_trials, sm.params.trials, sm.params.frfs, sm.output[0], threads=sm.threads)
