"""Size, power and speed of the model-free FRF statistics on the realistic twin (prints).

    python benchmarks/bench_frfstats.py [--seeds 20] [--subjects 19] [--patients 12]

Per seed, cohorts are made by the default config's twin through the workflow's chain in
memory (raw markers -> ingestion -> angles -> band FRFs, :mod:`headsway.statistics.frftables`
on top), then:

* **size, paired**: a cohort with ``effects: none`` and two trials per condition; in
  each condition the paired sign-flip test of trial 1 against trial 2 of every subject
  (the same subject, condition and generator: a true null) should reject at most at
  alpha plus two binomial standard errors.  EO against EC and 0.5 against 1 deg are
  *not* nulls under the twin even with ``effects: none``: its whole-body sway has its own
  vision effect (:func:`headsway.twin.synthetic.body_sway`), which moves the trunk that the
  head sits on, and the tilt dead zone makes the response amplitude-dependent with the
  same parameters; their rejections are printed, not held to alpha.
* **size, unpaired**: two independent ``effects: none`` cohorts of the same generator
  (different seeds), each condition: rejections at most alpha + 2 SE.
* **power, unpaired**: the example patients' hypothesised neck difference
  (``config/example_patients.yaml``, psp_like: K_PP x 1.8, K_PD x 1.5, delay x 1.3)
  against a healthy cohort, per condition.
* **speed**: one cohort's tables (bands, paired tests, PERMANOVA, trial scores) with the
  configured resamples, and the between-cohort tables.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

from headsway.adapters.config import settings
from headsway.data.angles import trial_angles
from headsway.data.ingest import QualityError, ingest
from headsway.data.raw import RawTrial
from headsway.experiment.frf import FRFPlan
from headsway.formats.names import trial_id
from headsway.model.time_domain import time_domain_kernel
from headsway.numerics.parallel import map_processes
from headsway.statistics.frfbetween import between_frf_tables
from headsway.statistics.frfstats import paired_test
from headsway.statistics.frftables import cohort_frf_tables
from headsway.statistics.frftrials import assemble
from headsway.statistics.pir import generator, pir, pir_grid
from headsway.twin.cohort import synthetic_raw_trial
from headsway.twin.spec import CohortSpec

REPO = Path(__file__).resolve().parents[1]
SEGS = ("legs", "trunk", "head", "head_trunk")


def _subject(args) -> list[dict]:
    spec, s, cfg = args
    out = []
    for vis, amp in spec.conditions():
        for tr in range(1, spec.trials + 1):
            rt = synthetic_raw_trial(spec, s, vis, amp, tr, stimulus=cfg.stimulus)
            sid = rt.truth["subject"]
            ident = dict(trial=trial_id(sid, vis, amp, tr), subject=sid, vision=vis,
                         amplitude_deg=amp)  # fmt: skip
            raw = RawTrial(rt.t_raw_s, rt.platform_deg, rt.markers_mm, rt.command_deg,
                           dict(rt.meta), ident["trial"])  # fmt: skip
            try:
                uni, _ = ingest(raw, cfg.ingest)
                ang = trial_angles(uni, cfg.stimulus, amp)
            except QualityError as exc:
                out.append({**ident, "excluded": str(exc)})
                continue
            c = ang.columns
            st = cfg.stimulus.with_amplitude(amp)
            onset = ang.alignment.onset_s - float(c["time_s"][0])
            plan = FRFPlan.onset(c["stimulus_deg"], uni.fs_hz, onset, st, cfg.frf.discard_cycles)
            sig = {"legs": c["legs_deg"], "trunk": c["trunk_deg"], "head": c["head_deg"],
                   "head_trunk": c["head_deg"] - c["trunk_deg"]}  # fmt: skip
            H = {k: plan.frf(v).H for k, v in sig.items()}
            out.append({**ident, "freq_hz": st.band_centres_hz(), "H": H})
    return out


def _cohort(spec: CohortSpec, cfg) -> list[dict]:
    jobs = [(spec, s, cfg) for s in range(spec.n_subjects)]
    return [r for rs in map_processes(_subject, jobs, 2, preload=time_domain_kernel) for r in rs]


def _se(alpha: float, n: int) -> float:
    return math.sqrt(alpha * (1 - alpha) / n)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--subjects", type=int, default=19)
    ap.add_argument("--patients", type=int, default=12)
    ap.add_argument("--first-seed", type=int, default=500)
    a = ap.parse_args()
    raw = yaml.safe_load((REPO / "config.yaml").read_text())
    cfg = settings(raw)
    alpha = cfg.statistics.alpha
    st = cfg.frf_statistics
    base = CohortSpec.from_mapping(raw["cohorts"]["healthy"]["synthetic"])
    pat = yaml.safe_load((REPO / "config" / "example_patients.yaml").read_text())
    psp = pat["cohorts"]["psp_like"]["synthetic"]
    counts = {
        k: [0, 0] for k in ("paired null", "paired vision", "paired amplitude", "unpaired", "power")
    }
    speed = []
    t0 = time.perf_counter()
    for seed in range(a.first_seed, a.first_seed + a.seeds):
        null = replace(base, seed=seed, n_subjects=a.subjects, effects="none", trials=2)
        other = replace(null, seed=seed + 10_000, n_subjects=a.patients, trials=1)
        patients = CohortSpec.from_mapping({**psp, "seed": seed + 20_000,
                                            "n_subjects": a.patients})  # fmt: skip
        healthy = replace(base, seed=seed + 30_000, n_subjects=a.subjects)
        tn = assemble(_cohort(null, cfg), st.segments)
        to = assemble(_cohort(other, cfg), st.segments)
        tp = assemble(_cohort(patients, cfg), st.segments)
        th = assemble(_cohort(healthy, cfg), st.segments)
        tic = time.perf_counter()
        tabs = cohort_frf_tables(tn, "null", tn, "null", st, alpha)
        speed.append(time.perf_counter() - tic)
        line = []
        for r in tabs["frf_cohort_tests"]:
            if r["design"] != "paired" or r["domain"] != "pir":
                continue
            k = "paired vision" if r["comparison"].startswith("EO") else "paired amplitude"
            counts[k][0] += r["p"] <= alpha
            counts[k][1] += 1
            line.append("*" if r["p"] <= alpha else "-")
        line.append(" ")
        for vis, amp in null.conditions():
            one = [
                i for i, r in enumerate(tn.rows) if (r["vision"], r["amplitude_deg"]) == (vis, amp)
            ]
            by = {}
            for i in one:
                by.setdefault(tn.rows[i]["subject"], {})[tn.rows[i]["trial"][-1]] = i
            pairs = [(d["1"], d["2"]) for d in by.values() if {"1", "2"} <= set(d)]
            X = pir(tn.H, tn.freq_hz, pir_grid(tn.freq_hz)[1]).reshape(len(tn.rows), -1)
            D = np.array([X[i] - X[j] for i, j in pairs])
            p = paired_test(D, st.resamples, generator(st.seed, "null", vis, str(amp))).p
            counts["paired null"][0] += p <= alpha
            counts["paired null"][1] += 1
            line.append("*" if p <= alpha else "-")
        un, _ = between_frf_tables({"null": tn, "other": to}, "null", st, alpha)
        pw, _ = between_frf_tables({"healthy": th, "psp": tp}, "healthy", st, alpha)
        for key, rows in (("unpaired", un), ("power", pw)):
            line.append(" ")
            for r in rows:
                if r["domain"] == "pir" and "p" in r:
                    counts[key][0] += r["p"] <= alpha
                    counts[key][1] += 1
                    line.append("*" if r["p"] <= alpha else "-")
        n_rows = sum(len(v) for v in tabs.values())
        print(f"seed {seed}: {''.join(line)}   ({n_rows} rows)", flush=True)
    print(f"\n{a.seeds} seeds, {a.subjects} subjects (patients {a.patients}), alpha {alpha}, "
          f"B = {st.resamples}, {time.perf_counter() - t0:.0f} s")  # fmt: skip
    for k, (r, n) in counts.items():
        if not n:
            continue
        bound = alpha + 2 * _se(alpha, n)
        verdict = {
            "paired null": f"size: bound {bound:.3f}: " + ("ok" if r / n <= bound else "EXCEEDED"),
            "paired vision": "EO - EC: not a null under the twin (its body sway): printed only",
            "unpaired": f"size: bound {bound:.3f}: " + ("ok" if r / n <= bound else "EXCEEDED"),
            "paired amplitude": "not a null under the twin (dead zone): printed only",
            "power": "power of the unpaired PIR test, psp_like against healthy",
        }[k]
        print(f"{k:18s} {r:4d} / {n:4d} = {r / n:.3f}   {verdict}")
    print(f"speed: one cohort's tables ({a.subjects} subjects, {len(SEGS)} segments, "
          f"B = {st.resamples}): median {sorted(speed)[len(speed) // 2]:.2f} s")  # fmt: skip


if __name__ == "__main__":
    main()
