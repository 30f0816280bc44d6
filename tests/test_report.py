"""Recovery refits, figures and the report's tables on small inputs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from headsway.cohort import CohortSpec, synthetic_raw_trial
from headsway.fitting import FitSettings
from headsway.model import builtin_variant
from headsway.stimulus import lab_stimulus

SIX = ("K_P", "K_D", "K_PP", "K_PD", "K_G", "delay_s")
REPO = Path(__file__).resolve().parents[1]


def test_noiseless_refits_recover_the_truth_and_noise_degrades_them():
    from headsway.recovery import refit_subject

    spec, st = CohortSpec(seed=11), lab_stimulus()
    vs = {"ii": builtin_variant("ii")}
    err = {}
    for f in (0.0, 4.0):
        rows = refit_subject(
            spec, 0, f, stimulus=st, variants=vs, names=["ii"], settings=FitSettings(n_starts=2)
        )
        assert len(rows) == 4
        rel = []
        for r in rows:
            t = synthetic_raw_trial(spec, 0, r["vision"], r["amplitude_deg"], 1, stimulus=st).truth
            rel.append([abs(r[k] / t[k] - 1) for k in SIX])
        err[f] = np.array(rel)
    assert err[0.0].max() < 0.01  # the generator's truth, through the whole chain
    assert np.median(err[4.0]) > 10 * np.median(err[0.0])


def _overlaps(fig) -> list[tuple[str, str]]:
    """Pairs of visible texts (titles, labels, tick labels, legends) whose boxes overlap."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.text import Text

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    r = canvas.get_renderer()
    ticks, items = set(), []
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            for tk, loc in zip(axis.get_major_ticks(), axis.get_majorticklocs(), strict=False):
                ticks.update((id(tk.label1), id(tk.label2)))
                # only the ticks matplotlib draws: those inside the view interval
                if lo - 1e-9 * abs(hi - lo) <= loc <= hi + 1e-9 * abs(hi - lo):
                    for lab in (tk.label1, tk.label2):
                        if lab.get_visible() and lab.get_text().strip():
                            items.append((lab.get_text(), lab.get_window_extent(r)))
    for t in fig.findobj(Text):
        if id(t) in ticks or not (t.get_visible() and t.get_text().strip()):
            continue
        if t.axes is not None and not t.axes.get_visible():
            continue
        items.append((t.get_text(), t.get_window_extent(r)))
    bad = []
    for i in range(len(items)):
        for j in range(i + 1, len(items)):
            a, b = items[i][1], items[j][1]
            # 1 px tolerance: touching boxes are fine
            if a.x0 < b.x1 - 1 and b.x0 < a.x1 - 1 and a.y0 < b.y1 - 1 and b.y0 < a.y1 - 1:
                bad.append((items[i][0], items[j][0]))
    return bad


def _cohort_rows(n=6, seed=0):
    rng = np.random.default_rng(seed)
    rows = []
    for s in range(n):
        for v, a in (("EC", 0.5), ("EC", 1.0), ("EO", 0.5), ("EO", 1.0)):
            p = {
                k: float(np.exp(rng.normal(np.log(m), 0.3)))
                for k, m in zip(SIX, (8.0, 1.4, 10.0, 3.0, 0.9, 0.06), strict=True)
            }
            rows.append(
                {
                    "subject": f"S{s + 1:02d}",
                    "vision": v,
                    "amplitude_deg": a,
                    "trial": 1,
                    **p,
                    "theta_G_deg": 0.0,
                    "error": 0.05 + 0.01 * rng.random(),
                    "n_evals": 500,
                    "converged": True,
                }
            )
    return rows


