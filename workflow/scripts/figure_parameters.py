"""Rule figure_parameters: every variant's parameter distributions per condition."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import figure_parameters  # noqa: E402

sm = snakemake  # noqa: F821
vs = sm.params.variants
figure_parameters(
    sm.wildcards.cohort,
    {v: sm.input[v] for v in vs},
    {v: sm.output[f"png_{v}"][: -len(".png")] for v in vs},
    variants=vs,
)
