"""Rule figure_parameters: every variant's parameter distributions per condition."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages_summary import figure_parameters  # noqa: E402

specs = snakemake.params.specs  # noqa: F821
out = snakemake.output  # noqa: F821
figure_parameters(
    snakemake.wildcards.cohort,  # noqa: F821
    {v: snakemake.input[v] for v in specs},  # noqa: F821
    {v: out[f"png_{v}"][: -len(".png")] for v in specs},
    specs=specs,
)
