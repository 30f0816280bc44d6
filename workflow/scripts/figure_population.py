"""Rule figure_population: forest plots of a cohort's population values and contrasts."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import figure_population  # noqa: E402

sm = snakemake  # noqa: F821
o = sm.output
figure_population(
    sm.wildcards.cohort,
    sm.input.values,
    sm.input.contrasts,
    o.png[: -len(".png")],
    o.contrasts_png[: -len(".png")],
    variant=sm.params.variant,
    alpha=sm.params.alpha,
)
