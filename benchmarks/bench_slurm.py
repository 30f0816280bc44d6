"""A large study on SLURM against the same study run locally, and a model of its wall time
on more nodes (prints; not a timed test).

    python benchmarks/bench_slurm.py [--subjects 100] [--nodes 1 4 16 64] [--keep DIR]

Runs the default config with N synthetic subjects (default 100: 400 trials) twice in
copies of the repository: ``snakemake -c2`` locally, then ``snakemake --profile
profiles/slurm`` on a single-node SLURM cluster started for the purpose
(``tests/slurm/cluster.py``; a running cluster is used instead).  It prints both wall
times and their ratio (target: SLURM within 1.3 x the local run), checks that every table
of the two runs is byte-identical, prints the SLURM run's breakdown
(``slurm_breakdown.py``), and predicts the wall time on more nodes from what the run
measured (:func:`predict`).

The model.  The DAG on SLURM is four kinds of job: the cohort's simulation and its
recovery audit (ready at the start), the per-trial groups (independent jobs of up to
``cores`` CPUs each, ready once the simulation is seen done) and the summary group (one
job: the tables, statistics, figures, report; ready once all others are).  From
``squeue`` (submission, start and end of every job, polled during the run) and the main
log it takes: the main Snakemake's start to its first submission; each job's run time on
its node (start to end: its own Snakemake's start, its members, its end); the launch
latency (submission to start of each kind's first job); and the gaps from the simulation's
end to the trials' submission and from the last trial's end to the summary's (the status
check and the submission).  On ``n`` nodes of the measured machine's size it places the
measured jobs by a list schedule (:func:`predict`: one job a node at a time, the trial
groups longest first on the node free first).  Assumptions: nodes like this machine
(2 cores), free when asked (no queue wait from other users), a shared file system as fast
as this disk, the main Snakemake on a login node of its own; the simulation and the
summary are one job each and do not scale with the nodes.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))
sys.path.insert(0, str(REPO / "tests" / "slurm"))

from bench_workflow import _copy as copy_repository  # noqa: E402
from bench_workflow import compare_tables  # noqa: E402
from slurm_breakdown import report  # noqa: E402

# a SLURM job's phase, by the folder of its log
PHASES = (
    ("rule_simulate_cohort", "simulate"),
    ("group_recovery", "recovery"),
    ("rule_recovery_fit", "recovery"),
    ("group_trial", "trial"),
)
SUBMITTED = re.compile(r"submitted with SLURM jobid (\d+) \(log: (.+?)\)")


@dataclass(frozen=True)
class SlurmJob:
    """One SLURM job of a run (times in seconds since the epoch, from ``squeue``)."""

    jobid: str
    name: str  # the folder of its log: rule_<rule> or group_<group>_<rules>
    submitted: float
    started: float
    ended: float

    @property
    def phase(self) -> str:
        for prefix, phase in PHASES:
            if self.name.startswith(prefix):
                return phase
        return "summary"

    @property
    def run_s(self) -> float:
        return self.ended - self.started


def _copy(dst: Path, n_subjects: int) -> Path:
    dst.mkdir(parents=True)
    copy_repository(dst)
    cfg = yaml.safe_load((REPO / "config.yaml").read_text())
    cfg["cohorts"] = {"healthy": {"synthetic": {"n_subjects": n_subjects, "seed": 2024}}}
    (dst / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))  # its order
    return dst


def _cpu_of_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _snakemake(wd: Path, args: list[str], env: dict) -> tuple[float, str, float]:
    """Wall seconds, output and CPU seconds of a Snakemake run (with the processes it
    waited for: locally its jobs, on SLURM only its sbatch and squeue calls)."""
    cpu0 = _cpu_of_children()
    t0 = time.perf_counter()
    r = subprocess.run(
        ["snakemake", "-d", str(wd), "-s", str(wd / "Snakefile"), *args],
        cwd=wd,
        capture_output=True,
        text=True,
        env={**env, "PYTHONPATH": str(wd / "src")},
    )
    wall = time.perf_counter() - t0
    if r.returncode:
        raise SystemExit(f"snakemake {' '.join(args)} in {wd} failed:\n{r.stderr[-4000:]}")
    return wall, r.stdout + r.stderr, _cpu_of_children() - cpu0


def _epoch(text: str) -> float:
    return dt.datetime.fromisoformat(text).timestamp()


def _squeue(env: dict) -> dict[str, tuple[str, str, str, str]]:
    """SLURM job id -> (state, submitted, started, ended) of every job squeue knows."""
    q = subprocess.run(
        ["squeue", "-h", "-t", "all", "-o", "%i %T %V %S %e"],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    ).stdout
    return {i: (t, v, s, e) for i, t, v, s, e in (line.split() for line in q.splitlines())}


class JobTimes(threading.Thread):
    """``squeue`` every ``every_s`` seconds while a run lasts: a finished job leaves
    squeue after the cluster's MinJobAge, perhaps before a long run ends."""

    def __init__(self, env: dict, every_s: float = 30.0):
        super().__init__(daemon=True)
        self.env, self.every_s = env, every_s
        self.seen: dict[str, tuple[str, str, str, str]] = {}
        self._done = threading.Event()

    def run(self) -> None:
        while not self._done.wait(self.every_s):
            self.poll()

    def poll(self) -> None:
        self.seen.update(_squeue(self.env))

    def stop(self) -> dict[str, tuple[str, str, str, str]]:
        self._done.set()
        self.join()
        self.poll()
        return self.seen


