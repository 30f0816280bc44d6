"""The workflow's fix to Snakemake's scheduler wake-ups (workflow/rules/coalesce_wakeups.py).

Snakemake 9 starts a wake-up timer per scheduling round; the rounds multiply with the
finished jobs.  The fix keeps one pending wake-up.  Checked against Snakemake itself: the
method it replaces exists, and a real run of many short jobs needs far fewer scheduling
rounds with it than without (the count the fix is for), and still runs every job.
"""

from __future__ import annotations

import importlib.util
import inspect
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
MODULE = REPO / "workflow" / "rules" / "coalesce_wakeups.py"


def _load():
    spec = importlib.util.spec_from_file_location("coalesce_wakeups_under_test", MODULE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_snakemake_still_has_the_method_the_fix_replaces():
    from snakemake.scheduling.job_scheduler import JobScheduler

    mod = _load()
    original = getattr(JobScheduler, mod.METHOD)
    assert list(inspect.signature(original).parameters) == ["self", "delay"]


def test_many_requests_give_one_pending_daemon_wakeup_and_then_a_new_one():
    mod = _load()

    class Scheduler:
        def __init__(self):
            self._open_jobs = threading.Semaphore(0)

    s = Scheduler()
    before = threading.active_count()
    for _ in range(50):
        mod._coalesced(s, 0.3)
    assert threading.active_count() - before == 1
    assert s._headsway_wakeup.daemon
    assert not s._open_jobs.acquire(timeout=0.1)  # not before its delay
    assert s._open_jobs.acquire(timeout=1.0)  # once after it
    assert not s._open_jobs.acquire(timeout=0.5)  # and only once
    mod._coalesced(s, 0.05)  # the next request, after it fired, schedules again
    assert s._open_jobs.acquire(timeout=1.0)


def test_install_replaces_the_method_only_where_it_is_the_one_fixed():
    """Snakemake 9.15's method (its signature, a Timer releasing _open_jobs) is replaced;
    a method with other arguments or another body, or none, is left alone."""
    import threading

    mod = _load()

    class WithIt:  # Snakemake 9.15's, word for word
        def _schedule_reevalutation(self, delay: int) -> None:
            threading.Timer(delay, lambda: self._open_jobs.release()).start()

    class OtherArguments:
        def _schedule_reevalutation(self, delay, jobs):
            threading.Timer(delay, lambda: self._open_jobs.release()).start()

    class OtherBody:
        def _schedule_reevalutation(self, delay):
            self._wake(delay)

    class Without:
        pass

    assert mod.install(WithIt) and WithIt._schedule_reevalutation is mod._coalesced
    assert mod.install(WithIt)  # twice is once
    for cls in (OtherArguments, OtherBody):
        before = cls.__dict__[mod.METHOD]
        assert not mod.install(cls) and cls.__dict__[mod.METHOD] is before, cls
    assert not mod.install(Without) and not hasattr(Without, mod.METHOD)


def test_the_installed_snakemakes_method_is_the_one_fixed():
    """An upgrade whose scheduler method changed fails here (and runs unpatched)."""
    from snakemake.scheduling.job_scheduler import JobScheduler

    mod = _load()
    current = JobScheduler.__dict__[mod.METHOD]
    assert current is mod._coalesced or mod.is_the_fixed_method(current)


_RUNNER = """
import sys, importlib.util
if sys.argv.pop(1) == "fix":
    spec = importlib.util.spec_from_file_location("cw", {module!r})
    mod = importlib.util.module_from_spec(spec); spec.loader.exec_module(mod)
    from snakemake.scheduling.job_scheduler import JobScheduler
    assert mod.install(JobScheduler)
sys.argv[0] = "snakemake"
from snakemake.cli import main
main()
"""


def _rounds(tmp: Path, fix: bool, n: int) -> tuple[int, float]:
    wd = tmp / ("fix" if fix else "plain")
    wd.mkdir()
    (wd / "Snakefile").write_text(
        f"rule all:\n    input: expand('o/{{i}}', i=range({n}))\n"
        "rule one:\n    output: 'o/{i}'\n    shell: 'sleep 0.05; touch {output}'\n"
    )
    t0 = time.perf_counter()
    r = subprocess.run(
        [sys.executable, "-c", _RUNNER.format(module=str(MODULE)), "fix" if fix else "plain",
         "-c1", "--verbose", "--scheduler", "greedy", "-d", str(wd), "-s", str(wd / "Snakefile")],
        capture_output=True, text=True, cwd=wd, timeout=300,
    )  # fmt: skip
    wall = time.perf_counter() - t0
    assert r.returncode == 0, r.stderr[-2000:]
    assert len(list((wd / "o").iterdir())) == n
    # Snakemake logs this once per scheduling round that had jobs waiting (--verbose)
    return len(re.findall(r"Resources before job selection", r.stderr)), wall


@pytest.mark.slow
def test_a_run_of_short_jobs_needs_about_one_round_per_job_with_the_fix(tmp_path):
    n = 100  # measured: 351 rounds without the fix, 107 with it
    plain, _ = _rounds(tmp_path, fix=False, n=n)
    fixed, wall = _rounds(tmp_path, fix=True, n=n)
    # with the fix: a round per finished job plus at most one wake-up per second
    assert fixed <= n + wall + 5, (fixed, wall)
    # without it the rounds multiply (the fault the fix is for; if Snakemake fixes it
    # upstream this fails, and the fix can go)
    assert plain > 2.5 * fixed, (plain, fixed)
