"""benchmarks/slurm_breakdown.py reads a group job's log in both layouts: the official
SLURM plugin's (the group's Snakemake, each member's Snakemake started by srun) and the
project's executor's (the group's Snakemake runs its members itself, side by side)."""

from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))

from slurm_breakdown import members, report  # noqa: E402

# two members of a trial group, as in a real log (headers shortened)
LOG = """host: vm
Building DAG of jobs...
Execute 1 jobs...

[Fri Dec 18 10:55:26 2026]
rule ingest:
    output: results/trials/healthy/ingest/S01_EC_0.5_1.tsv.gz
    jobid: 10
    benchmark: results/benchmarks/ingest/healthy/S01_EC_0.5_1.tsv
srun: cluster configuration lacks support for cpu binding
host: vm
Building DAG of jobs...

[Fri Dec 18 10:55:28 2026]
localrule ingest:
    jobid: 0
    benchmark: results/benchmarks/ingest/healthy/S01_EC_0.5_1.tsv
[Fri Dec 18 10:55:29 2026]
Finished jobid: 0 (Rule: ingest)
1 of 1 steps (100%) done
[Fri Dec 18 10:55:29 2026]
Finished jobid: 10 (Rule: ingest)
1 of 56 steps (2%) done

[Fri Dec 18 10:55:29 2026]
rule angles:
    jobid: 9
    benchmark: results/benchmarks/angles/healthy/S01_EC_0.5_1.tsv
srun: cluster configuration lacks support for cpu binding
[Fri Dec 18 10:55:32 2026]
localrule angles:
    jobid: 0
[Fri Dec 18 10:55:32 2026]
Finished jobid: 0 (Rule: angles)
[Fri Dec 18 10:55:33 2026]
Finished jobid: 9 (Rule: angles)
"""


def test_a_group_log_gives_each_members_phases():
    ms = members(LOG.splitlines())
    assert [(m.rule, m.jobid) for m in ms] == [("ingest", "10"), ("angles", "9")]
    ingest, angles = ms
    assert ingest.benchmark == "results/benchmarks/ingest/healthy/S01_EC_0.5_1.tsv"
    assert (ingest.running - ingest.started, ingest.done - ingest.running) == (2.0, 1.0)
    assert ingest.ended == ingest.done
    assert (angles.running - angles.started, angles.ended - angles.done) == (3.0, 1.0)


def test_the_report_adds_the_science_from_the_benchmark_files(tmp_path):
    logs = tmp_path / ".snakemake" / "slurm_logs" / "group_trial"
    logs.mkdir(parents=True)
    (logs / "4.log").write_text(LOG)
    for rule, s in (("ingest", 0.4), ("angles", 0.3)):
        b = tmp_path / f"results/benchmarks/{rule}/healthy/S01_EC_0.5_1.tsv"
        b.parent.mkdir(parents=True)
        b.write_text(f"s\th:m:s\tmax_rss\n{s}\t0:00:00\t50\n")
    text = "\n".join(report(tmp_path))
    # 7 s from the first member's start to the last one's end, 0.7 s of it science
    assert "2 members in 1 SLURM jobs: 7 s in the jobs, 0.7 s of it science; 3.15 s" in text


# the project's executor (headsway-slurm): two members side by side on two cores, then one
LOCAL = """host: vm
Building DAG of jobs...
Provided cores: 2
Select jobs to execute...
Execute 2 jobs...

[Fri Dec 18 12:42:52 2026]
localrule ingest:
    jobid: 10
    benchmark: results/benchmarks/ingest/healthy/A.tsv
[Fri Dec 18 12:42:52 2026]
localrule ingest:
    jobid: 21
    benchmark: results/benchmarks/ingest/healthy/B.tsv
[Fri Dec 18 12:42:53 2026]
Finished jobid: 21 (Rule: ingest)
1 of 3 steps (33%) done
[Fri Dec 18 12:42:53 2026]
localrule angles:
    jobid: 26
    benchmark: results/benchmarks/angles/healthy/B.tsv
[Fri Dec 18 12:42:54 2026]
Finished jobid: 10 (Rule: ingest)
[Fri Dec 18 12:42:55 2026]
Finished jobid: 26 (Rule: angles)
3 of 3 steps (100%) done
"""


def test_a_log_of_the_projects_executor_gives_each_member_its_span():
    ms = members(LOCAL.splitlines())
    assert [(m.rule, m.jobid) for m in ms] == [("ingest", "10"), ("ingest", "21"), ("angles", "26")]
    spans = [(m.ended - m.started, m.running == m.started, m.done == m.ended) for m in ms]
    assert spans == [(2.0, True, True), (1.0, True, True), (2.0, True, True)]


def test_the_report_counts_the_cpus_of_members_side_by_side(tmp_path):
    logs = tmp_path / ".snakemake" / "slurm_logs" / "group_trial"
    logs.mkdir(parents=True)
    (logs / "7.log").write_text(LOCAL)
    for rule, name, s in (("ingest", "A", 1.5), ("ingest", "B", 0.5), ("angles", "B", 1.0)):
        b = tmp_path / f"results/benchmarks/{rule}/healthy/{name}.tsv"
        b.parent.mkdir(parents=True, exist_ok=True)
        b.write_text(f"s\th:m:s\tmax_rss\n{s}\t0:00:00\t50\n")
    text = "\n".join(report(tmp_path))
    # 3 s of wall on 2 cores = 6 CPU s for 3 s of science: 1 CPU s a member;
    # spans 2 + 1 + 2 = 5 s less 3 s of science: 0.67 s a member
    assert "3 members in 1 SLURM jobs: 3 s in the jobs, 3.0 s of it science; 0.67 s" in text
    assert "6 CPU s for 3.0 s of science, 1.00 CPU s a member" in text
