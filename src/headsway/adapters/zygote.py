"""A warm parent for the workflow's ``headsway stage`` jobs: fork instead of start.

Every shell job of the workflow is a new Python process, and before any science it imports
numpy, the package and, in the fits, numba's compiled kernel: 0.2-0.3 s of imports in a
job that computes for 0.3-1.6 s, in each of the default run's 500-odd jobs.  A *zygote*
pays them once: a server that has imported the modules of the workflow's shell stages
forks one child per job, and the child runs the stage exactly as the command would
(:func:`headsway.adapters.runner.main`, as :func:`headsway.adapters.cli.main` does), in the job's
working directory, with the job's environment, umask and standard input, output and error (passed
over the socket as file descriptors).

* ``headsway stage ...`` asks the server named by ``HEADSWAY_ZYGOTE`` (:func:`delegate`).
  When no server answers, or it serves another Python or another copy of the package, the
  command runs the stage itself: the server only saves time.  What a job computes,
  writes and logs is the same either way (``tests/test_workflow.py`` compares the tables
  of two runs).
* The workflow starts one server per run (``onstart``; local execution only, since on a
  cluster a job must run where the scheduler put it) and stops it at the end; the server
  also ends when the Snakemake process that started it is gone.
* The socket is a Linux abstract one (no file left behind), named by the user, the working
  directory and the package's content, and the server answers only its own user (the
  peer's credentials).  It refuses to start when the package on disk is not the one it
  imported, and it preloads what the stages import (their code closures,
  :func:`headsway.formats.provenance.code_closure`), not a list kept by hand.
* A job's exit status is the child's, from the server's ``waitpid``: a child that dies of
  a signal still ends its job with a status (``128 + signal``, as a shell says it), and a
  job whose command is killed has its child, and the child's workers, killed with it.

``HEADSWAY_ZYGOTE=off`` in the environment runs every job as its own process (the
``benchmark:`` files then measure a job's memory: ``benchmarks/slurm_resources.py``).

This module imports only the standard library's cheapest modules at module level: the
client side runs in every job before anything else.
"""

from __future__ import annotations

import os
import sys

__all__ = ["ENV", "delegate", "package_digest", "serve", "server_name", "start", "switched_off"]

#: The environment variable that names the server; ``off`` (or ``0``, empty) disables it.
ENV = "HEADSWAY_ZYGOTE"
_OFF = ("", "0", "off", "no", "false")

# the server's messages to a client: 1 kind byte + a signed 32-bit value
_ACCEPTED = b"A"  # the child took the job (value: its pid)
_STATUS = b"S"  # the job ended (value: exit status, or -signal)
_MESSAGE = 5
_HEADER = 8  # the request's length, little-endian
_MAX_REQUEST = 1 << 24


def switched_off(environ=os.environ) -> bool:
    """True where ``environ`` turns the server off (``HEADSWAY_ZYGOTE=off``, ``0``, ...)
    or the platform has no abstract sockets (not Linux); unset is on."""
    value = environ.get(ENV)
    return (value is not None and value.lower() in _OFF) or not sys.platform.startswith("linux")


def _enabled() -> str | None:
    """The server's name for a job: None where it is off or not named."""
    name = os.environ.get(ENV, "")
    return None if not name or switched_off() else name


def _package_dir() -> str:
    return os.path.dirname(os.path.abspath(__file__))


# ------------------------------------------------------------------------- client
def delegate(argv: list[str]) -> int | None:
    """Run ``headsway`` with ``argv`` in the server's child; its exit status, or None
    when no server took the job (the caller then runs it itself).

    The request carries the job's arguments, working directory, environment, umask,
    Python (its environment's prefix and version: ``python`` and ``python3`` of one
    virtual environment are one) and package folder, with its file descriptors 0, 1
    and 2."""
    name = _enabled()
    if name is None:
        return None
    import _socket

    s = _socket.socket(_socket.AF_UNIX, _socket.SOCK_STREAM)
    try:
        s.connect("\0" + name)
        mask = os.umask(0)
        os.umask(mask)
        request = _dumps(
            {
                "argv": list(argv),
                "argv0": sys.argv[0] if sys.argv else "headsway",
                "cwd": os.getcwd(),
                "env": dict(os.environ),
                "umask": mask,
                "python": [sys.prefix, sys.version],
                "package": _package_dir(),
            }
        )
        fds = b"".join(fd.to_bytes(4, sys.byteorder, signed=True) for fd in (0, 1, 2))
        header = len(request).to_bytes(_HEADER, "little")
        s.sendmsg([header], [(_socket.SOL_SOCKET, _socket.SCM_RIGHTS, fds)])
        s.sendall(request)
        kind, value = _read_message(s)
    except OSError:
        s.close()
        return None
    if kind != _ACCEPTED:  # the child refused before starting: run it here
        s.close()
        return None
    _forward_signals(value)
    try:
        kind, value = _read_message(s)
    except OSError:
        kind, value = None, 0
    s.close()
    if kind != _STATUS:
        print(
            f"headsway stage: the stage server ({ENV}={name}) ended before the job did; "
            "the job's outcome is unknown",
            file=sys.stderr,
        )
        return 1
    if value < 0:
        print(f"headsway stage: the job's process was killed by signal {-value}", file=sys.stderr)
        return 128 - value
    return value


def _forward_signals(pid: int) -> None:
    """Pass the signals that end a job (Ctrl-C, Snakemake's terminate, a hang-up) on to
    the child that runs it, which then ends as the job's own process would; a SIGKILL
    cannot be passed on: the server kills the child when this process is gone."""
    import _signal  # the C module: ``signal`` imports enum

    def forward(sig, _frame):
        try:
            os.kill(pid, sig)
        except OSError:
            pass

    for sig in (_signal.SIGINT, _signal.SIGTERM, _signal.SIGHUP, _signal.SIGQUIT):
        _signal.signal(sig, forward)


