"""Data integrity (issue #24): a result always comes from the data it names, and every
input is checked before it can mislead.  One test per numbered item of the issue (the
workflow-level ones are in ``test_workflow_integrity.py``); docs/reliability.md's
table names each."""

from __future__ import annotations

import gzip
import json
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from headsway.adapters import config as hcfg
from headsway.data.raw import read_raw_trial, write_raw_trial
from headsway.formats.exclusion import read_exclusion, write_exclusion
from headsway.formats.files import atomic_write
from headsway.formats.fingerprint import fingerprint
from headsway.formats.sheets import read_sample_sheet
from headsway.twin.cohort import synthetic_raw_trial
from headsway.twin.spec import CohortSpec

SPEC = CohortSpec(n_subjects=2, seed=11).as_clean()
SHEET_HEAD = "subject\tvision\tamplitude_deg\tpath\ttrial\texclude\n"


@pytest.fixture(scope="module")
def trial():
    return synthetic_raw_trial(SPEC, 0, "EO", 1.0)


def _write(path: Path, rt, meta=None, markers=None, **kw) -> Path:
    write_raw_trial(
        path,
        kw.get("t", rt.t_raw_s),
        rt.platform_deg,
        rt.markers_mm if markers is None else markers,
        rt.meta if meta is None else meta,
        rt.command_deg,
    )
    return path


