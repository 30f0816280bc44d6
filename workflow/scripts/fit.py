"""Rule fit: one model variant fitted to one trial."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import fit  # noqa: E402

sm = snakemake  # noqa: F821
p = sm.params
fit(
    sm.input.angles,
    sm.output[0],
    variant=p.variant,
    variants=p.variants,
    settings=p.settings,
    anthropometrics=p.anthropometrics,
    stimulus=p.stimulus,
    frf=p.frf,
    nested_json=sm.input.get("nested"),
)
