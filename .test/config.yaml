# The small config of the Snakemake workflow catalog's convention: two synthetic subjects,
# every built-in variant, every other setting at its default.  Run from the repository
# root: snakemake -c2 -d .test   (its results go to .test/results/)
cohorts:
  healthy:
    synthetic:
      n_subjects: 2
      seed: 5