def test_figures_are_deterministic_and_their_text_does_not_overlap(tmp_path):
    from headsway.figures import (
        cohort_frf_figure,
        paired_error_figure,
        parameter_figure,
        prts_figure,
        recovery_figure,
        save,
        trial_fit_figure,
    )
    from headsway.frf import FRFPlan

    st = lab_stimulus()
    rt = synthetic_raw_trial(CohortSpec(), 0, "EC", 0.5, stimulus=st)
    fs = rt.fs_hz
    n = rt.true_angles["head"].size
    t = np.arange(n) / fs
    onset = rt.truth["onset_s"]
    s = st.with_amplitude(0.5)
    stim = s.as_function(onset)(t)
    plan = FRFPlan.onset(stim, fs, onset, s)
    res = plan.frf(rt.true_angles["head"])
    rows = _cohort_rows()
    trials = [
        {
            "vision": r["vision"],
            "amplitude_deg": r["amplitude_deg"],
            "freq_hz": res.freq_hz,
            "H": res.H * (1 + 0.1 * i),
            "coherence": res.coherence,
        }
        for i, r in enumerate(rows)
    ]
    keys = [(r["subject"], r["vision"], r["amplitude_deg"], 1) for r in rows]
    figs = {
        "fig5": prts_figure(st, 0.5, res, "Stimulus and FRF method"),
        "fig6": cohort_frf_figure(trials, "Cohort test: head-in-space FRF"),
        "trial": trial_fit_figure(
            res.freq_hz,
            res.H,
            {"i": res.H * 1.1, "ii": res.H},
            {"i": 0.1, "ii": 0.05},
            "Trial S01_EC_0.5_1",
            res.gain_bound,
        ),
        "params": parameter_figure(rows, list(SIX), "Cohort test, variant ii", ("K_G",)),
        "errors": paired_error_figure(
            {"i": {k: 0.2 for k in keys}, "ii": {k: 0.1 for k in keys}}, "Cohort test"
        ),
        "recovery": recovery_figure(
            {
                "own": (
                    {k: [r[k] for r in rows] for k in SIX},
                    {k: [r[k] * 1.1 for r in rows] for k in SIX},
                )
            },
            list(SIX),
            "Cohort test",
        ),
    }
    for name, fig in figs.items():
        paths = save(fig, tmp_path / "a" / name)
        again = save(fig, tmp_path / "b" / name)
        for p, q in zip(paths, again, strict=True):
            assert p.read_bytes() == q.read_bytes(), p.name  # no dates, fixed SVG ids
        assert {p.suffix for p in paths} == {".png", ".svg"}
        assert _overlaps(fig) == [], name
        # every axis has a label with a unit, or is a shared axis of a labelled row/column
        for ax in fig.axes:
            if ax.get_visible() and ax.get_ylabel():
                assert "[" in ax.get_ylabel() or ax.get_ylabel() in ("coherence", "fitted")


def test_tables_and_report_survive_degenerate_input(tmp_path):
    """One subject; a parameter constant across trials; every trial of a condition
    excluded: the tables carry messages and the report says why a test is missing."""
    from headsway.io import write_rows
    from headsway.report import write_report
    from headsway.tables import COLUMNS, cohort_tables

    one = [r for r in _cohort_rows(1)]
    flat = [dict(r, K_PD=2.0) for r in _cohort_rows(5)]
    no_ec05 = [
        r for r in _cohort_rows(5) if not (r["vision"] == "EC" and r["amplitude_deg"] == 0.5)
    ]
    specs = {"ii": builtin_variant("ii")}
    png = tmp_path / "x.png"
    from headsway.figures import _figure, save

    save(_figure(1, 1), tmp_path / "x")
    fits, stats = {}, {}
    for name, rows in (("one", one), ("flat", flat), ("noec", no_ec05)):
        tabs = cohort_tables({"ii": rows}, specs)
        fits[name] = {"ii": str(tmp_path / f"{name}_fit.tsv")}
        write_rows(fits[name]["ii"], list(rows[0]), rows)
        stats[name] = {}
        for t, rs in tabs.items():
            stats[name][t] = str(tmp_path / f"{name}_{t}.tsv")
            write_rows(stats[name][t], COLUMNS[t], rs)
    a = {
        r["parameter"]: r
        for r in cohort_tables({"ii": one}, specs)["anova"]
        if r["test"] == "vision"
    }
    assert "no test" in a["K_P"]["message"]
    a = {
        r["parameter"]: r
        for r in cohort_tables({"ii": flat}, specs)["anova"]
        if r["test"] == "vision"
    }
    assert "constant" in a["K_PD"]["message"] and math.isfinite(a["K_P"]["F"])
    ex = tmp_path / "excluded.tsv"
    write_rows(ex, ("cohort", "subject", "vision", "amplitude_deg", "trial", "stage", "reason"), [])
    between = tmp_path / "between.tsv"
    write_rows(between, COLUMNS["between"], [], ["one cohort: no between-cohort comparison"])
    out = tmp_path / "report.html"
    write_report(
        str(out),
        config={"variants": {"ii": {"theta_fs_deg_s": 0.065}}},
        fits=fits,
        excluded=str(ex),
        statistics=stats,
        between=str(between),
        fig5=str(png),
        figures={},
        trial_figures={},
    )
    html = out.read_text()
    assert "1 subject(s) with all four conditions: no test" in html
    assert "K_PD is constant across trials: no test" in html
    assert "No fitted trials in EC 0.5" in html
    assert "0 subject(s) with all four conditions: no test" in html  # EC 0.5 missing for all
    assert "one cohort: no between-cohort comparison" in html


def _refit_default(subject: int) -> list[dict]:
    import yaml

    from headsway.config import build, variants
    from headsway.recovery import refit_subject

    cfg = yaml.safe_load((REPO / "config.yaml").read_text())
    spec = CohortSpec.from_mapping(cfg["cohorts"]["healthy"]["synthetic"])
    return refit_subject(
        spec,
        subject,
        1.0,  # the cohort's own noise: the workflow's trials, without the text round trip
        stimulus=lab_stimulus(),
        variants=variants(cfg["variants"]),
        names=["ii"],
        settings=build(FitSettings, cfg["fit"], "fit"),
    )


