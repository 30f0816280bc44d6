"""The fork pool of the multi-process jobs: order, the preload, and a dying worker."""

import os
import subprocess
import sys

from headsway.parallel import map_processes

_LOADED = []


def _square(x):
    return x * x, os.getpid()


def _preloaded(_):
    return list(_LOADED)


def test_results_come_in_order_from_two_processes():
    out = map_processes(_square, range(20), 2, chunksize=3)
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
        "from headsway.parallel import map_processes\n"
        "def f(x):\n"
        "    if x == 5:\n"
        "        os._exit(9)\n"
        "    return x\n"
        "map_processes(f, range(10), 2)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode != 0
    assert "a worker process died" in r.stderr
