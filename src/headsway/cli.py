"""The ``headsway`` command.

``headsway stage NAME ARGS``  runs one workflow stage (:mod:`headsway.runner`): what the
                              workflow's shell rules call, and what a job's log shows
``headsway prts|frf|fit``     single-trial tools (:mod:`headsway.tools`)

This module only dispatches, so that a stage job imports neither the tools nor their
options (its code hash covers this file, :mod:`headsway.runner` and its stage).
``python -m headsway`` runs it too (:mod:`headsway.__main__`).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; return its exit status (0 done, 2 refused with one line)."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args[:1] == ["stage"]:
        from .runner import main as stage

        return stage(args[1:])
    from .tools import main as tools

    return tools(args)
