$schema: "https://json-schema.org/draft/2020-12/schema"
description: one row of a cohort's sample sheet (trials.tsv)
type: object
properties:
  subject: {type: string, pattern: "^[A-Za-z0-9][A-Za-z0-9_.-]*$"}
  vision: {enum: [EO, EC]}
  amplitude_deg: {type: string, pattern: "^[0-9]*\\.?[0-9]+$"}
  path: {type: string, minLength: 1}
  trial: {type: string, pattern: "^[0-9]+$"}
  exclude: {type: string, description: "a boolean or a reason: empty, no, false, 0 keep the trial; yes, true, 1 exclude it; any other text excludes it with that reason (headsway.formats.sheets.exclusion_of)"}
required: [subject, vision, amplitude_deg, path]
