"""``headsway stage NAME [--threads N] ARGS``: one workflow stage from a shell.

The workflow's per-trial and per-cohort rules run their stage as a shell command::

    headsway stage fit '{"variant": "ii", "fit": {...}, "frf": {...}, ...}' \\
        angles_path=results/trials/... out_json=results/trials/...

``ARGS`` is one JSON object of the keyword arguments of
``headsway.adapters.stages.NAME.NAME`` (settings as plain data, each under its config
section's name), or ``@FILE`` naming a file that holds it, followed by
``NAME=PATH`` words for the input and output paths (a NAME given again makes a list
of paths).  (The workflow keeps the two apart:
a rule's JSON is a param, which Snakemake compares with the last run's to decide a rerun,
and Snakemake does that only for params that do not depend on the job's files.)  The
command writes its own command line as the first line of standard error (the job's log),
so the log reproduces the job by hand.  A job started this way costs a Python process and
numpy, not Snakemake's script preamble; in a local run, only the command's small process,
the stage itself running in a child forked from the run's stage server
(:mod:`headsway.adapters.zygote`; ``benchmarks/bench_workflow.py`` measures both).

Exit status: 0 done; 2 refused or failed with one line ``headsway stage NAME: error: ...``
naming the argument or file (a wrong argument, an unreadable input, a wrong setting);
any other exception is a bug and ends in its traceback.

The stage's plain arguments become the settings objects its annotations name here, once
(:func:`headsway.adapters.plain.from_plain`); the stage's module is imported by name, and
its imports are what the rule's code hash follows
(:func:`headsway.formats.provenance.stage_entries`).
"""

from __future__ import annotations

import importlib
import inspect
import json
import os
import pkgutil
import re
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

from ..formats.files import check_output_path
from ..numerics.blas import one_blas_thread
from . import stages
from .plain import from_plain

__all__ = ["main", "parse"]

_USAGE = "usage: headsway stage NAME [--threads N] JSON|@FILE [NAME=PATH ...]"


class _Refused(Exception):
    """A command line that cannot run: one line, exit 2."""


def parse(argv: Sequence[str]) -> tuple[str, int | None, dict]:
    """``(stage name, threads or None, keyword arguments)`` of a ``headsway stage`` line.

    Raises
    ------
    ValueError
        Naming the part of the command line that is wrong.
    """
    args = list(argv)
    if not args or args[0] in ("-h", "--help"):
        raise ValueError(_USAGE)
    name, rest = args[0], args[1:]
    threads = None
    if rest[:1] == ["--threads"]:
        if len(rest) < 2:
            raise ValueError("--threads needs a number")
        try:
            threads = int(rest[1])
        except ValueError:
            raise ValueError(f"--threads must be a whole number >= 1, got {rest[1]!r}") from None
        if threads < 1:
            raise ValueError(f"--threads must be a whole number >= 1, got {threads}")
        rest = rest[2:]
    if not rest:
        raise ValueError(f"expected one JSON object of arguments after the stage name; {_USAGE}")
    text, words = rest[0], rest[1:]
    where = "the JSON argument"
    if text.startswith("@"):
        where = text[1:]
        text = _read_arguments_file(where)
    if len(text) > MAX_ARGUMENT_BYTES:
        raise ValueError(
            f"{where} is larger than {MAX_ARGUMENT_BYTES} bytes: not a stage's arguments"
        )
    depth = _json_depth(text)
    if depth > MAX_JSON_DEPTH:
        raise ValueError(
            f"{where} is nested deeper than {MAX_JSON_DEPTH} levels ({depth}): not a stage's "
            "arguments"
        )
    try:
        kwargs = json.loads(text)
    except ValueError as exc:
        raise ValueError(f"{where} is not valid JSON: {exc}") from None
    if not isinstance(kwargs, dict):
        raise ValueError(f"{where} must be a JSON object of keyword arguments")
    seen: set[str] = set()
    for w in words:
        key, eq, value = w.partition("=")
        if not eq or not key.isidentifier():
            raise ValueError(f"expected NAME=PATH after the JSON argument, got {w!r}; {_USAGE}")
        if key in kwargs and key not in seen:
            raise ValueError(f"argument {key} is given twice (in the JSON and as {w!r})")
        if key in seen:  # a NAME given again: a list of paths
            prev = kwargs[key]
            kwargs[key] = [*prev, value] if isinstance(prev, list) else [prev, value]
        else:
            kwargs[key] = value
        seen.add(key)
    _check_outputs(kwargs, [w.partition("=")[0] for w in words])
    return name, threads, kwargs


