"""Where a SLURM run's time goes, member by member, from its logs.

    python benchmarks/slurm_breakdown.py WORKDIR

``WORKDIR`` is the Snakemake working directory of a run made with the SLURM profile and
``--slurm-keep-successful-logs`` (the plugin deletes a successful job's log otherwise).
Each SLURM job's log (``.snakemake/slurm_logs/**/<jobid>.log``) is the job's own Snakemake
(the group's, or the single rule's) and, for every member, the member's Snakemake started by
``srun``.  Per member it reads four time stamps (the logs' one-second resolution; the means
over many members are what count):

* ``rule X:`` in the job's Snakemake: the member is started (``srun``);
* ``localrule X:`` in the member's Snakemake: it has started, parsed the Snakefile and built
  its DAG, and runs the job;
* ``Finished jobid: 0`` in the member's Snakemake: the job (and its Snakemake's checks of the
  outputs) done;
* ``Finished jobid: N`` in the job's Snakemake: the member's end seen by the group;

and the member's science from its ``benchmark:`` file (seconds).  The main log gives each
SLURM job's submission time (``has been submitted with SLURM jobid``), so the queue wait plus
the job's own Snakemake start is the time from there to its first member.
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
    """The members of one SLURM job's log, in the order they ran."""
    out: list[Member] = []
    now = None
    current: Member | None = None  # the member whose header lines follow
    for line in (ln.rstrip("\n") for ln in lines):
        if m := STAMP.match(line):
            now = _time(m.group(1))
        elif (m := RULE.match(line)) and now is not None:
            local, rule = m.groups()
            if local:  # the member's own Snakemake: it is running now
                pending = [x for x in out if x.rule == rule and x.running is None]
                if pending:
                    pending[-1].running = now
                current = None
            else:
                current = Member(rule, "", now)
                out.append(current)
        elif current is not None and line.strip().startswith(("jobid:", "benchmark:")):
            key, _, value = line.strip().partition(": ")
            setattr(current, "jobid" if key == "jobid" else "benchmark", value.strip())
        elif (m := FINISHED.match(line)) and now is not None:
            jobid, rule = m.groups()
            inner = [x for x in out if x.rule == rule and x.running is not None and x.done is None]
            if inner:
                inner[-1].done = now
            else:
                outer = [x for x in out if x.jobid == jobid and x.rule == rule and x.ended is None]
                if outer:
                    outer[-1].ended = now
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


def report(workdir: Path) -> list[str]:
    """The breakdown as lines: per rule, the mean seconds of each phase of a member, and
    per SLURM job its members, its queue wait plus start, and its wall time."""
    jobs = sorted((workdir / ".snakemake" / "slurm_logs").rglob("*.log"))
    if not jobs:
        raise SystemExit(f"{workdir}: no SLURM logs (run with --slurm-keep-successful-logs)")
    sub = submissions(workdir)
    per_rule: dict[str, list[tuple[float, float, float, float]]] = {}
    lines = ["SLURM job                          members  wait+start s  wall s  science s"]
    total_members = total_science = total_wall = 0.0
    for log in jobs:
        ms = [m for m in members(log.read_text().splitlines()) if m.ended and m.running]
        if not ms:
            continue
        sci = [science_s(workdir, m.benchmark) or 0.0 for m in ms]
        for m, s in zip(ms, sci, strict=True):
            per_rule.setdefault(m.rule, []).append(
                (
                    m.running - m.started,
                    s,
                    (m.done or m.ended) - m.running - s,
                    m.ended - (m.done or m.ended),
                )
            )
        wall = ms[-1].ended - ms[0].started
        wait = ms[0].started - sub[log.stem] if log.stem in sub else float("nan")
        lines.append(
            f"{log.parent.name[:32]:<34} {len(ms):>7}  {wait:>12.0f}  {wall:>6.0f}  "
            f"{sum(sci):>9.1f}"
        )
        total_members += len(ms)
        total_science += sum(sci)
        total_wall += wall
    lines += [
        "",
        "rule                 members  start s  science s  rest s  end s   (means per member)",
    ]
    for rule, rows in sorted(per_rule.items()):
        start, sci, rest, end = (statistics.fmean(c) for c in zip(*rows, strict=True))
        lines.append(
            f"{rule:<20} {len(rows):>7}  {start:>7.2f}  {sci:>9.2f}  {rest:>6.2f}  {end:>5.2f}"
        )
    overhead = (total_wall - total_science) / total_members if total_members else float("nan")
    lines += [
        "",
        f"{int(total_members)} members in {len(jobs)} SLURM jobs: {total_wall:.0f} s in the jobs, "
        f"{total_science:.1f} s of it science; {overhead:.2f} s of overhead a member "
        "(start: srun and the member's Snakemake up to its job; rest: the member's Snakemake "
        "around the job; end: the group seeing it end)",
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
