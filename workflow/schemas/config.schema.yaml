$schema: "https://json-schema.org/draft/2020-12/schema"
description: headsway workflow configuration (defaults are filled in)
type: object
additionalProperties: false
properties:
  cohorts:
    type: object
    description: "cohort name -> trials: a sample sheet, or synthetic: generator settings"
    minProperties: 1
    propertyNames: {pattern: "^[A-Za-z0-9][A-Za-z0-9_.-]*$"}
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        trials:
          type: string
          description: path of the cohort's trials.tsv (relative to the working directory)
        raw_format:
          type: object
          description: "a recorded cohort's own raw_format keys, over the top-level raw_format (its site's export)"
        synthetic:
          type: object
          description: settings of headsway.twin.spec.CohortSpec
          additionalProperties: false
          properties:
            n_subjects: {type: integer, minimum: 1}
            seed: {type: integer}
            visions: {type: array, items: {enum: [EO, EC]}, minItems: 1}
            amplitudes_deg: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 1, uniqueItems: true, description: "the largest: headsway.twin.spec.MAX_AMPLITUDE_DEG"}
            trials: {type: integer, minimum: 1}
            subject_share: {type: number, minimum: 0, exclusiveMaximum: 1}
            differences:
              type: object
              additionalProperties: {type: number, exclusiveMinimum: 0}
            preset: {enum: [realistic, clean], description: "starting point of the other keys (default realistic)"}
            head_variant: {type: string}
            theta_G_deg: {type: number, minimum: 0}
            effects: {enum: [table2, none]}
            effect_scale: {type: number, minimum: 0, description: "the Table 2 condition differences to this power (log scale; 1 the paper's)"}
            spread: {enum: [calibrated, table2, none], description: "true between-subject spread: Table 2's less the estimation noise (calibrated), Table 2's, or none"}
            marker_noise_mm: {type: number, minimum: 0}
            neck_noise_nm: {type: number, minimum: 0}
            neck_noise_corner_hz: {type: number, exclusiveMinimum: 0}
            drift_nm: {type: number, minimum: 0, description: "RMS of a slow 1/f neck-torque drift (0: none)"}
            drift_corner_hz: {type: number, exclusiveMinimum: 0}
            anthro_cv: {type: number, minimum: 0}
            platform_corner_hz: {type: number, minimum: 0}
            platform_noise_deg: {type: number, minimum: 0}
            time_jitter_s: {type: number, minimum: 0}
            dropouts: {type: integer, minimum: 0}
            dropout_samples: {type: array, items: {type: integer, minimum: 1}, minItems: 2, maxItems: 2}
            platform_lag_s: {type: array, items: {type: number, minimum: 0}, minItems: 2, maxItems: 2}
            quiet_stance_s: {type: array, items: {type: number, minimum: 0}, minItems: 2, maxItems: 2}
            raw_fs_hz: {type: number, exclusiveMinimum: 0}
            tail_s: {type: number, minimum: 0}
      oneOf:
        - required: [trials]
        - required: [synthetic]
  reference_cohort:
    type: string
    description: the cohort the others are compared with (default the first)
  stimulus:
    type: object
    default: {}
    additionalProperties: false
    properties:
      n_stages: {type: integer, minimum: 1, default: 4}
      feedback: {type: array, items: {type: integer}, default: [0, 0, -1, 1]}
      initial: {type: array, items: {type: integer, minimum: 0, maximum: 2}, default: [0, 0, 0, 1]}
      state_duration_s: {type: number, exclusiveMinimum: 0, default: 0.25}
      n_cycles: {type: integer, minimum: 2, default: 3}
      rotate_samples: {type: integer, minimum: 0, default: 912}
      command_fs_hz: {type: number, exclusiveMinimum: 0, default: 100.0}
      lead_zeros: {type: integer, minimum: 0, default: 197}
      tail_zeros: {type: integer, minimum: 0, default: 192}
      normalisation: {enum: [lab, peak_to_peak], default: lab}
      band_groups:
        type: array
        items: {type: array, items: {type: integer, minimum: 1}, minItems: 2, maxItems: 2}
        default: [[1, 1], [2, 2], [3, 4], [4, 5], [5, 7], [6, 9], [8, 11], [10, 13], [12, 16], [16, 20], [20, 25]]
  raw_format:
    type: object
    default: {}
    description: how to read another lab's raw export (headsway.data.raw.RawFormat)
    additionalProperties: false
    properties:
      rename: {type: object, additionalProperties: {type: string}, default: {}}
      units: {enum: [mm, m], description: "default: the file's own '# units:' key (mm)"}
      axes:
        type: object
        additionalProperties: false
        default: {x: x, y: y, z: z}
        properties:
          x: {type: string, pattern: "^[+-]?[xyz]$"}
          y: {type: string, pattern: "^[+-]?[xyz]$"}
          z: {type: string, pattern: "^[+-]?[xyz]$"}
      markers:
        type: object
        additionalProperties: {type: string}
        default: {}
        description: "labelled formats (Vicon CSV, Qualisys TSV, C3D): marker number 1-9 -> the file's label"
      platform_markers:
        type: array
        items: {type: string}
        default: []
        description: "labelled formats: two or more markers on the platform; its tilt from their geometry"
      c3d_platform: {type: string}
      c3d_platform_scale: {type: number, default: 1.0}
  ingest:
    type: object
    default: {}
    additionalProperties: false
    properties:
      fs_hz: {type: number, exclusiveMinimum: 0, default: 100.0}
      max_gap_s: {type: number, minimum: 0, default: 0.1}
      leg_length_range_m: {type: array, items: {type: number}, minItems: 2, maxItems: 2, default: [0.55, 1.25]}
      trunk_length_range_m: {type: array, items: {type: number}, minItems: 2, maxItems: 2, default: [0.15, 0.8]}
      outlier_sigma: {type: number, exclusiveMinimum: 0, default: 10.0}
      outlier_floor_mm: {type: number, minimum: 0, default: 0.5}
      outlier_floor_deg: {type: number, minimum: 0, default: 0.02}
  frf:
    type: object
    default: {}
    additionalProperties: false
    properties:
      discard_cycles: {type: integer, minimum: 0, default: 1}
      lowpass_hz: {type: number, exclusiveMinimum: 0, default: 10.0}
  anthropometrics:
    type: object
    default: {}
    additionalProperties: false
    properties:
      inertia_kg_m2: {type: number, exclusiveMinimum: 0, default: 0.4797}
      leg_length_m: {type: number, exclusiveMinimum: 0, default: 0.8543}
      trunk_length_m: {type: number, exclusiveMinimum: 0, default: 0.5011}
      com_height_m: {type: number, exclusiveMinimum: 0, default: 0.2053}
      mass_kg: {type: number, exclusiveMinimum: 0, default: 4.5}
      gravity_m_s2: {type: number, exclusiveMinimum: 0, default: 9.81}
  fit:
    type: object
    default: {}
    additionalProperties: false
    properties:
      n_starts: {type: integer, minimum: 1, default: 3}
      seed: {type: integer, default: 0}
      start_spread: {type: number, minimum: 0, default: 0.4}
      max_evals_start: {type: integer, minimum: 10, default: 150}
      max_evals_restart: {type: integer, minimum: 10, default: 600}
      max_restarts: {type: integer, minimum: 0, default: 3}
      n_polish: {type: integer, minimum: 0, default: 2}
      nested_starts: {type: integer, minimum: 1, default: 1}
      max_iter_polish: {type: integer, minimum: 1, default: 60}
      xatol: {type: number, exclusiveMinimum: 0, default: 1.0e-7}
      fatol: {type: number, exclusiveMinimum: 0, default: 1.0e-9}
      polish: {type: boolean, default: true}
      td_substeps: {type: integer, minimum: 1, default: 1}
      practical_rel_std: {type: number, exclusiveMinimum: 0, default: 0.5}
      structural_rel_sv: {type: number, exclusiveMinimum: 0, default: 1.0e-6}
      optimality_tol: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.05, description: "converged: no single parameter's move lowers chi^2 by more than about this squared (headsway.model.identifiability.kkt_violations)"}
  variants:
    type: object
    minProperties: 1
    propertyNames: {pattern: "^[A-Za-z0-9][A-Za-z0-9_.-]*$"}
    description: "variant name -> headsway.model.variants.Variant settings (default: the built-in i, ii, iii, ii_ht)"
    additionalProperties:
      type: object
      additionalProperties: false
      required: [theta_fs_deg_s]
      properties:
        theta_fs_deg_s: {type: number, minimum: 0}
        controlled: {enum: [head_space, head_trunk]}
        free: {type: array, items: {enum: [K_P, K_D, K_PP, K_PD, K_G, delay_s, theta_G_deg]}, uniqueItems: true}
        fixed: {type: object, additionalProperties: {type: number}}
        bounds: {type: object, additionalProperties: {type: array, items: {type: number}, minItems: 2, maxItems: 2}}
        start: {type: object, additionalProperties: {type: number}}
        nests: {type: string}
        description: {type: string}
  recovery:
    type: object
    default: {}
    description: recovery audit of synthetic cohorts (refits at other marker-noise levels)
    additionalProperties: false
    properties:
      noise_factors:
        type: array
        description: marker noise as multiples of the cohort's own (0 = noiseless); the own level (1) comes from the cohort's fits
        items: {type: number, minimum: 0}
        uniqueItems: true
        default: [0, 3]
      variants:
        type: array
        description: variants refitted at those levels (all variants are audited at the own level)
        items: {type: string}
        uniqueItems: true
        default: [ii]
      max_median_rel_error: {type: number, exclusiveMinimum: 0, default: 0.25}
      min_correlation: {type: number, minimum: -1, maximum: 1, default: 0.7}
  statistics:
    type: object
    default: {}
    additionalProperties: false
    properties:
      alpha: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.05}
      table2_n_se: {type: number, exclusiveMinimum: 0, default: 3.0}
      include_unconverged: {type: boolean, default: false, description: keep fits that did not converge or stopped at a bound in Table 2, the ANOVAs and the mixed models}
  frf_statistics:
    type: object
    default: {}
    additionalProperties: false
    description: model-free FRF group statistics (headsway.statistics.frfstats); the level is statistics.alpha
    properties:
      resamples: {type: integer, minimum: 99, default: 2000, description: bootstrap resamples and permutations per band or test}
      seed: {type: integer, minimum: 0, default: 0, description: seed of every resampling (each result mixes in its own name)}
      segments:
        type: array
        minItems: 1
        uniqueItems: true
        items: {enum: [legs, trunk, head, head_trunk]}
        default: [legs, trunk, head, head_trunk]
        description: segments whose PIRs form the supervector of the tests and trial scores
      comparisons:
        type: array
        minItems: 1
        uniqueItems: true
        items: {enum: [vision, amplitude, conditions, cohorts]}
        default: [vision, amplitude, conditions, cohorts]
        description: vision and amplitude (paired), conditions (PERMANOVA within subjects), cohorts (unpaired against the reference cohort, PERMANOVA across cohorts)
      min_subjects: {type: integer, minimum: 3, default: 3, description: fewest subjects for a band or test}
  population:
    type: object
    default: {}
    additionalProperties: false
    description: population values per condition, hierarchical and two-stage (headsway.statistics.population); the level is statistics.alpha
    properties:
      hierarchical_variants: {type: array, items: {type: string}, uniqueItems: true, default: [ii], description: "the variants pooled hierarchically (10-20 s of one core each on the default cohort); every variant gets the two-stage reference"}
      max_relinearisations: {type: integer, minimum: 1, default: 20, description: outer iterations (linearise every trial, fit the linear mixed model, move every trial)}
      tolerance: {type: number, exclusiveMinimum: 0, default: 0.05, description: the iterations stop when no condition mean moves by more than this many of its standard errors}
      em_iterations: {type: integer, minimum: 1, default: 100, description: EM iterations of one linear mixed-model fit (warm-started at each relinearisation)}
      resamples: {type: integer, minimum: 1, default: 2000, description: subject resamples of the two-stage reference}
      seed: {type: integer, minimum: 0, default: 0, description: seed of the two-stage resamples}
      dispersion: {type: boolean, default: true, description: "scale the trials' likelihoods by the cohort's pooled chi^2 / dof at the fits (quasi-likelihood)"}
required: [cohorts]
