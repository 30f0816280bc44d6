"""SLURM for workflows of many short jobs: a SLURM job's members run side by side in one
Snakemake on the job's node.

``snakemake --executor headsway-slurm`` (the project's profile ``profiles/slurm``) is the
official ``snakemake-executor-plugin-slurm`` with one difference: how a submitted job runs
on its node.  The official plugin starts the job's Snakemake with ``--executor
slurm-jobstep --jobs 1``, which runs every member of a group job through ``srun`` and a
Snakemake of its own, one member after the other (snakemake-executor-plugin-slurm#469):
about 2.3 s of starting a member, for members whose science lasts 0.1-0.5 s.  Here the
job's Snakemake runs its members with Snakemake's local executor on the CPUs the job was
given (``--cores`` = the job's ``cpus_per_task``, or its threads), as a local run does:
in parallel, each a process of its own, no ``srun`` and no Snakemake per member.

Two smaller differences.  A job's end is seen as soon as its log says its Snakemake is
done ("N of N steps (100%) done"; the logs are on the shared file system), not at the
next of the official status checks, whose waits grow by 10 s up to 180 s; the controller
is still asked for the job's state, once a second while an ended job winds down, and the
waits are capped by ``--headsway-slurm-max-seconds-between-status-checks``.  And a group
job's command names its members' rules in ``HEADSWAY_NODE_SERVER``, so that the workflow
can start a warm parent for them on the node (``workflow/rules/common.smk``).

Everything else (submission, the resources and their measurement, accounts and
partitions, status checks, logs, cancellation) is the official plugin's, and so are the
settings, under this plugin's prefix: ``--headsway-slurm-status-command`` is the official
``--slurm-status-command``, and so on (``snakemake --help``).  Nothing of the ``headsway``
package is imported: this is a Snakemake plugin, shipped with the project, found by
Snakemake by its name.  It overrides internals of the official plugin (the job's
command, the wait between status checks): the project pins the version it is tested with.
"""

import asyncio
import os
import re
import time
from dataclasses import dataclass, field

from snakemake_interface_common.exceptions import WorkflowError
from snakemake_interface_executor_plugins.jobs import JobExecutorInterface

try:
    from snakemake_executor_plugin_slurm import Executor as _SlurmExecutor
    from snakemake_executor_plugin_slurm import ExecutorSettings as _SlurmSettings
    from snakemake_executor_plugin_slurm import common_settings

    _MISSING = None
except ImportError as missing:
    # Snakemake imports every installed executor plugin at its start, local runs too:
    # without the official plugin (the project's `slurm` extra) this one must still load,
    # and say what is missing only when it is asked to run
    from snakemake_interface_executor_plugins.executors.remote import (
        RemoteExecutor as _SlurmExecutor,
    )
    from snakemake_interface_executor_plugins.settings import CommonSettings
    from snakemake_interface_executor_plugins.settings import (
        ExecutorSettingsBase as _SlurmSettings,
    )

    common_settings = CommonSettings(
        non_local_exec=True, implies_no_shared_fs=False, job_deploy_sources=False
    )
    _MISSING = missing

__all__ = [
    "Executor",
    "ExecutorSettings",
    "common_settings",
    "job_cores",
    "log_says_done",
    "member_rules",
]

#: how often the logs of the running jobs are looked at between two status checks
LOG_POLL_S = 0.25
#: after a job's log says done, the controller is asked once a second for this long
#: (SLURM reports the job ended a moment after its Snakemake has)
ENDING_S = 30.0
# the last line of a job's Snakemake that ran all its steps (Snakemake 7-9)
_DONE = re.compile(rb"^(\d+) of \1 steps \(100%\) done\s*$", re.M)
_TAIL = 4096


def log_says_done(path: str | os.PathLike) -> bool:
    """Whether the SLURM log of a job says that its Snakemake ran all its steps
    ("N of N steps (100%) done" near its end)."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - _TAIL))
            return _DONE.search(f.read()) is not None
    except OSError:
        return False


@dataclass
class ExecutorSettings(_SlurmSettings):
    """The official plugin's settings, and the longest wait between two status checks."""

    max_seconds_between_status_checks: int = field(
        default=180,
        metadata={
            "help": "The longest wait between two status checks of the submitted jobs "
            "(the official plugin waits 10 s longer after every check that saw no job "
            "end, up to 180 s).  A job that ends is seen at most this long after; "
            "each check is one squeue or sacct call to the cluster's controller.",
        },
    )


