"""Where a SLURM run's time goes, member by member, from its logs.

    python benchmarks/slurm_breakdown.py WORKDIR

``WORKDIR`` is the Snakemake working directory of a run made with the SLURM profile and
``--headsway-slurm-keep-successful-logs`` (the plugin deletes a successful job's log
otherwise).  Each SLURM job's log (``.snakemake/slurm_logs/**/<jobid>.log``) is the job's
own Snakemake (the group's, or the single rule's).  It reads two layouts:

* the project's executor (``headsway-slurm``): the job's Snakemake runs its members
  itself, so a member is ``localrule X:`` (started) and ``Finished jobid: N`` (ended);
* the official plugin's (``slurm``): the job's Snakemake starts each member with ``srun``
  and a Snakemake of its own, so a member is ``rule X:`` in the job's Snakemake (started),
  ``localrule X:`` in the member's Snakemake (its start, Snakefile and DAG done: running),
  ``Finished jobid: 0`` there (done) and ``Finished jobid: N`` in the job's (ended).

The logs have one-second time stamps (the means over many members are what count); a
member's science is its ``benchmark:`` file's seconds.  The main log gives each SLURM job's
submission time (``has been submitted with SLURM jobid``), so the queue wait plus the job's
own Snakemake start is the time from there to its first member.
"""

from __future__ import annotations

import argparse
import datetime as dt
import re
import statistics
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

STAMP = re.compile(r"^\[(\w{3} \w{3} +\d+ \d\d:\d\d:\d\d \d{4})\]$")
RULE = re.compile(r"^(local)?rule (\w+):$")
FINISHED = re.compile(r"^Finished jobid: (\d+) \(Rule: (\w+)\)$")
SUBMITTED = re.compile(r"has been submitted with SLURM jobid (\d+)")
CORES = re.compile(r"^Provided cores: (\d+)$", re.M)


def _time(text: str) -> float:
    return dt.datetime.strptime(" ".join(text.split()), "%a %b %d %H:%M:%S %Y").timestamp()


@dataclass
class Member:
    """One Snakemake job run inside a SLURM job (times in seconds since the epoch)."""

    rule: str
    jobid: str
    started: float
    benchmark: str = ""
    running: float | None = None  # its own Snakemake is running the job
    done: float | None = None  # its own Snakemake has finished
    ended: float | None = None  # the SLURM job's Snakemake has seen it end


def members(lines: Iterable[str]) -> list[Member]:
    """The members of one SLURM job's log, in the order they started (either layout)."""
    lines = [ln.rstrip("\n") for ln in lines]
    nested = any((m := RULE.match(ln)) and not m.group(1) for ln in lines)
    out: list[Member] = []
    now = None
    current: Member | None = None  # the member whose header lines follow
    for line in lines:
        if m := STAMP.match(line):
            now = _time(m.group(1))
        elif (m := RULE.match(line)) and now is not None:
            local, rule = m.groups()
            if local and nested:  # the member's own Snakemake: it is running now
                pending = [x for x in out if x.rule == rule and x.running is None]
                if pending:
                    pending[-1].running = now
                current = None
            else:  # the job's Snakemake starts the member (itself, or through srun)
                current = Member(rule, "", now, running=None if nested else now)
                out.append(current)
        elif current is not None and line.strip().startswith(("jobid:", "benchmark:")):
            key, _, value = line.strip().partition(": ")
            setattr(current, "jobid" if key == "jobid" else "benchmark", value.strip())
        elif (m := FINISHED.match(line)) and now is not None:
            jobid, rule = m.groups()
            inner = [
                x
                for x in out
                if nested and x.rule == rule and x.running is not None and x.done is None
            ]
            if inner:
                inner[-1].done = now
            else:
                outer = [x for x in out if x.jobid == jobid and x.rule == rule and x.ended is None]
                if outer:
                    outer[-1].ended = now
                    if not nested:
                        outer[-1].done = now
    return out


def science_s(workdir: Path, benchmark: str) -> float | None:
    """The seconds a member's ``benchmark:`` file measured (None without one)."""
    p = workdir / benchmark
    if not benchmark or not p.exists():
        return None
    head, row = p.read_text().splitlines()[:2]
    return float(dict(zip(head.split("\t"), row.split("\t"), strict=False))["s"])


def submissions(workdir: Path) -> dict[str, float]:
    """SLURM job id -> its submission time, from the run's newest main log."""
    logs = sorted((workdir / ".snakemake" / "log").glob("*.snakemake.log"))
    out: dict[str, float] = {}
    now = None
    for line in logs[-1].read_text().splitlines() if logs else []:
        if m := STAMP.match(line):
            now = _time(m.group(1))
        elif (m := SUBMITTED.search(line)) and now is not None:
            out[m.group(1)] = now
    return out