# ----------------------------------------------------------------- 1: one recording, one trial
def test_the_same_recording_under_two_rows_has_one_data_fingerprint(tmp_path, trial):
    """The same file, a copy, a copy without its header, a re-compressed one, one with a
    BOM and CR line ends, a truncated one: all have the same data fingerprint; another
    trial has another (the workflow refuses two rows with one: test_workflow_integrity)."""
    a = _write(tmp_path / "a.tsv.gz", trial)
    text = gzip.decompress(a.read_bytes())
    body = b"".join(ln for ln in text.splitlines(keepends=True) if not ln.startswith(b"#"))
    (tmp_path / "b.tsv").write_bytes(body)  # header stripped, not compressed
    (tmp_path / "c.tsv.gz").write_bytes(gzip.compress(text, compresslevel=9))
    (tmp_path / "d.tsv").write_bytes(b"\xef\xbb\xbf" + text.replace(b"\n", b"\r\n"))
    other = _write(tmp_path / "o.tsv.gz", synthetic_raw_trial(SPEC, 1, "EO", 1.0))
    # a truncated copy is the same recording too; a header-only file is no one's
    (tmp_path / "e.tsv").write_bytes(body[: len(body) // 2])
    (tmp_path / "h1.tsv").write_bytes(b"# subject: S01\n")
    (tmp_path / "h2.tsv").write_bytes(b"# subject: S02\n")
    fa = fingerprint(a)
    for name in ("b.tsv", "c.tsv.gz", "d.tsv", "e.tsv"):
        assert fingerprint(tmp_path / name).data == fa.data, name
    # content is of the bytes: what reruns a trial
    assert len({fingerprint(tmp_path / n).content for n in ("b.tsv", "c.tsv.gz", "d.tsv")}) == 3
    assert fingerprint(tmp_path / "h1.tsv").data != fingerprint(tmp_path / "h2.tsv").data
    assert fingerprint(other).data != fa.data
    # the data are the first rows after the header: a change further on is not another
    # recording, but reruns its trial
    late = body.replace(body[-200:], body[-200:].replace(b"1", b"2"))
    (tmp_path / "late.tsv").write_bytes(late)
    assert fingerprint(tmp_path / "late.tsv").data == fingerprint(tmp_path / "b.tsv").data
    assert fingerprint(tmp_path / "late.tsv").content != fingerprint(tmp_path / "b.tsv").content


def test_unique_recordings_names_both_rows():
    from headsway.formats.fingerprint import Fingerprint, check_unique_recordings

    f1, f2 = Fingerprint("c1", "d1"), Fingerprint("c2", "d2")
    check_unique_recordings([("s.tsv:2", "a", f1), ("s.tsv:3", "b", f2)])
    with pytest.raises(ValueError, match=r"s\.tsv:4: .*same recording .*as s\.tsv:2"):
        check_unique_recordings(
            [("s.tsv:2", "a", f1), ("s.tsv:3", "b", f2), ("s.tsv:4", "c", Fingerprint("x", "d1"))]
        )
    with pytest.raises(ValueError, match=r"t\.tsv:2: .*the same file as s\.tsv:2"):
        check_unique_recordings([("s.tsv:2", "a", f1), ("t.tsv:2", "a", f1)])


# ----------------------------------------------------------------- 2 and 9: strict YAML
@pytest.mark.parametrize(
    "text,line,key",
    [
        ("cohorts:\n  ext: {trials: t.tsv}\n  ext: {synthetic: {}}\n", 3, "ext"),
        ("variants:\n  ii: {theta_fs_deg_s: 0.065}\n  ii: {theta_fs_deg_s: 0}\n", 3, "ii"),
        ("fit:\n  n_starts: 3\n  seed: 1\n  n_starts: 5\n", 4, "n_starts"),
        ("fit: {}\nfit: {}\n", 2, "fit"),
    ],
)
def test_a_key_given_twice_is_refused_naming_file_line_and_key(tmp_path, capsys, text, line, key):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    with pytest.raises(hcfg.ConfigError, match=rf"c\.yaml, line {line}: key '{key}' .*twice"):
        hcfg.load_yaml(p)
    # the command's --config reads it the same way (before the trial is looked at)
    from headsway.adapters.cli import main

    rc = main(["fit", "--trial", str(tmp_path / "none.tsv"), "--config", str(p),
               "-o", str(tmp_path / "f.json")])  # fmt: skip
    assert rc == 2 and not (tmp_path / "f.json").exists()
    assert f"c.yaml, line {line}: key '{key}' is given twice" in capsys.readouterr().err
    # the same in JSON (Snakemake reads a JSON config too)
    j = tmp_path / "c.json"
    j.write_text('{"fit": {"seed": 1, "seed": 2}}')
    with pytest.raises(hcfg.ConfigError, match=r"c\.json, line 1: key 'seed' .*twice"):
        hcfg.load_yaml(j)


@pytest.mark.parametrize(
    "text,says",
    [
        ("cohorts:\n  yes: {synthetic: {}}\n", "line 2: cohort name yes is read by YAML as true"),
        ("cohorts:\n  2024: {synthetic: {}}\n", "line 2: cohort name 2024 is read by YAML as 2024"),
        (
            "variants:\n  010: {theta_fs_deg_s: 0}\n",
            "line 2: variant name 010 is read by YAML as 8",
        ),
        (
            "variants:\n  2024-01-01: {theta_fs_deg_s: 0}\n",
            "variant name 2024-01-01 is read by YAML as 2024-01-01 (a date)",
        ),
        ("reference_cohort: no\n", "line 1: reference_cohort no is read by YAML as false"),
        ("recovery: {variants: [1.5]}\n", "recovery.variants entry 1.5 is read by YAML as 1.5"),
        ("variants:\n  v: {theta_fs_deg_s: 0, nests: 010}\n", "nests 010 is read by YAML as 8"),
    ],
)
def test_names_yaml_reads_as_booleans_numbers_or_dates_are_refused(tmp_path, text, says):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    with pytest.raises(hcfg.ConfigError, match="quote it") as e:
        hcfg.load_yaml(p)
    assert says in str(e.value)
    # quoted, they are names like any other
    p.write_text("cohorts:\n  'yes': {synthetic: {}}\nvariants:\n  '010': {theta_fs_deg_s: 0}\n")
    cfg = hcfg.load_yaml(p)
    assert list(cfg["cohorts"]) == ["yes"] and list(cfg["variants"]) == ["010"]


def test_a_config_mapping_with_names_that_are_not_strings_is_refused():
    """What Snakemake has parsed (its own YAML reader) is checked too."""
    with pytest.raises(hcfg.ConfigError, match=r"cohort name True .* quote it"):
        hcfg.check_names({"cohorts": {True: {"synthetic": {}}}})
    with pytest.raises(hcfg.ConfigError, match=r"variant name 8 .* quote it"):
        hcfg.check_names({"variants": {8: {"theta_fs_deg_s": 0}}})


# ----------------------------------------------------------------- 4: a raw header is data
def test_a_raw_header_line_cannot_exclude_a_trial(tmp_path, trial):
    from headsway.adapters.plain import call
    from headsway.adapters.stages.angles import angles
    from headsway.adapters.stages.ingest import ingest

    meta = {"excluded": "no", "stage": "x", **trial.meta}
    raw = _write(tmp_path / "r.tsv.gz", trial, meta=meta)
    uni, ang = tmp_path / "u.tsv.gz", tmp_path / "a.tsv.gz"
    call(ingest, str(raw), str(uni), str(tmp_path / "q.json"), raw_format={}, ingest={}, meta={})
    assert read_exclusion(uni) is None
    call(angles, str(uni), str(ang), stimulus={}, amplitude_deg=1.0, meta={})
    assert read_exclusion(ang) is None
    # an exclusion record is exactly that: two lines, nothing after
    rec = tmp_path / "x.tsv.gz"
    write_exclusion(rec, "ingest", "a reason")
    assert read_exclusion(rec) == ("ingest", "a reason")


# ----------------------------------------------------------------- 5, 10, 13: names
def test_names_that_differ_only_in_case_are_refused(tmp_path):
    with pytest.raises(hcfg.ConfigError, match="'healthy' and 'Healthy' differ only in case"):
        hcfg.cohorts({"healthy": {"synthetic": {}}, "Healthy": {"synthetic": {}}})
    with pytest.raises(hcfg.ConfigError, match="'ii' and 'II' differ only in case"):
        hcfg.variants({"ii": {"theta_fs_deg_s": 0.065}, "II": {"theta_fs_deg_s": 0.0}})
    (tmp_path / "a.tsv").write_text("x")
    sheet = tmp_path / "trials.tsv"
    sheet.write_text(SHEET_HEAD + "S01\tEO\t1\ta.tsv\t1\t\ns01\tEC\t1\ta.tsv\t1\t\n")
    with pytest.raises(ValueError, match=r"trials\.tsv:3: subject 's01' .*'S01' of row 2"):
        read_sample_sheet(sheet)


@pytest.mark.parametrize("name", ["ii.ci", "ii.CONTRASTS", "x.subjects", "report.tsv", "f.png"])
def test_a_name_that_collides_with_the_projects_file_suffixes_is_refused(name):
    with pytest.raises(hcfg.ConfigError, match="ends in"):
        hcfg.variants({"ii": {"theta_fs_deg_s": 0.065}, name: {"theta_fs_deg_s": 0.0}})
    with pytest.raises(hcfg.ConfigError, match="ends in"):
        hcfg.cohorts({name: {"synthetic": {}}})


def test_a_long_name_is_refused_at_start_up(tmp_path):
    from headsway.formats.names import MAX_NAME_LENGTH

    (tmp_path / "a.tsv").write_text("x")
    sheet = tmp_path / "trials.tsv"
    long = "S" * 245
    sheet.write_text(SHEET_HEAD + f"{long}\tEO\t1\ta.tsv\t1\t\n")
    with pytest.raises(ValueError, match=rf"trials\.tsv:2: subject .* {MAX_NAME_LENGTH} char"):
        read_sample_sheet(sheet)
    with pytest.raises(hcfg.ConfigError, match=f"at most {MAX_NAME_LENGTH}"):
        hcfg.cohorts({"c" * (MAX_NAME_LENGTH + 1): {"synthetic": {}}})
    # the longest allowed name makes file names well within the file systems' 255 bytes
    sheet.write_text(SHEET_HEAD + f"{'S' * MAX_NAME_LENGTH}\tEO\t0.123456789\ta.tsv\t99999\t\n")
    (row,) = read_sample_sheet(sheet)
    assert len(f".{row.trial_id}.tsv.gz.host-with-a-long-name.4194304.abcdefgh.tmp") < 200


# ----------------------------------------------------------------- 6: overflow
def test_an_overflow_in_the_unit_conversion_is_a_data_error_naming_the_channel(tmp_path, trial):
    p = _write(tmp_path / "m.tsv", trial, meta={**trial.meta, "units": "m"},
               markers=trial.markers_mm / 1000.0)  # fmt: skip
    lines = p.read_text().split("\n")
    head = next(i for i, ln in enumerate(lines) if ln.startswith("time_s"))
    cols = lines[head].split("\t")
    k = cols.index("m4_y")
    for j, v in ((head + 50, "1e307"), (head + 60, "nan")):
        cells = lines[j].split("\t")
        cells[k] = v
        lines[j] = "\t".join(cells)
    p.write_text("\n".join(lines))
    with pytest.raises(ValueError, match=rf"m\.tsv:{head + 51}: column m4_y: 1e\+307 m .*mm"):
        read_raw_trial(p)


def test_gaps_are_every_non_finite_value():
    from headsway.data.ingest import _channel_gaps

    t = np.arange(10) / 100
    x = np.ones(10)
    x[3], x[6] = np.inf, np.nan
    assert [g[:2] for g in _channel_gaps(t, x)] == [(3, 4), (6, 7)]


def test_a_head_markers_column_exchanged_with_a_knee_markers_is_a_quality_failure(tmp_path, trial):
    """Found by the damage property test this session: marker 2's x and marker 9's x
    names exchanged passed every check (heights, lengths, leans) with the head FRF 90%
    off; the head markers no longer keep their distances."""
    from headsway.data.ingest import QualityError, ingest

    p = _write(tmp_path / "x.tsv", trial)
    lines = p.read_text().split("\n")
    h = next(i for i, ln in enumerate(lines) if ln.startswith("time_s"))
    lines[h] = lines[h].replace("m2_x", "TMP").replace("m9_x", "m2_x").replace("TMP", "m9_x")
    p.write_text("\n".join(lines))
    with pytest.raises(QualityError, match=r"head markers 1 and 2 do not move as one rigid"):
        ingest(read_raw_trial(p))
    ingest(read_raw_trial(_write(tmp_path / "ok.tsv", trial)))  # the undamaged file passes


# ----------------------------------------------------------------- 7, 11: headsway stage
def _stage(argv, capsys):
    from headsway.adapters.runner import main

    rc = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    return rc, err[1:]  # the first line is the command line


@pytest.fixture
def stage_files(tmp_path, trial):
    raw = _write(tmp_path / "raw.tsv.gz", trial)
    return tmp_path, raw


@pytest.mark.parametrize("target", ["input", "symlink", "fifo", "device", "directory"])
def test_the_stage_command_refuses_outputs_onto_inputs_links_pipes_and_devices(
    stage_files, capsys, target
):
    d, raw = stage_files
    before = raw.read_bytes()
    out = {
        "input": raw,
        "symlink": d / "link.tsv.gz",
        "fifo": d / "fifo.tsv.gz",
        "device": d / "null",  # a device of its own: a regression must not replace /dev/null
        "directory": d / "adir",
    }[target]
    if target == "symlink":
        (d / "elsewhere.tsv.gz").write_text("keep")
        out.symlink_to(d / "elsewhere.tsv.gz")
    elif target == "fifo":
        os.mkfifo(out)
    elif target == "directory":
        out.mkdir()
    elif target == "device":
        import stat

        try:
            os.mknod(out, stat.S_IFCHR | 0o666, os.makedev(1, 3))
        except PermissionError:
            pytest.skip("no permission to make a device node here")
    args = json.dumps({"raw_path": str(raw), "raw_format": {}, "ingest": {}, "meta": {}})
    rc, err = _stage(["ingest", args, f"out_uniform={out}", f"out_quality={d / 'q.json'}"], capsys)
    assert rc == 2 and len(err) == 1, err
    assert str(out) in err[0]
    assert raw.read_bytes() == before
    assert not (d / "q.json").exists()
    if target == "symlink":
        assert out.is_symlink() and (d / "elsewhere.tsv.gz").read_text() == "keep"
    if target == "fifo":
        assert out.is_fifo()
    if target == "device":
        assert out.is_char_device()


@pytest.mark.parametrize("kind", ["deep", "large"])
def test_the_stage_arguments_have_a_depth_and_size_limit(tmp_path, capsys, kind):
    from headsway.adapters.runner import MAX_ARGUMENT_BYTES, MAX_JSON_DEPTH

    text = (
        "[" * 200_000 + "]" * 200_000
        if kind == "deep"
        else '{"a": "' + "x" * (MAX_ARGUMENT_BYTES + 1) + '"}'
    )
    f = tmp_path / "args.json"
    f.write_text(text)
    rc, err = _stage(["frf", f"@{f}"], capsys)
    assert rc == 2 and len(err) == 1, err
    says = f"nested deeper than {MAX_JSON_DEPTH}" if kind == "deep" else "larger than"
    assert says in err[0] and "Traceback" not in err[0]


# ----------------------------------------------------------------- 8: resources
@pytest.mark.parametrize(
    "section,entry,value",
    [
        ("frf_statistics", "resamples", 1_000_000_000),
        ("fit", "n_starts", 1_000_000_000),
        ("fit", "max_evals_start", 10**9),
        ("fit", "td_substeps", 10**6),
        ("ingest", "fs_hz", 1e9),
        ("stimulus", "command_fs_hz", 1e7),
        ("stimulus", "n_cycles", 10**6),
    ],
)
def test_settings_that_could_exhaust_memory_or_time_are_refused(section, entry, value):
    with pytest.raises(hcfg.ConfigError, match=rf"config key {section}.*{entry}.*at most"):
        hcfg.settings({section: {entry: value}})


def test_a_synthetic_cohort_too_large_to_make_is_refused():
    with pytest.raises(hcfg.ConfigError, match=r"n_subjects .* at most"):
        hcfg.cohorts({"c": {"synthetic": {"n_subjects": 10**8}}})


# ----------------------------------------------------------------- 12, 15: sheets
@pytest.mark.parametrize(
    "value,excluded",
    [("", ""), ("no", ""), ("No", ""), ("false", ""), ("0", ""), ("FALSE", ""),
     ("yes", "yes"), ("true", "yes"), ("1", "yes"), ("fell asleep", "fell asleep")],
)  # fmt: skip
def test_exclude_is_a_boolean_or_a_reason(tmp_path, value, excluded):
    (tmp_path / "a.tsv").write_text("x")
    sheet = tmp_path / "trials.tsv"
    sheet.write_text(SHEET_HEAD + f"S01\tEO\t1\ta.tsv\t1\t{value}\n")
    (row,) = read_sample_sheet(sheet)
    assert row.exclude == excluded


def test_a_symlinked_data_folder_below_the_sheet_is_accepted(tmp_path):
    store = tmp_path / "store"
    store.mkdir()
    (store / "a.tsv").write_text("x")
    lab = tmp_path / "lab"
    lab.mkdir()
    (lab / "raw").symlink_to(store)
    sheet = lab / "trials.tsv"
    sheet.write_text(SHEET_HEAD + "S01\tEO\t1\traw/a.tsv\t1\t\n")
    (row,) = read_sample_sheet(sheet)
    assert row.path == lab / "raw" / "a.tsv"  # the path as given, not where the link points
    # a real escape is still refused
    sheet.write_text(SHEET_HEAD + "S01\tEO\t1\traw/../../store/a.tsv\t1\t\n")
    with pytest.raises(ValueError, match="outside the sample sheet's folder"):
        read_sample_sheet(sheet)


# ----------------------------------------------------------------- 14: the tools
@pytest.mark.parametrize(
    "argv,says",
    [
        (["frf", "--stimulus", "{d}/s.csv", "--response", "{d}/s.csv", "--onset-s", "nan",
          "-o", "{d}/o.tsv"], "--onset-s must be a finite time"),
        (["frf", "--stimulus", "{d}/s.csv", "--response", "{d}/s.csv", "--onset-s", "inf",
          "-o", "{d}/o.tsv"], "--onset-s must be a finite time"),
        (["frf", "--stimulus", "{d}/s.csv", "--response", "{d}/s.csv", "--onset-s", "1e9",
          "-o", "{d}/o.tsv"], "--onset-s"),
        (["fit", "--trial", "{d}/s.csv", "--starts", "1000000000", "-o", "{d}/f.json"],
         "--starts must be"),
        (["fit", "--trial", "/dev/zero", "-o", "{d}/f.json"], "/dev/zero: not a regular file"),
        (["frf", "--stimulus", "/dev/zero", "--response", "{d}/s.csv", "-o", "{d}/o.tsv"],
         "/dev/zero: not a regular file"),
    ],
)  # fmt: skip
def test_the_tools_refuse_non_finite_onsets_endless_starts_and_devices(tmp_path, argv, says):
    from headsway.adapters.cli import main

    assert main(["prts", "-o", str(tmp_path / "s.csv")]) == 0
    argv = [a.format(d=tmp_path) for a in argv]
    r = subprocess.run(
        [sys.executable, "-c", "import sys; from headsway.adapters.cli import main; "
         "sys.exit(main(sys.argv[1:]))", *argv],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1 and says in err[0], err
    assert not (tmp_path / "o.tsv").exists() and not (tmp_path / "f.json").exists()


# ----------------------------------------------------------------- 16, 18, 20: writes
def test_an_io_error_names_its_path(tmp_path):
    """A full disk (here: a file-size limit, the same failure of write(2)) names the file
    being written, and leaves neither the output nor a temporary file."""
    out = tmp_path / "o.csv"

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))

    r = subprocess.run(
        [sys.executable, "-c", "import sys; from headsway.adapters.cli import main; "
         "sys.exit(main(sys.argv[1:]))", "prts", "-o", str(out)],
        capture_output=True, text=True, preexec_fn=limit, timeout=60,
    )  # fmt: skip
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1, err
    assert "File too large" in err[0] and str(out) in err[0], err
    assert list(tmp_path.iterdir()) == []


def test_a_killed_writers_temporary_file_is_removed_by_the_next_write(tmp_path):
    out = tmp_path / "o.json"
    code = (
        "import os, sys, time\n"
        "from headsway.formats.files import atomic_write\n"
        "with atomic_write(sys.argv[1]) as f:\n"
        "    f.write('partial'); f.flush(); print('writing', flush=True); time.sleep(60)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "writing"
    tmps = list(tmp_path.glob(".o.json.*.tmp"))
    assert len(tmps) == 1
    # a live writer's temporary file is left alone by another write of the same output
    with atomic_write(out) as f:
        f.write("{}")
    assert tmps[0].exists()
    p.kill()
    p.wait()
    assert tmps[0].exists()  # killed: nothing removed it
    with atomic_write(out) as f:
        f.write("{}\n")
    assert not tmps[0].exists() and out.read_text() == "{}\n"
    assert [q.name for q in tmp_path.iterdir()] == ["o.json"]


def test_atomic_writes_reach_the_disk_before_and_after_the_rename(tmp_path, monkeypatch):
    synced = []
    real = os.fsync

    def fsync(fd):
        synced.append(os.readlink(f"/proc/self/fd/{fd}"))
        real(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    for name in ("a.tsv", "b.tsv.gz"):
        with atomic_write(tmp_path / name) as f:
            f.write("x\n")
    assert len(synced) == 4
    assert Path(synced[0]).name.startswith(".a.tsv.") and Path(synced[1]) == tmp_path
    assert Path(synced[2]).name.startswith(".b.tsv.gz.") and Path(synced[3]) == tmp_path
    assert gzip.decompress((tmp_path / "b.tsv.gz").read_bytes()) == b"x\n"


# ----------------------------------------------------------------- 19: messages
def test_a_time_column_in_minutes_gets_a_unit_hint(tmp_path, trial):
    """At 100 Hz a minutes column reads as a 1 s record at 6000 Hz (both possible in
    seconds): the trial is excluded as too short, and the reason names the unit; at a
    rate no system records (200 Hz in minutes: 12 kHz) it is a unit error."""
    from headsway.data.ingest import DataError, QualityError, ingest

    p = _write(tmp_path / "min.tsv.gz", trial, t=trial.t_raw_s / 60.0)
    with pytest.raises(QualityError, match=r"min\.tsv\.gz: the record lasts 1\.0\d* s, too short "
                       r".*look like minutes \(6\d(\.\d+)? s at (99\.\d+|100) Hz\)"):  # fmt: skip
        ingest(read_raw_trial(p))
    p = _write(tmp_path / "min.tsv.gz", trial, t=np.arange(trial.t_raw_s.size) / 200.0 / 60.0)
    with pytest.raises(DataError, match=r"not in seconds \(time in minutes\?\)"):
        ingest(read_raw_trial(p))


def test_numbers_in_messages_print_plainly(tmp_path, trial):
    t = trial.t_raw_s.copy()
    t[100] = t[99] - 0.01
    p = _write(tmp_path / "back.tsv", trial, t=t)
    with pytest.raises(ValueError) as e:
        read_raw_trial(p)
    assert "np.float64" not in str(e.value) and "time_s does not increase" in str(e.value)
    assert f"{t[99]:.6f}" in str(e.value)


# ----------------------------------------------------------------- 3: content decides
def test_the_data_hash_cache_follows_content_not_dates(tmp_path, trial):
    """A file replaced by other content of the same size with its old modification time
    (cp -p, tar x, rsync -a) gets its new fingerprint; a touched, unchanged file keeps its
    own; a warm cache reads no file."""
    from headsway.formats.provenance import data_fingerprints

    a = _write(tmp_path / "a.tsv", trial)
    cache = tmp_path / "cache" / "hashes.tsv"
    calls = []

    def counted(p):
        calls.append(p)
        return fingerprint(p)

    f1 = data_fingerprints([a], cache, compute=counted)[str(a)]
    assert f1 == fingerprint(a) and len(calls) == 1
    assert data_fingerprints([a], cache, compute=counted)[str(a)] == f1 and len(calls) == 1
    st = a.stat()
    text = a.read_text()
    head = text.index("\ntime_s")
    j = text.index("\n", head + 1) + 1  # first data row: change one digit, same size
    k = j + text[j:].index("1")
    a.write_text(text[:k] + "2" + text[k + 1 :])
    os.utime(a, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert a.stat().st_size == st.st_size and a.stat().st_mtime_ns == st.st_mtime_ns
    f2 = data_fingerprints([a], cache, compute=counted)[str(a)]
    assert f2 != f1 and f2 == fingerprint(a) and len(calls) == 2
    os.utime(a)  # touched, unchanged
    assert data_fingerprints([a], cache, compute=counted)[str(a)] == f2
