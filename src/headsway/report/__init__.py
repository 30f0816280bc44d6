"""The HTML report: one self-contained file a researcher reads.

Sections: a summary, provenance (package versions, the config and its hash, the code's
content hash, the date), methods (generated from the run's settings, with the Fig. 5
analogue), then per cohort: its first screen (key findings beside the headline figure),
what the data say, Table 2 and the ANOVA per variant with its parameter distributions,
the population values, the variant audit, the recovery audit and the Table 2 check
(synthetic cohorts), the excluded trials, and every trial's fit; then the between-cohort
comparisons.  Each module is one step, a function of the one before:

* :mod:`.tables` -- loading a cohort's TSV tables (strings) and the report's tables
  from them;
* :mod:`.format` -- numbers, p-values and intervals as text, the ``Sentence`` and
  ``Table`` data;
* :mod:`.sentences`, :mod:`.verdict` -- decisions: which effects are significant at the
  configured alpha and what each sentence says (as data, tested as such);
* :mod:`.summary` -- the first screen's key findings and its layout check;
* :mod:`.render` -- the Jinja2 templates of ``templates/`` (autoescaped, with the style
  sheet), which only lay the data out, and the provenance.

Everything shown is read from the workflow's TSV tables and PNG figures, so each number
in the report is traceable to a file; figures are embedded (base64), so the file opens in
a browser without a server.  The templates are this package's data: every module of it
is hashed with them (:mod:`headsway.formats.provenance`).
"""
