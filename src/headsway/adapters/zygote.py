"""A warm parent for the workflow's ``headsway stage`` jobs: fork instead of start.

Every shell job of the workflow is a new Python process, and before any science it imports
numpy, the package and, in the fits, numba's compiled kernel: 0.2-0.3 s of imports in a
job that computes for 0.3-1.6 s, in each of the default run's 500-odd jobs.  A *zygote*
pays them once: a server (:mod:`headsway.adapters.zygote_server`) that has imported the
modules of the workflow's shell stages forks one child per job, and the child runs the
stage exactly as the command would (:func:`headsway.adapters.runner.main`, as
:func:`headsway.adapters.cli.main` does), in the job's working directory, with the job's
environment, umask and standard input, output and error (passed over the socket as file
descriptors).

* ``headsway stage ...`` asks the server named by ``HEADSWAY_ZYGOTE`` (:func:`delegate`).
  When no server answers, or it serves another Python or another copy of the package, the
  command runs the stage itself: the server only saves time.  What a job computes,
  writes and logs is the same either way (``tests/test_workflow.py`` compares the tables
  of two runs).
* The workflow starts one server per run (``onstart``) and stops it at the end; the
  server also ends when the Snakemake process that started it is gone.  Not for jobs a
  scheduler places (a job must run where it was put); but on SLURM, the Snakemake of a
  group job that runs its members on its own node (the executor ``headsway-slurm``)
  starts one there for them, named also by the SLURM job.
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

This module is the client (:func:`delegate`) and the protocol both ends speak; the server
(its start, loop and forked child) is :mod:`headsway.adapters.zygote_server`.  The client
runs in every job before anything else, so this module imports only C modules of the
standard library (``_socket`` and ``_signal``, without ``socket``'s and ``signal``'s
enums; ``marshal``).
"""

from __future__ import annotations

import _signal
import _socket
import marshal
import os
import sys

__all__ = ["ENV", "delegate", "package_dir", "switched_off"]

#: The environment variable that names the server; ``off`` (or ``0``, empty) disables it.
ENV = "HEADSWAY_ZYGOTE"
_OFF = ("", "0", "off", "no", "false")

# the server's messages to a client: 1 kind byte + a signed 32-bit value
ACCEPTED = b"A"  # the child took the job (value: its pid)
STATUS = b"S"  # the job ended (value: exit status, or -signal)
MESSAGE = 5
HEADER = 8  # the request's length, little-endian
MAX_REQUEST = 1 << 24


def switched_off(environ=os.environ) -> bool:
    """True where ``environ`` turns the server off (``HEADSWAY_ZYGOTE=off``, ``0``, ...)
    or the platform has no abstract sockets (not Linux); unset is on."""
    value = environ.get(ENV)
    return (value is not None and value.lower() in _OFF) or not sys.platform.startswith("linux")


def _enabled() -> str | None:
    """The server's name for a job: None where it is off or not named."""
    name = os.environ.get(ENV, "")
    return None if not name or switched_off() else name


def package_dir() -> str:
    """The folder of the package this process imported (client and server compare it)."""
    return os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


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
    s = _socket.socket(_socket.AF_UNIX, _socket.SOCK_STREAM)
    try:
        s.connect("\0" + name)
        mask = os.umask(0)
        os.umask(mask)
        request = dumps(
            {
                "argv": list(argv),
                "argv0": sys.argv[0] if sys.argv else "headsway",
                "cwd": os.getcwd(),
                "env": dict(os.environ),
                "umask": mask,
                "python": [sys.prefix, sys.version],
                "package": package_dir(),
            }
        )
        fds = b"".join(fd.to_bytes(4, sys.byteorder, signed=True) for fd in (0, 1, 2))
        header = len(request).to_bytes(HEADER, "little")
        s.sendmsg([header], [(_socket.SOL_SOCKET, _socket.SCM_RIGHTS, fds)])
        s.sendall(request)
        kind, value = read_message(s)
    except OSError:
        s.close()
        return None
    if kind != ACCEPTED:  # the child refused before starting: run it here
        s.close()
        return None
    _forward_signals(value)
    try:
        kind, value = read_message(s)
    except OSError:
        kind, value = None, 0
    s.close()
    if kind != STATUS:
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

    def forward(sig, _frame):
        try:
            os.kill(pid, sig)
        except OSError:
            pass

    for sig in (_signal.SIGINT, _signal.SIGTERM, _signal.SIGHUP, _signal.SIGQUIT):
        _signal.signal(sig, forward)


def dumps(obj) -> bytes:
    """A request's bytes (``marshal``: built in, and both ends are the same Python)."""
    return marshal.dumps(obj)


def read_exactly(s, n: int) -> bytes:
    buf = b""
    while len(buf) < n:
        chunk = s.recv(n - len(buf))
        if not chunk:
            raise OSError("the connection closed")
        buf += chunk
    return buf


def read_message(s) -> tuple[bytes, int]:
    m = read_exactly(s, MESSAGE)
    return m[:1], int.from_bytes(m[1:], "little", signed=True)


def message(kind: bytes, value: int) -> bytes:
    return kind + int(value).to_bytes(4, "little", signed=True)
