"""The fork pool of the multi-process jobs: order, the preload, and a dying worker."""

import os
import subprocess
import sys

from headsway.numerics.parallel import map_processes

_LOADED = []
_FIRST = []  # per process: whether it has met the other worker at the barrier
_BARRIER = None  # made before the fork, inherited by the workers


def _square(x):
    if _BARRIER is not None and not _FIRST:
        # each worker's first item waits for the other's: "two workers" is then a fact
        # of the pool, not of who was quicker to grab the chunks (flaky under load)
        _FIRST.append(True)
        _BARRIER.wait(timeout=60)
    return x * x, os.getpid()


def _preloaded(_):
    return list(_LOADED)


def test_results_come_in_order_from_two_processes():
    import multiprocessing as mp

    global _BARRIER
    _BARRIER = mp.get_context("fork").Barrier(2)
    try:
        out = map_processes(_square, range(20), 2, chunksize=3)
    finally:
        _BARRIER = None
    assert [r for r, _ in out] == [x * x for x in range(20)]
    assert len({pid for _, pid in out}) == 2  # really two workers
    assert map_processes(_square, [3], 2) == [(9, os.getpid())]  # one item: inline


def test_workers_inherit_what_the_preload_made():
    _LOADED.clear()
    out = map_processes(_preloaded, range(4), 2, preload=lambda: _LOADED.append("kernel"))
    assert out == [["kernel"]] * 4


def test_a_worker_that_dies_stops_the_map_with_a_message():
    # a multiprocessing.Pool would wait for the dead worker's items for ever (what the
    # recovery job did when the kernel killed a worker for lack of memory)
    code = (
        "import os\n"
        "from headsway.numerics.parallel import map_processes\n"
        "def f(x):\n"
        "    if x == 5:\n"
        "        os._exit(9)\n"
        "    return x\n"
        "map_processes(f, range(10), 2)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode != 0
    assert "a worker process died" in r.stderr


_ORPHAN = """
import os, sys, time
sys.path.insert(0, {src!r})
from headsway.numerics.parallel import map_processes
out = {out!r}

def work(i):
    with open(os.path.join(out, f"tmp{{i}}"), "w") as f:
        f.write(str(os.getpid()))
    os.replace(os.path.join(out, f"tmp{{i}}"), os.path.join(out, f"pid{{i}}"))
    time.sleep(2.0)  # the parent is killed meanwhile
    open(os.path.join(out, f"late{{i}}"), "w").write("a dead job's worker wrote this")
    return i

map_processes(work, range(2), 2)
"""


def _alive(pid: int) -> bool:
    """Running (a zombie waiting for its reaper has stopped: not alive)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_workers_die_with_a_killed_parent_and_write_nothing_after(tmp_path):
    """The OOM killer's or ``kill -KILL``'s case: the job's process dies at once, its
    workers must not go on (and write into outputs Snakemake has already removed)."""
    import signal
    import time
    from pathlib import Path

    src = str(Path(__file__).resolve().parents[1] / "src")
    job = subprocess.Popen([sys.executable, "-c", _ORPHAN.format(src=src, out=str(tmp_path))])
    t0 = time.monotonic()
    while len(list(tmp_path.glob("pid*"))) < 2:
        assert time.monotonic() - t0 < 30 and job.poll() is None, "workers did not start"
        time.sleep(0.02)
    workers = [int(p.read_text()) for p in tmp_path.glob("pid*")]
    assert all(_alive(w) for w in workers)
    os.kill(job.pid, signal.SIGKILL)
    job.wait()
    t1 = time.monotonic()
    while any(_alive(w) for w in workers):
        assert time.monotonic() - t1 < 1.0, f"workers {workers} outlived their parent"
        time.sleep(0.02)
    time.sleep(2.5)  # past the moment the workers would have written
    assert not list(tmp_path.glob("late*"))
