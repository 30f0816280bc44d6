"""Rule angles: segment angles and the aligned stimulus of one trial."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import angles  # noqa: E402

sm = snakemake  # noqa: F821
angles(
    sm.input[0],
    sm.output[0],
    stimulus=sm.params.stimulus,
    amplitude_deg=sm.params.amplitude_deg,
    meta=sm.params.meta,
)
