"""Rule figure_recovery: true against fitted parameters at every noise level,
every variant."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import figure_recovery  # noqa: E402

sm = snakemake  # noqa: F821
vs = sm.params.variants
figure_recovery(
    sm.wildcards.cohort,
    {v: sm.input[v] for v in vs},
    sm.input.truth,
    sm.input.refits,
    {v: sm.output[f"png_{v}"][: -len(".png")] for v in vs},
    variants=vs,
)
