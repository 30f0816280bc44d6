"""The workflow on a real single-node SLURM cluster (tests/slurm/cluster.py), with the
project's profile (profiles/slurm): the small config (.test/config.yaml) must give the
same tables as a local ``-c2`` run, in fewer than half as many SLURM jobs as Snakemake
jobs, and within 1.5 times the local run's wall time.

Skipped where SLURM or the executor plugin is not installed, unless
``HEADSWAY_REQUIRE_SLURM=1`` (CI sets it), which turns the skip into a failure.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "slurm"))
sys.path.insert(0, str(REPO / "benchmarks"))

from cluster import available, cluster  # noqa: E402

pytestmark = pytest.mark.slow


def _missing() -> str | None:
    if shutil.which("snakemake") is None:
        return "snakemake not installed"
    if importlib.util.find_spec("snakemake_executor_plugin_slurm") is None:
        return "snakemake-executor-plugin-slurm not installed (pip install -e '.[slurm]')"
    return available()


def _copy(dst: Path) -> Path:
    dst.mkdir(parents=True)
    for item in ("Snakefile", "workflow", "src", "envs", "config", "profiles", ".test"):
        s = REPO / item
        if s.is_dir():
            shutil.copytree(s, dst / item, ignore=shutil.ignore_patterns("__pycache__", "results"))
        else:
            shutil.copy2(s, dst / item)
    shutil.copy2(REPO / "config.yaml", dst / "config.yaml")
    return dst


def _smk(wd: Path, *args: str, env: dict) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["snakemake", "-d", ".test", *args],
        cwd=wd,
        capture_output=True,
        text=True,
        env={**env, "PYTHONPATH": str(wd / "src")},
        timeout=1800,
    )


def _tables(wd: Path) -> dict[str, bytes]:
    res = wd / ".test" / "results"
    out = {str(p.relative_to(res)): p.read_bytes() for p in res.glob("fits/**/*.tsv")}
    out.update({str(p.relative_to(res)): p.read_bytes() for p in res.glob("statistics/**/*.tsv")})
    out["excluded.tsv"] = (res / "excluded.tsv").read_bytes()
    return out


def test_the_small_config_runs_on_slurm_as_it_does_locally(tmp_path):
    why = _missing()
    if why:
        if os.environ.get("HEADSWAY_REQUIRE_SLURM") == "1":
            pytest.fail(f"HEADSWAY_REQUIRE_SLURM=1 but {why}")
        pytest.skip(why)
    local = _copy(tmp_path / "local")
    t0 = time.perf_counter()
    r = _smk(local, "-c2", env=dict(os.environ))
    local_wall = time.perf_counter() - t0
    assert r.returncode == 0, r.stderr[-3000:]
    dry = _smk(local, "-n", "-F", env=dict(os.environ))
    n_smk = int(re.search(r"^total\s+(\d+)", dry.stdout, re.M).group(1))

    remote = _copy(tmp_path / "slurm")
    with cluster(tmp_path / "cluster") as env:
        t0 = time.perf_counter()
        r = _smk(
            remote, "--profile", "profiles/slurm", "--headsway-slurm-keep-successful-logs", env=env
        )
        wall = time.perf_counter() - t0
        assert r.returncode == 0, f"{r.stdout[-3000:]}\n{r.stderr[-5000:]}"
        ids = set(re.findall(r"SLURM jobid (\d+)", r.stdout + r.stderr))
        q = subprocess.run(
            ["squeue", "-h", "-t", "all", "-o", "%i %T"], capture_output=True, text=True, env=env
        ).stdout.split()
    n_slurm = len(ids)
    print(
        f"\nSLURM: {n_slurm} SLURM jobs for {n_smk} Snakemake jobs, {wall:.0f} s wall "
        f"(local -c2: {local_wall:.0f} s, {wall / local_wall:.2f}x)"
    )
    assert (remote / ".test/results/report.html").stat().st_size > 10_000
    # a SLURM job is worth its scheduling: fewer than half as many as Snakemake's jobs
    assert 0 < 2 * n_slurm < n_smk, (n_slurm, n_smk, q)
    # and the run costs its science, not its starts (issue 26: within 1.5x of local; a
    # group's member costs at most 0.3 CPU s besides its science, where the official
    # plugin's srun and Snakemake a member cost 2.7 s)
    assert wall <= 1.5 * local_wall, (wall, local_wall)
    from slurm_breakdown import analyse

    b = analyse(remote / ".test")
    assert b.members == n_smk - 1, (b.members, n_smk)  # every job but the target rule
    assert b.cpu_overhead_s <= 0.3, b.cpu_overhead_s
    a, b = _tables(local), _tables(remote)
    assert set(a) == set(b) and len(a) > 10
    different = sorted(k for k in a if a[k] != b[k])
    assert not different, f"tables differ between local and SLURM: {different}"
    # the profile's requests cover what the jobs used (benchmarks/slurm_resources.py)
    from slurm_resources import measured, uncovered

    m = measured(remote / ".test/results/benchmarks")
    assert m and not uncovered(m, REPO / "profiles/slurm/config.yaml")