@dataclass
class Breakdown:
    """A SLURM run's time, from its logs: per SLURM job (name, members, wait+start s,
    wall s, science s), per rule its members' phases, and the totals."""

    jobs: list[tuple[str, int, float, float, float]]
    per_rule: dict[str, list[tuple[float, float, float, float]]]
    n_logs: int
    members: int = 0
    science_s: float = 0.0
    wall_s: float = 0.0  # the jobs' walls, first member's start to last member's end
    elapsed_s: float = 0.0  # the members' spans, start to end
    cpu_s: float = 0.0  # the jobs' walls times their cores

    @property
    def overhead_s(self) -> float:
        """A member's span less its science, mean over the members."""
        return (self.elapsed_s - self.science_s) / self.members if self.members else float("nan")

    @property
    def cpu_overhead_s(self) -> float:
        """CPU seconds of the jobs not spent in science, per member (starts, waits for
        inputs, idle CPUs): robust to the logs' one-second stamps."""
        return (self.cpu_s - self.science_s) / self.members if self.members else float("nan")


def analyse(workdir: Path) -> Breakdown:
    """The breakdown of the run in ``workdir`` (its SLURM logs and benchmark files)."""
    root = workdir / ".snakemake" / "slurm_logs"
    logs = sorted(root.rglob("*.log"))
    if not logs:
        raise SystemExit(
            f"{workdir}: no SLURM logs (run with --headsway-slurm-keep-successful-logs)"
        )
    sub = submissions(workdir)
    out = Breakdown([], {}, len(logs))
    for log in logs:
        text = log.read_text()
        ms = [m for m in members(text.splitlines()) if m.ended and m.running]
        if not ms:
            continue
        sci = [science_s(workdir, m.benchmark) or 0.0 for m in ms]
        for m, s in zip(ms, sci, strict=True):
            out.per_rule.setdefault(m.rule, []).append(
                (
                    m.running - m.started,
                    s,
                    (m.done or m.ended) - m.running - s,
                    m.ended - (m.done or m.ended),
                )
            )
        first = min(m.started for m in ms)
        wall = max(m.ended for m in ms) - first
        wait = first - sub[log.stem] if log.stem in sub else float("nan")
        out.jobs.append((log.relative_to(root).parts[0], len(ms), wait, wall, sum(sci)))
        cores = CORES.search(text)
        out.members += len(ms)
        out.science_s += sum(sci)
        out.wall_s += wall
        out.elapsed_s += sum(m.ended - m.started for m in ms)
        out.cpu_s += wall * (int(cores.group(1)) if cores else 1)
    return out


def report(workdir: Path) -> list[str]:
    """The breakdown as lines: per SLURM job its members, its queue wait plus start, its
    wall time and science, per rule the mean seconds of each phase of a member, and the
    overhead a member."""
    b = analyse(workdir)
    lines = ["SLURM job                          members  wait+start s  wall s  science s"]
    for name, n, wait, wall, sci in b.jobs:
        lines.append(f"{name[:32]:<34} {n:>7}  {wait:>12.0f}  {wall:>6.0f}  {sci:>9.1f}")
    lines += [
        "",
        "rule                 members  start s  science s  rest s  end s   (means per member)",
    ]
    for rule, rows in sorted(b.per_rule.items()):
        start, sci, rest, end = (statistics.fmean(c) for c in zip(*rows, strict=True))
        lines.append(
            f"{rule:<20} {len(rows):>7}  {start:>7.2f}  {sci:>9.2f}  {rest:>6.2f}  {end:>5.2f}"
        )
    lines += [
        "",
        f"{b.members} members in {b.n_logs} SLURM jobs: {b.wall_s:.0f} s in the jobs, "
        f"{b.science_s:.1f} s of it science; {b.overhead_s:.2f} s of overhead a member "
        "(start: srun and the member's Snakemake up to its job, official plugin only; rest: "
        "the member's process and Snakemake around the job; end: the job's Snakemake seeing "
        "it end)",
        f"the jobs' CPUs (wall x cores): {b.cpu_s:.0f} CPU s for {b.science_s:.1f} s of "
        f"science, {b.cpu_overhead_s:.2f} CPU s a member not spent in its science (starts, "
        "waits for inputs, idle CPUs)",
    ]
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("workdir", type=Path, help="the run's Snakemake working directory")
    a = ap.parse_args(argv)
    print("\n".join(report(a.workdir)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
