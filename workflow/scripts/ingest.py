"""Rule ingest: one raw trial onto a uniform time base (or its exclusion record)."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import ingest  # noqa: E402

sm = snakemake  # noqa: F821
ingest(
    sm.params.raw,
    sm.output.trial,
    sm.output.quality,
    raw_format=sm.params.raw_format,
    settings=sm.params.settings,
    meta=sm.params.meta,
    exclude=sm.params.exclude,
)
