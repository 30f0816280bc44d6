"""Rule figure_recovery: true against fitted parameters at every noise level, every
variant."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages_summary import figure_recovery  # noqa: E402

specs = snakemake.params.specs  # noqa: F821
i = snakemake.input  # noqa: F821
out = snakemake.output  # noqa: F821
figure_recovery(
    snakemake.wildcards.cohort,  # noqa: F821
    {v: i[v] for v in specs},
    i.truth,
    i.refits,
    {v: out[f"png_{v}"][: -len(".png")] for v in specs},
    specs=specs,
)
