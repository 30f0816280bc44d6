"""One BLAS thread per process, set before numpy loads.

Snakemake sets ``OPENBLAS_NUM_THREADS`` to a job's threads, and two BLAS threads change
some sums in their last digit: a table's bytes would depend on the core count.  Every
process that computes (a stage job, the stage server, a tool, a worker) sets one thread
first.  This module imports nothing but ``os``: the ``headsway`` command's client loads it
before it knows whether a server takes the job.
"""

from __future__ import annotations

import os

__all__ = ["BLAS_VARIABLES", "one_blas_thread"]

#: Environment variables that set the thread count of the BLAS libraries numpy may use.
BLAS_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def one_blas_thread() -> None:
    """One BLAS thread in this process and its children; call before importing numpy."""
    for v in BLAS_VARIABLES:
        os.environ[v] = "1"
