# The workflow is workflow/Snakefile (the Snakemake workflow catalog's layout); this file
# runs it from the repository root.  A rule in an included file cannot be the default
# target (snakemake/snakemake#2773), hence this one.
include: "workflow/Snakefile"


rule default:
    default_target: True
    input:
        rules.all.input,
