"""The stage server (headsway.adapters.zygote): a job run by a forked child is the job run by the
command, in its directory, environment and descriptors, with its exit status; a job
whose command is killed or signalled takes its child with it; the server ends with its
parent and refuses a package that is not the one it loaded.

The science is the same either way: ``tests/test_workflow.py`` compares the tables of a
run with the server to those of one without.  Here a server whose ``headsway.adapters.runner.main``
is replaced by a small test double (the child looks the name up when it runs) shows the
process plumbing in seconds."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from headsway.adapters import zygote, zygote_server

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux sockets")

# a server whose children run this instead of the command (chosen by the job's argv)
_DOUBLE = r"""
import os, sys, time, signal
import headsway.adapters.runner as runner
from headsway.adapters import zygote, zygote_server

def main(argv):  # the words after "stage"
    what = argv[0]
    if what == "echo":
        print(os.getcwd(), os.environ.get("HEADSWAY_TEST"), oct(os.umask(0)), sep="|")
        print("to stderr", file=sys.stderr)
        return 3
    if what == "sleep":
        with open("started", "w") as f:
            f.write(str(os.getpid()))
        time.sleep(60)
        return 0
    if what == "die":
        os.kill(os.getpid(), signal.SIGKILL)
    if what == "raise":
        raise RuntimeError("a bug in a stage")
    return 0

runner.main = main
sys.exit(zygote_server.serve(sys.argv[1], zygote_server.package_digest(zygote.package_dir()), []))
"""

_CLIENT = (
    "import sys; from headsway.adapters.zygote import delegate; s = delegate(sys.argv[1:]); "
    "sys.exit(100 if s is None else s)"
)


def _ready(name: str, timeout_s: float = 30.0) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            s.connect("\0" + name)
            return
        except OSError:
            time.sleep(0.05)
        finally:
            s.close()
    raise AssertionError(f"server {name} did not start")


def _listening(name: str) -> bool:
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        s.connect("\0" + name)
        return True
    except OSError:
        return False
    finally:
        s.close()


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.fixture
def double(tmp_path):
    name = f"headsway-test-{uuid.uuid4().hex[:12]}"
    log = open(tmp_path / "server.log", "w")
    proc = subprocess.Popen(
        [sys.executable, "-c", _DOUBLE, name], stdout=log, stderr=subprocess.STDOUT
    )
    _ready(name)
    yield name, tmp_path
    zygote_server.stop(proc)
    log.close()


def _client(name, cwd, *argv, env=None, **kw):
    return subprocess.Popen(
        [sys.executable, "-c", _CLIENT, "stage", *argv],
        cwd=cwd,
        env={**os.environ, zygote.ENV: name, **(env or {})},
        **kw,
    )


def test_the_child_runs_in_the_jobs_directory_environment_umask_and_descriptors(double):
    name, tmp = double
    work = tmp / "job"
    work.mkdir()
    out = work / "stdout.txt"
    with open(out, "w") as f:
        p = _client(
            name, work, "echo", env={"HEADSWAY_TEST": "a value"}, stdout=f,
            stderr=subprocess.PIPE, preexec_fn=lambda: os.umask(0o027),
        )  # fmt: skip
        _, err = p.communicate(timeout=30)
    assert p.returncode == 3  # the stage's status, not the client's
    assert out.read_text() == f"{work}|a value|0o27\n"
    assert err == b"to stderr\n"


def test_no_server_or_off_leaves_the_job_to_the_command(tmp_path):
    for value in (f"headsway-test-none-{uuid.uuid4().hex[:8]}", "off"):
        p = _client(value, tmp_path, "echo")
        assert p.wait(timeout=30) == 100  # delegate returned None


def test_another_copy_of_the_package_is_refused(double, monkeypatch):
    name, _ = double
    monkeypatch.setenv(zygote.ENV, name)
    monkeypatch.setattr(zygote, "package_dir", lambda: "/another/copy/headsway")
    assert zygote.delegate(["stage", "echo"]) is None


def test_a_job_of_another_start_up_environment_is_refused(double, monkeypatch):
    """PYTHONHASHSEED (or PYTHONPATH, NUMBA_CACHE_DIR) acts when Python starts or a module
    loads: a forked child cannot take the job's value, so the command runs the job."""
    name, _ = double
    monkeypatch.setenv(zygote.ENV, name)
    monkeypatch.setenv("PYTHONHASHSEED", "12345")
    assert zygote.delegate(["stage", "echo"]) is None


def test_a_killed_command_kills_its_child(double):
    name, tmp = double
    p = _client(name, tmp, "sleep")
    started = tmp / "started"
    t0 = time.monotonic()
    while not started.exists() or not started.read_text():
        assert time.monotonic() - t0 < 30, "the job did not start"
        time.sleep(0.02)
    child = int(started.read_text())
    assert _alive(child)
    p.kill()  # SIGKILL: nothing can be passed on
    p.wait()
    t1 = time.monotonic()
    while _alive(child):
        assert time.monotonic() - t1 < 5, "the child outlived its job's command"
        time.sleep(0.02)


