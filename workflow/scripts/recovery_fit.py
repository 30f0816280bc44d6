"""Rule recovery_fit: a synthetic cohort's trials refitted at another noise level."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821
from headsway.parallel import one_blas_thread  # noqa: E402

one_blas_thread()  # before numpy: the job's threads are worker processes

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
