"""Data integrity at the workflow's start-up (issue #24): a recorded cohort's sheet,
files and the config are checked before any job, so that nothing misleads a run.  The
reruns by content and the deleted intermediate are in ``test_workflow.py`` (they reuse
its small run)."""

from __future__ import annotations

import gzip
import shutil
import sys
from pathlib import Path

import pytest
import yaml

from test_workflow import _config, _copy_repo, _jobs, _smk

REPO = Path(__file__).resolve().parents[1]
pytestmark = [
    pytest.mark.skipif(shutil.which("snakemake") is None, reason="snakemake not installed"),
    pytest.mark.slow,  # Snakemake runs
]


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """A recorded cohort of one subject (the clean twin's files): its sheet and raw/."""
    sys.path.insert(0, str(REPO / "src"))
    from headsway.twin.cohort import generate_cohort
    from headsway.twin.spec import CohortSpec

    d = tmp_path_factory.mktemp("lab") / "lab"
    generate_cohort(CohortSpec(n_subjects=1, seed=99).as_clean(), d)
    return d


def _wd(tmp_path: Path, lab: Path, text: str | None = None, **cfg) -> Path:
    """A copy of the repository with ``lab/`` and a config of that cohort alone (or
    ``text`` as config.yaml)."""
    wd = _copy_repo(tmp_path / "wd")
    shutil.copytree(lab, wd / "lab")
    if text is None:
        c = _config(cohorts={"lab": {"trials": "lab/trials.tsv"}}, reference_cohort="lab")
        c.update(cfg)
        text = yaml.safe_dump(c, sort_keys=False)
    (wd / "config.yaml").write_text(text)
    return wd


def _sheet(wd: Path) -> list[str]:
    return (wd / "lab" / "trials.tsv").read_text().splitlines()


def _refused(wd: Path, *says: str, args: tuple[str, ...] = ()) -> str:
    r = _smk(wd, "-n", *args, check=False)
    out = r.stdout + r.stderr
    assert r.returncode != 0, out[-2000:]
    for s in says:
        assert s in out, (s, out[-3000:])
    assert "Traceback" not in out and not (wd / "results").exists()
    return out


def _config_text(**cohorts_text) -> str:
    rest = {k: v for k, v in _config().items() if k not in ("cohorts", "reference_cohort")}
    return cohorts_text["text"] + yaml.safe_dump(rest, sort_keys=False)


# 1
def test_the_same_recording_filed_twice_stops_the_run_naming_both_rows(tmp_path, lab):
    wd = _wd(tmp_path, lab)
    rows = _sheet(wd)
    # the same raw file on a second row (as subject S02)
    s02 = rows[1].replace("S01", "S02", 1)
    (wd / "lab" / "trials.tsv").write_text("\n".join([*rows, s02]) + "\n")
    _refused(wd, "lab/trials.tsv:6", "the same file as", "lab/trials.tsv:2")
    # a copy of S01's file, its header stripped, filed as S02's
    src = wd / "lab" / rows[1].split("\t")[-1]
    text = gzip.decompress(src.read_bytes()).decode()
    body = "".join(ln for ln in text.splitlines(keepends=True) if not ln.startswith("#"))
    (wd / "lab" / "raw" / "S02_copy.tsv").write_text(body)
    s02 = "\t".join([*rows[1].split("\t")[:-1], "raw/S02_copy.tsv"]).replace("S01", "S02", 1)
    (wd / "lab" / "trials.tsv").write_text("\n".join([*rows, s02]) + "\n")
    _refused(wd, "lab/trials.tsv:6", "the same recording (the same data after the header) as",
             "lab/trials.tsv:2")  # fmt: skip


# 2
def test_a_config_key_given_twice_stops_the_run_naming_file_line_and_key(tmp_path, lab):
    text = _config_text(
        text="cohorts:\n  lab:\n    trials: lab/trials.tsv\n"
        "  lab:\n    synthetic: {n_subjects: 1}\nreference_cohort: lab\n"
    )
    wd = _wd(tmp_path, lab, text=text)
    _refused(wd, "config.yaml, line 4: key 'lab' is given twice (first on line 2)")
    # in a --configfile too
    wd = _wd(tmp_path / "b", lab)
    (wd / "mine.yaml").write_text(
        "variants:\n  ii: {theta_fs_deg_s: 0.065}\n  ii: {theta_fs_deg_s: 0.0}\n"
    )
    _refused(wd, "mine.yaml, line 3: key 'ii' is given twice",
             args=("--configfile", str(wd / "mine.yaml")))  # fmt: skip


