"""Speed of a clean workflow run (prints; not a timed test).

    python benchmarks/bench_workflow.py [--subjects N] [--scale K] [--cores 2]
        [--keep DIR] [--compare DIR]

Runs ``snakemake -c2`` on the default config with N synthetic subjects (default 19, the
paper's study) in a temporary copy of the repository, then with K x N subjects
(default K = 4; ``--scale 0`` skips it), and prints: the wall time of each run (target
<= 180 s for the default config, stretch 120 s), the time per rule from the ``benchmark:``
files, the share spent starting processes and importing modules (measured with
``headsway stage fit`` shell jobs on an exclusion record: every import of a fit job, no
science; and the same jobs forked from a stage server, ``headsway.adapters.zygote``, as
the workflow runs them), Snakemake's own CPU time per job, their sum as the per-job fixed
cost (target <= 0.15 s), and the scaling ratio (target <= 4.5 x for 4 x the subjects).
``--compare DIR`` checks that every table of the run is byte-identical to an earlier
run's (``--keep DIR`` of another checkout: a refactoring must not change a number).  Run
it in the README's virtual environment; ``HEADSWAY_ZYGOTE=off`` measures the workflow
with every job a process of its own.
"""

from __future__ import annotations

import argparse
import compileall
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def _copy(dst: Path) -> None:
    for item in ("Snakefile", "workflow", "src", "envs", "config", "profiles"):
        s = REPO / item
        if s.is_dir():
            shutil.copytree(
                s, dst / item, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info")
            )
        else:
            shutil.copy2(s, dst / item)


# Snakemake run in this process, reporting its own CPU time (not its jobs') at exit
_SNAKEMAKE = """
import atexit, resource, sys
out = sys.argv.pop(1)
def _cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    open(out, "w").write(repr(r.ru_utime + r.ru_stime))
atexit.register(_cpu)
sys.argv[0] = "snakemake"
from snakemake.cli import main
main()
"""


