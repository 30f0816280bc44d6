"""Speed of the science core on this machine (prints; not a timed test).

    python benchmarks/bench_science.py [--quick]

Figures (targets from issue 2, on the 2-core machine):
  time-domain simulation of a 64 s trial at default settings       <= 2 ms
  one frequency-domain model FRF evaluation                       <= 300 us
  a variant-ii fit                                                <= 0.5 s
  a variant-iii fit (warm-started from ii)                        <= 5 s
  SciPy solve_ivp (method of steps) at matched accuracy, ratio    >= 100x

Each time is the best of several repeats after a warm-up (numba's compilation, cached
on disk after the first run, is reported separately).  Accuracy is the relative 2-norm
of the band FRF against the frequency-domain path (the exact linear response).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def best_of(f, repeat: int, number: int = 1) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            f()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, no SciPy baseline")
    args = ap.parse_args()
    rep = 3 if args.quick else 7

    t0 = time.perf_counter()
    from headsway.experiment.stimulus import lab_stimulus
    from headsway.model.analysis import fit_variants, prepare_trial
    from headsway.model.parameters import NeckParams
    from headsway.model.simulation import FrequencyDomainModel
    from headsway.model.time_domain import simulate_td
    from headsway.model.variants import BUILTIN_VARIANTS
    from headsway.twin.synthetic import synthetic_trial

    t_import = time.perf_counter() - t0

    st = lab_stimulus(1.0)
    truth = NeckParams(7.1597, 1.1701, 6.9293, 3.7765, 0.8516, 0.085444)
    tr = synthetic_trial(truth, st, vision="EC", seed=1, onset_s=2.0037)
    rng = np.random.default_rng(0)
    noisy = [
        tr.legs_deg + 0.007 * rng.standard_normal(tr.legs_deg.size),
        tr.trunk_deg + 0.012 * rng.standard_normal(tr.legs_deg.size),
        tr.head_deg + 0.05 * rng.standard_normal(tr.legs_deg.size),
    ]
    trial = prepare_trial(tr.fs_hz, 1.0, tr.onset_s, tr.stimulus_deg, *noisy, st)
    inp, plan = trial.inputs, trial.plan
    th = math.radians(0.065)
    dur = inp.n / inp.fs_hz

    t0 = time.perf_counter()
    simulate_td(inp, truth, th)
    t_jit = time.perf_counter() - t0
    t_td = best_of(lambda: simulate_td(inp, truth, th), rep, 20)
    fd = FrequencyDomainModel(inp, plan, th)
    t_fd = best_of(lambda: fd.band_H(truth), rep, 200)
    H_fd = fd.band_H(truth)
    y_td, _ = simulate_td(inp, truth, th)
    acc_td = np.linalg.norm(plan.band_H(np.degrees(y_td)) - H_fd) / np.linalg.norm(H_fd)

    fit_ii = fit_variants(trial, BUILTIN_VARIANTS, ["ii"])["ii"]
    t_ii = best_of(lambda: fit_variants(trial, BUILTIN_VARIANTS, ["ii"]), max(rep // 2, 2))
    t0 = time.perf_counter()
    fits = fit_variants(trial, BUILTIN_VARIANTS, ["iii"])  # fits ii first (warm start)
    t_iii = time.perf_counter() - t0 - t_ii

    print(
        f"trial: {dur:.1f} s at {inp.fs_hz:g} Hz ({inp.n} samples); "
        f"package import {t_import * 1e3:.0f} ms"
    )
    print(f"numba first call (compile or load from cache): {t_jit * 1e3:.0f} ms")
    print(
        f"time-domain simulation, default settings   {t_td * 1e3:8.3f} ms   (target <= 2 ms)"
        f"   FRF vs exact {acc_td:.1e}"
    )
    print(f"frequency-domain model FRF evaluation      {t_fd * 1e6:8.1f} us   (target <= 300 us)")
    print(
        f"variant-ii fit                             {t_ii:8.3f} s    (target <= 0.5 s)"
        f"   {fit_ii.n_evals} evaluations, error {fit_ii.error:.4f}"
    )
    print(
        f"variant-iii fit (after ii)                 {t_iii:8.3f} s    (target <= 5 s)"
        f"   {fits['iii'].n_evals} evaluations, error {fits['iii'].error:.4f}"
        f" <= ii {fit_ii.error:.4f}"
    )

    if args.quick:
        return
    from reference_solver import simulate_reference

    e = inp.tilt_error_rad(th)
    # matched accuracy: loosen SciPy's tolerances until its FRF error is no better than
    # the compiled simulator's, then time the loosest setting that is still as accurate
    chosen = None
    for rtol in (1e-4, 1e-5, 1e-6, 1e-7):
        t0 = time.perf_counter()
        y = simulate_reference(
            inp.t_s,
            inp.legs_rad,
            inp.trunk_rad,
            e,
            truth,
            rtol=rtol,
            atol=rtol * 1e-3,
            max_step=0.05,
        )
        t_sp = time.perf_counter() - t0
        acc = np.linalg.norm(plan.band_H(np.degrees(y)) - H_fd) / np.linalg.norm(H_fd)
        print(f"  SciPy solve_ivp rtol={rtol:g}: {t_sp:7.2f} s, FRF vs exact {acc:.1e}")
        if acc <= max(acc_td, 1e-6) * 1.5:
            chosen = (rtol, t_sp, acc)
            break
        chosen = (rtol, t_sp, acc)
    rtol, t_sp, acc = chosen
    print(f"SciPy at matched accuracy (rtol={rtol:g})   {t_sp:8.2f} s    FRF vs exact {acc:.1e}")
    print(f"speed ratio SciPy / compiled               {t_sp / t_td:8.0f} x  (target >= 100x)")


if __name__ == "__main__":
    main()