#: Largest arguments text (a stage's settings are a few kB) and deepest nesting (the
#: settings nest four levels): beyond them the text is not a stage's arguments, and
#: Python's JSON reader would exhaust memory or its recursion limit.
MAX_ARGUMENT_BYTES = 1 << 20
MAX_JSON_DEPTH = 32


def _read_arguments_file(where: str) -> str:

    try:
        st = os.stat(where)
        if not (st.st_mode & 0o170000) == 0o100000:
            raise ValueError(f"{where}: the arguments file is not a regular file")
        if st.st_size > MAX_ARGUMENT_BYTES:
            raise ValueError(
                f"{where} is larger than {MAX_ARGUMENT_BYTES} bytes: not a stage's arguments"
            )
        with open(where, encoding="utf-8") as f:
            return f.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{where}: cannot read the arguments file ({exc})") from None


def _json_depth(text: str) -> int:
    """Deepest nesting of brackets outside strings (no recursion, linear in the text)."""

    brackets = re.sub(r"[^\[\]{}]", "", re.sub(r'"(?:[^"\\]|\\.)*"', "", text))
    depth = deepest = 0
    for ch in brackets:
        depth += 1 if ch in "[{" else -1
        deepest = max(deepest, depth)
    return deepest


def _check_outputs(kwargs: dict, words: Sequence[str]) -> None:
    """Outputs (``out_*`` words; ``out_*_dir`` a folder) are checked as the tools' ``-o``
    (:func:`headsway.formats.files.check_output_path`): none is an input named among the arguments,
    a symbolic link, a pipe or a device."""

    outs = [k for k in words if k.startswith("out_")]
    inputs = [
        x
        for k, v in kwargs.items()
        if k not in outs
        for x in (v if isinstance(v, list) else [v])
        if isinstance(x, str) and x and Path(x).exists()
    ]
    for k in outs:
        if isinstance(kwargs[k], list):
            raise ValueError(f"output {k} is given more than once")
        out = Path(kwargs[k])
        if k.endswith("_dir"):
            if out.is_symlink() or (out.exists() and not out.is_dir()):
                raise ValueError(f"{k} {out}: must be a folder (not a link or a file)")
            continue
        check_output_path(out, inputs, k)


def main(argv: Sequence[str]) -> int:
    """Run ``headsway stage`` with ``argv`` (the words after ``stage``)."""
    if list(argv[:1]) in (["-h"], ["--help"]):
        print(__doc__.split("\n\n")[0] + "\n\n" + _USAGE)
        return 0
    print(shlex.join(["headsway", "stage", *argv]), file=sys.stderr, flush=True)
    name = argv[0] if argv else "?"
    # every stage job is a process of its own: one BLAS thread, so that numbers do not
    # depend on the core count (multi-threaded stages use worker processes); before
    # anything imports numpy (the argument checks do)

    one_blas_thread()
    try:
        name, threads, kwargs = parse(argv)
        fn = _stage(name)
        if threads is not None:
            kwargs["threads"] = threads
        _bind(fn, name, kwargs)
        fn(**from_plain(fn, kwargs))
    except _Refused as exc:
        print(f"headsway stage {name}: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, KeyError, OSError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"headsway stage {name}: error: {msg}", file=sys.stderr)
        return 2
    return 0


def _stage(name: str):

    # a stage is a module of headsway.adapters.stages with a function of its name; the
    # only import by name in the package, of the stage's module alone: its code is what
    # the rule's hash covers (provenance.stage_entries)
    known = sorted(m.name for m in pkgutil.iter_modules(stages.__path__) if m.name != "common")
    fn = None
    if name in known:
        fn = getattr(importlib.import_module(f"{stages.__name__}.{name}"), name, None)
    if not callable(fn):
        raise _Refused(f"no stage {name!r}; the stages are: {', '.join(known)}")
    return fn


def _bind(fn, name: str, kwargs: dict) -> None:

    sig = inspect.signature(fn)
    unknown = sorted(set(kwargs) - set(sig.parameters))
    if unknown:
        raise _Refused(
            f"unknown argument(s) {', '.join(unknown)}; "
            f"headsway.adapters.stages.{name}.{name} takes "
            f"{', '.join(sig.parameters)}"
        )
    try:
        sig.bind(**kwargs)
    except TypeError as exc:
        raise _Refused(
            f"arguments do not fit headsway.adapters.stages.{name}.{name}: {exc}"
        ) from None
