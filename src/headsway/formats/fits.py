"""A trial's fit JSON (one variant's fit), the fit table of a cohort and variant
(:data:`FIT_COLUMNS`, one row per fitted trial) with its row's bound and convergence, and
the fitted population model's JSON."""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping, Sequence

from .files import atomic_write
from .rows import read_table, write_rows

__all__ = [
    "FIT_COLUMNS",
    "RECOVERY_COLUMNS",
    "converged",
    "fit_row",
    "on_bound",
    "read_fit_json",
    "read_fit_table",
    "read_population_model",
    "write_fit_json",
    "write_fit_table",
    "write_population_model",
]


#: Columns of a fit table (``results/fits/{cohort}/{variant}.tsv``).
FIT_COLUMNS: tuple[str, ...] = (
    "subject",
    "vision",
    "amplitude_deg",
    "trial",
    "K_P",
    "K_D",
    "K_PP",
    "K_PD",
    "K_G",
    "delay_s",
    "theta_G_deg",
    "error",
    "chi2",
    "dof",
    "n_evals",
    "converged",
    "at_bound",
    "cross_amplitude_error",
)


#: Columns of a recovery table (``results/recovery/{cohort}/x{noise}.tsv``): the fit
#: table's, with the noise level and the variant in front.
RECOVERY_COLUMNS = ("noise_factor", "marker_noise_mm", "variant", *FIT_COLUMNS, "excluded")


def _write_json(path: str | os.PathLike, obj: Mapping) -> None:
    """A JSON object, strict (no NaN), atomically."""
    with atomic_write(path) as f:
        json.dump(obj, f, indent=1, allow_nan=False)
        f.write("\n")


def _read_json_object(path: str | os.PathLike, what: str, keys: Sequence[str], need: str):
    """A JSON object that has ``keys``; ValueError naming the file and ``what`` (``need``:
    the keys as the message says them) otherwise."""
    try:
        with open(path, encoding="utf-8") as f:
            d = json.load(f)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a {what} JSON ({exc})") from None
    if not isinstance(d, dict) or any(k not in d for k in keys):
        raise ValueError(f"{path}: not a {what} JSON (no {need})")
    return d


def write_fit_json(path: str | os.PathLike, record: Mapping) -> None:
    """Write one fit (a JSON object: ``variant``, ``params``, ``error``, ``n_evals``,
    ``converged``, the FRFs, ``trial``, ...), strict JSON (no NaN)."""
    _write_json(path, record)


def read_fit_json(path: str | os.PathLike) -> dict:
    """One fit as written by :func:`write_fit_json`.

    Raises
    ------
    ValueError
        Naming the file if it is not a JSON object with ``params`` and ``error``.
    """
    return _read_json_object(path, "fit", ("params", "error"), "'params' and 'error'")


def write_population_model(path: str | os.PathLike, model: Mapping) -> None:
    """Write a fitted population model
    (:meth:`headsway.statistics.hierarchical.Hierarchical.to_json_dict`
    and the two-stage reference's values), strict JSON (no NaN: a missing cell is null)."""
    _write_json(path, model)


def read_population_model(path: str | os.PathLike) -> dict:
    """A population model as written by :func:`write_population_model`.

    Raises
    ------
    ValueError
        Naming the file if it is not a JSON object with ``hierarchical`` and ``two_stage``.
    """
    keys = ("hierarchical", "two_stage")
    return _read_json_object(path, "population model", keys, "'hierarchical', 'two_stage'")


def fit_row(record: Mapping) -> dict:
    """A fit JSON's row of the fit table."""
    return {
        **record["trial"],
        **record["params"],
        "error": record["error"],
        "chi2": record.get("chi2"),
        "dof": record.get("dof"),
        "n_evals": record["n_evals"],
        "converged": record["converged"],
        "at_bound": " ".join(record.get("at_bound", ())),
        "cross_amplitude_error": (record.get("cross_amplitude") or {}).get("error"),
    }


def on_bound(row: Mapping) -> tuple[str, ...]:
    """The parameters a fit-table row has on a bound (its ``at_bound`` column, as
    :func:`fit_row` writes it)."""
    return tuple(str(row.get("at_bound") or "").split())


def converged(row: Mapping) -> bool:
    """Whether a fit-table row's fit converged (its ``converged`` column, a bool or its
    text)."""
    return str(row.get("converged")).lower() == "true"


def write_fit_table(path: str | os.PathLike, rows: Iterable[Mapping]) -> None:
    """Write a fit table (:data:`FIT_COLUMNS`), one row per fitted trial."""
    write_rows(path, FIT_COLUMNS, rows)


def read_fit_table(path: str | os.PathLike) -> list[dict[str, str]]:
    """A fit table's rows (strings, as :func:`read_rows`), its columns checked."""
    return read_table(path, FIT_COLUMNS)