def test_default_cohort_table2_lies_near_the_papers():
    """The default config's variant-ii Table 2: at least 90% of the cell means of the
    parameters the recovery audit calls identifiable within 3 SE of the paper's means."""
    import multiprocessing as mp

    import yaml

    from headsway.tables import cohort_tables

    cfg = yaml.safe_load((REPO / "config.yaml").read_text())
    spec = CohortSpec.from_mapping(cfg["cohorts"]["healthy"]["synthetic"])
    with mp.get_context("fork").Pool(2) as pool:
        rows = [r for part in pool.map(_refit_default, range(spec.n_subjects)) for r in part]
    assert len(rows) == 4 * spec.n_subjects and not any("excluded" in r for r in rows)
    truth = [
        synthetic_raw_trial(
            spec,
            int(r["subject"][1:]) - 1,
            r["vision"],
            r["amplitude_deg"],
            1,
            stimulus=lab_stimulus(),
        ).truth
        for r in rows
    ]
    from headsway.config import variants

    tabs = cohort_tables(
        {"ii": rows},
        variants(cfg["variants"]),
        truth=truth,
        own_noise_mm=spec.marker_noise_mm,
    )
    cells = tabs["table2_check"]
    ident = [c for c in cells if c["identifiable"]]
    share = sum(c["within"] for c in ident) / len(ident)
    outside = [
        (c["parameter"], c["vision"], c["amplitude_deg"], round(c["z"], 2))
        for c in ident
        if not c["within"]
    ]
    assert len(ident) >= 18, "the recovery audit should call most cells identifiable"
    assert share >= 0.9, f"only {share:.0%} within 3 SE; outside: {outside}"


def _anova_row(parameter, test, p_holm, variant="ii"):
    return {
        "variant": variant,
        "parameter": parameter,
        "test": test,
        "n_subjects": "19",
        "F": "6.0",
        "df_num": "1.0",
        "df_den": "18.0",
        "p": str(p_holm / 3),
        "p_holm": str(p_holm),
        "partial_eta2": "0.25",
        "dropped": "",
        "message": "",
    }


def test_sentences_are_data_and_follow_the_configured_alpha():
    from headsway.report import anova_table, what_the_data_say

    anova = [
        _anova_row("K_PP", "amplitude within EC", 0.03),
        _anova_row("K_P", "vision", 0.4),
    ]
    audit = [
        {"variant": "ii", "reference": "ii", "wilcoxon_p": "nan", "median_difference": "nan",
         "mean_error": "2.1", "mean_aic": "10", "nests": "", "nesting_worse": "nan",
         "nesting_n": "0"},
        {"variant": "iii", "reference": "ii", "wilcoxon_p": "0.2", "median_difference": "-0.01",
         "mean_error": "2.0", "mean_aic": "11", "nests": "ii", "nesting_worse": "0.0",
         "nesting_n": "76"},
    ]  # fmt: skip
    at5 = what_the_data_say(anova, audit, [], math.nan, alpha=0.05, n_se=3.0)
    kinds = [s.kind for s in at5]
    assert kinds == ["effects", "variant_comparison", "nesting"]
    assert at5[0].values["effects"] == [("K_PP", "amplitude within EC", 0.03)]
    assert "α = 0.05" in at5[0].text and "K_PP: amplitude within EC" in at5[0].text
    assert at5[1].values["significant"] is False
    assert "not significantly better" in at5[1].text
    at1 = what_the_data_say(anova, audit, [], math.nan, alpha=0.01, n_se=3.0)
    assert at1[0].kind == "no_effect" and at1[0].values["n_tests"] == 2
    assert "α = 0.01" in at1[0].text
    # the table marks significance at the same alpha, not at 0.05
    cls = {a: [c["cls"] for c in anova_table(anova, "ii", a).rows[0][2:7] if isinstance(c, dict)]
           for a in (0.05, 0.01)}  # fmt: skip
    assert "sig" in cls[0.05] and "sig" not in cls[0.01]


def test_methods_text_comes_from_the_settings():
    from headsway.report import methods

    m = methods({})
    assert (m["n_bands"], m["period_s"], m["discard_cycles"], m["n_starts"]) == (11, 20.0, 1, 3)
    m = methods(
        {
            "stimulus": {"band_groups": [[1, 1], [2, 3], [4, 25]]},
            "frf": {"discard_cycles": 0},
            "fit": {"n_starts": 5},
        }
    )
    assert (m["n_bands"], m["n_residuals"], m["discard_cycles"], m["n_starts"]) == (3, 6, 0, 5)
