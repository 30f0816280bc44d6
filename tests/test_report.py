"""Recovery refits, figures and the report's tables on small inputs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from headsway.experiment.stimulus import lab_stimulus
from headsway.model.fit_settings import FitSettings
from headsway.model.variants import builtin_variant
from headsway.twin.cohort import synthetic_raw_trial
from headsway.twin.spec import CohortSpec

SIX = ("K_P", "K_D", "K_PP", "K_PD", "K_G", "delay_s")
REPO = Path(__file__).resolve().parents[1]


def test_noiseless_refits_recover_the_truth_and_noise_degrades_them():
    from headsway.twin.recovery import refit_subject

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


#: Labels of axes without a unit: counts and numbers of their own.
DIMENSIONLESS = ("coherence", "ratio (dimensionless)")


def _numeric_ticks(labels) -> bool:
    text = [t.get_text().replace("\u2212", "-") for t in labels if t.get_text()]
    if not text:
        return False
    try:
        [float(x) for x in text]
    except ValueError:
        return False  # a categorical axis (conditions, quantities): its ticks say it
    return True


def _unlabelled_axes(fig) -> list[str]:
    """Axes with numeric ticks but no label with a unit (``[unit]``) on that axis, on
    themselves or on a visible axes of the same row (y) or column (x) of their grid."""
    fig.canvas.draw()
    bad = []
    axes = [a for a in fig.axes if a.get_visible() and a.axison]

    def ok(label: str) -> bool:
        return ("[" in label and "]" in label) or label in DIMENSIONLESS

    for ax in axes:
        spec = ax.get_subplotspec()
        for which in ("x", "y"):
            ticks = ax.get_xticklabels() if which == "x" else ax.get_yticklabels()
            if not _numeric_ticks(ticks):
                continue
            labels = [ax.get_xlabel() if which == "x" else ax.get_ylabel()]
            if spec is not None:
                for other in axes:
                    o = other.get_subplotspec()
                    if o is None or o.get_gridspec() is not spec.get_gridspec():
                        continue
                    if which == "x":
                        same = o.colspan == spec.colspan
                    else:
                        same = o.rowspan == spec.rowspan
                    if same:
                        labels.append(other.get_xlabel() if which == "x" else other.get_ylabel())
            if not any(ok(lb) for lb in labels):
                bad.append(f"{ax.get_title()!r} {which}: {labels[0]!r}")
    return bad


#: The smallest type on the page [pt], and the least share of its natural size a
#: figure is shown at (the browser test measures each image's: at the report's width
#: every figure is shown whole).
MIN_PT, MIN_SHOWN = 8.0, 0.96


def _small_text(fig, dpi: float = 110.0) -> list[str]:
    """Texts of a figure (saved at ``dpi``, shown at ``MIN_SHOWN`` of its natural size on
    a 96 px/in page) smaller than ``MIN_PT``."""
    fig.canvas.draw()
    scale = dpi / 96.0 * MIN_SHOWN
    return [
        f"{t.get_text()!r} at {t.get_fontsize() * scale:.1f} pt"
        for t in fig.findobj(lambda a: hasattr(a, "get_fontsize") and hasattr(a, "get_text"))
        if t.get_visible() and t.get_text().strip() and t.get_fontsize() * scale < MIN_PT
    ]


def _difference_rows():
    rows = []
    for c in ("EO - EC in EC 0.5 deg", "1 - 0.5 deg in EC"):
        for seg in ("legs", "head"):
            for i, t in enumerate(np.linspace(0, 1, 5)):
                rows.append(dict(comparison=c, segment=seg, t_s=t, difference=0.1 * i,
                                 lower=0.1 * i - 0.2, upper=0.1 * i + 0.2,
                                 significant=i > 3, status=""))  # fmt: skip
    return rows


def _population_rows():
    rows = []
    for q in ("K_PP", "delay_s"):
        for vis, amp in (("EC", 0.5), ("EO", 1.0)):
            for m in ("hierarchical", "two-stage"):
                v = 5.0 if q == "K_PP" else 0.05
                rows.append(dict(parameter=q, vision=vis, amplitude_deg=amp, estimate=v,
                                 ci_low=v / 2, ci_high=v * 2, n_subjects=6, method=m))  # fmt: skip
    return rows


def _contrast_rows():
    return [dict(parameter=q, contrast=c, ratio=1.2, ci_low=0.8, ci_high=1.8, p=0.2,
                 p_holm=0.4, method=m)
            for q in ("K_PP", "delay_s") for c in ("vision", "amplitude")
            for m in ("hierarchical", "two-stage")]  # fmt: skip


def test_figures_are_deterministic_and_their_text_does_not_overlap(tmp_path):
    from headsway.experiment.frf import FRFPlan
    from headsway.figures.frf import (
        cohort_frf_figure,
        difference_band_figure,
        prts_figure,
        trial_fit_figure,
    )
    from headsway.figures.parameters import paired_error_figure, parameter_figure, recovery_figure
    from headsway.figures.population import population_contrast_figure, population_figure
    from headsway.figures.style import save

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
        "params": parameter_figure(
            rows, list(SIX), "Cohort test, variant ii", ("K_G",), _cohort_rows(1, seed=3)
        ),
        "errors": paired_error_figure(
            {"i": {k: 0.2 for k in keys}, "ii": {k: 0.1 for k in keys}}, "Cohort test"
        ),
        "differences": difference_band_figure(_difference_rows()),
        "population": population_figure(_population_rows()),
        "contrasts": population_contrast_figure(_contrast_rows()),
        "recovery": recovery_figure(
            {
                "own": (
                    {k: [r[k] for r in rows] for k in SIX},
                    {k: [r[k] * 1.1 for r in rows] for k in SIX},
                )
            },
            list(SIX),
            "Cohort test",
            {
                "own": {
                    k: [
                        "bound" if i % 5 == 0 else "left out" if i == 3 else ""
                        for i in range(len(rows))
                    ]
                    for k in SIX
                }
            },
        ),
    }
    for name, fig in figs.items():
        paths = save(fig, tmp_path / "a" / name)
        again = save(fig, tmp_path / "b" / name)
        for p, q in zip(paths, again, strict=True):
            assert p.read_bytes() == q.read_bytes(), p.name  # no dates, fixed SVG ids
        assert {p.suffix for p in paths} == {".png", ".svg"}
        assert _overlaps(fig) == [], name
        assert _unlabelled_axes(fig) == [], name
        assert _small_text(fig) == [], name


def test_parameter_plots_box_the_used_fits_and_mark_bounds_and_left_out_ones():
    """The boxes are of the fits Table 2 uses; a fit with the panel's parameter on a
    bound is an open point (kept); a left-out fit a cross in no box."""
    from headsway.figures.parameters import parameter_figure

    rows = _cohort_rows(6)
    for r in rows[:5]:
        r["at_bound"] = "K_G"  # 5 fits with K_G = 0, of which 2 in EC 0.5
        r["K_G"] = 0.0
    gone = [dict(r, K_G=1e3, K_PP=1e3) for r in _cohort_rows(1, seed=4)[:3]]
    fig = parameter_figure(rows, ["K_G", "K_PP"], "t", (), gone)
    fig.canvas.draw()
    for ax, q in zip(fig.axes[:2], ("K_G", "K_PP"), strict=True):
        pts = [c for c in ax.collections if len(c.get_offsets())]
        open_ = sum(len(c.get_offsets()) for c in pts if len(c.get_facecolors()) == 0)
        crosses = [c for c in pts if c.get_paths()[0].vertices.shape[0] == 4]  # "x": 2 lines
        assert open_ == (5 if q == "K_G" else 0), q
        assert sum(len(c.get_offsets()) for c in crosses) == 3, q
        # no box reaches the left-out values
        tops = [ln.get_ydata().max() for ln in ax.lines if len(ln.get_ydata())]
        assert max(tops) < 1e3 and max(r[q] for r in rows) >= max(tops) - 1e-9, q
    legend = " ".join(t.get_text() for t in fig.legends[0].get_texts())
    assert "24 used" in legend and "5 fits" in legend and "not converged (3)" in legend


def test_recovery_plots_mark_fits_at_a_bound_and_not_converged():
    from headsway.figures.parameters import recovery_figure

    t = {"K_G": np.linspace(0.1, 2, 6)}
    marks = {"own": {"K_G": ["bound", "bound", "", "left out", "", ""]}}
    fig = recovery_figure({"own": (t, {"K_G": t["K_G"] * 1.1})}, ["K_G"], "t", marks)
    fig.canvas.draw()
    ax = fig.axes[0]
    open_ = [ln for ln in ax.lines if ln.get_marker() == "o" and ln.get_markerfacecolor() == "none"]
    crosses = [ln for ln in ax.lines if ln.get_marker() == "x"]
    assert sum(len(ln.get_xdata()) for ln in open_) == 2
    assert sum(len(ln.get_xdata()) for ln in crosses) == 1
    legend = " ".join(x.get_text() for x in fig.legends[0].get_texts())
    assert "on a bound (2 points)" in legend and "left out of the tables (1)" in legend


def test_tables_and_report_survive_degenerate_input(tmp_path):
    """One subject; a parameter constant across trials; every trial of a condition
    excluded: the tables carry messages and the report says why a test is missing."""
    from headsway.formats.rows import write_rows
    from headsway.report.render import write_report
    from headsway.statistics.tables import COLUMNS, cohort_tables

    one = [r for r in _cohort_rows(1)]
    flat = [dict(r, K_PD=2.0) for r in _cohort_rows(5)]
    no_ec05 = [
        r for r in _cohort_rows(5) if not (r["vision"] == "EC" and r["amplitude_deg"] == 0.5)
    ]
    specs = {"ii": builtin_variant("ii")}
    png = tmp_path / "x.png"
    from headsway.figures.style import _figure, save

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
    from headsway.adapters.config import settings

    config = {"variants": {"ii": {"theta_fs_deg_s": 0.065}}}
    write_report(
        str(out),
        config=config,
        settings=settings(config),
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

    from headsway.adapters.config import settings
    from headsway.twin.recovery import refit_subject

    raw = yaml.safe_load((REPO / "config.yaml").read_text())
    cfg = settings(raw)
    spec = CohortSpec.from_mapping(raw["cohorts"]["healthy"]["synthetic"])
    return refit_subject(
        spec,
        subject,
        1.0,  # the cohort's own noise: the workflow's trials, without the text round trip
        stimulus=cfg.stimulus,
        variants=cfg.variants,
        names=["i", "ii"],
        settings=cfg.fit,
        records=True,
    )


@pytest.mark.slow
def test_the_default_twin_is_calibrated_to_the_papers_error():
    """The default synthetic cohort (the realistic twin) fits with the paper's error: mean
    variant-ii error within 2.1 +- 0.3 (paper: 2.1; variant i, 2.7, is printed beside),
    and its statistics leave out, and list, every fit that did not converge or stopped at
    a bound; the ANOVA of the true parameters stands beside the fitted one."""
    import multiprocessing as mp

    import yaml

    from headsway.adapters.config import variants
    from headsway.statistics.tables import cohort_tables

    raw = yaml.safe_load((REPO / "config.yaml").read_text())
    spec = CohortSpec.from_mapping(raw["cohorts"]["healthy"]["synthetic"])
    with mp.get_context("fork").Pool(2) as pool:
        rows = [r for part in pool.map(_refit_default, range(spec.n_subjects)) for r in part]
    assert len(rows) == 2 * 4 * spec.n_subjects and not any("excluded" in r for r in rows)
    err = {v: np.mean([r["error"] for r in rows if r["variant"] == v]) for v in ("i", "ii")}
    print(f"mean error: variant i {err['i']:.3f} (paper 2.7), ii {err['ii']:.3f} (paper 2.1)")
    assert 1.8 <= err["ii"] <= 2.4, err
    truth = [
        synthetic_raw_trial(
            spec, int(r["subject"][1:]) - 1, r["vision"], r["amplitude_deg"], 1
        ).truth
        for r in rows
        if r["variant"] == "ii"
    ]
    vs = variants(raw["variants"])
    ii = [r for r in rows if r["variant"] == "ii"]
    tabs = cohort_tables({"ii": ii}, {"ii": vs["ii"]}, truth=truth, own_noise_mm=0.1)
    # every converged fit enters Table 2, whatever bounds it touches (#20): at least 90%
    # of the trials, and the ANOVA has at least 15 complete subjects
    bad = [r for r in ii if not r["converged"]]
    assert len(tabs["left_out"]) == len(bad)
    assert all(r["reason"].startswith("not converged") for r in tabs["left_out"])
    n_used = sum(int(r["n"]) for r in tabs["table2"] if r["parameter"] == "K_PP")
    assert n_used == len(ii) - len(bad) >= 0.9 * len(ii)
    assert sum(bool(r["at_bound"]) for r in ii if r["converged"]) > 0.5 * len(ii)  # kept
    two_way = [r for r in tabs["anova"] if r["test"] == "vision"]
    assert min(int(r["n_subjects"]) for r in two_way) >= 15
    shares = [r["at_bound_share"] for r in tabs["table2"] if r["parameter"] == "K_G"]
    assert all(0 <= x <= 1 for x in shares) and max(shares) > 0
    assert {r["variant"] for r in tabs["truth_anova"]} == {"truth"}
    assert {r["test"] for r in tabs["truth_anova"]} >= {"vision", "amplitude"}
    # the intervals (calibrated on other seeds of the twin) on this cohort: the recovery
    # table's coverage; at least 90% for what the audit calls identifiable at this noise,
    # and not all 76 (a 95% interval holds all of 76 trials with probability 0.95^76 = 2%;
    # 74 of 76, 97.4%, is within one binomial SE of 95%)
    from headsway.model.intervals import CI_COLUMNS, trial_intervals

    cis = [
        {**{k: r[k] for k in CI_COLUMNS[:4]}, **c}
        for r in ii
        for c in trial_intervals(r["record"], vs["ii"])
    ]
    rec = cohort_tables(
        {"ii": ii}, {"ii": vs["ii"]}, truth=truth, own_noise_mm=0.1, intervals={"ii": cis}
    )["recovery"]
    own = {r["parameter"]: r for r in rec if r["noise_factor"] == 1.0 and r["subset"] == "all"}
    print({k: round(r["coverage"], 3) for k, r in own.items()})
    for k, r in own.items():
        assert 0.8 <= r["coverage"] <= 0.99, (k, r["coverage"])
        if r["identifiable"]:
            assert 0.90 <= r["coverage"] < 1.0, (k, r["coverage"])


def _audit(variant, mean_error, aicc, p, d, n_lower, cross_d=float("nan"), nests=""):
    return {
        "variant": variant, "reference": "ii", "mean_error": str(mean_error),
        "mean_aicc": str(aicc), "wilcoxon_p": str(p), "median_difference": str(d),
        "n_lower": str(n_lower), "wilcoxon_n": "76", "cross_amplitude_error": "2.5",
        "cross_median_difference": str(cross_d), "cross_n_lower": "8", "cross_n": "19",
        "cross_wilcoxon_p": "0.5", "nests": nests,
    }  # fmt: skip


def test_a_nesting_variant_is_not_called_better_for_its_in_sample_gain():
    """Data made by ii: iii (which nests it) fits lower in sample in almost every trial,
    significantly, but AICc and the prediction of the other amplitude prefer ii: not
    "better"."""
    from headsway.report.verdict import variant_verdict

    base = _audit("ii", 2.08, 10.0, "nan", "nan", 0)
    iii = _audit("iii", 2.05, 12.5, 1e-8, -0.02, 70, cross_d=0.03, nests="ii")
    s = variant_verdict(iii, base, 0.05)
    assert s.values["verdict"] == "not_supported" and s.values["aicc_prefers"] == "ii"
    assert "fits better" not in s.text and "cannot be larger" in s.text and "70 of 76" in s.text
    # AICc for iii but the prediction of the other amplitude against it: still not better
    iii = _audit("iii", 2.05, 9.0, 1e-8, -0.02, 70, cross_d=0.03, nests="ii")
    assert variant_verdict(iii, base, 0.05).values["verdict"] != "better"


def test_the_oversized_likelihood_ratio_test_does_not_decide_the_verdict():
    """The chi-bar-square LRT of theta_G rejected in null cohorts (#20): a tiny lrt_p with
    a subject-level test that finds nothing is no significant difference, and the text
    says the LRT was not used."""
    from headsway.report.verdict import variant_verdict

    base = _audit("ii", 2.08, 10.0, "nan", "nan", 0)
    iii = {
        **_audit("iii", 2.05, 9.0, 0.4, -0.02, 40, cross_d=-0.01, nests="ii"),
        "lrt_p": "1e-6", "subject_wilcoxon_p": "0.3", "subject_n": "19", "mean_aic": "9.0",
    }  # fmt: skip
    base["mean_aic"] = "10.0"
    s = variant_verdict(iii, base, 0.05)
    assert s.values["significant"] is False and s.values["verdict"] != "better"
    assert "the improvement is not significant" in s.text
    assert "chi-bar-square reference p < 0.001 (not used for the verdict" in s.text
    # the same numbers with a significant subject-level test: better
    iii["subject_wilcoxon_p"] = "0.001"
    assert variant_verdict(iii, base, 0.05).values["verdict"] == "better"


def test_a_variant_is_called_better_when_every_criterion_agrees():
    from headsway.report.verdict import variant_verdict

    base = _audit("ii", 2.08, 10.0, "nan", "nan", 0)
    iii = _audit("iii", 1.20, -20.0, 1e-9, -0.5, 74, cross_d=-0.4, nests="ii")
    s = variant_verdict(iii, base, 0.05)
    assert s.values["verdict"] == "better" and s.text.startswith("Variant iii fits better")
    # the out-of-sample numbers are the audit's cross-amplitude comparison on subjects
    assert "at the other amplitude, mean error 2.5 against 2.5, lower in 8 of 19 subjects" in s.text
    assert "median difference -0.4, Wilcoxon on the subjects' means p = 0.5" in s.text
    worse = _audit("i", 2.5, 14.0, 0.001, 0.3, 10, cross_d=0.2)
    assert variant_verdict(worse, base, 0.05).values["verdict"] == "worse"
    none = _audit("ii_ht", 2.1, 10.2, 0.4, 0.01, 36)
    assert variant_verdict(none, base, 0.05).values["verdict"] == "no_difference"


@pytest.mark.slow
def test_iii_is_called_better_on_data_with_a_gravity_dead_zone():
    """Made by iii with theta_G = 0.3 deg (the clean twin, 6 subjects: the paired test
    on subjects' means that decides can reach p < 0.05 from six on): the fits, the audit
    and the sentence agree that iii fits better; made by ii, they do not."""
    from headsway.model.variants import BUILTIN_VARIANTS
    from headsway.report.verdict import variant_verdict
    from headsway.statistics.tables import cohort_tables
    from headsway.twin.recovery import refit_subject

    for made, theta, expect in (("iii", 0.3, "better"), ("ii", 0.0, None)):
        # the conditions share their neck distribution (effect_scale 0): the out-of-sample
        # criterion predicts a subject's trial at the other amplitude, a fair test of
        # the dead zone only where the amplitudes do not change the neck itself
        spec = CohortSpec(
            n_subjects=6, seed=4, head_variant=made, theta_G_deg=theta, effect_scale=0.0
        ).as_clean()
        rows = []
        for s in range(spec.n_subjects):
            rows += refit_subject(
                spec, s, 1.0, stimulus=lab_stimulus(), variants=BUILTIN_VARIANTS,
                names=["ii", "iii"], settings=FitSettings(n_starts=2), records=True,
            )  # fmt: skip
        fits = {}
        for r in rows:
            fits.setdefault(r["variant"], []).append(r)
        audit = {
            r["variant"]: {k: str(v) for k, v in r.items()}
            for r in cohort_tables(fits, BUILTIN_VARIANTS)["audit"]
        }
        v = variant_verdict(audit["iii"], audit["ii"], 0.05).values["verdict"]
        if expect:
            assert v == expect, audit["iii"]
        else:
            assert v != "better", audit["iii"]


def test_every_fitted_parameter_gets_an_interval_a_users_variant_a_borrowed_one():
    from headsway.model.intervals import trial_intervals
    from headsway.model.variants import BUILTIN_VARIANTS, Variant

    params = {"K_P": 5.0, "K_D": 1.0, "K_PP": 10.0, "K_PD": 2.0, "K_G": 0.8,
              "delay_s": 0.05, "theta_G_deg": 0.1}  # fmt: skip
    rec = {"params": params, "error": 2.0}
    for name, v in BUILTIN_VARIANTS.items():
        rows = {r["parameter"]: r for r in trial_intervals(rec, v)}
        reported, bad = v.reported_parameters()
        assert set(rows) == set(v.free) | set(reported), name
        for k, r in rows.items():
            if k in bad:
                assert "ci_low" not in r and "not identifiable" in r["method"]
            else:
                assert r["ci_low"] <= r["estimate"] <= r["ci_high"], (name, k)
    mine = Variant("stiff", 0.065, free=("K_P", "K_D", "K_PP", "delay_s"),
                   fixed={"K_PD": 2.0, "K_G": 0.9, "theta_G_deg": 0.0})  # fmt: skip
    rows = trial_intervals(rec, mine)
    assert all("ci_low" in r and "band of variant ii" in r["method"] for r in rows)


def test_a_long_table_comes_folded_with_its_row_count():
    from headsway.report.format import Table
    from headsway.report.render import LONG_TABLE_ROWS, _environment

    m = _environment().get_template("macros.html.j2").module
    long = Table(["a"], [[str(i)] for i in range(LONG_TABLE_ROWS + 1)])
    short = Table(["a"], [[str(i)] for i in range(LONG_TABLE_ROWS)])
    html = str(m.table(long))
    assert html.startswith("<details") and html.endswith("</details>")
    assert f"<summary>{LONG_TABLE_ROWS + 1} rows" in html
    assert "<details" not in str(m.table(short))
    assert "<details" not in str(m.table(long, folded=True))  # its caller folded it


def test_fig5_puts_the_harmonics_on_the_band_averages_phase_branch():
    """A noisy trial's harmonics unwrapped on their own ran whole turns away from the
    band averages (+600 deg against -250 deg); now every one lies within half a turn of
    the band curve, which starts within (-180, 180]."""
    from headsway.experiment.frf import FRFPlan
    from headsway.figures.frf import prts_figure
    from headsway.figures.style import _unwrap_deg

    st = lab_stimulus()
    rt = synthetic_raw_trial(CohortSpec(), 0, "EC", 0.5, stimulus=st)
    fs, onset = rt.fs_hz, rt.truth["onset_s"]
    head = rt.true_angles["head"]
    head = head + 0.05 * np.random.default_rng(3).standard_normal(head.size)
    s = st.with_amplitude(0.5)
    plan = FRFPlan.onset(s.as_function(onset)(np.arange(head.size) / fs), fs, onset, s)
    res = plan.frf(head)
    alone = _unwrap_deg(res.harmonic_H)
    band = _unwrap_deg(res.H)
    ref = np.interp(np.log(res.harmonic_freq_hz), np.log(res.freq_hz), band)
    assert np.max(np.abs(alone - ref)) > 180.0  # the case: unwrapped alone, off the branch
    fig = prts_figure(st, 0.5, res)
    harm, bands = fig.axes[2].get_lines()[:2]
    fh, ph = harm.get_data()
    fb, pb = bands.get_data()
    np.testing.assert_allclose(pb, band)
    assert -180.0 < pb[0] <= 180.0
    assert np.max(np.abs(ph - np.interp(np.log(fh), np.log(fb), pb))) <= 180.0
