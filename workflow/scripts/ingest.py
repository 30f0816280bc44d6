"""Rule ingest: one raw trial onto a uniform time base (or its exclusion record)."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import ingest_trial  # noqa: E402

p = snakemake.params  # noqa: F821
ingest_trial(
    p.raw,
    snakemake.output.trial,  # noqa: F821
    snakemake.output.quality,  # noqa: F821
    raw_format=p.raw_format,
    ingest=p.ingest,
    meta=p.meta,
    exclude=p.exclude,
)
