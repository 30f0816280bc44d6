"""The stage server of :mod:`headsway.adapters.zygote`: its start and stop (from the
workflow's ``onstart``), and the process that preloads the shell stages' code and forks
one child per job, which runs the stage as the ``headsway stage`` command would.

``python -m headsway.adapters.zygote_server NAME DIGEST STAGE...`` is the server process.
"""

from __future__ import annotations

import gc
import hashlib
import importlib
import marshal
import os
import select
import signal
import socket
import struct
import subprocess
import sys
import time
import traceback
from pathlib import Path

from ..formats import provenance
from ..numerics.blas import one_blas_thread
from . import runner
from .zygote import (
    ACCEPTED,
    HEADER,
    MAX_REQUEST,
    STATUS,
    message,
    package_dir,
    read_exactly,
    switched_off,
)

__all__ = ["package_digest", "serve", "server_name", "start", "stop"]


# ------------------------------------------------------------------------- naming
def package_digest(folder: str | os.PathLike) -> str:
    """SHA-256 of every file of the package folder (names and contents, bytecode caches
    left out): the code a server imported is the code on disk only if this agrees."""
    root = Path(folder)
    h = hashlib.sha256()
    files = sorted(
        p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.relative_to(root).parts
    )
    for p in files:
        rel = p.relative_to(root).as_posix().encode()
        data = p.read_bytes()
        h.update(len(rel).to_bytes(8, "little") + rel + len(data).to_bytes(8, "little") + data)
    return h.hexdigest()


def server_name(workdir: str | os.PathLike, folder: str | os.PathLike, digest: str) -> str:
    """The abstract socket's name: this user's, for one working directory, one Python,
    one version of the package and one SLURM job (two jobs of a run on one node each
    serve their own, within their own allocation)."""
    key = "\n".join(
        [str(os.path.abspath(workdir)), str(os.path.abspath(folder)), digest,
         sys.prefix, sys.version, os.environ.get("SLURM_JOB_ID", "")]
    )  # fmt: skip
    return f"headsway-stage-{os.getuid()}-{hashlib.sha256(key.encode()).hexdigest()[:24]}"


def start(stages, log_path: str | os.PathLike, workdir: str | os.PathLike = "."):
    """Start a server for the ``stages`` (names of :mod:`headsway.adapters.stages`) of a run in
    ``workdir``; ``(name, process)``, or None where the server is off or not possible.

    The server runs this Python with this process's environment and logs to
    ``log_path``; set ``HEADSWAY_ZYGOTE`` to the name in the environment of the jobs.  It
    takes jobs once its imports are done (about a second); jobs that come earlier run
    on their own."""
    if switched_off():
        return None
    pkg = package_dir()
    digest = package_digest(pkg)
    name = server_name(workdir, pkg, digest)
    log = Path(log_path)
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "ab") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", __spec__.name, name, digest, *sorted(stages)],
            cwd=os.path.abspath(workdir),
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # a terminal's Ctrl-C goes to Snakemake, which stops it
        )
    return name, proc


def stop(proc, timeout_s: float = 5.0) -> None:
    """End a server started by :func:`start` (its running jobs with it)."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


# ------------------------------------------------------------------------- server
def _preload(stages) -> list[str]:
    """Import the package modules the stages can import, and load numba's kernel."""
    names: set[str] = set()
    for stage in stages:
        names |= provenance.code_closure(provenance.stage_entries(stage))
    names.discard(__spec__.name)  # this module: the server is it
    for m in sorted(names):
        importlib.import_module(m)
    if "headsway.model.time_domain" in sys.modules:
        # numba loads a compiled function on its first call, not at import
        sys.modules["headsway.model.time_domain"].time_domain_kernel()
    if "headsway.figures.style" in sys.modules:
        # matplotlib loads its fonts and backends on the first figure, not at import
        sys.modules["headsway.figures.style"].warm()
    return sorted(names)


def serve(name: str, digest: str, stages) -> int:
    """The server's loop: preload, check the package, then fork a child per request
    until the parent (Snakemake) is gone or SIGTERM comes.  Returns the exit status."""
    parent = os.getppid()
    startup = _startup_environment(os.environ)
    one_blas_thread()
    t0 = time.perf_counter()
    loaded = _preload(stages)
    if package_digest(package_dir()) != digest:
        print(f"stage server {name}: the package changed while it loaded; not serving", flush=True)
        return 1
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        listener.bind("\0" + name)
    except OSError as exc:
        print(f"stage server {name}: cannot listen ({exc}); not serving", flush=True)
        return 1
    listener.listen(128)
    print(
        f"stage server {name} (pid {os.getpid()}): {len(loaded)} modules of "
        f"{', '.join(sorted(stages))} loaded in {time.perf_counter() - t0:.2f} s",
        flush=True,
    )
    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_r, False)
    os.set_blocking(wake_w, False)
    signal.set_wakeup_fd(wake_w)
    signal.signal(signal.SIGCHLD, lambda *_: None)
    stopping = []
    signal.signal(signal.SIGTERM, lambda *_: stopping.append(True))
    gc.freeze()  # the children share the loaded modules' pages: keep GC off them
    poll = select.poll()
    poll.register(listener, select.POLLIN)
    poll.register(wake_r, select.POLLIN)
    jobs: dict[int, socket.socket] = {}  # child pid -> its job's connection
    by_fd: dict[int, int] = {}
    served = 0
    while not stopping and os.getppid() == parent:
        for fd, _ in poll.poll(1000):
            if fd == wake_r:
                while True:
                    try:
                        if not os.read(wake_r, 512):
                            break
                    except BlockingIOError:
                        break
            elif fd == listener.fileno():
                try:
                    conn, _ = listener.accept()
                except OSError:
                    continue
                _pid, uid, _gid = struct.unpack("3i", conn.getsockopt(
                    socket.SOL_SOCKET, socket.SO_PEERCRED, struct.calcsize("3i")))  # fmt: skip
                if uid != os.getuid():
                    conn.close()
                    continue
                pid = os.fork()
                if pid == 0:  # the job's process
                    code = 1
                    try:
                        code = _child(conn, [listener.fileno(), wake_r, wake_w, *by_fd], startup)
                    finally:
                        os._exit(code)
                try:
                    os.setpgid(pid, pid)
                except OSError:  # it did so itself, or it is gone already
                    pass
                jobs[pid] = conn
                by_fd[conn.fileno()] = pid
                poll.register(conn, select.POLLRDHUP)
                served += 1
            elif fd in by_fd:  # the job's command is gone (killed): so is its child
                poll.unregister(fd)
                _kill_group(by_fd[fd])
        _reap(jobs, by_fd, poll)
    for pid in list(jobs):
        _kill_group(pid)
    while jobs:
        _reap(jobs, by_fd, poll, block=True)
    print(f"stage server {name}: {served} jobs served; stopping", flush=True)
    return 0


