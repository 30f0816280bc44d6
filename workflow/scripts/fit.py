"""Rule fit: one model variant fitted to one trial."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.stages import fit_trial_file  # noqa: E402

p = snakemake.params  # noqa: F821
fit_trial_file(
    snakemake.input.angles,  # noqa: F821
    snakemake.output[0],  # noqa: F821
    variant=p.variant,
    variants=p.variants,
    fit=p.fit,
    anthropometrics=p.anthropometrics,
    stimulus=p.stimulus,
    frf=p.frf,
    nested_json=snakemake.input.get("nested"),  # noqa: F821
)
