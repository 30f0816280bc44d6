"""The workflow rule ``collect_recovery``: :func:`collect_recovery`."""

from __future__ import annotations

from collections.abc import Sequence

from ...formats.fits import RECOVERY_COLUMNS
from ...formats.rows import read_table, write_rows


def collect_recovery(paths: Sequence[str], out_tsv: str) -> None:
    """Rule ``collect_recovery``: the recovery tables of every noise level in one
    (inputs' order); their columns must agree."""
    rows = [r for p in paths for r in read_table(p, RECOVERY_COLUMNS)]
    write_rows(out_tsv, RECOVERY_COLUMNS, rows)
