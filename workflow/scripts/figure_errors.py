"""Rule figure_errors: each trial's fit error under every variant."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import figure_errors  # noqa: E402

sm = snakemake  # noqa: F821
figure_errors(sm.wildcards.cohort, dict(sm.input.items()), sm.output.png[: -len(".png")])
