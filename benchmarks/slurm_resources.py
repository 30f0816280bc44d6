"""Per-rule SLURM resources measured from a run's ``benchmark:`` files (prints YAML).

    python benchmarks/slurm_resources.py results/benchmarks [--check profiles/slurm/config.yaml]

For every rule with benchmark files: the largest resident memory (``max_rss``, MB) and
wall time (``s``) over its jobs, and the request derived from them for
``profiles/slurm/config.yaml``: ``mem_mb`` twice the largest RSS rounded up to 100 MB (at
least 200), ``runtime`` (minutes) three times the longest job rounded up (at least 1),
``cpus_per_task`` the rule's ``threads``.  With ``--check``, exits 1 naming every rule
whose measured use exceeds what the profile requests (the SLURM test runs this on its own
run).  Run it on the benchmark files of the default config's clean run with every job a
process of its own (``HEADSWAY_ZYGOTE=off python benchmarks/bench_workflow.py --keep
DIR``) to refresh the profile: a job forked from the local run's stage server
(``headsway.adapters.zygote``) is measured as its command's small process, not the stage's memory.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import yaml

# benchmark folder -> rule (where they differ)
RULE_OF = {"simulate": "simulate_cohort", "recovery": "recovery_fit"}
THREADS = {"simulate_cohort": 2, "recovery_fit": 2, "figures_trials": 2}


def measured(bench_dir: Path) -> dict[str, dict[str, float]]:
    """rule -> {"max_rss_mb", "max_s", "jobs"} over its benchmark files."""
    out: dict[str, dict[str, float]] = {}
    for f in sorted(bench_dir.rglob("*.tsv")):
        rule = f.relative_to(bench_dir).parts[0]
        rule = RULE_OF.get(rule, rule)
        head, *rows = f.read_text().splitlines()
        cols = head.split("\t")
        for row in rows:
            v = dict(zip(cols, row.split("\t"), strict=True))
            rss = float(v["max_rss"]) if v["max_rss"] not in ("", "-", "NA") else 0.0
            r = out.setdefault(rule, {"max_rss_mb": 0.0, "max_s": 0.0, "jobs": 0})
            r["max_rss_mb"] = max(r["max_rss_mb"], rss)
            r["max_s"] = max(r["max_s"], float(v["s"]))
            r["jobs"] += 1
    return out


def request(m: dict[str, float], rule: str) -> dict[str, int]:
    return {
        "mem_mb": max(200, math.ceil(2 * m["max_rss_mb"] / 100.0) * 100),
        "runtime": max(1, math.ceil(3 * m["max_s"] / 60.0)),
        "cpus_per_task": THREADS.get(rule, 1),
    }


def uncovered(m: dict[str, dict[str, float]], profile: Path) -> list[str]:
    """The rules whose measured memory or time exceed what ``profile`` requests (its
    ``default-resources`` overridden by ``set-resources``), one line each."""
    prof = yaml.safe_load(Path(profile).read_text())
    sr = prof.get("set-resources", {})
    default = dict(w.split("=", 1) for w in prof.get("default-resources", []))
    bad = []
    for rule, v in sorted(m.items()):
        got = {**{k: float(x) for k, x in default.items()}, **sr.get(rule, {})}
        if v["max_rss_mb"] > float(got.get("mem_mb", 0)):
            bad.append(f"{rule}: used {v['max_rss_mb']:.0f} MB, requests {got.get('mem_mb')}")
        if v["max_s"] > 60.0 * float(got.get("runtime", 0)):
            bad.append(f"{rule}: ran {v['max_s']:.1f} s, requests {got.get('runtime')} min")
    return bad


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("bench_dir", type=Path)
    ap.add_argument("--check", type=Path, help="a profile whose set-resources must cover it")
    a = ap.parse_args()
    m = measured(a.bench_dir)
    if not m:
        print(f"{a.bench_dir}: no benchmark files", file=sys.stderr)
        return 2
    if a.check is None:
        print("# measured:  rule: jobs, largest max_rss (MB), longest s")
        for rule, v in sorted(m.items()):
            print(f"#   {rule}: {v['jobs']:.0f}, {v['max_rss_mb']:.0f}, {v['max_s']:.2f}")
        print(yaml.safe_dump({"set-resources": {r: request(v, r) for r, v in sorted(m.items())}}))
        return 0
    bad = uncovered(m, a.check)
    for b in bad:
        print(b, file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
