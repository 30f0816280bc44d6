"""A single-node SLURM cluster for a test: munged, slurmctld and slurmd started directly
(no systemd), from ``slurm.conf.template`` filled with this host's name, CPUs and memory
(``slurmd -C``), and stopped by their pids at the end, whatever happens in between.

Where SLURM already answers (``sinfo``), that cluster is used instead and nothing is
started or stopped.  Starting one needs root (the daemons, and a link to the
configuration at ``/etc/slurm/slurm.conf`` while it runs).
"""

from __future__ import annotations

import contextlib
import getpass
import os
import shutil
import signal
import socket
import string
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

HERE = Path(__file__).resolve().parent
DAEMONS = ("munged", "slurmctld", "slurmd")
SYSTEM_CONF = Path("/etc/slurm/slurm.conf")


def available() -> str | None:
    """None if this machine can start the cluster, else what is missing."""
    missing = [d for d in (*DAEMONS, "sbatch", "squeue", "sinfo") if shutil.which(d) is None]
    if missing:
        return f"not installed: {', '.join(missing)} (Debian: apt-get install slurm-wlm munge)"
    return None


def _running(env: dict) -> bool:
    r = subprocess.run(["sinfo", "-h"], capture_output=True, env=env, timeout=20)
    return r.returncode == 0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _node_line() -> tuple[str, str]:
    """``NodeName=... CPUs=... RealMemory=...`` of this host and its node name."""
    out = subprocess.run(["slurmd", "-C"], capture_output=True, text=True, check=True).stdout
    line = next(ln for ln in out.splitlines() if ln.startswith("NodeName="))
    name = line.split()[0].split("=", 1)[1]
    # leave the operating system some memory: jobs get at most 80% of it
    words = []
    for w in line.split():
        if w.startswith("RealMemory="):
            w = f"RealMemory={int(int(w.split('=')[1]) * 0.8)}"
        words.append(w)
    return " ".join(words) + " State=UNKNOWN", name


def _wait(what: str, ok, timeout_s: float, logs: list[Path]) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if ok():
            return
        time.sleep(0.2)
    tails = "\n".join(f"--- {p}\n{p.read_text()[-2000:]}" for p in logs if p.exists())
    raise RuntimeError(f"SLURM test cluster: {what} not ready after {timeout_s} s\n{tails}")


def _stop(pid_file: Path, pids: dict, name: str) -> None:
    pid = None
    if pid_file.exists():
        with contextlib.suppress(ValueError):
            pid = int(pid_file.read_text().split()[0])
    pid = pid or pids.get(name)
    if not pid:
        return
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGTERM)
    for _ in range(50):
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGKILL)
    time.sleep(0.2)


@contextlib.contextmanager
def cluster(state: Path) -> Iterator[dict]:
    """Yield the environment (``SLURM_CONF`` set) in which ``sbatch``/``squeue`` reach a
    running single-node cluster; ``state`` holds its configuration, spool and logs."""
    if _running(dict(os.environ)):
        yield dict(os.environ)
        return
    state = Path(state).resolve()
    for d in ("ctld", "d", "munge"):
        (state / d).mkdir(parents=True, exist_ok=True)
    os.chmod(state / "munge", 0o700)
    key = state / "munge" / "munge.key"
    key.write_bytes(os.urandom(1024))
    os.chmod(key, 0o400)
    sock = state / "munge" / "munge.socket"
    node, nodename = _node_line()
    conf = state / "slurm.conf"
    text = string.Template((HERE / "slurm.conf.template").read_text()).substitute(
        host=socket.gethostname(),
        user=getpass.getuser(),
        ctld_port=_free_port(),
        d_port=_free_port(),
        state=state,
        node=node,
        nodename=nodename,
    )
    conf.write_text(text + f"AuthInfo=socket={sock}\n")
    env = dict(os.environ, SLURM_CONF=str(conf))
    # Snakemake's job-step plugin drops SLURM_* variables (SLURM_CONF too) before the
    # srun inside each job, which then reads the default path: link the configuration
    # there for the cluster's lifetime (never over an existing one)
    if SYSTEM_CONF.exists() or SYSTEM_CONF.is_symlink():
        raise RuntimeError(
            f"{SYSTEM_CONF} exists but SLURM does not answer: start that cluster, or move "
            "the file aside, for the test to start its own"
        )
    SYSTEM_CONF.parent.mkdir(parents=True, exist_ok=True)
    SYSTEM_CONF.symlink_to(conf)
    pids: dict[str, int] = {}
    procs: dict[str, subprocess.Popen] = {}
    logs = [state / "munge" / "munged.log", state / "slurmctld.log", state / "slurmd.log"]
    try:
        subprocess.run(
            [
                "munged",
                "--force",
                f"--socket={sock}",
                f"--key-file={key}",
                f"--pid-file={state / 'munge' / 'munged.pid'}",
                f"--log-file={logs[0]}",
                f"--seed-file={state / 'munge' / 'munged.seed'}",
            ],
            check=True,
            capture_output=True,
            timeout=30,
        )
        _wait("munged", sock.exists, 20, logs)
        for daemon in ("slurmctld", "slurmd"):
            p = subprocess.Popen(
                [daemon, "-D", "-f", str(conf)],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=open(state / f"{daemon}.stderr", "w"),
                start_new_session=True,
            )
            pids[daemon] = p.pid
            procs[daemon] = p
            if daemon == "slurmctld":
                _wait("slurmctld", lambda: _running(env), 30, logs)

        def idle() -> bool:
            r = subprocess.run(
                ["sinfo", "-h", "-o", "%T"], capture_output=True, text=True, env=env, timeout=20
            )
            return r.returncode == 0 and r.stdout.strip() in ("idle", "mixed")

        _wait("slurmd (node idle)", idle, 60, logs)
        yield env
    finally:
        for daemon in ("slurmd", "slurmctld"):
            if daemon in procs:
                procs[daemon].terminate()
                try:
                    procs[daemon].wait(timeout=10)
                except subprocess.TimeoutExpired:
                    procs[daemon].kill()
                    procs[daemon].wait(timeout=10)
        _stop(state / "munge" / "munged.pid", pids, "munged")
        if SYSTEM_CONF.is_symlink() and SYSTEM_CONF.resolve() == conf:
            SYSTEM_CONF.unlink()