def run(n_subjects: int, cores: int, keep: str | None = None) -> tuple[float, dict, int, float]:
    """Wall time, per-rule job times, number of jobs and Snakemake's own CPU seconds of
    a clean run on a copy of the repository (its jobs import the copy's package); prints
    the report's first-screen facts (:func:`headsway.report.summary.first_screen`)."""
    wd = Path(tempfile.mkdtemp(prefix=f"hs-bench-{n_subjects}-"))
    _copy(wd)
    cfg = yaml.safe_load((REPO / "config.yaml").read_text())
    cfg["cohorts"] = {"healthy": {"synthetic": {"n_subjects": n_subjects, "seed": 2024}}}
    (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
    env = dict(os.environ, PYTHONPATH=str(wd / "src"))
    t0 = time.perf_counter()
    args = ["-c", str(cores), "-q", "-d", str(wd), "-s", str(wd / "Snakefile")]
    subprocess.run(
        [sys.executable, "-c", _SNAKEMAKE, str(wd / "cpu.txt"), *args],
        check=True,
        capture_output=True,
        env=env,
    )
    wall = time.perf_counter() - t0
    main_cpu = float((wd / "cpu.txt").read_text())
    per_rule = defaultdict(list)
    for f in (wd / "results/benchmarks").rglob("*.tsv"):
        rule = f.relative_to(wd / "results/benchmarks").parts[0]
        if rule == "fit":
            rule = f"fit {f.parent.name}"
        lines = f.read_text().splitlines()
        per_rule[rule].append(float(lines[1].split("\t")[0]))
    n_jobs = sum(len(v) for v in per_rule.values())
    from headsway.report.summary import MAX_FINDINGS, first_screen

    fs = first_screen((wd / "results/report.html").read_text())
    ok = (
        fs.figure_before_sections
        and fs.text_before_figure < 2500
        and all(1 <= n <= MAX_FINDINGS for n in fs.findings)
    )
    print(
        f"report's first screen: figure {fs.figure_id!r} before the sections "
        f"{fs.figure_before_sections}, after {fs.text_before_figure} characters of text "
        f"(< 2500), key findings {list(fs.findings)} (<= {MAX_FINDINGS}): "
        + ("met" if ok else "NOT MET")
    )
    if keep:
        shutil.rmtree(keep, ignore_errors=True)
        shutil.copytree(wd / "results", keep)
    shutil.rmtree(wd, ignore_errors=True)
    return wall, per_rule, n_jobs, main_cpu


def startup_cost(cores: int, n: int = 100, server: bool = False) -> tuple[float, float, float]:
    """Seconds of one ``headsway stage fit`` shell job, as the workflow runs it, whose
    input is an exclusion record: the process, the command and every import of a fit job
    (from a byte-compiled copy of the package), then no science.  Median and quartiles
    of ``n`` jobs (Snakemake's benchmark files round to 10 ms).  With ``server``, the
    jobs fork from a stage server (:mod:`headsway.adapters.zygote`) as the workflow's do: the
    command's process, the request and the fork."""
    import json

    wd = Path(tempfile.mkdtemp(prefix="hs-start-"))
    shutil.copytree(REPO / "src", wd / "src", ignore=shutil.ignore_patterns("__pycache__"))
    compileall.compile_dir(str(wd / "src"), quiet=2)
    env = dict(os.environ, PYTHONPATH=str(wd / "src"))
    subprocess.run(
        [sys.executable, "-c", "from headsway.formats.exclusion import write_exclusion as w; "
         "w('excluded.tsv.gz', 'ingest', 'benchmark input')"],
        check=True, cwd=wd, env=env,
    )  # fmt: skip
    cfg = yaml.safe_load((REPO / "config.yaml").read_text())
    sys.path.insert(0, str(wd / "src"))
    from headsway.adapters import config as hcfg

    s = hcfg.settings(cfg)
    args = {
        "angles_path": "excluded.tsv.gz",
        "variant": "ii",
        "variants": {"ii": s.plain("variants")["ii"]},
        "fit": s.plain("fit"),
        "anthropometrics": s.plain("anthropometrics"),
        "stimulus": s.plain("stimulus"),
        "frf": s.plain("frf"),
    }
    exe = Path(sys.executable).with_name("headsway")
    cmd = str(exe) if exe.exists() else f"{sys.executable} -m headsway"
    (wd / "args.py").write_text(f"ARGS = {json.dumps(args)!r}\n")
    (wd / "Snakefile").write_text(
        "import json\n"
        "from args import ARGS\n"
        f"rule all:\n    input: expand('o/{{i}}.json', i=range({n}))\n"
        "rule one:\n    output: 'o/{i}.json'\n    benchmark: 'b/{i}.tsv'\n"
        "    params: a=lambda w, output: json.dumps(dict(json.loads(ARGS), out_json=output[0]))\n"
        f"    shell: '{cmd} stage fit {{params.a:q}} 2> /dev/null'\n"
    )
    env = dict(env, PYTHONPATH=f"{wd / 'src'}{os.pathsep}{wd}", HEADSWAY_ZYGOTE="off")
    proc = None
    if server:
        proc = subprocess.Popen(
            [sys.executable, "-c", "import sys; from headsway.adapters import zygote_server; "
             "s = zygote_server.start(['fit'], 'server.log'); print(s[0], flush=True); "
             "s[1].wait()"],
            cwd=wd, env={k: v for k, v in env.items() if k != "HEADSWAY_ZYGOTE"},
            stdout=subprocess.PIPE, text=True,
        )  # fmt: skip
        env["HEADSWAY_ZYGOTE"] = proc.stdout.readline().strip()
        t0 = time.perf_counter()
        while "loaded" not in _read(wd / "server.log") and time.perf_counter() - t0 < 60:
            time.sleep(0.1)
    try:
        subprocess.run(
            ["snakemake", "-c", str(cores), "-q", "-d", str(wd), "--scheduler", "greedy"],
            check=True, capture_output=True, cwd=wd, env=env,
        )  # fmt: skip
    finally:
        if proc is not None:
            proc.kill()  # the server ends with its parent
            proc.wait()
    times = [
        float((wd / "b" / f"{i}.tsv").read_text().splitlines()[1].split("\t")[0]) for i in range(n)
    ]
    shutil.rmtree(wd, ignore_errors=True)
    times.sort()
    return times[n // 2], times[n // 4], times[(3 * n) // 4]


#: The results that are tables (the report, the figures and the job benchmarks hold
#: versions, times or pixels, not the science's numbers).
TABLES = ("*.tsv", "*.tsv.gz", "*.json", "*.csv")


def compare_tables(new: Path, old: Path) -> tuple[int, list[str], list[str]]:
    """Byte-for-byte comparison of every table of two runs' ``results/`` (benchmarks
    aside): the number identical, those that differ, those only in one run."""

    def tables(root: Path) -> dict[str, Path]:
        out = {}
        for pat in TABLES:
            for p in root.rglob(pat):
                rel = p.relative_to(root).as_posix()
                if not rel.startswith("benchmarks/"):
                    out[rel] = p
        return out

    a, b = tables(new), tables(old)
    differ = sorted(k for k in a.keys() & b.keys() if a[k].read_bytes() != b[k].read_bytes())
    missing = sorted(a.keys() ^ b.keys())
    return len(a.keys() & b.keys()) - len(differ), differ, missing


def _read(path: Path) -> str:
    try:
        return path.read_text()
    except OSError:
        return ""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--subjects", type=int, default=19)
    ap.add_argument("--scale", type=int, default=4)
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--keep", help="copy the first run's results/ to this directory")
    ap.add_argument(
        "--compare",
        metavar="DIR",
        help="compare the first run's tables with those of an earlier run's results/ "
        "(--keep of another checkout): byte for byte",
    )
    a = ap.parse_args()
    sys.path.insert(0, str(REPO / "src"))
    from headsway.adapters.zygote import (
        switched_off,  # whether the workflow's jobs fork from a server
    )

    # first, on the idle machine: after a clean run the disk is still writing its results
    # back, and a job's start-up (reading its modules) measured then was up to 0.05 s longer
    own, own_q1, own_q3 = startup_cost(a.cores)
    served = not switched_off()
    start, start_q1, start_q3 = (
        startup_cost(a.cores, server=True) if served else (own, own_q1, own_q3)
    )
    keep = a.keep or (tempfile.mkdtemp(prefix="hs-bench-keep-") if a.compare else None)
    wall, per_rule, n_jobs, main_cpu = run(a.subjects, a.cores, keep)
    if a.compare:
        same, differ, missing = compare_tables(Path(keep), Path(a.compare))
        print(
            f"tables against {a.compare}: {same} byte-identical, {len(differ)} differ "
            f"{differ[:10]}, {len(missing)} only in one run {missing[:10]}: "
            + ("met" if not differ and not missing else "NOT MET")
        )
    busy = sum(sum(v) for v in per_rule.values())
    print(
        f"clean snakemake -c{a.cores}, {a.subjects} subjects ({4 * a.subjects} trials): "
        f"{wall:.1f} s wall   (target <= 180 s, stretch 120 s)"
    )
    print(f"{'rule':<16}{'jobs':>6}{'total s':>10}{'mean s':>9}")
    for rule in sorted(per_rule, key=lambda r: -sum(per_rule[r])):
        v = per_rule[rule]
        print(f"{rule:<16}{len(v):>6}{sum(v):>10.1f}{sum(v) / len(v):>9.2f}")
    print(f"job time in all {n_jobs} benchmarked jobs: {busy:.1f} s (of {a.cores} x {wall:.1f} s)")
    print(
        f"process start + imports of one job (headsway stage fit, no science): {own:.2f} s"
        f" (quartiles {own_q1:.2f}-{own_q3:.2f} s)"
    )
    if served:
        print(
            f"the same job forked from the stage server (the workflow's way): {start:.2f} s"
            f" (quartiles {start_q1:.2f}-{start_q3:.2f} s)"
        )
    print(f"  -> {100 * start * n_jobs / busy:.0f}% of the job time")
    print(
        f"Snakemake's own process (DAG, scheduling, job set-up): {main_cpu:.1f} core-s "
        f"= {main_cpu / n_jobs:.3f} s a job"
    )
    print(
        f"per-job fixed cost (start-up + Snakemake's share): "
        f"{start + main_cpu / n_jobs:.3f} s   (target <= 0.15 s)"
    )
    fixed = n_jobs * start + main_cpu
    print(
        f"fixed cost of {n_jobs} jobs (start-up + Snakemake): {fixed:.0f} core-s = "
        f"{fixed / a.cores:.0f} s of wall time on {a.cores} cores before any science"
    )
    if a.scale > 1:
        wall_k, _, _, _ = run(a.scale * a.subjects, a.cores)
        print(
            f"{a.scale} x the subjects: {wall_k:.1f} s = {wall_k / wall:.2f} x the time "
            f"(target <= {1.125 * a.scale:.1f} x)"
        )


if __name__ == "__main__":
    main()
