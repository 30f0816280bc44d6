"""Rule recovery_fit: one synthetic subject's trials refitted at another noise level."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages_summary import recovery_subject  # noqa: E402

p = snakemake.params  # noqa: F821
w = snakemake.wildcards  # noqa: F821
recovery_subject(
    p.synthetic,
    w.subject,
    float(w.noise),
    snakemake.output[0],  # noqa: F821
    variants=p.variants,
    names=p.names,
    fit=p.fit,
    anthropometrics=p.anthropometrics,
    stimulus=p.stimulus,
    ingest=p.ingest,
    frf=p.frf,
)
