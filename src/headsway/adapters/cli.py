"""The ``headsway`` command.

``headsway stage NAME ARGS``  runs one workflow stage (:mod:`headsway.adapters.runner`): what the
                              workflow's shell rules call, and what a job's log shows
``headsway prts|frf|fit``     single-trial tools (:mod:`headsway.adapters.tools`)

This module only dispatches, so that a stage job imports neither the tools nor their
options (its code hash covers this file, :mod:`headsway.adapters.runner` and its stage).
``python -m headsway`` runs it too (:mod:`headsway.__main__`).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; return its exit status (0 done, 2 refused with one line)."""
    if argv is None and sys.argv[1:2] == ["stage"]:
        # the workflow's stage server runs the job in a warm child (headsway.adapters.zygote);
        # without one (None), the job runs here
        from .zygote import delegate

        status = delegate(sys.argv[1:])
        if status is not None:
            _end_process(status)
    from ..numerics.parallel import one_blas_thread

    # one BLAS thread before numpy loads: the tools' numbers are the workflow's, whatever
    # the machine's cores (a fit with OpenBLAS's threads differs in the last digits)
    one_blas_thread()
    args = list(sys.argv[1:] if argv is None else argv)
    if args[:1] == ["stage"]:
        from .runner import main as stage

        status = stage(args[1:])
        if argv is None:
            _end_process(status)
        return status
    from .tools import main as tools

    return tools(args)


def _end_process(status: int) -> None:
    """End a ``headsway stage`` process now, without Python's teardown.

    A stage job is one process that has written its outputs (each closed and renamed into
    place) when its stage returns; what is left is the interpreter freeing every module and
    object, about 25 ms of nothing in each of the workflow's hundreds of jobs (a fit job
    without science: 0.12 -> 0.096 s).  Standard output and error are flushed first.
    Only the command ends this way: :func:`main` called with ``argv`` returns.
    """
    import os

    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # closed or gone: nothing left to say there
            pass
    os._exit(status)
