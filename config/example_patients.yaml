# Example: the healthy cohort plus two synthetic patient cohorts with hypothesised neck
# differences, so that the between-cohort comparison can be exercised before real patient
# data arrive.  Run with:
#   snakemake -c2 --configfile config/example_patients.yaml --replace-workflow-config
# (without the flag, config.yaml's settings and cohorts are merged in as well)
# The differences are hypotheses (factors on the healthy Table 2 means), not findings.

cohorts:
  healthy:
    synthetic:
      n_subjects: 19
      seed: 2024
  psp_like:
    # Progressive Supranuclear Palsy: axial rigidity, a stiffer neck, slower control
    synthetic:
      n_subjects: 12
      seed: 3001
      differences: {K_PP: 1.8, K_PD: 1.5, delay_s: 1.3}
  ipd_like:
    # Idiopathic Parkinson's disease: rigidity, milder than PSP
    synthetic:
      n_subjects: 12
      seed: 3002
      differences: {K_PP: 1.3, K_PD: 1.2}

reference_cohort: healthy
