"""The Snakemake workflow on small configs, in temporary copies of the repository."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
pytestmark = [
    pytest.mark.skipif(shutil.which("snakemake") is None, reason="snakemake not installed"),
    pytest.mark.slow,  # Snakemake runs
]


def _copy_repo(dst: Path) -> Path:
    dst.mkdir(parents=True, exist_ok=True)
    for item in ("Snakefile", "workflow", "src", "envs", "config", "profiles"):
        src = REPO / item
        if src.is_dir():
            shutil.copytree(
                src, dst / item, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info")
            )
        else:
            shutil.copy2(src, dst / item)
    return dst


def _config(**over) -> dict:
    cfg = yaml.safe_load((REPO / "config.yaml").read_text())
    cfg.update(over)
    return cfg


def _smk(
    wd: Path, *args: str, check: bool = True, env: dict | None = None
) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(wd / "src"), **(env or {})}
    r = subprocess.run(
        ["snakemake", "-s", str(wd / "Snakefile"), "-d", str(wd), *args],
        capture_output=True,
        text=True,
        env=env,
    )
    if check and r.returncode != 0:
        raise AssertionError(
            f"snakemake {' '.join(args)} failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
        )
    return r


def _jobs(dry: subprocess.CompletedProcess) -> dict[str, int]:
    """Job counts per rule from a dry run's job stats."""
    out, on = {}, False
    for ln in dry.stdout.splitlines():
        if ln.startswith("job ") and "count" in ln:
            on = True
            continue
        if on:
            parts = ln.split()
            if not parts or ln.startswith("-"):
                continue
            if parts[0] == "total":
                break
            out[parts[0]] = int(parts[1])
    return out


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """2 synthetic subjects (all conditions, all variants) and an external cohort of one
    subject whose trials include a damaged file and a trial excluded in the sheet."""
    wd = _copy_repo(tmp_path_factory.mktemp("wf"))
    sys.path.insert(0, str(REPO / "src"))
    from headsway.data.raw import read_raw_trial, write_raw_trial
    from headsway.twin.cohort import generate_cohort
    from headsway.twin.spec import CohortSpec

    ext = wd / "lab"
    # the clean twin: its fits converge, so the degenerate statistics below are about
    # the design (one subject), not about fits left out
    sheet = generate_cohort(CohortSpec(n_subjects=1, seed=99).as_clean(), ext)
    rows = sheet.read_text().splitlines()
    # damage S01_EO_1_1: a 0.4 s dropout of marker 2; exclude S01_EC_0.5_1 in the sheet
    bad = ext / "raw" / "S01_EO_1_1.tsv.gz"
    raw = read_raw_trial(bad)
    mk = raw.markers_mm.copy()
    mk[3000:3040, 1, :] = np.nan
    write_raw_trial(bad, raw.t_s, raw.platform_deg, mk, raw.meta, command_deg=raw.command_deg)
    rows[0] += "\texclude"
    rows = [rows[0]] + [r + ("\tsubject fell asleep" if "EC_0.5" in r else "\t") for r in rows[1:]]
    sheet.write_text("\n".join(rows) + "\n")
    cfg = _config(
        cohorts={
            "healthy": {"synthetic": {"n_subjects": 2, "seed": 5}},
            "lab": {"trials": "lab/trials.tsv"},
        }
    )
    (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
    # every job records the package modules it imports (tests/import_recorder)
    log = wd / "import-log"
    log.mkdir()
    rec = {
        "PYTHONPATH": f"{wd / 'src'}{os.pathsep}{REPO / 'tests' / 'import_recorder'}",
        "HEADSWAY_IMPORT_LOG": str(log),
        # each job a process of its own, so that it records what it imports (a job
        # forked from the stage server finds most modules loaded)
        "HEADSWAY_ZYGOTE": "off",
    }
    t0 = time.perf_counter()
    run = _smk(wd, "-c2", env=rec)
    return wd, run, time.perf_counter() - t0


def test_outputs_of_a_small_run(small_run):
    wd, _, _ = small_run
    for v in ("i", "ii", "iii", "ii_ht"):
        lines = (wd / f"results/fits/healthy/{v}.tsv").read_text().splitlines()
        assert lines[0].split("\t") == [
            "subject",
            "vision",
            "amplitude_deg",
            "trial",
            "K_P",
            "K_D",
            "K_PP",
            "K_PD",
            "K_G",
            "delay_s",
            "theta_G_deg",
            "error",
            "chi2",
            "dof",
            "n_evals",
            "converged",
            "at_bound",
            "cross_amplitude_error",
        ]
        assert len(lines) == 1 + 8
        assert len((wd / f"results/fits/lab/{v}.tsv").read_text().splitlines()) == 1 + 2
    ex = (wd / "results/excluded.tsv").read_text().splitlines()
    assert len(ex) == 3
    reasons = {ln.split("\t")[2] + ln.split("\t")[3]: ln for ln in ex[1:]}
    assert "subject fell asleep" in reasons["EC0.5"] and "\tsheet\t" in reasons["EC0.5"]
    assert "marker 2" in reasons["EO1"] and "gap limit" in reasons["EO1"]
    html = (wd / "results/report.html").read_text()
    assert "subject fell asleep" in html and "Cohort lab" in html and "Provenance" in html
    # per-trial outputs: FRFs of every segment, angles, quality records, logs, benchmarks
    frf = (wd / "results/trials/healthy/frf/S01_EC_1_1.tsv").read_text()
    for seg in ("legs", "trunk", "head", "head_trunk"):
        assert f"\n{seg}\t" in frf
    assert (wd / "results/trials/healthy/quality/S02_EO_0.5_1.json").exists()
    assert (wd / "logs/fit/healthy/iii/S01_EO_1_1.log").exists()
    assert (wd / "results/benchmarks/fit/healthy/iii/S01_EO_1_1.tsv").exists()
    # the package was byte-compiled before the jobs (the copy had no __pycache__), so
    # each job loads its modules instead of compiling them
    import importlib.util

    for m in (
        "adapters/stages/fit",
        "model/fitting",
        "model/time_domain",
        "data/ingest",
        "data/angles",
        "figures/style",
        "model/__init__",
    ):
        src = wd / "src" / "headsway" / f"{m}.py"
        assert Path(importlib.util.cache_from_source(str(src))).exists(), m
    # statistics, recovery and figures
    for c in ("healthy", "lab"):
        from headsway.statistics.tables import COHORT_TABLES

        for t in COHORT_TABLES:
            assert (wd / f"results/statistics/{c}/{t}.tsv").exists()
        for f in ("fig6_head_frf", "paired_errors", "parameters_i", "parameters_iii"):
            assert (wd / f"results/figures/{c}/{f}.png").stat().st_size > 10_000
            assert (wd / f"results/figures/{c}/{f}.svg").exists()
    assert len(list((wd / "results/figures/healthy/trials").glob("*.png"))) == 8
    assert not list((wd / "results/figures/healthy/trials").glob("*.svg"))  # bitmaps only
    assert len(list((wd / "results/figures/lab/trials").glob("*.png"))) == 2  # 2 excluded
    assert (wd / "results/figures/healthy/recovery_ii.png").exists()
    assert not (wd / "results/figures/lab/recovery_ii.png").exists()  # not synthetic
    refits = (wd / "results/recovery/healthy/refits.tsv").read_text().splitlines()
    assert len(refits) == 1 + 2 * 8  # noise x0 and x3, 8 trials, variant ii
    rec = (wd / "results/statistics/healthy/recovery.tsv").read_text()
    assert "\n0.0\t0.0\tii\t" in rec and "\n3.0\t" in rec and "\n1.0\t0.1\tiii\t" in rec
    assert (wd / "results/statistics/between_cohorts.tsv").read_text().count(
        "\tlab\thealthy\t"
    ) > 10
    # degenerate statistics are messages in the report, not crashes: the lab cohort has one
    # subject, its EC 0.5 deg trial is excluded in the sheet and its EO 1 deg trial damaged
    assert "0 subject(s) with all four conditions: no test" in html
    assert "0 subject(s) with both amplitudes: no test" in html
    assert "fewer than 2 subjects" in html  # the mixed model against the lab cohort
    assert "No fitted trials in EC 0.5°, EO 1°" in html
    # a synthetic cohort says so, with its generator's settings and its built-in effects
    assert "This cohort is synthetic" in html and "neck_noise_nm" in html
    assert "Built in: the ANOVA of the cohort's true parameters" in html
    assert "Built in by the generator" in html
    assert (wd / "results/statistics/healthy/truth_anova.tsv").read_text().count("\ttruth\t") == 0
    assert "\ntruth\t" in (wd / "results/statistics/healthy/truth_anova.tsv").read_text()
    assert not (wd / "results/statistics/lab/truth_anova.tsv").read_text().count("\n") > 1
    ci = (wd / "results/fits/healthy/ii.ci.tsv").read_text().splitlines()
    assert ci[0].split("\t") == [
        "subject", "vision", "amplitude_deg", "trial", "parameter", "estimate", "ci_low",
        "ci_high", "method",
    ]  # fmt: skip
    assert len(ci) == 1 + 8 * 8  # six parameters and the two identifiable combinations
    # population values: every quantity per condition, hierarchical and two-stage; the
    # contrasts' p-values never 0, at the config's alpha; between cohorts per variant
    from headsway.formats.rows import read_comments, read_rows
    from headsway.statistics.population import BETWEEN_COLUMNS, CONTRAST_COLUMNS, POPULATION_COLUMNS

    for v in ("i", "ii", "iii", "ii_ht"):
        vals = read_rows(wd / f"results/population/healthy/{v}.tsv")
        assert list(vals[0]) == list(POPULATION_COLUMNS)
        # pooled hierarchically: ii (population.hierarchical_variants); all: two-stage
        methods = {"hierarchical", "two-stage"} if v == "ii" else {"two-stage"}
        assert {r["method"] for r in vals} == methods
        assert len(vals) == len(methods) * 4 * {"i": 5, "ii": 8, "iii": 9, "ii_ht": 8}[v]
        assert all(r["n_subjects"] == "2" for r in vals)
        con = read_rows(wd / f"results/population/healthy/{v}.contrasts.tsv")
        assert list(con[0]) == list(CONTRAST_COLUMNS)
        assert all(float(r["p"]) > 0 for r in con if r["p"] != "nan")
        assert "alpha 0.05" in read_comments(wd / f"results/population/healthy/{v}.tsv")[0]
    lab = read_rows(wd / "results/population/lab/ii.contrasts.tsv")
    assert lab == []  # one subject, no two conditions of a contrast: none
    between = read_rows(wd / "results/population/between_cohorts.tsv")
    assert list(between[0]) == list(BETWEEN_COLUMNS)
    assert {(r["variant"], r["cohort"], r["method"]) for r in between} == {
        (v, "lab", m)
        for v in ("i", "ii", "iii", "ii_ht")
        for m in ("two-stage", "hierarchical")
        if m == "two-stage" or v == "ii"
    }
    assert "Population values, variant ii (synthetic cohort)" in html
    # nesting: iii never fits worse than ii
    ii = (wd / "results/fits/healthy/ii.tsv").read_text().splitlines()[1:]
    iii = (wd / "results/fits/healthy/iii.tsv").read_text().splitlines()[1:]
    for a, b in zip(ii, iii, strict=True):  # in what both minimise: chi2
        assert float(b.split("\t")[12]) <= float(a.split("\t")[12]) * (1 + 1e-9)


def _unfolded_long_tables(html: str, limit: int) -> list[int]:
    """Row counts of the tables of more than ``limit`` body rows outside any collapsed
    ``<details>`` (one without ``open``: the report's sections come open)."""
    from html.parser import HTMLParser

    class P(HTMLParser):
        def __init__(self):
            super().__init__()
            self.details, self.stack, self.bad = [], [], []

        def handle_starttag(self, tag, attrs):
            if tag == "details":
                self.details.append("open" not in dict(attrs))
            elif tag == "table":
                self.stack.append([0, any(self.details)])
            elif tag == "tr" and self.stack:
                self.stack[-1][0] += 1

        def handle_endtag(self, tag):
            if tag == "details":
                self.details.pop()
            elif tag == "table" and self.stack:
                rows, inside = self.stack.pop()
                if rows - 1 > limit and not inside:  # (less the header row)
                    self.bad.append(rows - 1)

    p = P()
    p.feed(html)
    return p.bad


def test_no_long_table_of_the_report_is_unfolded(small_run):
    from headsway.report.render import LONG_TABLE_ROWS

    wd, _, _ = small_run
    html = (wd / "results/report.html").read_text()
    assert html.count("<table") > 10
    assert _unfolded_long_tables(html, LONG_TABLE_ROWS) == []
    # the check itself: a long table outside a <details> is found
    rows = "".join(f"<tr><td>{i}</td></tr>" for i in range(LONG_TABLE_ROWS + 1))
    long = f"<table><tr><th>h</th></tr>{rows}</table>"
    assert _unfolded_long_tables(long, 30) == [31]
    assert _unfolded_long_tables(f"<details open>{long}</details>", 30) == [31]
    assert _unfolded_long_tables(f"<details open><details>{long}</details></details>", 30) == []


def test_the_reports_first_screen_answers(small_run):
    """The headline figure before any section after the summary and before 2,500
    characters of text; per cohort at most six key findings, each exactly the sentence
    made from the run's own tables (:mod:`headsway.report.summary`, whose tests hold each
    kind of sentence against its rows), head before body."""
    import html as _html
    import re

    from headsway.formats.rows import read_rows
    from headsway.report.render import _key_findings
    from headsway.report.summary import MAX_FINDINGS, first_screen

    wd, _, _ = small_run
    page = (wd / "results/report.html").read_text()
    fs = first_screen(page)
    assert fs.figure_before_sections and fs.figure_id == "headline-healthy"
    assert fs.text_before_figure < 2500
    assert len(fs.findings) == 2 and all(1 <= n <= MAX_FINDINGS for n in fs.findings)
    shown = [
        [_html.unescape(li) for li in re.findall(r"<li>(.*?)</li>", ul, re.S)]
        for ul in re.findall(r'<ul class="key">(.*?)</ul>', page, re.S)
    ]
    tests = read_rows(wd / "results/statistics/frf_tests.tsv")
    for c, said in zip(("healthy", "lab"), shown, strict=True):
        st = {p.stem: read_rows(p) for p in (wd / "results/statistics" / c).glob("*.tsv")}
        pop = {"contrasts": str(wd / f"results/population/{c}/ii.contrasts.tsv")}
        made = _key_findings(c, st, tests, pop, 0.05)
        assert said == [s.text for s in made], c
        kinds = [s.kind for s in made]
        assert kinds[:2] == ["key_head", "key_body"], kinds
    assert "synthetic" in page[: page.index('id="headline-healthy"')]


def test_snakemake_report_has_the_figures_with_captions(small_run):
    wd, _, _ = small_run
    out = wd / "results/snakemake-report.html"
    _smk(wd, "--report", str(out))
    text = out.read_text()
    for s in ("Figures", "fig6_head_frf.png", "recovery_ii.png", "Fig. 5 analogue"):
        assert s in text, s


def test_second_run_does_nothing_and_is_fast(small_run):
    wd, _, _ = small_run
    assert "Nothing to be done" in (_smk(wd, "-n").stdout + _smk(wd, "-n").stderr)
    t0 = time.perf_counter()
    _smk(wd, "-c2")
    assert time.perf_counter() - t0 < 5.0


def test_reruns_follow_config_and_code_changes(small_run):
    wd, _, _ = small_run
    saved = {p: p.read_text() for p in (wd / "config.yaml", wd / "src/headsway/model/fitting.py")}
    saved[wd / "src/headsway/data/ingest.py"] = (wd / "src/headsway/data/ingest.py").read_text()
    try:
        cfg = yaml.safe_load((wd / "config.yaml").read_text())
        cfg["variants"]["ii_ht"]["start"] = {"K_PP": 12.0}
        (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
        jobs = _jobs(_smk(wd, "-n"))
        # all 12 trials of ii_ht (the 2 excluded ones rewrite their records), nothing upstream
        assert jobs.get("fit") == 12
        assert "ingest" not in jobs and "angles" not in jobs and "frf" not in jobs
        assert jobs.get("collect_fits") == 2  # healthy and lab for ii_ht
        fitting = wd / "src/headsway/model/fitting.py"
        fitting.write_text(fitting.read_text() + "\n# a change of the fitting code\n")
        jobs = _jobs(_smk(wd, "-n"))
        assert jobs.get("fit") == 4 * 12 and "ingest" not in jobs
        ing = wd / "src/headsway/data/ingest.py"
        ing.write_text(ing.read_text() + "\n# a change of the ingestion code\n")
        jobs = _jobs(_smk(wd, "-n"))
        assert jobs.get("ingest") == 12 and jobs.get("angles") == 12
    finally:
        for p, text in saved.items():
            p.write_text(text)
    assert "Nothing to be done" in _smk(wd, "-n").stdout


def _trials_in(dry: subprocess.CompletedProcess) -> set[str]:
    """The trials whose jobs a dry run lists."""
    import re

    return set(re.findall(r"trial=([A-Za-z0-9_.-]+)", dry.stdout))


def test_replaced_data_rerun_by_content_whatever_their_dates(small_run):
    """#24 item 3: a raw file or a sample sheet replaced by new content with an older
    modification time (unzip, tar x, cp -p, rsync -a) reruns exactly its trial's chain; a
    touched, unchanged file reruns nothing."""
    from headsway.data.raw import read_raw_trial, write_raw_trial

    wd, _, _ = small_run
    raw, sheet = wd / "lab/raw/S01_EC_1_1.tsv.gz", wd / "lab/trials.tsv"
    saved = {p: (p.read_bytes(), p.stat()) for p in (raw, sheet)}
    year_ago = time.time() - 365 * 86400
    try:
        for p in (raw, sheet):
            os.utime(p)
        assert "Nothing to be done" in _smk(wd, "-n").stdout
        r = read_raw_trial(raw)
        mk = r.markers_mm.copy()
        mk[500, 0, 0] += 0.01
        new = wd / "lab/new.tsv.gz"
        write_raw_trial(new, r.t_s, r.platform_deg, mk, r.meta, command_deg=r.command_deg)
        os.replace(new, raw)
        os.utime(raw, (year_ago, year_ago))
        dry = _smk(wd, "-n")
        jobs = _jobs(dry)
        assert (jobs.get("ingest"), jobs.get("angles"), jobs.get("frf")) == (1, 1, 1), jobs
        # its four fits, and the four of the same subject's other-amplitude trial, which
        # predict it (the cross-amplitude test)
        assert jobs.get("fit") == 8 and "simulate_cohort" not in jobs
        assert _trials_in(dry) == {"S01_EC_1_1", "S01_EC_0.5_1"}
        # the sheet: another trial excluded, the sheet dated back
        raw.write_bytes(saved[raw][0])
        assert "Nothing to be done" in _smk(wd, "-n").stdout
        rows = sheet.read_text().splitlines()
        i = next(k for k, ln in enumerate(rows) if "EO\t0.5" in ln)
        rows[i] = rows[i].rstrip("\t") + "\tthe platform was loose"
        sheet.write_text("\n".join(rows) + "\n")
        os.utime(sheet, (year_ago, year_ago))
        dry = _smk(wd, "-n")
        assert _jobs(dry).get("ingest") == 1
        assert _trials_in(dry) == {"S01_EO_0.5_1", "S01_EO_1_1"}  # and its partner's fits
    finally:
        for p, (data, st) in saved.items():
            p.write_bytes(data)
            os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert "Nothing to be done" in _smk(wd, "-n").stdout


def test_a_deleted_intermediate_is_rebuilt_by_the_documented_command(small_run):
    """#24 item 17: Snakemake does not rebuild a deleted intermediate output for a plain
    run (its rule: the final outputs are up to date); the documented command does, and the
    tables stay byte-identical."""
    wd, _, _ = small_run
    before = _tables_of(wd)
    f = wd / "results/trials/lab/angles/S01_EC_1_1.tsv.gz"
    command = f"snakemake -c2 {f.relative_to(wd)} all"
    assert f"`{command}`" in (REPO / "docs/troubleshooting.md").read_text()  # as documented
    data = f.read_bytes()
    f.unlink()
    assert "Nothing to be done" in _smk(wd, "-n").stdout
    _smk(wd, "-c2", *command.split()[2:])
    assert f.read_bytes() == data and _tables_of(wd) == before
    assert "Nothing to be done" in _smk(wd, "-n").stdout


def test_one_and_two_cores_give_identical_tables(tmp_path):
    """... and so do jobs forked from the stage server (the two-core run, as by default)
    and jobs that are processes of their own (the one-core run)."""
    runs = []
    for cores, server in (("1", "off"), ("2", None)):
        wd = _copy_repo(tmp_path / f"c{cores}")
        cfg = _config(cohorts={"healthy": {"synthetic": {"n_subjects": 1, "seed": 8}}})
        (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
        _smk(wd, f"-c{cores}", env={"HEADSWAY_ZYGOTE": server} if server else None)
        runs.append(wd)
    assert not (runs[0] / ".snakemake/headsway/stage-server.log").exists()
    log = (runs[1] / ".snakemake/headsway/stage-server.log").read_text()
    served = int(log.rsplit(": ", 1)[1].split()[0])
    assert served >= 10, log  # most shell jobs: all but those before it listened
    tables = sorted(
        p.relative_to(runs[0])
        for p in (runs[0] / "results").rglob("*")
        if p.is_file()
        and p.suffix in (".tsv", ".json", ".gz", ".png", ".svg")
        and "benchmarks" not in p.parts
    )
    # raw 4, sheet, truth, 4 x 4 per-trial stages, 16 fits, 4 fit tables, excluded,
    # recovery 2 + 1, statistics 6 + 1; figures: (fig5, fig6, errors, 4 parameters,
    # 4 recovery) x 2 formats, trials 4 (PNG only)
    # + the interval tables (4) and the statistics tables anova_log, truth_anova,
    # left_out, intervals
    # + the FRF statistics: 4 per cohort, frf_tests and frf_differences, the difference
    # figure x 2 formats
    # + the population values: 4 files x 4 variants, between cohorts, 2 forest plots x 2
    assert len(tables) == 39 + 10 + 22 + 8 + 4 + 4 + 4 + 2 + 2 + 16 + 1 + 4
    for rel in tables:
        assert (runs[0] / rel).read_bytes() == (runs[1] / rel).read_bytes(), rel


def test_example_patient_config_runs(tmp_path):
    wd = _copy_repo(tmp_path)
    (wd / "config.yaml").write_text((REPO / "config.yaml").read_text())
    small = {
        "cohorts": {
            c: {"synthetic": {"n_subjects": 1}} for c in ("healthy", "psp_like", "ipd_like")
        }
    }
    (wd / "small.yaml").write_text(yaml.safe_dump(small))
    _smk(
        wd, "-c2", "--configfile", str(wd / "config/example_patients.yaml"), str(wd / "small.yaml")
    )
    for c in ("healthy", "psp_like", "ipd_like"):
        assert len((wd / f"results/fits/{c}/ii.tsv").read_text().splitlines()) == 5
    truth = (wd / "results/cohorts/psp_like/truth.tsv").read_text()
    assert truth.count("\n") == 5
    assert "Cohort psp_like" in (wd / "results/report.html").read_text()


def test_a_twin_at_three_amplitudes_runs_end_to_end(tmp_path):
    """A synthetic cohort at 0.5, 1 and 2 deg with eyes closed and open: Table 2 has its six
    conditions, the ANOVA tests amplitude with three levels and every pair of them within
    each vision, the FRF statistics compare every pair, and the report's Table 2 and the
    headline figure's caption show the six conditions."""
    from headsway.formats.rows import read_rows

    wd = _copy_repo(tmp_path / "wf")
    spec = {"n_subjects": 3, "seed": 5, "amplitudes_deg": [0.5, 1, 2]}
    cfg = _config(cohorts={"three": {"synthetic": spec}}, reference_cohort="three")
    (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
    _smk(wd, "-c2")
    st = wd / "results/statistics/three"
    six = {(v, a) for v in ("EC", "EO") for a in ("0.5", "1.0", "2.0")}
    t2 = [r for r in read_rows(st / "table2.tsv") if r["variant"] == "ii"]
    assert {(r["vision"], r["amplitude_deg"]) for r in t2} == six
    anova = [r for r in read_rows(st / "anova.tsv") if r["variant"] == "ii"]
    tested = [r for r in anova if r["test"] == "amplitude" and r["message"] == ""]
    assert tested and all(r["df_num"] == "2.0" for r in tested)  # three levels
    pairs = {r["test"] for r in anova if r["test"].startswith("amplitude ") and " - " in r["test"]}
    assert pairs == {f"amplitude {hi} - {lo} deg within {v}" for v in ("EC", "EO")
                     for lo, hi in (("0.5", "1"), ("0.5", "2"), ("1", "2"))}  # fmt: skip
    frf = {r["comparison"] for r in read_rows(st / "frf_cohort_tests.tsv")}
    assert {"EO - EC at 2 deg", "2 - 0.5 deg in EC", "2 - 1 deg in EO"} <= frf
    page = (wd / "results/report.html").read_text()
    for v in ("EC", "EO"):
        for a in ("0.5", "1", "2"):
            assert f"<th>{v} {a}° mean</th>" in page, (v, a)
    assert "0.5 deg blue, 1 deg vermillion, 2 deg bluish green" in page
    assert (wd / "results/figures/three/parameters_ii.png").stat().st_size > 0


def test_an_eyes_closed_cohort_runs_and_says_which_tests_do_not_apply(tmp_path):
    """A recorded cohort with eyes closed only: Table 2 has its two conditions, the ANOVA
    tests amplitude and says the vision tests do not apply, the FRF statistics say so of
    their vision comparison, and so does the report's summary."""
    sys.path.insert(0, str(REPO / "src"))
    from headsway.formats.rows import read_rows
    from headsway.twin.cohort import generate_cohort
    from headsway.twin.spec import CohortSpec

    wd = _copy_repo(tmp_path / "wf")
    sheet = generate_cohort(CohortSpec(n_subjects=3, seed=4), wd / "ec")
    lines = sheet.read_text().splitlines()
    sheet.write_text("\n".join([lines[0], *(ln for ln in lines[1:] if "\tEC\t" in ln)]) + "\n")
    cfg = _config(cohorts={"ec": {"trials": "ec/trials.tsv"}}, reference_cohort="ec")
    (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
    _smk(wd, "-c2")
    st = wd / "results/statistics/ec"
    assert {(r["vision"], r["amplitude_deg"]) for r in read_rows(st / "table2.tsv")} == {
        ("EC", "0.5"), ("EC", "1.0")}  # fmt: skip
    anova = [r for r in read_rows(st / "anova.tsv") if r["variant"] == "ii"]
    for r in anova:
        if r["test"] in ("vision", "vision:amplitude", "amplitude within EO"):
            assert r["message"].startswith("does not apply") and r["p"] == "nan", r
        else:
            assert r["message"] == "" and float(r["p"]) >= 0, r
    frf = read_rows(st / "frf_cohort_tests.tsv")
    assert {r["status"] for r in frf if r["comparison"] == "EO - EC"} == {
        "does not apply: the design has one vision level (EC)"}  # fmt: skip
    assert any(r["comparison"] == "1 - 0.5 deg in EC" and r["status"] == "" for r in frf)
    page = (wd / "results/report.html").read_text()
    assert (
        "Design (from the sample sheet): EC at 0.5 and 1 deg. Tests that do not apply to it: "
        "vision, vision:amplitude (the design has one vision level (EC))" in page
    )


def test_each_cohort_is_read_in_its_own_format(tmp_path):
    """A multi-site run: site_b's files in other axes and in metres (the run's raw_format),
    site_a's in the project's frame (its own raw_format over the run's), and a synthetic
    cohort, whose files are the project's own whatever the run's raw_format says (it was
    read with the run's raw_format). Every trial of every cohort is fitted."""
    sys.path.insert(0, str(REPO / "src"))
    from headsway.data.raw import read_raw_trial, write_raw_trial
    from headsway.twin.cohort import generate_cohort
    from headsway.twin.spec import CohortSpec

    wd = _copy_repo(tmp_path / "wf")
    generate_cohort(CohortSpec(n_subjects=1, seed=6), wd / "site_a")
    sheet_b = generate_cohort(CohortSpec(n_subjects=1, seed=7), wd / "site_b")
    for f in (sheet_b.parent / "raw").iterdir():
        r = read_raw_trial(f)
        m = r.markers_mm / 1000.0  # file x = -lab y, file y = lab x, in metres
        other = np.stack([-m[..., 1], m[..., 0], m[..., 2]], axis=-1)
        write_raw_trial(f, r.t_s, r.platform_deg, other, {**r.meta, "units": "m"},
                        command_deg=r.command_deg, decimals=8)  # fmt: skip
    lab_frame = {"axes": {"x": "x", "y": "y", "z": "z"}, "units": "mm"}
    cfg = _config(
        cohorts={
            "healthy": {"synthetic": {"n_subjects": 1, "seed": 5}},
            "site_a": {"trials": "site_a/trials.tsv", "raw_format": lab_frame},
            "site_b": {"trials": "site_b/trials.tsv"},
        },
        raw_format={"axes": {"x": "y", "y": "-x", "z": "z"}, "units": "m"},
    )
    (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
    _smk(wd, "-c2")
    for c in ("healthy", "site_a", "site_b"):
        fits = (wd / f"results/fits/{c}/ii.tsv").read_text().splitlines()
        assert len(fits) == 5, (c, fits)
    excluded = (wd / "results/excluded.tsv").read_text().splitlines()
    assert len(excluded) == 1, excluded  # the header alone


def test_a_cohort_whose_sheet_mixes_formats_runs(tmp_path):
    """One subject's four trials as format v1, a Vicon Nexus CSV, a Qualisys TSV and a C3D
    file (15 points, the platform tracked by two markers), in one sample sheet with one
    raw_format: every trial is read, fitted and reported."""
    sys.path.insert(0, str(REPO / "src"))
    from headsway.twin.cohort import generate_cohort
    from headsway.twin.spec import CohortSpec
    from test_labelled import FMT, write_as

    wd = _copy_repo(tmp_path / "wf")
    sheet = generate_cohort(CohortSpec(n_subjects=1, seed=8), wd / "mixed")
    lines = sheet.read_text().splitlines()
    head = lines[0].split("\t")
    kinds = {"S01_EC_1_1": ("vicon", ".csv"), "S01_EO_0.5_1": ("qualisys", ".tsv"),
             "S01_EO_1_1": ("c3d", ".c3d")}  # fmt: skip
    for n, ln in enumerate(lines[1:], start=1):
        row = dict(zip(head, ln.split("\t"), strict=True))
        stem = Path(row["path"]).name.split(".")[0]
        if stem in kinds:
            kind, suffix = kinds[stem]
            new = f"raw/{stem}_{kind}{suffix}"
            write_as(kind, sheet.parent / row["path"], sheet.parent / new)
            row["path"] = new
            lines[n] = "\t".join(row[h] for h in head)
    sheet.write_text("\n".join(lines) + "\n")
    cfg = _config(
        cohorts={"mixed": {"trials": "mixed/trials.tsv"}},
        reference_cohort="mixed",
        raw_format={"markers": dict(FMT.markers), "platform_markers": list(FMT.platform_markers)},
    )
    (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
    _smk(wd, "-c2")
    fits = (wd / "results/fits/mixed/ii.tsv").read_text().splitlines()
    assert len(fits) == 5, fits  # the four trials
    assert "mixed" not in (wd / "results/excluded.tsv").read_text()
    assert "Cohort mixed" in (wd / "results/report.html").read_text()


@pytest.mark.parametrize(
    "mutate,match",
    [
        (lambda c: c.update(fitt={"n_starts": 3}), "fitt"),
        (lambda c: c["fit"].update(n_starts="many"), "n_starts"),
        (
            lambda c: c["variants"]["ii"].update(fixed={"K_G": 1.0, "theta_G_deg": 0.0}),
            "variants.ii",
        ),
        (lambda c: c.update(cohorts={"x": {"trials": "nowhere/trials.tsv"}}), "cohorts.x.trials"),
        (lambda c: c["variants"]["iii"].update(nests="iv"), "nests unknown variant"),
        (lambda c: c["stimulus"].update(n_stages=5), "config key stimulus"),
        (
            lambda c: c.update(cohorts={"..": {"synthetic": {"n_subjects": 1}}}),
            "['cohorts']['propertyNames']",
        ),
        (lambda c: c.update(reference_cohort="nobody"), "reference_cohort"),
    ],
)
def test_config_errors_stop_before_any_job(tmp_path, mutate, match):
    wd = _copy_repo(tmp_path)
    cfg = _config()
    mutate(cfg)
    (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
    r = _smk(wd, "-c1", check=False)
    assert r.returncode != 0
    assert match in (r.stdout + r.stderr)
    assert not (wd / "results").exists()


def test_a_different_copy_of_the_package_stops_the_run(tmp_path):
    # the jobs would import REPO/src while the code hashes read the copy's src/
    wd = _copy_repo(tmp_path)
    (wd / "config.yaml").write_text(yaml.safe_dump(_config()))
    r = subprocess.run(
        ["snakemake", "-n", "-s", str(wd / "Snakefile"), "-d", str(wd)],
        capture_output=True,
        text=True,
        env=dict(os.environ, PYTHONPATH=str(REPO / "src")),
    )
    assert r.returncode != 0
    out = r.stdout + r.stderr
    assert "the jobs would import headsway from" in out and "pip install -e ." in out
    assert str((wd / "src" / "headsway").resolve()) in out


def test_lint_is_clean():
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "snakemake",
            "--lint",
            "-s",
            str(REPO / "Snakefile"),
            "-d",
            str(REPO),
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert r.returncode == 0, r.stdout + r.stderr


_PROBE = """<script>
window.addEventListener('load', () => {
  const imgs = [...document.images];
  const bad = imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.alt);
  const secs = [...document.querySelectorAll('section[id]')].map(s => s.id);
  const h3 = [...document.querySelectorAll('h3')].map(h => h.textContent);
  const head = document.querySelector('figure[id^="headline"] img');
  const box = head ? head.getBoundingClientRect() : null;
  const headline = box ? {top: box.top + window.scrollY, bottom: box.bottom + window.scrollY,
                          id: head.parentElement.id} : null;
  // every figure opened, at the share of its natural size the page shows it
  document.querySelectorAll('details').forEach(d => { d.open = true; });
  const shown = imgs.map(i => [i.alt, i.getBoundingClientRect().width / i.naturalWidth]);
  const pre = document.createElement('pre');
  pre.id = 'hs-probe';
  pre.textContent = JSON.stringify({n: imgs.length, bad, secs, h3, headline, shown,
                                    inner: window.innerWidth,
                                    width: document.documentElement.scrollWidth});
  document.body.appendChild(pre);
});
</script>"""


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    if os.environ.get("HEADSWAY_REQUIRE_CHROMIUM"):
        pytest.fail("HEADSWAY_REQUIRE_CHROMIUM is set but no chromium is installed")
    pytest.skip("chromium is not installed (Debian: apt-get install chromium)")


def _chrome_args(tmp: Path) -> list[str]:
    return [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp / 'chrome-profile'}",
    ]


def test_report_renders_in_headless_chromium(small_run, tmp_path):
    """The report opens without a server at 1,400 px: every image loads, every section
    is there, the headline figure lies within the first 1,000 px, no figure is shrunk
    below 96% of its natural size; a screenshot of the first screen (1,400 x 1,000) is
    kept in tests/artifacts/."""
    import json

    chrome = _chromium()
    wd, _, _ = small_run
    report = wd / "results/report.html"
    probe = tmp_path / "probe.html"
    probe.write_text(report.read_text().replace("</body>", _PROBE + "</body>"))
    r = subprocess.run(
        [
            chrome,
            *_chrome_args(tmp_path),
            "--virtual-time-budget=10000",
            "--window-size=1400,1000",
            "--dump-dom",
            probe.as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=180,
    )
    dom = r.stdout
    start = dom.find('<pre id="hs-probe">')
    assert start >= 0, f"the probe did not run:\n{r.stderr[-2000:]}"
    import html as _html

    res = json.loads(
        _html.unescape(dom[start + len('<pre id="hs-probe">') : dom.find("</pre>", start)])
    )
    assert res["bad"] == [], f"images that did not load: {res['bad']}"
    # fig5, per cohort fig6 + FRF differences + errors + 4 parameter figures, healthy 4
    # recovery; trials 8 + 2; the between-cohort FRF differences
    assert res["n"] == 1 + 2 * 7 + 4 + 8 + 2 + 1 + 2 * 2  # + the population forest plots
    for sec in ("summary", "provenance", "methods", "cohort-healthy", "cohort-lab", "between"):
        assert sec in res["secs"]
    for h in (
        "What the data say",
        "Variant audit",
        "Recovery audit (fitted against true parameters)",
        "Excluded trials",
        "Every trial's fit",
    ):
        assert h in res["h3"], h
    assert res["inner"] == 1400 and res["width"] <= 1400  # nothing wider than the window
    # the headline figure on the first screen, 1,000 px high
    assert res["headline"]["id"] == "headline-healthy" and res["headline"]["bottom"] <= 1000
    # every figure shown at >= 96% of its natural size: its type as set (test_report)
    small = [(alt, round(k, 2)) for alt, k in res["shown"] if k < 0.96]
    assert small == [], small
    art = Path(os.environ.get("HEADSWAY_ARTIFACTS", REPO / "tests/artifacts"))
    art.mkdir(parents=True, exist_ok=True)
    shot = art / "report-first-screen.png"
    shot.unlink(missing_ok=True)
    subprocess.run(
        [
            chrome,
            *_chrome_args(tmp_path),
            "--window-size=1400,1000",
            "--hide-scrollbars",
            f"--screenshot={shot}",
            report.as_uri(),
        ],
        capture_output=True,
        timeout=180,
        check=True,
    )
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 20_000


# ------------------------------------------------------------------ one source of truth
def _recorded(wd: Path) -> dict[str, set[str]]:
    """rule -> modules its jobs imported (package modules and the watched libraries)."""
    out: dict[str, set[str]] = {}
    for f in (wd / "import-log").glob("*.tsv"):
        for ln in f.read_text().splitlines():
            rule, mod = ln.split("\t")
            out.setdefault(rule, set()).add(mod)
    return out


def _rule_entries(wd: Path) -> dict[str, set]:
    """rule -> the package names its job runs: its script's imports, or those of the
    ``headsway stage`` command its shell runs."""
    import re

    from headsway.formats.provenance import script_entries, stage_entries

    out = {}
    for f in sorted((REPO / "workflow" / "rules").glob("*.smk")):
        for block in re.split(r"\n(?=rule \w+:)", f.read_text()):
            m = re.match(r"rule (\w+):", block.lstrip())
            sc = re.search(r'script:\s*\n\s*"\.\./scripts/(\w+)\.py"', block)
            sh = re.search(r'shell:\s*\n\s*"headsway stage (\w+) ', block)
            if m and sc:
                out[m.group(1)] = script_entries(wd / "workflow" / "scripts" / f"{sc.group(1)}.py")
            elif m and sh:
                out[m.group(1)] = stage_entries(sh.group(1))
    return out


def test_each_jobs_imports_are_covered_by_its_rules_code_hash(small_run):
    """What every job really imported (recorded at run time, forked workers included)
    lies inside the import closure that its rule's code hash covers."""
    from headsway.formats.provenance import code_closure

    wd, _, _ = small_run
    seen = _recorded(wd)
    entries = _rule_entries(wd)
    assert set(seen) == set(entries), set(entries) ^ set(seen)  # every rule ran and recorded
    for rule, mods in seen.items():
        pkg = {m for m in mods if m.split(".")[0] == "headsway"}
        closure = code_closure(entries[rule], wd / "src" / "headsway")
        assert pkg, rule
        assert pkg <= closure, f"rule {rule} imported {sorted(pkg - closure)} outside its hash"


def test_a_per_trial_job_imports_neither_scipy_nor_pandas_nor_matplotlib(small_run):
    """The reason the package carries its own optimisers and filters stays true."""
    wd, _, _ = small_run
    seen = _recorded(wd)
    for rule in ("ingest", "angles", "frf", "fit"):
        heavy = {m for m in seen[rule] if m in ("scipy", "pandas", "matplotlib")}
        assert not heavy, f"rule {rule} imports {sorted(heavy)}"
    assert "numba" in seen["fit"] and "numba" not in seen["ingest"]


def _params_changed(wd: Path) -> set[str]:
    """Rules with an output whose params (the code hash among them) changed since it was
    made: ``snakemake --summary`` (no job runs), which judges every job on its own; a
    dry run names only the first reason of a job downstream of another."""
    out = set()
    for ln in _smk(wd, "--summary").stdout.splitlines()[1:]:
        cells = ln.split("\t")
        if len(cells) >= 6 and cells[4] == "params changed":
            out.add(cells[2])
    return out


@pytest.mark.parametrize(
    "module",
    [
        "model/parameters.py",
        "model/__init__.py",
        "statistics/anova.py",
        "report/__init__.py",
        "data/ingest.py",
        "model/fitting.py",
        "statistics/hierarchical.py",
        "adapters/stages/fit.py",
    ],
)
def test_a_change_to_a_module_reruns_exactly_the_rules_that_import_it(small_run, module):
    wd, _, _ = small_run
    name = "headsway." + module.removesuffix(".py").removesuffix("/__init__").replace("/", ".")
    users = {rule for rule, mods in _recorded(wd).items() if name in mods}
    path = wd / "src" / "headsway" / module
    text = path.read_text()
    assert _params_changed(wd) == set()
    try:
        path.write_text(text + "\n# touched by a test\n")
        changed = _params_changed(wd)
    finally:
        path.write_text(text)
    assert changed == users, f"{module}: reruns {sorted(changed)}, imported by {sorted(users)}"
    if module == "report/__init__.py":
        assert changed == {"report"}
    if module == "statistics/hierarchical.py":
        # a module of a subpackage: the rules that import it, not the subpackage's others
        assert "population" in changed and "statistics" not in changed, changed
    if module == "adapters/stages/fit.py":
        assert changed == {"fit"}, changed
    if module == "model/fitting.py":
        assert "ingest" not in changed and "angles" not in changed


def test_the_command_fits_a_trial_as_the_workflow_does(small_run, tmp_path):
    """``headsway fit --config config.yaml`` writes the workflow's fit JSON, byte for byte
    (a nesting variant too: the command fits the variant it nests first)."""
    wd, _, _ = small_run
    for variant in ("ii", "iii"):
        out = tmp_path / f"{variant}.json"
        r = subprocess.run(
            [
                sys.executable,
                "-m",
                "headsway",
                "fit",
                "--config",
                str(wd / "config.yaml"),
                "--trial",
                str(wd / "results/trials/healthy/angles/S02_EO_0.5_1.tsv.gz"),
                "--variant",
                variant,
                "--partner",
                str(wd / "results/trials/healthy/angles/S02_EO_1_1.tsv.gz"),
                "-o",
                str(out),
            ],
            capture_output=True,
            text=True,
            env=dict(os.environ, PYTHONPATH=str(wd / "src")),
        )
        assert r.returncode == 0, r.stderr
        ref = wd / f"results/trials/healthy/fits/{variant}/S02_EO_0.5_1.json"
        assert out.read_bytes() == ref.read_bytes(), variant


def test_the_command_makes_a_trials_angles_table_as_the_workflow_does(small_run, tmp_path):
    """``headsway angles --config config.yaml RAW`` writes the workflow's angles columns
    and alignment for the trial, to the last bit (the header's sheet keys aside: the
    command has the file's own); ``headsway check`` of that file says ok."""
    from headsway.formats.angles_table import read_angles_table

    wd, _, _ = small_run
    raw = wd / "results/cohorts/healthy/raw/S02_EO_0.5_1.tsv.gz"
    out = tmp_path / "angles.tsv.gz"
    env = dict(os.environ, PYTHONPATH=str(wd / "src"))
    cmd = [sys.executable, "-m", "headsway"]
    cfg = ["--config", str(wd / "config.yaml")]
    r = subprocess.run([*cmd, "angles", str(raw), *cfg, "-o", str(out)], capture_output=True,
                       text=True, env=env)  # fmt: skip
    assert r.returncode == 0, r.stderr
    mine = read_angles_table(out)
    ref = read_angles_table(wd / "results/trials/healthy/angles/S02_EO_0.5_1.tsv.gz")
    assert list(mine.columns) == list(ref.columns)
    for col in ref.columns:
        assert np.array_equal(mine.columns[col], ref.columns[col]), col
    for key in ("onset_s", "platform_lag_s", "fs_hz", "amplitude_deg", "subject", "vision"):
        assert mine.meta.get(key) == ref.meta.get(key), key
    r = subprocess.run([*cmd, "check", str(raw), *cfg], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and r.stdout.startswith(f"{raw}: ok"), r.stdout + r.stderr


def test_the_matlab_export_holds_the_tables_values(small_run):
    """``results/export/{cohort}.mat`` (scipy.io.loadmat, as MATLAB's load reads it):
    every trial's FRF as its FRF table has it (NaN, with the reason, for an excluded
    trial), and per variant every column of the fits, intervals, population values and
    contrasts as the TSV tables have them."""
    import scipy.io as sio

    from headsway.formats.exclusion import read_exclusion
    from headsway.formats.frf_table import SEGMENTS, read_frf_table
    from headsway.formats.rows import read_columns, read_rows

    wd, _, _ = small_run
    variants = _variant_names(wd)
    excluded = 0
    for cohort, synthetic in (("healthy", 1), ("lab", 0)):
        m = sio.loadmat(wd / f"results/export/{cohort}.mat", simplify_cells=True)
        assert m["cohort"] == cohort and m["synthetic"] == synthetic
        assert list(m["frf"]["segment"]) == list(SEGMENTS)
        assert list(m["variants"]) == variants
        ids = list(m["trials"]["trial_id"])
        assert len(ids) == len(set(ids)) > 0
        for i, t in enumerate(ids):
            path = wd / f"results/trials/{cohort}/frf/{t}.tsv"
            why = m["trials"]["excluded"][i]
            if read_exclusion(path) is not None:
                assert np.all(np.isnan(m["frf"]["H"][i])) and np.size(why), t
                excluded += 1
                continue
            assert np.size(why) == 0, t
            _, segs = read_frf_table(path)
            for j, seg in enumerate(SEGMENTS):
                assert np.array_equal(m["frf"]["H"][i, j], segs[seg]["H"]), (t, seg)
                assert np.array_equal(m["frf"]["noise_sd"][i, j], segs[seg]["noise_sd"])
                assert np.array_equal(m["frf"]["freq_hz"], segs[seg]["freq_hz"])
        tables = {
            "fits": f"fits/{cohort}/{{}}.tsv",
            "intervals": f"fits/{cohort}/{{}}.ci.tsv",
            "population": f"population/{cohort}/{{}}.tsv",
            "population_contrasts": f"population/{cohort}/{{}}.contrasts.tsv",
        }
        for field, where in tables.items():
            for v in variants:
                path = wd / "results" / where.format(v)
                rows, struct = read_rows(path), m[field][v]
                assert list(struct) == read_columns(path), (field, v)
                for col in struct:
                    _assert_column(np.atleast_1d(struct[col]), [r[col] for r in rows],
                                   (cohort, field, v, col))  # fmt: skip
    assert excluded >= 2  # the lab's trial excluded in the sheet and its damaged one


def _variant_names(wd: Path) -> list[str]:
    from headsway.adapters.config import load_yaml, settings

    return list(settings(load_yaml(wd / "config.yaml")).variants)


def _assert_column(got, cells, where) -> None:
    assert len(got) == len(cells), where
    for g, c in zip(got, cells, strict=True):
        if isinstance(g, str | np.str_) or (np.size(g) == 0):
            assert (str(g) if np.size(g) else "") == c, where
        elif c in ("true", "false"):
            assert bool(g) == (c == "true"), where
        else:
            assert (np.isnan(g) and c in ("", "nan")) or g == float(c), where


def _dictionary() -> tuple[dict[str, set[str]], set[str]]:
    """docs/data-dictionary.md: the columns described per table path (a section's
    heading names its paths; a bare file name is in the first path's folder) and the
    recurring columns."""
    import re

    text = (REPO / "docs" / "data-dictionary.md").read_text()
    tables: dict[str, set[str]] = {}
    recurring: set[str] = set()
    for part in re.split(r"\n(?=#{2,3} )", text):
        head, _, body = part.partition("\n")
        cols = {c for ln in body.splitlines() if ln.startswith("| `")
                for c in re.findall(r"`([^`]+)`", ln.split("|")[1])}  # fmt: skip
        if head.startswith("## Columns that recur"):
            recurring = cols
        elif head.startswith("### "):
            paths = re.findall(r"`([^`]+)`", head)
            folder = paths[0].rsplit("/", 1)[0]
            for q in paths:
                tables[q if "/" in q else f"{folder}/{q}"] = cols
    return tables, recurring


def test_every_column_of_every_table_is_in_the_data_dictionary(small_run):
    """Each TSV a run writes under results/ has a section in docs/data-dictionary.md, and
    each of its columns is described there or among the recurring columns."""
    from headsway.formats.rows import read_columns

    wd, _, _ = small_run
    tables, recurring = _dictionary()
    variants = _variant_names(wd)
    res = wd / "results"
    missing = []
    seen = set()
    for f in sorted(res.rglob("*.tsv")):
        rel = f.relative_to(res).parts
        if rel[0] == "benchmarks" or (rel[0] == "trials" and rel[2] != "frf"):
            continue
        if rel[0] in ("trials", "statistics", "fits", "population", "recovery", "cohorts"):
            if len(rel) > 2:
                rel = (rel[0], "{cohort}", *rel[2:])
        name = rel[-1]
        if rel[0] == "trials":
            name = "{trial}.tsv"
        elif rel[0] in ("fits", "population") and len(rel) == 3:
            v, _, rest = name.partition(".")
            name = ("{variant}." + rest) if v in variants else name
        elif rel[0] == "recovery" and name.startswith("x"):
            name = "x{factor}.tsv"
        pattern = "results/" + "/".join([*rel[:-1], name])
        if pattern in seen or read_columns(f) == []:
            continue
        seen.add(pattern)
        if pattern not in tables:
            missing.append(f"{pattern}: no section")
            continue
        missing += [
            f"{pattern}: {c}" for c in read_columns(f) if c not in tables[pattern] | recurring
        ]
    assert missing == []
    assert len(seen) >= 25, sorted(seen)


# ------------------------------------------------------------------ faults
def _tables_of(wd: Path) -> dict[str, bytes]:
    res = wd / "results"
    out = {str(p.relative_to(res)): p.read_bytes() for p in res.glob("fits/**/*.tsv")}
    out.update({str(p.relative_to(res)): p.read_bytes() for p in res.glob("statistics/**/*.tsv")})
    return out


def _cmdlines(pid: int) -> list[list[str]]:
    """Command lines of a process's descendants (those that end meanwhile are skipped)."""
    import psutil

    out = []
    for c in psutil.Process(pid).children(recursive=True):
        try:
            out.append(c.cmdline())
        except psutil.Error:  # ended, or a zombie, while we looked
            continue
    return out


def _clean_run_and_a_copy(tmp_path: Path, n_subjects: int) -> tuple[Path, Path]:
    """A clean ``-c2`` run of a small synthetic config, and a fresh copy with that config
    for a run to be disturbed."""
    cfg = _config(cohorts={"healthy": {"synthetic": {"n_subjects": n_subjects, "seed": 5}}})
    out = []
    for name in ("clean", "disturbed"):
        wd = _copy_repo(tmp_path / name)
        (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
        out.append(wd)
    _smk(out[0], "-c2")
    return out[0], out[1]


def _files_under(folder: Path) -> set[str]:
    """Every path under ``folder`` now; Snakemake may be removing a failed job's output
    folder meanwhile, so a folder vanishing under the walk is not an error (``os.walk``
    skips what it cannot list, where ``Path.rglob`` raises)."""
    return {
        os.path.join(top, name) for top, dirs, files in os.walk(folder) for name in dirs + files
    }


@pytest.mark.slow
def test_a_killed_pool_job_leaves_no_worker_and_no_file_and_a_rerun_completes(tmp_path):
    """The OOM killer's case: SIGKILL to the parent of a fork-pool job
    (``simulate_cohort``, two workers) mid-run.  Its workers die with it (checked by pid),
    no file appears in the cohort's folder after the kill, and a rerun completes with
    the tables of a clean run."""
    import signal

    import psutil

    clean, wd = _clean_run_and_a_copy(tmp_path, n_subjects=3)
    # the job as a process of its own (its workers die with it); a job forked from the
    # stage server: tests/test_zygote.py
    env = {**os.environ, "PYTHONPATH": str(wd / "src"), "HEADSWAY_ZYGOTE": "off"}
    run = subprocess.Popen(
        # --keep-going: Snakemake does not kill the failed job's process group on its way
        # out (without it, it does, and would hide the fault)
        ["snakemake", "-s", str(wd / "Snakefile"), "-d", str(wd), "-c2", "--keep-going"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )
    job, workers, t0 = None, [], time.monotonic()
    while not workers:
        assert run.poll() is None and time.monotonic() - t0 < 120, "no pool job seen"
        for p in psutil.Process(run.pid).children(recursive=True):
            try:
                # the job's Python (headsway stage simulate_cohort), not the bash around it
                cmd = p.cmdline()
                if "stage" in cmd and "simulate_cohort" in cmd and len(p.children()) >= 2:
                    job, workers = p, p.children()
            except psutil.NoSuchProcess:
                continue
        time.sleep(0.01)
    pids = [w.pid for w in workers]
    os.kill(job.pid, signal.SIGKILL)
    t1 = time.monotonic()
    while any(psutil.pid_exists(p) and psutil.Process(p).status() != "zombie" for p in pids):
        assert time.monotonic() - t1 < 2.0, f"workers {pids} outlived their job"
        time.sleep(0.02)
    cohort = wd / "results/cohorts/healthy"
    before = _files_under(cohort)
    time.sleep(3.0)  # a surviving worker would have written its next trial by now
    after = _files_under(cohort)
    # Snakemake removes the failed job's outputs meanwhile (a race: before or after the
    # first look); nothing may be added
    assert not after - before, f"files appeared after the kill: {after - before}"
    run.communicate(timeout=300)
    assert run.returncode != 0
    _smk(wd, "-c2")
    a, b = _tables_of(clean), _tables_of(wd)
    assert len(a) > 10 and a == b


def test_an_empty_or_merged_cohorts_mapping_is_said_plainly(tmp_path):
    """``cohorts: {}`` is an error wherever it is; a --configfile's cohorts are merged
    with config.yaml's (Snakemake's rule) and the run says so; with
    ``--replace-workflow-config`` (the README's way) only the file's cohorts run."""
    wd = _copy_repo(tmp_path / "wf")
    shutil.copy2(REPO / "config.yaml", wd / "config.yaml")
    empty, mine = tmp_path / "empty.yaml", tmp_path / "mine.yaml"
    empty.write_text("cohorts: {}\n")
    mine.write_text("cohorts:\n  mine:\n    synthetic: {n_subjects: 1, seed: 7}\n")
    r = _smk(wd, "-n", "--configfile", str(empty), check=False)
    out = r.stdout + r.stderr
    assert r.returncode != 0 and "config key cohorts in" in out and str(empty) in out
    assert "--replace-workflow-config" in out
    r = _smk(wd, "-n", "--configfile", str(mine))
    out = r.stdout + r.stderr
    assert "cohorts healthy come from the workflow's config.yaml" in out
    r = _smk(wd, "-n", "--configfile", str(mine), "--replace-workflow-config")
    out = r.stdout + r.stderr
    assert "results/cohorts/mine/" in out and "healthy" not in out
    assert _jobs(r).get("simulate_cohort") == 1
    (wd / "config.yaml").write_text("cohorts: {}\n")
    r = _smk(wd, "-n", check=False)
    assert r.returncode != 0 and "config key cohorts: at least one cohort" in r.stdout + r.stderr


@pytest.mark.slow
def test_an_interrupted_run_leaves_whole_outputs_and_asks_for_rerun_incomplete(tmp_path):
    """Ctrl-C (SIGINT) while fits run: every output is whole (JSON parses, gzip ends, no
    temporary file left), the running jobs' outputs are marked incomplete, a plain rerun
    refuses and names --rerun-incomplete (docs/troubleshooting.md), and with it the run
    completes with a clean run's tables."""
    import gzip
    import json
    import signal

    clean, wd = _clean_run_and_a_copy(tmp_path, n_subjects=2)
    run = subprocess.Popen(
        ["snakemake", "-s", str(wd / "Snakefile"), "-d", str(wd), "-c2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONPATH": str(wd / "src")},
    )
    t0 = time.monotonic()
    while not any("fit" in cmd for cmd in _cmdlines(run.pid)):
        assert run.poll() is None and time.monotonic() - t0 < 120, "no fit job seen"
        time.sleep(0.02)
    time.sleep(0.3)
    run.send_signal(signal.SIGINT)
    out, _ = run.communicate(timeout=120)
    assert run.returncode != 0 and "Terminating processes on user request" in out
    res = wd / "results"
    for f in res.rglob("*"):
        assert not (f.name.startswith(".") and f.name.endswith(".tmp")), f"left behind: {f}"
        if f.suffix == ".json":
            json.loads(f.read_text())
        elif f.suffix == ".gz":
            gzip.decompress(f.read_bytes())
    r = _smk(wd, "-n", check=False)
    assert r.returncode != 0 and "--rerun-incomplete" in r.stdout + r.stderr
    _smk(wd, "-c2", "--rerun-incomplete")
    a, b = _tables_of(clean), _tables_of(wd)
    assert len(a) > 10 and a == b


@pytest.mark.parametrize("fault", ["renamed column", "time in ms"])
def test_a_raw_format_that_does_not_fit_the_files_stops_before_any_job(tmp_path, fault):
    """#14 item 6: the first file of each cohort is checked against raw_format at
    start-up; a wrong format stops the run naming the key, the cohort and the file,
    instead of failing or excluding every trial one job at a time."""
    sys.path.insert(0, str(REPO / "src"))
    from headsway.data.raw import read_raw_trial, write_raw_trial
    from headsway.twin.cohort import generate_cohort
    from headsway.twin.spec import CohortSpec

    wd = _copy_repo(tmp_path / "wf")
    sheet = generate_cohort(CohortSpec(n_subjects=1, seed=3).as_clean(), wd / "lab")
    cfg = _config(cohorts={"lab": {"trials": "lab/trials.tsv"}}, reference_cohort="lab")
    if fault == "renamed column":
        cfg["raw_format"] = {"rename": {"time_s": "Time"}}
        says = "missing column(s) time_s (as 'Time')"
    else:
        first = sheet.parent / sheet.read_text().splitlines()[1].split("\t")[-1]
        raw = read_raw_trial(first)
        write_raw_trial(first, raw.t_s * 1000, raw.platform_deg, raw.markers_mm, raw.meta,
                        command_deg=raw.command_deg)  # fmt: skip
        says = "time_s is not in seconds (time in ms?)"
    (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
    r = _smk(wd, "-c1", check=False)
    out = r.stdout + r.stderr
    assert (
        r.returncode != 0
        and "config key raw_format, checked on the first file of cohort lab" in out
    )
    assert says in out, out[-2000:]
    assert not (wd / "results").exists()


@pytest.mark.parametrize("fault", ["empty sheet", "a row with an extra field", "byte-order marks"])
def test_sample_sheet_faults_are_named_and_a_bom_is_accepted(tmp_path, fault):
    """#14 item 10: an empty sheet gave a pandas traceback, a row with an extra field was
    reported as "'1' is not one of ['EO','EC']"; a spreadsheet's byte-order mark hid the
    first column."""
    sys.path.insert(0, str(REPO / "src"))
    from headsway.twin.cohort import generate_cohort
    from headsway.twin.spec import CohortSpec

    wd = _copy_repo(tmp_path / "wf")
    sheet = generate_cohort(CohortSpec(n_subjects=1, seed=3).as_clean(), wd / "lab")
    cfg = _config(cohorts={"lab": {"trials": "lab/trials.tsv"}}, reference_cohort="lab")
    (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
    lines = sheet.read_text().splitlines()
    if fault == "empty sheet":
        sheet.write_text("")
        says = "config key cohorts.lab.trials: " + str(sheet.resolve()) + ": empty sample sheet"
    elif fault == "a row with an extra field":
        lines[2] += "\textra"
        sheet.write_text("\n".join(lines) + "\n")
        says = f"trials.tsv:3: {len(lines[0].split(chr(9))) + 1} fields, the header has"
    else:
        sheet.write_bytes(b"\xef\xbb\xbf" + sheet.read_bytes())
        first = sheet.parent / lines[1].split("\t")[-1]
        import gzip  # the raw file is gzipped: the mark goes inside

        first.write_bytes(gzip.compress(b"\xef\xbb\xbf" + gzip.decompress(first.read_bytes())))
    r = _smk(wd, "-n", check=False)
    out = r.stdout + r.stderr
    if fault == "byte-order marks":
        assert r.returncode == 0, out[-2000:]
        assert _jobs(r).get("ingest") == len(lines) - 1  # every trial of the sheet
    else:
        assert r.returncode != 0 and says in out, out[-2000:]
        assert "pandas" not in out and "is not one of" not in out
