# headsway: from motion-capture markers to fitted DEC neck models and the report.
# Run: snakemake -c2   (README: set-up, outputs, adding cohorts)
from snakemake.utils import min_version

min_version("8.0")


configfile: "config.yaml"


include: "workflow/rules/common.smk"


wildcard_constraints:
    cohort=_alt(COHORTS),
    trial=_alt(t for _, t in TRIALS),
    variant=_alt(VARIANTS),


include: "workflow/rules/simulate.smk"
include: "workflow/rules/ingest.smk"
include: "workflow/rules/angles.smk"
include: "workflow/rules/frf.smk"
include: "workflow/rules/fit.smk"
include: "workflow/rules/recovery.smk"
include: "workflow/rules/statistics.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/report.smk"


onstart:
    compile_package()


rule all:
    input:
        "results/report.html",