@pytest.mark.parametrize(
    "case,says",
    [
        # 9: names YAML reads as something else
        ("cohort yes", "cohort name yes is read by YAML as true (a boolean); quote it"),
        ("cohort 2024", "cohort name 2024 is read by YAML as 2024 (a number); quote it"),
        ("variant 010", "variant name 010 is read by YAML as 8 (a number); quote it"),
        # 10: a name that is another's file
        ("variant ii.ci", "variant name 'ii.ci' ends in '.ci'"),
        # 5: names alike but for case
        ("cohorts lab and Lab", "cohort names 'lab' and 'Lab' differ only in case"),
        ("subjects S01 and s01", "subject 's01' differs only in case from 'S01'"),
        # 13: a name too long for file names
        ("a long subject", "has 245 characters; a name has at most 64"),
        # 8: a setting that would exhaust memory
        ("resamples 1e9", "config key frf_statistics: resamples must be at most"),
    ],
)
def test_start_up_refuses_names_and_settings_that_would_mislead(tmp_path, lab, case, says):
    cfg = _config(cohorts={"lab": {"trials": "lab/trials.tsv"}}, reference_cohort="lab")
    text = None
    if case.startswith("cohort ") and case != "cohorts lab and Lab":
        name = case.split()[1]
        text = _config_text(text=f"cohorts:\n  {name}:\n    trials: lab/trials.tsv\n")
    elif case == "variant 010":
        v = yaml.safe_dump({"variants": cfg["variants"]}, sort_keys=False)
        text = yaml.safe_dump({k: cfg[k] for k in ("cohorts", "reference_cohort")}) + v.replace(
            "  ii_ht:", "  010:"
        )
    elif case == "variant ii.ci":
        cfg["variants"]["ii.ci"] = {"theta_fs_deg_s": 0.0}
    elif case == "cohorts lab and Lab":
        cfg["cohorts"]["Lab"] = {"synthetic": {"n_subjects": 1}}
    elif case == "resamples 1e9":
        cfg["frf_statistics"]["resamples"] = 1_000_000_000
    wd = _wd(tmp_path, lab, text=text, **{k: v for k, v in cfg.items() if k != "cohorts"})
    if text is None:
        (wd / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    rows = _sheet(wd)
    if case == "subjects S01 and s01":
        rows[2] = rows[2].replace("S01", "s01", 1)
    if case == "a long subject":
        rows[2] = rows[2].replace("S01", "S" * 245, 1)
    (wd / "lab" / "trials.tsv").write_text("\n".join(rows) + "\n")
    _refused(wd, says)


# 15
def test_a_symlinked_data_folder_below_the_sheet_is_accepted(tmp_path, lab):
    wd = _wd(tmp_path, lab)
    store = tmp_path / "store"
    shutil.move(wd / "lab" / "raw", store)
    (wd / "lab" / "raw").symlink_to(store)
    r = _smk(wd, "-n")
    assert "ingest" in r.stdout


# 12
def test_exclusions_follow_the_schema_and_a_cohort_without_trials_gets_its_report(tmp_path, lab):
    """``exclude`` is a boolean or a reason: ``no`` excludes nothing; a cohort whose every
    trial is excluded still gets its tables and the report, which says so."""
    wd = _wd(tmp_path, lab)
    rows = _sheet(wd)
    rows = [rows[0] + "\texclude"] + [r + "\tyes" for r in rows[1:]]
    (wd / "lab" / "trials.tsv").write_text("\n".join(rows) + "\n")
    _smk(wd, "-c2")
    excluded = (wd / "results/excluded.tsv").read_text().splitlines()
    assert len(excluded) == 1 + 4
    assert all("excluded in the sample sheet" in ln for ln in excluded[1:])
    html = (wd / "results/report.html").read_text()
    assert "Cohort lab" in html and "no usable trial" in html
    # 'no' everywhere: nothing is excluded (the ingest commands say so)
    rows = [rows[0]] + [r.rsplit("\t", 1)[0] + "\tno" for r in rows[1:]]
    (wd / "lab" / "trials.tsv").write_text("\n".join(rows) + "\n")
    dry = _smk(wd, "-n", "-p")
    commands = [ln for ln in dry.stdout.splitlines() if "headsway stage ingest '" in ln]
    assert _jobs(dry).get("ingest") == 4 and commands
    assert all('"exclude":""' in c for c in commands), commands
