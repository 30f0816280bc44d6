"""Rule angles: segment angles and the aligned stimulus of one trial."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import angles_trial  # noqa: E402

p = snakemake.params  # noqa: F821
angles_trial(
    snakemake.input[0],  # noqa: F821
    snakemake.output[0],  # noqa: F821
    stimulus=p.stimulus,
    amplitude_deg=p.amplitude_deg,
    meta=p.meta,
)
