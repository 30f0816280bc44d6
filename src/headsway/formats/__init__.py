"""The formats layer: every file format's one writer and one reader (no science here).

* :mod:`.two_column`: the two-column CSV (``time, value``) of the lab's profiles.
* :mod:`.angles_table`: the interchange between the data stage and the model stage.
* :mod:`.frf_table`: a trial's FRF table, one row per segment and band.
* :mod:`.fits`: a trial's fit JSON, the fit table of a cohort and variant, the
  population model's JSON.
* :mod:`.rows`: row tables (TSV with a header, ``#`` comment lines): the statistics
  tables, and the one cell format (:func:`.rows.format_cell`: a float as its shortest
  round-trip ``repr``, exact and identical across runs and machines).
* :mod:`.sheets`: sample sheets and a synthetic cohort's truth.
* :mod:`.exclusion`: the records that stand in for an excluded trial's outputs.
* :mod:`.names`: the name rules and the trial and subject ids.
* :mod:`.files`: atomic writes (a failure never leaves a partial output behind), the
  path checks of the commands.
* :mod:`.fingerprint`: a raw file's content fingerprint; :mod:`.provenance`: code
  closures and content hashes.

ARCHITECTURE.md, "The layers", has the map of all layers.
"""
