"""The project's SLURM executor (src/snakemake_executor_plugin_headsway_slurm) without a
cluster: what a job's Snakemake is told, when a job's end is seen, and what happens where
the official plugin is missing.  On a real single-node cluster: tests/test_slurm.py."""

from __future__ import annotations

import asyncio
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

REPO = Path(__file__).resolve().parents[1]

pytest.importorskip("snakemake_executor_plugin_slurm")
plugin = pytest.importorskip("snakemake_executor_plugin_headsway_slurm")


class _Resources(dict):
    def get(self, key, default=None):  # Snakemake's Resources answer .get like a dict
        return super().get(key, default)


def _job(name="fit", threads=1, cpus=None, members=None):
    res = _Resources() if cpus is None else _Resources(cpus_per_task=cpus)
    return SimpleNamespace(
        name=name,
        threads=threads,
        resources=res,
        is_group=lambda: members is not None,
        jobs=members or [],
    )


def test_a_jobs_snakemake_gets_the_cpus_slurm_gives_the_job():
    assert plugin.job_cores(_job(cpus=2)) == 2
    assert plugin.job_cores(_job(threads=3)) == 3  # no cpus_per_task: the threads
    assert plugin.job_cores(_job(cpus=-1, threads=2)) == 2  # "no CPU setting": threads
    assert plugin.job_cores(_job(threads=0)) == 1


def test_only_a_group_of_several_members_asks_for_a_stage_server():
    group = _job(members=[_job("fit"), _job("ingest"), _job("fit")])
    assert plugin.member_rules(group) == ["fit", "ingest"]
    assert plugin.member_rules(_job(members=[_job("frf")])) == []
    assert plugin.member_rules(_job("simulate_cohort")) == []


def test_the_official_srun_per_member_is_replaced_by_the_local_executor():
    ex = object.__new__(plugin.Executor)
    assert ex.additional_general_args() == "--executor local"
    assert ex.get_job_exec_prefix(_job(members=[_job("a"), _job("b")])) == (
        "export HEADSWAY_NODE_SERVER=a,b"
    )


def test_a_log_says_done_only_when_every_step_ran(tmp_path):
    log = tmp_path / "1.log"
    assert not plugin.log_says_done(log)  # not there yet
    log.write_text("Building DAG of jobs...\n" + "x" * 10_000 + "\n55 of 56 steps (98%) done\n")
    assert not plugin.log_says_done(log)
    with log.open("a") as f:
        f.write("56 of 56 steps (100%) done\nStoring output in storage.\n")
    assert plugin.log_says_done(log)
    log.write_text("5 of 56 steps (100%) done\n")  # not a Snakemake line
    assert not plugin.log_says_done(log)


def _sleeper(log: Path, wait_s: float):
    ex = object.__new__(plugin.Executor)
    ex._next_seconds_between_status_checks = wait_s
    ex.active_jobs = [SimpleNamespace(external_jobid="7", aux={"slurm_logfile": str(log)})]
    return ex


def test_the_wait_between_status_checks_ends_when_a_jobs_log_says_done(tmp_path):
    log = tmp_path / "7.log"
    log.write_text("Building DAG of jobs...\n")
    ex = _sleeper(log, 30.0)

    def finish():
        time.sleep(0.5)
        with log.open("a") as f:
            f.write("3 of 3 steps (100%) done\n")

    threading.Thread(target=finish).start()
    t0 = time.monotonic()
    asyncio.run(ex.sleep())
    assert 0.4 < time.monotonic() - t0 < 2.0  # not the 30 s of the official cadence
    # SLURM may still call it running: asked again a second later, not in a busy loop
    t0 = time.monotonic()
    asyncio.run(ex.sleep())
    assert 0.9 < time.monotonic() - t0 < 2.0


def test_without_a_finished_job_the_wait_is_the_official_one(tmp_path):
    log = tmp_path / "7.log"
    log.write_text("Building DAG of jobs...\n")
    t0 = time.monotonic()
    asyncio.run(_sleeper(log, 1.2).sleep())
    assert 1.1 < time.monotonic() - t0 < 2.0


def test_the_status_checks_wait_at_most_the_cap():
    ex = object.__new__(plugin.Executor)
    ex._next_seconds_between_status_checks = 100
    ex.workflow = SimpleNamespace(
        executor_settings=plugin.ExecutorSettings(max_seconds_between_status_checks=10)
    )

    async def official(self, active_jobs):  # the official check: nothing ended
        self.next_seconds_between_status_checks = 110
        for j in active_jobs:
            yield j

    async def run():
        saved = plugin._SlurmExecutor.check_active_jobs
        plugin._SlurmExecutor.check_active_jobs = official
        try:
            return [j async for j in ex.check_active_jobs(["a"])]
        finally:
            plugin._SlurmExecutor.check_active_jobs = saved

    assert asyncio.run(run()) == ["a"]
    assert ex.next_seconds_between_status_checks == 10


def test_without_the_official_plugin_local_runs_load_and_slurm_runs_say_what_is_missing():
    code = (
        "import sys; sys.modules['snakemake_executor_plugin_slurm'] = None\n"
        "import snakemake_executor_plugin_headsway_slurm as p\n"
        "try:\n"
        "    p.Executor(None, None)\n"
        "except Exception as e:\n"
        "    print(type(e).__name__, e)\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO / "src")},
        check=True,
    )
    assert r.stdout.startswith("WorkflowError")
    assert "snakemake-executor-plugin-slurm" in r.stdout and ".[slurm]" in r.stdout