def slurm_jobs(log: str, times: dict[str, tuple[str, str, str, str]]) -> list[SlurmJob]:
    """The run's SLURM jobs: names from the main log, times from ``squeue``."""
    # a log's first folder under slurm_logs/ (a rule's has its wildcards' folder below)
    names = {i: p.split("slurm_logs/", 1)[-1].split("/")[0] for i, p in SUBMITTED.findall(log)}
    out = [
        SlurmJob(i, names[i], _epoch(v), _epoch(s), _epoch(e))
        for i, (state, v, s, e) in times.items()
        if i in names and state == "COMPLETED"
    ]
    missing = set(names) - {j.jobid for j in out}
    if missing:
        raise SystemExit(f"no record of the jobs {sorted(missing)} as completed in squeue")
    return sorted(out, key=lambda j: (j.submitted, int(j.jobid)))


def launch_latency(jobs: list[SlurmJob]) -> float:
    """The median seconds from a job's being able to start (submitted, and the node free:
    on the single node, the jobs before it ended) to its start."""
    waits = []
    for j in jobs:
        before = [k.ended for k in jobs if k is not j and k.ended <= j.started]
        waits.append(j.started - max([j.submitted, *before]))
    return statistics.median(waits)


def predict(jobs: list[SlurmJob], t0: float, t_end: float, nodes: int) -> dict[str, float]:
    """The modelled wall time on ``nodes`` nodes, and its parts (see the module's text):
    a list schedule of the measured jobs, one job a node at a time, each paying the
    launch latency; the simulation and the recovery audit at the start, the trial groups
    longest first once the simulation is seen done, the summary once all are."""
    by = {
        p: [j for j in jobs if j.phase == p] for p in ("simulate", "recovery", "trial", "summary")
    }
    if not (by["simulate"] and by["trial"] and by["summary"]):
        raise SystemExit(f"expected simulate, trial and summary jobs, got {[j.name for j in jobs]}")
    launch = launch_latency(jobs)
    sim_end = max(j.ended for j in by["simulate"])
    gap_trial = min(j.submitted for j in by["trial"]) - sim_end
    before_summary = max(j.ended for j in by["trial"] + by["recovery"])
    gap_summary = min(j.submitted for j in by["summary"]) - before_summary
    start = min(j.submitted for j in jobs) - t0
    free = [start] * max(1, nodes)
    for j in sorted(by["simulate"], key=lambda j: -j.run_s):
        k = free.index(min(free))
        free[k] += launch + j.run_s
    simulated = max(free[: len(by["simulate"])] or free)
    for j in sorted(by["recovery"], key=lambda j: -j.run_s):
        k = free.index(min(free))
        free[k] += launch + j.run_s
    ready = simulated + gap_trial
    for j in sorted(by["trial"], key=lambda j: -j.run_s):
        k = free.index(min(free))
        free[k] = max(free[k], ready) + launch + j.run_s
    summary = gap_summary + launch + max(j.run_s for j in by["summary"])
    parts = {
        "start": start,
        "simulate": simulated - start,
        "trials": max(free) - simulated,
        "summary": summary,
        "end": t_end - max(j.ended for j in jobs),
    }
    parts["wall"] = sum(parts.values())
    return parts


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--subjects", type=int, default=100)
    ap.add_argument("--nodes", type=int, nargs="+", default=[1, 4, 16, 64])
    ap.add_argument("--keep", help="keep the two runs' working directories here")
    a = ap.parse_args(argv)
    from cluster import cluster

    root = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="hs-slurm-bench-"))
    shutil.rmtree(root, ignore_errors=True)
    local = _copy(root / "local", a.subjects)
    remote = _copy(root / "slurm", a.subjects)
    wall_local, _, _ = _snakemake(local, ["-c2"], dict(os.environ))
    print(f"{a.subjects} subjects, local snakemake -c2: {wall_local:.0f} s", flush=True)
    with cluster(root / "cluster") as env:
        t0 = time.time()
        args = ["--profile", "profiles/slurm", "--headsway-slurm-keep-successful-logs"]
        watch = JobTimes(env)
        watch.start()
        wall_slurm, log, main_cpu = _snakemake(remote, args, env)
        t_end = time.time()
        jobs = slurm_jobs(log, watch.stop())
    n_smk = log.count("\nFinished jobid:") + log.startswith("Finished jobid:")
    print(
        f"{a.subjects} subjects on the single-node SLURM: {wall_slurm:.0f} s "
        f"({wall_slurm / wall_local:.2f} x local; target <= 1.3 x), {len(jobs)} SLURM jobs; "
        f"the main Snakemake's CPU (with its sbatch and squeue calls): {main_cpu:.0f} s"
    )
    same, differ, missing = compare_tables(remote / "results", local / "results")
    print(
        f"tables SLURM vs local: {same} byte-identical, {len(differ)} differ "
        f"{differ[:5]}, {len(missing)} in one run only {missing[:5]}"
    )
    print()
    print("\n".join(report(remote)))
    print()
    print(f"SLURM jobs ({n_smk} Snakemake jobs finished in the main log):")
    print("phase     jobs  submitted to started s (mean; on one node: queued)  run s (min-max)")
    for p in ("simulate", "recovery", "trial", "summary"):
        js = [j for j in jobs if j.phase == p]
        if not js:
            continue
        runs = [j.run_s for j in js]
        launch = sum(j.started - j.submitted for j in js) / len(js)
        print(f"{p:<9} {len(js):>4}  {launch:>48.1f}  {min(runs):.0f}-{max(runs):.0f}")
    print(f"launch latency (able to start -> started, median): {launch_latency(jobs):.1f} s")
    print()
    print("nodes (2 cores)  predicted wall s  simulate  trials (and recovery)  summary  start+end")
    for n in a.nodes:
        p = predict(jobs, t0, t_end, n)
        print(
            f"{n:>15}  {p['wall']:>16.0f}  {p['simulate']:>8.0f}  {p['trials']:>21.0f}  "
            f"{p['summary']:>7.0f}  {p['start'] + p['end']:>9.0f}"
        )
    print(f"(measured on 1 node: {wall_slurm:.0f} s)")
    if not a.keep:
        shutil.rmtree(root, ignore_errors=True)
    return 0 if not differ and not missing else 1


if __name__ == "__main__":
    sys.exit(main())
