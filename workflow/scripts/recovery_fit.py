"""Rule recovery_fit: a synthetic cohort's trials refitted at another noise level."""

import os
import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821
# this job's threads are worker processes: one BLAS thread each, so that the numbers do
# not depend on the core count (Snakemake sets OPENBLAS_NUM_THREADS to the job's threads)
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

from headsway.stages_summary import recovery_level  # noqa: E402

p = snakemake.params  # noqa: F821
recovery_level(
    p.synthetic,
    float(snakemake.wildcards.noise),  # noqa: F821
    snakemake.output[0],  # noqa: F821
    variants=p.variants,
    names=p.names,
    fit=p.fit,
    anthropometrics=p.anthropometrics,
    stimulus=p.stimulus,
    ingest=p.ingest,
    frf=p.frf,
    threads=snakemake.threads,  # noqa: F821
)
