"""The ``headsway`` command.

``headsway stage NAME ARGS``  runs one workflow stage (:mod:`headsway.adapters.runner`): what the
                              workflow's shell rules call, and what a job's log shows
``headsway prts|frf|fit``     single-trial tools (:mod:`headsway.adapters.tools`)

This module only dispatches.  Each subcommand is a module named in :data:`COMMANDS`, loaded
by name when it is chosen, as the runner loads a stage's module: a stage job imports
neither the tools nor their options (its code hash covers this file's module-level code,
:mod:`headsway.adapters.runner` and its stage: :func:`headsway.formats.provenance.stage_entries`),
and a job the stage server takes (:mod:`headsway.adapters.zygote`) imports nothing else.
``python -m headsway`` runs it too (:mod:`headsway.__main__`).
"""

from __future__ import annotations

import os
import sys

from ..numerics.blas import one_blas_thread
from .zygote import delegate

__all__ = ["COMMANDS", "TOOLS", "main"]

#: The module whose ``main(args)`` runs a subcommand; any other first word is the tools'.
COMMANDS = {"stage": f"{__package__}.runner"}
TOOLS = f"{__package__}.tools"


def main(argv: list[str] | tuple[str, ...] | None = None) -> int:
    """Run the command; return its exit status (0 done, 2 refused with one line)."""
    if argv is None and sys.argv[1:2] == ["stage"]:
        # the workflow's stage server runs the job in a warm child; without one (None),
        # the job runs here
        status = delegate(sys.argv[1:])
        if status is not None:
            _end_process(status)
    # one BLAS thread before numpy loads: the tools' numbers are the workflow's, whatever
    # the machine's cores (a fit with OpenBLAS's threads differs in the last digits)
    one_blas_thread()
    args = list(sys.argv[1:] if argv is None else argv)
    if args[:1] == ["stage"]:
        status = _load(COMMANDS["stage"]).main(args[1:])
        if argv is None:
            _end_process(status)
        return status
    return _load(TOOLS).main(args)


def _load(module: str):
    """The module named ``module``: the built-in ``__import__`` (with a ``fromlist`` it
    returns the submodule itself), since ``importlib`` would cost every job's client its
    import before the server takes the job."""
    return __import__(module, fromlist=["main"])


def _end_process(status: int) -> None:
    """End a ``headsway stage`` process now, without Python's teardown.

    A stage job is one process that has written its outputs (each closed and renamed into
    place) when its stage returns; what is left is the interpreter freeing every module and
    object, about 25 ms of nothing in each of the workflow's hundreds of jobs (a fit job
    without science: 0.12 -> 0.096 s).  Standard output and error are flushed first.
    Only the command ends this way: :func:`main` called with ``argv`` returns.
    """
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # closed or gone: nothing left to say there
            pass
    os._exit(status)