def job_cores(job: JobExecutorInterface) -> int:
    """The CPUs a submitted job asks of SLURM (``--cpus-per-task``, as the official
    plugin computes it: the job's ``cpus_per_task`` resource, else its threads; for a
    group, what its members run side by side), so the CPUs its Snakemake may use."""
    cpus = job.resources.get("cpus_per_task")
    if not isinstance(cpus, int) or cpus < 1:
        cpus = job.threads
    return max(1, int(cpus))


def member_rules(job: JobExecutorInterface) -> list[str]:
    """The rules of a group job's members, sorted (nothing for a job of one member:
    a stage server would only compete with it for its CPUs)."""
    members = list(job.jobs) if job.is_group() else [job]
    return sorted({m.name for m in members}) if len(members) > 1 else []


class Executor(_SlurmExecutor):
    """The official SLURM executor; a job's Snakemake on its node uses the local
    executor on the job's CPUs instead of one ``srun`` and Snakemake per member."""

    def __new__(cls, *args, **kwargs):
        # before the abstract-class check: without the official plugin, say what is missing
        if _MISSING is not None:
            raise WorkflowError(
                "the executor headsway-slurm extends snakemake-executor-plugin-slurm, "
                f"which is not installed ({_MISSING}): pip install -e '.[slurm]'"
            )
        return super().__new__(cls)

    def additional_general_args(self) -> str:
        # the official: "--executor slurm-jobstep --jobs 1" (and its script option)
        return "--executor local"

    async def sleep(self):
        """Wait until the next status check, as the official plugin does, but wake as
        soon as a running job's log says that its Snakemake is done: a job's end is
        seen within a fraction of a second, and the controller is asked no more often
        than the official cadence plus once a second while an ended job winds down."""
        duration = self.next_seconds_between_status_checks
        if duration is None:
            duration = self.workflow.remote_execution_settings.seconds_between_status_checks
        end = time.monotonic() + duration
        while (left := end - time.monotonic()) > 0:
            await asyncio.sleep(min(LOG_POLL_S, left))
            if self._an_active_job_ended():
                return

    def _an_active_job_ended(self) -> bool:
        state = self.__dict__.setdefault("_log_state", {})  # job id -> [size, done at]
        now = time.monotonic()
        for info in list(self.active_jobs):
            log = (info.aux or {}).get("slurm_logfile")
            if not log:
                continue
            seen = state.setdefault(info.external_jobid, [-1, None, 0.0])
            if seen[1] is not None:
                # done, not yet reported ended by SLURM: ask once a second for a while
                if now - seen[1] < ENDING_S and now - seen[2] >= 1.0:
                    seen[2] = now
                    return True
                continue
            try:
                size = os.stat(log).st_size
            except OSError:
                continue
            if size != seen[0]:
                seen[0] = size
                if log_says_done(log):
                    seen[1] = seen[2] = now
                    return True
        return False

    async def check_active_jobs(self, active_jobs):
        async for job_info in super().check_active_jobs(active_jobs):
            yield job_info
        cap = max(1, int(self.workflow.executor_settings.max_seconds_between_status_checks))
        self.next_seconds_between_status_checks = min(self.next_seconds_between_status_checks, cap)

    def get_job_exec_prefix(self, job: JobExecutorInterface) -> str:
        # a group's Snakemake runs its members on this node: the workflow may start a
        # warm parent for the members' rules there (workflow/rules/common.smk)
        return f"export HEADSWAY_NODE_SERVER={','.join(member_rules(job))}"

    def format_job_exec(self, job: JobExecutorInterface) -> str:
        # --cores last: the job's own CPUs, not the node's (a node may run other jobs)
        return f"{super().format_job_exec(job)} --cores {job_cores(job)}"
