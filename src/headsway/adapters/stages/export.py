"""The workflow rule ``export``: :func:`export`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ... import __version__
from ...formats.exclusion import read_exclusion
from ...formats.frf_table import FRF_COLUMNS, SEGMENTS, read_frf_table
from ...formats.matlab import field_name, table_struct, write_mat
from ...formats.rows import read_columns, read_rows

#: The FRF table's columns exported per trial, segment and band (besides ``H``).
FRF_FIELDS = tuple(c for c in FRF_COLUMNS if c not in ("segment", "freq_hz", "re", "im"))


def _table(path: str) -> dict:
    return table_struct(read_rows(path), read_columns(path))


def _frfs(records: Sequence[Mapping]) -> tuple[dict, list[str]]:
    """The trials' FRFs as arrays (trial x segment x band; NaN for an excluded trial) and
    each trial's exclusion ("" where it has an FRF)."""
    tables, excluded = [], []
    for r in records:
        rec = read_exclusion(r["path"])
        excluded.append("" if rec is None else f"{rec[0]}: {rec[1]}")
        tables.append(None if rec is not None else read_frf_table(r["path"])[1])
    have = [t for t in tables if t is not None]
    freq = have[0][SEGMENTS[0]]["freq_hz"] if have else np.zeros(0)
    shape = (len(records), len(SEGMENTS), freq.size)
    out = {"freq_hz": np.asarray(freq, float).reshape(-1, 1), "H": np.full(shape, np.nan + 0j)}
    out |= {k: np.full(shape, np.nan) for k in FRF_FIELDS}
    for i, t in enumerate(tables):
        if t is None:
            continue
        for j, seg in enumerate(SEGMENTS):
            if not np.array_equal(t[seg]["freq_hz"], freq):
                raise ValueError(f"{records[i]['path']}: its bands differ from the cohort's")
            out["H"][i, j] = t[seg]["H"]
            for k in FRF_FIELDS:
                out[k][i, j] = t[seg][k]
    seg = np.empty((len(SEGMENTS), 1), dtype=object)
    seg[:, 0] = SEGMENTS
    out["segment"] = seg
    return out, excluded


def export(
    records: Sequence[Mapping],
    fits: Mapping[str, str],
    intervals: Mapping[str, str],
    population: Mapping[str, str],
    contrasts: Mapping[str, str],
    out_mat: str,
    *,
    cohort: str,
    synthetic: bool,
) -> None:
    """Rule ``export``: a cohort's results as one MATLAB file (docs/data-dictionary.md):
    its trials (``records``: ``trial_id, subject, vision, amplitude_deg, trial, path`` of
    the FRF table), their FRFs, and per variant (in ``fits`` order) the fits, their
    intervals, the population values and contrasts."""
    frf, excluded = _frfs(records)
    trials = table_struct(
        [
            {
                **{k: str(r[k]) for k in ("trial_id", "subject", "vision", "trial")},
                "amplitude_deg": repr(float(r["amplitude_deg"])),
                "excluded": e,
            }
            for r, e in zip(records, excluded, strict=True)
        ],
        ("trial_id", "subject", "vision", "amplitude_deg", "trial", "excluded"),
    )
    names = list(fits)
    variants = np.empty((len(names), 1), dtype=object)
    variants[:, 0] = names
    fields = np.empty((len(names), 1), dtype=object)
    fields[:, 0] = [field_name(v) for v in names]
    content = {
        "cohort": cohort,
        "synthetic": bool(synthetic),
        "headsway_version": __version__,
        "trials": trials,
        "frf": frf,
        "variants": variants,
        "variant_fields": fields,
        "fits": {field_name(v): _table(fits[v]) for v in names},
        "intervals": {field_name(v): _table(intervals[v]) for v in names},
        "population": {field_name(v): _table(population[v]) for v in names},
        "population_contrasts": {field_name(v): _table(contrasts[v]) for v in names},
    }
    write_mat(out_mat, content, f"cohort {cohort}, written by headsway {__version__}")
