"""Rule recovery_fit: a synthetic cohort's trials refitted at another noise level."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821
from headsway.parallel import one_blas_thread  # noqa: E402

one_blas_thread()  # before numpy: the job's threads are worker processes

from headsway.stages import recovery_fit  # noqa: E402

sm = snakemake  # noqa: F821
p = sm.params
recovery_fit(
    p.synthetic,
    float(sm.wildcards.noise),
    sm.output[0],
    variants=p.variants,
    names=p.names,
    settings=p.settings,
    anthropometrics=p.anthropometrics,
    stimulus=p.stimulus,
    ingest=p.ingest,
    frf=p.frf,
    threads=sm.threads,
)
