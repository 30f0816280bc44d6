"""A cohort's sample sheet (one row per trial: subject, vision, amplitude, trial, path, an
optional exclusion) and a synthetic cohort's ground truth."""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from .fits import FIT_COLUMNS
from .names import check_name, trial_id
from .rows import read_table, write_rows

__all__ = [
    "AMPLITUDE_TOL_DEG",
    "EXCLUDED_WITHOUT_REASON",
    "NOT_EXCLUDED",
    "SHEET_COLUMNS",
    "SHEET_OPTIONAL",
    "TRUTH_COLUMNS",
    "SheetRow",
    "exclusion_of",
    "read_sample_sheet",
    "read_truth_table",
    "write_sample_sheet",
    "write_truth_table",
]


#: Columns of a synthetic cohort's ground truth (``results/cohorts/{cohort}/truth.tsv``);
#: the parameters are :data:`headsway.model.parameters.PARAM_NAMES` (a test checks).
TRUTH_COLUMNS: tuple[str, ...] = (
    "subject",
    "vision",
    "amplitude_deg",
    "trial",
    *FIT_COLUMNS[4:11],
    "onset_s",
    "platform_lag_s",
    "legs_rms_deg",
    "trunk_rms_deg",
    "head_rms_deg",
)


def write_truth_table(path: str | os.PathLike, rows: Iterable[Mapping]) -> None:
    """Write a synthetic cohort's ground truth, one row per trial."""
    write_rows(path, TRUTH_COLUMNS, rows)


def read_truth_table(path: str | os.PathLike) -> list[dict[str, str]]:
    """A ground-truth table's rows (strings), its columns checked."""
    return read_table(path, TRUTH_COLUMNS)


#: Two sample-sheet amplitudes on the same grid step of this size (deg) are one amplitude.
AMPLITUDE_TOL_DEG = 1e-6


#: Columns of a sample sheet as the generator writes it (a user's sheet may also have
#: ``exclude``, and needs only ``subject, vision, amplitude_deg, path``).
SHEET_COLUMNS: tuple[str, ...] = ("subject", "vision", "amplitude_deg", "trial", "path")


SHEET_OPTIONAL: tuple[str, ...] = ("trial", "exclude")


def write_sample_sheet(path: str | os.PathLike, rows: Iterable[Mapping]) -> None:
    """Write a sample sheet (:data:`SHEET_COLUMNS`); paths relative to the sheet."""
    write_rows(path, SHEET_COLUMNS, rows)


#: ``exclude`` values that mean "not excluded" and "excluded, no reason given" (compared
#: without regard to case); any other text excludes the trial with that text as reason.
NOT_EXCLUDED = ("", "no", "false", "0", "n", "off")


EXCLUDED_WITHOUT_REASON = ("yes", "true", "1", "y", "on")


def exclusion_of(value: str) -> str:
    """A sheet's ``exclude`` cell as the trial's exclusion: ``""`` (not excluded),
    ``"yes"`` (excluded, no reason given) or the reason."""
    v = " ".join(str(value).split())
    if v.lower() in NOT_EXCLUDED:
        return ""
    if v.lower() in EXCLUDED_WITHOUT_REASON:
        return "yes"
    return v


@dataclass(frozen=True)
class SheetRow:
    """One row of a sample sheet.

    ``exclude`` is ``""`` (not excluded), ``"yes"`` (excluded without a reason) or the
    reason (:func:`exclusion_of`); ``where`` is ``sheet:line``, for messages."""

    subject: str
    vision: str
    amplitude_deg: float
    path: Path
    trial: int
    exclude: str
    where: str = ""

    @property
    def trial_id(self) -> str:
        """Stable identifier used in file names (:func:`trial_id`)."""
        return trial_id(self.subject, self.vision, self.amplitude_deg, self.trial)


