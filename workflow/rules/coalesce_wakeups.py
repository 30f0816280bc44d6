"""One pending scheduler wake-up at a time (a fix to Snakemake 9's local scheduling cost).

Snakemake 9's job scheduler (``snakemake.scheduling.job_scheduler.JobScheduler``) applies
its job-rate limiter (``--max-jobs-per-timespan``, default ``100/1s``) by starting a
``threading.Timer`` at the end of every scheduling round that leaves jobs waiting; the
timer wakes the scheduler one timespan later.  Every finished job starts a round, and
every round started by a timer starts another timer, so with jobs always waiting (this
workflow's hundreds of short trial jobs on two cores) the number of live timer chains
grows with the number of finished jobs, and so do the rounds: 2,726 rounds for 161 jobs
in a 5-subject run, each re-evaluating every waiting job's params and resources and
stat-ing its inputs.  That was half of Snakemake's own CPU time there (6.7 -> 3.4 s;
``benchmarks/bench_workflow.py`` prints the per-job share).

One pending wake-up is all the limiter needs: while it is pending the scheduler is
re-evaluated within one timespan anyway, and a finished job wakes it at once through its
own path.  The timer is a daemon thread, so that the end of a run does not wait up to a
timespan for it.  Which jobs run, and in which order they may start, is the scheduler's
choice as before; no result depends on it (tests: one and two cores give byte-identical
tables).

:func:`install` patches the class where it has the method this fixes, with the same
signature and body (:func:`is_the_fixed_method`), and leaves any other Snakemake as it
is (``tests/test_scheduling.py`` fails if the installed Snakemake's method is not the
one fixed, so that an upgrade is looked at).
"""

from __future__ import annotations

import threading

__all__ = ["METHOD", "install", "is_the_fixed_method"]

#: the scheduler's method this replaces (Snakemake's own spelling)
METHOD = "_schedule_reevalutation"


def _coalesced(self, delay: float) -> None:
    """Wake the scheduler after ``delay`` seconds unless a wake-up is already pending."""
    lock = self.__dict__.setdefault("_headsway_wakeup_lock", threading.Lock())
    with lock:
        pending = self.__dict__.get("_headsway_wakeup")
        if pending is not None and pending.is_alive():
            return
        timer = threading.Timer(delay, self._open_jobs.release)
        timer.daemon = True
        self._headsway_wakeup = timer
        timer.start()


def _names(code) -> set[str]:
    """The global and attribute names a code object and the code nested in it use."""
    out = set(code.co_names)
    for c in code.co_consts:
        if hasattr(c, "co_names"):
            out |= _names(c)
    return out


def is_the_fixed_method(fn) -> bool:
    """Whether ``fn`` is the method this fixes: ``(self, delay)``, starting a
    ``threading.Timer`` that releases ``self._open_jobs``.  A Snakemake whose method takes
    other arguments or does something else is left alone: replaced, it would raise, or
    change scheduling, inside Snakemake's scheduler thread."""
    import inspect

    code = getattr(fn, "__code__", None)
    if code is None:
        return False
    try:
        params = list(inspect.signature(fn).parameters)
    except (TypeError, ValueError):
        return False
    return params == ["self", "delay"] and {"Timer", "_open_jobs", "release"} <= _names(code)


def install(scheduler_class: type) -> bool:
    """Replace ``scheduler_class``'s per-round timer by :func:`_coalesced`.

    Returns
    -------
    bool
        True if installed (or already installed), False if the class has no such method
        or one that is not :func:`is_the_fixed_method` (another Snakemake: left unchanged).
    """
    current = getattr(scheduler_class, METHOD, None)
    if current is _coalesced:
        return True
    if current is None or not is_the_fixed_method(current):
        return False
    setattr(scheduler_class, METHOD, _coalesced)
    return True
