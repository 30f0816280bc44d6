"""Process parallelism of the workflow's multi-threaded jobs.

A job with ``threads: 2`` (cohort generation, recovery refits, per-trial figures) spreads
independent items over forked worker processes.  Its numbers must not depend on the core
count, so each process uses one BLAS thread (:func:`headsway.numerics.blas.one_blas_thread`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from typing import TypeVar

__all__ = ["die_with_parent", "map_processes"]

T = TypeVar("T")
R = TypeVar("R")

_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent(parent_pid: int) -> None:
    """Make this (forked worker) process die with ``parent_pid``, its parent.

    A job killed by the system (the OOM killer) or by ``kill -KILL`` cannot stop its
    workers; without this they would go on writing into outputs that Snakemake has
    already removed.  On Linux the kernel sends SIGKILL to the worker when the parent
    dies (``prctl(PR_SET_PDEATHSIG)``); a parent that died before that call was made is
    caught by comparing ``getppid``.  Elsewhere only the second check applies.
    """
    import signal
    import sys

    if sys.platform.startswith("linux"):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG) failed")
    if os.getppid() != parent_pid:
        os._exit(1)


def map_processes(
    fn: Callable[[T], R],
    items: Iterable[T],
    processes: int,
    chunksize: int = 1,
    preload: Callable[[], object] | None = None,
) -> list[R]:
    """``[fn(x) for x in items]``, in order, over ``processes`` forked workers.

    ``preload`` runs once in the parent before forking (for example loading a compiled
    kernel, which the workers then inherit).  One process, or one item, runs inline.
    The workers die with the parent, however it ends (:func:`die_with_parent`).

    Raises
    ------
    RuntimeError
        When a worker process dies (killed for lack of memory, say).  A
        ``multiprocessing.Pool`` would replace the worker and wait for its lost items
        for ever; the executor used here notices.
    """
    items = list(items)
    if processes <= 1 or len(items) <= 1:
        return [fn(x) for x in items]
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    if preload is not None:
        preload()
    try:
        with ProcessPoolExecutor(
            processes,
            mp_context=mp.get_context("fork"),
            initializer=die_with_parent,
            initargs=(os.getpid(),),
        ) as pool:
            return list(pool.map(fn, items, chunksize=chunksize))
    except BrokenProcessPool as exc:
        raise RuntimeError(
            f"a worker process died while working on {len(items)} items of "
            f"{getattr(fn, '__qualname__', fn)!r} (killed by the system, for example for "
            "lack of memory: see the kernel log, `dmesg`)"
        ) from exc