def read_sample_sheet(path: str | os.PathLike, check_paths: bool = True) -> list[SheetRow]:
    """Read and validate a sample sheet.

    A row's ``path`` is relative to the sheet and must stay inside the sheet's folder as
    written (a folder there may be a symbolic link to the data elsewhere); it is returned
    as given, not resolved.

    Raises
    ------
    ValueError
        Naming the sheet and row: missing columns, a vision other than EO/EC, a
        non-positive or non-numeric amplitude, a non-integer trial, duplicate
        (subject, vision, amplitude, trial), subjects that differ only in case, a name
        that cannot be a file name, a path outside the sheet's folder or that does not
        exist.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: sample sheet does not exist")
    lines = [ln.rstrip("\r") for ln in path.read_text(encoding="utf-8-sig").split("\n")]
    numbered = [(i, ln) for i, ln in enumerate(lines, 1) if ln.strip() and not ln.startswith("#")]
    if not numbered:
        raise ValueError(f"{path}: empty sample sheet")
    header = [h.strip() for h in numbered[0][1].split("\t")]
    need = [c for c in SHEET_COLUMNS if c not in SHEET_OPTIONAL]
    missing = [c for c in need if c not in header]
    if missing:
        raise ValueError(f"{path}: sample sheet lacks column(s) {missing}; found {header}")
    unknown = sorted(set(header) - {*need, *SHEET_OPTIONAL})
    if unknown:
        raise ValueError(f"{path}: unknown sample-sheet column(s) {unknown}")
    base = Path(os.path.abspath(path.parent))
    rows: list[SheetRow] = []
    seen: dict[tuple, int] = {}
    ids: dict[str, int] = {}
    spelled: dict[str, tuple[str, int]] = {}
    for ln_no, ln in numbered[1:]:
        parts = [p.strip() for p in ln.split("\t")]
        parts += [""] * (len(header) - len(parts))
        if len(parts) > len(header):
            raise ValueError(f"{path}:{ln_no}: {len(parts)} fields, the header has {len(header)}")
        r = dict(zip(header, parts, strict=True))
        where = f"{path}:{ln_no}"
        if not r["subject"]:
            raise ValueError(f"{where}: subject is empty")
        check_name(r["subject"], f"{where}: subject")
        first = spelled.setdefault(r["subject"].casefold(), (r["subject"], ln_no))
        if first[0] != r["subject"]:
            raise ValueError(
                f"{where}: subject {r['subject']!r} differs only in case from {first[0]!r} "
                f"of row {first[1]}; on a case-insensitive file system their files would "
                "overwrite each other (spell a subject one way)"
            )
        if r["vision"] not in ("EO", "EC"):
            raise ValueError(f"{where}: vision must be EO or EC, got {r['vision']!r}")
        try:
            amp = float(r["amplitude_deg"])
        except ValueError:
            raise ValueError(
                f"{where}: amplitude_deg {r['amplitude_deg']!r} is not a number"
            ) from None
        if not (math.isfinite(amp) and amp > 0):
            raise ValueError(f"{where}: amplitude_deg must be positive, got {amp}")
        tr = r.get("trial", "") or "1"
        try:
            trial = int(tr)
        except ValueError:
            raise ValueError(f"{where}: trial {tr!r} is not an integer") from None
        # amplitudes within AMPLITUDE_TOL_DEG are one amplitude (1 and 1.0000001)
        key = (r["subject"], r["vision"], round(amp / AMPLITUDE_TOL_DEG), trial)
        if key in seen:
            raise ValueError(
                f"{where}: duplicate of row {seen[key]} (subject {key[0]}, {key[1]}, "
                f"{amp:g} deg, trial {trial}; amplitudes within {AMPLITUDE_TOL_DEG:g} deg "
                "are the same)"
            )
        seen[key] = ln_no
        tid = trial_id(r["subject"], r["vision"], amp, trial)
        if tid in ids:  # a collision of the file names: never let one trial vanish
            raise ValueError(
                f"{where}: trial id {tid!r} is also that of row {ids[tid]}; the two rows would "
                "write the same files"
            )
        ids[tid] = ln_no
        if not r["path"]:
            raise ValueError(f"{where}: path is empty")
        # the path as written: a symbolic link below the sheet's folder is the user's own
        # layout; only a path that leaves the folder by its own words is refused
        p = Path(os.path.normpath(base / r["path"]))
        if not p.is_relative_to(base):
            raise ValueError(
                f"{where}: trial file {r['path']!r} lies outside the sample sheet's folder "
                f"{base}; put the trials beside or below their sheet"
            )
        if check_paths and not p.exists():
            raise ValueError(f"{where}: trial file {r['path']!r} does not exist (looked at {p})")
        excl = exclusion_of(r.get("exclude", ""))
        rows.append(SheetRow(r["subject"], r["vision"], amp, p, trial, excl, where))
    if not rows:
        raise ValueError(f"{path}: sample sheet has no rows")
    return rows
