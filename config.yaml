# headsway: the paper's study (Lippi, Maurer, Kammermeier) on the embedded synthetic cohort.
# Keys and defaults: workflow/schemas/config.schema.yaml.  Point a cohort at your own data
# with `trials: path/to/trials.tsv` (see docs/own-data.md).

cohorts:
  healthy:
    synthetic:
      n_subjects: 19
      seed: 2024

reference_cohort: healthy

# the lab's 80-state PRTS, 20 s cycle, 3 cycles (docs/conventions.md section 5)
stimulus:
  n_stages: 4
  feedback: [0, 0, -1, 1]
  initial: [0, 0, 0, 1]
  state_duration_s: 0.25
  n_cycles: 3
  rotate_samples: 912
  command_fs_hz: 100.0
  normalisation: lab

raw_format: {}

ingest:
  fs_hz: 100.0
  max_gap_s: 0.1

frf:
  discard_cycles: 1
  lowpass_hz: 10.0

anthropometrics:
  inertia_kg_m2: 0.4797
  leg_length_m: 0.8543
  trunk_length_m: 0.5011
  com_height_m: 0.2053
  mass_kg: 4.5
  gravity_m_s2: 9.81

fit:
  n_starts: 3
  seed: 0

# model variants as data (paper section 2.4, docs/conventions.md section 4)
variants:
  i:
    theta_fs_deg_s: 0.0
    description: "linear: no dead zones"
  ii:
    theta_fs_deg_s: 0.065
    description: tilt dead zone theta_FS = 0.065 deg/s (paper's model)
  iii:
    theta_fs_deg_s: 0.065
    free: [K_P, K_D, K_PP, K_PD, K_G, delay_s, theta_G_deg]
    fixed: {}
    nests: ii
    description: variant ii plus a fitted gravity dead zone theta_G
  ii_ht:
    theta_fs_deg_s: 0.065
    controlled: head_trunk
    description: variant ii controlling the head-to-trunk angle

# model-free FRF statistics (bands, paired/unpaired permutation tests, PERMANOVA, trial scores)
frf_statistics:
  resamples: 2000
  seed: 0
  segments: [legs, trunk, head, head_trunk]
  comparisons: [vision, amplitude, conditions, cohorts]

# population values per condition: the trials pooled (hierarchical) beside the mean of the
# fits (two-stage); docs/workflow.md, "Population values"
population:
  hierarchical_variants: [ii]
  max_relinearisations: 20
  tolerance: 0.05
  em_iterations: 100
  resamples: 2000
  seed: 0
  dispersion: true