def _kill_group(pid: int) -> None:

    try:
        os.killpg(pid, signal.SIGKILL)
    except OSError:
        pass


def _reap(jobs: dict, by_fd: dict, poll, block: bool = False) -> None:
    """Collect ended children and send each job its status."""
    while jobs:
        try:
            pid, status = os.waitpid(-1, 0 if block else os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return
        conn = jobs.pop(pid, None)
        if conn is None:
            continue
        value = (
            -os.WTERMSIG(status) if os.WIFSIGNALED(status) else os.waitstatus_to_exitcode(status)
        )
        fd = conn.fileno()
        by_fd.pop(fd, None)
        try:
            poll.unregister(fd)
        except KeyError:
            pass
        try:
            conn.sendall(message(STATUS, value))
        except OSError:
            pass
        conn.close()
        if block:
            return


def _startup_environment(env) -> dict[str, str]:
    """The variables that Python and numba read once, at start-up or import
    (``PYTHON*``, ``NUMBA_*``): a job whose values differ is not the server's to run."""
    return {k: v for k, v in env.items() if k.startswith(("PYTHON", "NUMBA_"))}


def _child(conn, close_fds: list[int], startup: dict[str, str]) -> int:
    """In the forked child: take the job (its descriptors, directory, environment) and
    run it as ``headsway`` would; the exit status."""
    signal.set_wakeup_fd(-1)
    for sig in (signal.SIGCHLD, signal.SIGTERM):
        signal.signal(sig, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    os.setpgid(0, 0)
    for fd in close_fds:
        try:
            os.close(fd)
        except OSError:
            pass
    try:
        size_b, ancillary, _flags, _addr = conn.recvmsg(HEADER, socket.CMSG_SPACE(3 * 4))
        fds: list[int] = []
        for level, kind, data in ancillary:
            if level == socket.SOL_SOCKET and kind == socket.SCM_RIGHTS:
                fds += [int.from_bytes(data[i : i + 4], sys.byteorder, signed=True)
                        for i in range(0, len(data) - len(data) % 4, 4)]  # fmt: skip
        size_b += read_exactly(conn, HEADER - len(size_b)) if len(size_b) < HEADER else b""
        size = int.from_bytes(size_b, "little")
        if len(fds) != 3 or size > MAX_REQUEST:
            return 1
        job = marshal.loads(read_exactly(conn, size))
    except (OSError, ValueError, EOFError, TypeError):
        return 1
    theirs = _startup_environment(job.get("env", {}))
    if job.get("argv", [None])[:1] != ["stage"]:
        return 1  # the server runs stages only
    if (
        job.get("python") != [sys.prefix, sys.version]
        or job.get("package") != package_dir()
        or theirs != startup
    ):
        # another Python, another copy of the package or another start-up environment
        # (PYTHONPATH, PYTHONHASHSEED, NUMBA_CACHE_DIR, ...): the command runs it itself
        diff = sorted(set(theirs.items()) ^ set(startup.items()))
        print(
            f"stage server: refused a job of Python {job.get('python')} with the package "
            f"in {job.get('package')} (serving {[sys.prefix, sys.version]}, "
            f"{package_dir()}; start-up variables that differ: {[k for k, _ in diff]})",
            flush=True,
        )
        return 1
    conn.sendall(message(ACCEPTED, os.getpid()))
    conn.close()
    for target, fd in enumerate(fds):
        os.dup2(fd, target)
        os.close(fd)
    os.chdir(job["cwd"])
    os.environ.clear()
    os.environ.update(job["env"])
    os.umask(job["umask"])
    sys.argv = [job["argv0"], *job["argv"]]
    # what the command does with ``stage ...`` (headsway.adapters.cli.main): the stage runner
    try:
        status = runner.main(job["argv"][1:])
    except SystemExit as exc:
        status = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        if not isinstance(exc.code, int) and exc.code is not None:
            print(exc.code, file=sys.stderr)
    except BaseException as exc:  # as Python ends on an uncaught exception: its traceback
        traceback.print_exc()
        status = 1
        if isinstance(exc, KeyboardInterrupt):  # and on Ctrl-C, by SIGINT (status 130)
            _flush()
            signal.signal(signal.SIGINT, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGINT)
    _flush()
    return int(status) & 0xFF


def _flush() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass


if __name__ == "__main__":
    sys.exit(serve(sys.argv[1], sys.argv[2], sys.argv[3:]))