@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 128 + 15), (signal.SIGINT, 128 + 2)])
def test_a_signal_to_the_command_ends_the_child_as_it_would_the_job(double, sig, status):
    name, tmp = double
    p = _client(name, tmp, "sleep", stderr=subprocess.PIPE)
    started = tmp / "started"
    t0 = time.monotonic()
    while not started.exists() or not started.read_text():
        assert time.monotonic() - t0 < 30, "the job did not start"
        time.sleep(0.02)
    p.send_signal(sig)
    _, err = p.communicate(timeout=30)
    assert p.returncode == status
    if sig == signal.SIGINT:  # Python's Ctrl-C: a traceback ending in KeyboardInterrupt
        assert b"KeyboardInterrupt" in err
    assert not _alive(int(started.read_text()))


def test_a_child_killed_by_a_signal_or_a_bug_ends_its_job_with_a_status(double):
    name, tmp = double
    p = _client(name, tmp, "die", stderr=subprocess.PIPE)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 128 + 9 and b"killed by signal 9" in err
    p = _client(name, tmp, "raise", stderr=subprocess.PIPE)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 1
    assert b"Traceback" in err and b"RuntimeError: a bug in a stage" in err


def test_the_server_ends_with_its_parent(tmp_path):
    name = f"headsway-test-{uuid.uuid4().hex[:12]}"
    # a parent that starts the server, waits until it listens, and is gone
    parent = subprocess.run(
        [sys.executable, "-c",
         "import subprocess, sys; subprocess.Popen([sys.executable, '-c', sys.argv[1], "
         "sys.argv[2]]); import time; time.sleep(3)", _DOUBLE, name],
        timeout=60,
    )  # fmt: skip
    assert parent.returncode == 0
    t0 = time.monotonic()
    while _listening(name):
        assert time.monotonic() - t0 < 10, "the server outlived its parent"
        time.sleep(0.1)


def test_a_package_changed_since_the_start_is_not_served(tmp_path):
    name = f"headsway-test-{uuid.uuid4().hex[:12]}"
    r = subprocess.run(
        [sys.executable, "-m", "headsway.adapters.zygote_server", name, "0" * 64],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode == 1 and "not serving" in r.stdout
    assert not _listening(name)


def test_a_real_stage_command_gives_the_same_status_and_log_through_the_server(tmp_path):
    """The ``headsway`` command itself (the console script, cli.main): a refused stage
    line, through a server started as the workflow starts it and without one."""
    started = zygote_server.start(["frf"], tmp_path / "server.log", workdir=tmp_path)
    assert started is not None
    name, proc = started
    try:
        _ready(name)
        cmd = ["headsway", "stage", "no_such_stage", "{}"]
        runs = [
            subprocess.run(
                cmd,
                capture_output=True,
                text=True,
                cwd=tmp_path,
                timeout=60,
                env={**os.environ, zygote.ENV: value},
            )
            for value in (name, "off")
        ]
    finally:
        zygote_server.stop(proc)
    assert runs[0].returncode == runs[1].returncode == 2
    assert runs[0].stderr == runs[1].stderr
    assert "no stage 'no_such_stage'" in runs[0].stderr
    log = (tmp_path / "server.log").read_text()
    # the readiness probe is served (an empty request), and the command's job
    served = int(log.rsplit(": ", 1)[1].split()[0])
    assert served == 2, log


def test_a_figure_stage_is_preloaded_warm():
    """The server of a figure stage has imported matplotlib and drawn once: its children
    fork with the fonts and the backends loaded (what a first figure costs)."""
    code = (
        "import sys; from headsway.adapters import zygote_server; "
        "zygote_server._preload(['figure_errors']); "
        "import matplotlib.font_manager as fm; "
        "print('matplotlib' in sys.modules, fm.fontManager is not None, "
        "'matplotlib.backends.backend_agg' in sys.modules, "
        "'matplotlib.backends.backend_svg' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True"] * 4
    cold = subprocess.run(
        [sys.executable, "-c", "import sys; from headsway.adapters import zygote_server; "
         "zygote_server._preload(['frf']);"
         " print('matplotlib' in sys.modules)"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert cold.stdout.split() == ["False"]  # a stage that draws nothing does not pay it


def test_the_command_client_imports_only_built_in_modules():
    """What a ``headsway stage`` job imports before the server takes it: the dispatcher,
    the client and their built-in modules; no stage, no tool, no numpy, not the server
    (``socket``, ``signal`` and ``subprocess`` are its imports)."""
    code = (
        "import sys; before = set(sys.modules); import headsway.adapters.cli; "
        "print(' '.join(sorted(set(sys.modules) - before)))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    loaded = set(r.stdout.split())
    ours = {m for m in loaded if m.split(".")[0] == "headsway"}
    assert ours == {
        "headsway", "headsway.adapters", "headsway.adapters.cli", "headsway.adapters.zygote",
        "headsway.numerics", "headsway.numerics.blas",
    }  # fmt: skip
    built_in = set(sys.builtin_module_names)
    others = {m for m in loaded - ours if m.split(".")[0] not in built_in}
    # beyond the interpreter's built-in modules: ``from __future__`` and the socket's
    # C extension (lib-dynload), nothing that imports more
    assert others <= {"__future__", "_socket"}, others
    from headsway.adapters import cli

    for name in (*cli.COMMANDS.values(), cli.TOOLS):
        assert callable(__import__(name, fromlist=["main"]).main), name


def test_the_server_checks_the_whole_package():
    """The digest a server compares is of the package's folder, every subpackage in it
    (a changed model module is another package, not only a changed adapter)."""
    import headsway

    assert Path(zygote.package_dir()) == Path(headsway.__file__).parent
    assert (Path(zygote.package_dir()) / "model" / "parameters.py").is_file()
