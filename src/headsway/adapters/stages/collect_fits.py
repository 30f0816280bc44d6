"""The workflow rule ``collect_fits``: :func:`collect_fits`."""

from __future__ import annotations

from collections.abc import Sequence

from ...formats.exclusion import read_exclusion
from ...formats.fits import fit_row, read_fit_json, write_fit_table
from ...formats.rows import write_rows
from ...model.intervals import CI_COLUMNS, trial_intervals
from ...model.variants import Variants


def collect_fits(
    fit_jsons: Sequence[str], out_tsv: str, out_ci: str, *, variant: str, variants: Variants
) -> None:
    """Rule ``collect_fits``: one row per fitted trial (inputs' order), excluded trials
    left out; and the 95% interval of every fitted parameter of every trial
    (:func:`headsway.model.intervals.trial_intervals`)."""
    v = variants[variant]
    rows, cis = [], []
    for p in fit_jsons:
        if read_exclusion(p) is not None:
            continue
        rec = read_fit_json(p)
        rows.append(fit_row(rec))
        ident = {k: rows[-1][k] for k in CI_COLUMNS[:4]}
        cis.extend({**ident, **c} for c in trial_intervals(rec, v))
    write_fit_table(out_tsv, rows)
    write_rows(out_ci, CI_COLUMNS, cis)
