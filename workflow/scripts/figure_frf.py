"""Rule figure_frf: a cohort's Fig. 6 analogue (mean head FRF per condition)."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import figure_frf  # noqa: E402

sm = snakemake  # noqa: F821
figure_frf(sm.wildcards.cohort, list(sm.input), sm.output.png[: -len(".png")])