def _dumps(obj) -> bytes:
    import marshal  # built in: no import cost, and both ends are the same Python

    return marshal.dumps(obj)


def _read_exactly(s, n: int) -> bytes:
    buf = b""
    while len(buf) < n:
        chunk = s.recv(n - len(buf))
        if not chunk:
            raise OSError("the connection closed")
        buf += chunk
    return buf


def _read_message(s) -> tuple[bytes, int]:
    m = _read_exactly(s, _MESSAGE)
    return m[:1], int.from_bytes(m[1:], "little", signed=True)


def _message(kind: bytes, value: int) -> bytes:
    return kind + int(value).to_bytes(4, "little", signed=True)


# ------------------------------------------------------------------------- naming
def package_digest(package_dir: str | os.PathLike) -> str:
    """SHA-256 of every file of the package folder (names and contents, bytecode caches
    left out): the code a server imported is the code on disk only if this agrees."""
    import hashlib
    from pathlib import Path

    root = Path(package_dir)
    h = hashlib.sha256()
    files = sorted(
        p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.relative_to(root).parts
    )
    for p in files:
        rel = p.relative_to(root).as_posix().encode()
        data = p.read_bytes()
        h.update(len(rel).to_bytes(8, "little") + rel + len(data).to_bytes(8, "little") + data)
    return h.hexdigest()


def server_name(workdir: str | os.PathLike, package_dir: str | os.PathLike, digest: str) -> str:
    """The abstract socket's name: this user's, for one working directory, one Python
    and one version of the package."""
    import hashlib

    key = "\n".join(
        [str(os.path.abspath(workdir)), str(os.path.abspath(package_dir)), digest,
         sys.prefix, sys.version]
    )  # fmt: skip
    return f"headsway-stage-{os.getuid()}-{hashlib.sha256(key.encode()).hexdigest()[:24]}"


def start(stages, log_path: str | os.PathLike, workdir: str | os.PathLike = "."):
    """Start a server for the ``stages`` (names of :mod:`headsway.adapters.stages`) of a run in
    ``workdir``; ``(name, process)``, or None where the server is off or not possible.

    The server runs this Python with this process's environment and logs to
    ``log_path``; set ``HEADSWAY_ZYGOTE`` to the name in the environment of the jobs.  It
    takes jobs once its imports are done (about a second); jobs that come earlier run
    on their own."""
    import subprocess
    from pathlib import Path

    if switched_off():
        return None
    pkg = _package_dir()
    digest = package_digest(pkg)
    name = server_name(workdir, pkg, digest)
    log = Path(log_path)
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "ab") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", f"{__package__}.zygote", name, digest, *sorted(stages)],
            cwd=os.path.abspath(workdir),
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # a terminal's Ctrl-C goes to Snakemake, which stops it
        )
    return name, proc


def stop(proc, timeout_s: float = 5.0) -> None:
    """End a server started by :func:`start` (its running jobs with it)."""
    import subprocess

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
    import importlib

    from ..formats import provenance

    names: set[str] = set()
    for stage in stages:
        names |= provenance.code_closure(provenance.stage_entries(stage))
    names.discard(f"{__package__}.zygote")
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
    import gc
    import select
    import signal
    import socket
    import struct
    import time

    from ..numerics.parallel import one_blas_thread

    parent = os.getppid()
    startup = _startup_environment(os.environ)
    one_blas_thread()
    t0 = time.perf_counter()
    loaded = _preload(stages)
    if package_digest(_package_dir()) != digest:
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
    import signal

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
            conn.sendall(_message(_STATUS, value))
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
    import signal
    import socket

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
        size_b, ancillary, _flags, _addr = conn.recvmsg(_HEADER, socket.CMSG_SPACE(3 * 4))
        fds: list[int] = []
        for level, kind, data in ancillary:
            if level == socket.SOL_SOCKET and kind == socket.SCM_RIGHTS:
                fds += [int.from_bytes(data[i : i + 4], sys.byteorder, signed=True)
                        for i in range(0, len(data) - len(data) % 4, 4)]  # fmt: skip
        size_b += _read_exactly(conn, _HEADER - len(size_b)) if len(size_b) < _HEADER else b""
        size = int.from_bytes(size_b, "little")
        if len(fds) != 3 or size > _MAX_REQUEST:
            return 1
        import marshal

        job = marshal.loads(_read_exactly(conn, size))
    except (OSError, ValueError, EOFError, TypeError):
        return 1
    theirs = _startup_environment(job.get("env", {}))
    if job.get("argv", [None])[:1] != ["stage"]:
        return 1  # the server runs stages only
    if (
        job.get("python") != [sys.prefix, sys.version]
        or job.get("package") != _package_dir()
        or theirs != startup
    ):
        # another Python, another copy of the package or another start-up environment
        # (PYTHONPATH, PYTHONHASHSEED, NUMBA_CACHE_DIR, ...): the command runs it itself
        diff = sorted(set(theirs.items()) ^ set(startup.items()))
        print(
            f"stage server: refused a job of Python {job.get('python')} with the package "
            f"in {job.get('package')} (serving {[sys.prefix, sys.version]}, "
            f"{_package_dir()}; start-up variables that differ: {[k for k, _ in diff]})",
            flush=True,
        )
        return 1
    conn.sendall(_message(_ACCEPTED, os.getpid()))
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
    from .runner import main

    try:
        status = main(job["argv"][1:])
    except SystemExit as exc:
        status = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        if not isinstance(exc.code, int) and exc.code is not None:
            print(exc.code, file=sys.stderr)
    except BaseException as exc:  # as Python ends on an uncaught exception: its traceback
        import traceback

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
