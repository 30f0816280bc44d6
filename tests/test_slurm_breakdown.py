"""benchmarks/slurm_breakdown.py reads a group job's log as the SLURM plugin writes it
(the group's Snakemake, each member's Snakemake started by srun) into each member's phases."""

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
