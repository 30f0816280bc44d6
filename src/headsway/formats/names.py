"""Names and ids: the rule every subject, trial, cohort and variant name obeys, and the
ids made from them for file names."""

from __future__ import annotations

from collections.abc import Iterable

__all__ = [
    "MAX_NAME_LENGTH",
    "NAME_PATTERN",
    "RESERVED_SUFFIXES",
    "check_name",
    "check_unique_names",
    "subject_id",
    "trial_id",
]


#: What a subject, cohort or variant name may be: it becomes part of file paths.
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"


#: Longest name: a trial id and the suffixes of its files stay far below the 255 bytes
#: of a file name.
MAX_NAME_LENGTH = 64


#: Endings of the project's own file names: a cohort or variant name ending in one would
#: be another file's name (variant ``ii.ci`` writes ``ii.ci.tsv``, variant ``ii``'s
#: intervals), compared without regard to case.
RESERVED_SUFFIXES = (
    ".ci",
    ".contrasts",
    ".subjects",
    ".tsv",
    ".json",
    ".gz",
    ".png",
    ".svg",
    ".html",
    ".log",
    ".tmp",
)


def check_name(name: str, what: str, *, file_stem: bool = False) -> str:
    """``name`` if it is a safe file-name component (:data:`NAME_PATTERN`: no path
    separator, no leading dot, no wildcard braces; at most :data:`MAX_NAME_LENGTH`
    characters), else a ValueError naming ``what``.  A ``file_stem`` (cohort and variant
    names, which stand alone before a file's suffix) must not end in one of
    :data:`RESERVED_SUFFIXES`."""
    import re

    if not isinstance(name, str) or not re.fullmatch(NAME_PATTERN, name):
        raise ValueError(
            f"{what} {name!r} is not a valid name: use letters, digits, '_', '.', '-', "
            "starting with a letter or digit (it becomes part of file paths)"
        )
    if len(name) > MAX_NAME_LENGTH:
        raise ValueError(
            f"{what} {name[:12]!r}... has {len(name)} characters; a name has at most "
            f"{MAX_NAME_LENGTH} characters (it becomes part of file names)"
        )
    if file_stem:
        end = next((s for s in RESERVED_SUFFIXES if name.lower().endswith(s)), None)
        if end is not None:
            raise ValueError(
                f"{what} {name!r} ends in {end!r}, the ending of the project's own files "
                f"(its files would be another name's); choose a name without it"
            )
    return name


def check_unique_names(names: Iterable[str], what: str) -> None:
    """Names that differ only in case would share their files on a case-insensitive file
    system (macOS, Windows, SMB shares): a ValueError naming both."""
    seen: dict[str, str] = {}
    for n in names:
        k = str(n).casefold()
        if k in seen and seen[k] != n:
            raise ValueError(
                f"{what} names {seen[k]!r} and {n!r} differ only in case; on a "
                "case-insensitive file system their files would overwrite each other"
            )
        seen.setdefault(k, n)


def subject_id(index: int) -> str:
    """A synthetic subject's identifier from its 0-based index: ``S01``, ``S02``, ..."""
    return f"S{index + 1:02d}"


def trial_id(subject: str, vision: str, amplitude_deg: float, trial: int) -> str:
    """A trial's identifier, used in file names: ``S01_EO_0.5_1``."""
    return f"{subject}_{vision}_{float(amplitude_deg):g}_{int(trial)}"
