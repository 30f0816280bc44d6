"""Rule figure_frf_between: the between-cohort PIR difference bands."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import figure_frf_between  # noqa: E402

sm = snakemake  # noqa: F821
figure_frf_between(sm.input[0], sm.output.png[: -len(".png")])
