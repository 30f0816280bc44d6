"""Rule figure_errors: each trial's fit error under every variant."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages_summary import figure_errors  # noqa: E402

figure_errors(
    snakemake.wildcards.cohort,  # noqa: F821
    dict(snakemake.input.items()),  # noqa: F821
    snakemake.output.png[: -len(".png")],  # noqa: F821
)
