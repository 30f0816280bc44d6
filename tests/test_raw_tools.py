"""``headsway check`` and ``headsway angles`` (headsway.adapters.raw_tools): one raw trial
read as the workflow reads it, against the generator's file and the damage tests' own
verdicts; the command's version and help."""

from __future__ import annotations

import argparse
import gzip
import importlib.metadata
import re
import subprocess
import sys

import numpy as np
import pytest

from headsway.adapters import tools
from headsway.adapters.cli import main
from headsway.data.ingest import IngestSettings, ingest
from headsway.data.raw import read_raw_trial, write_raw_trial
from headsway.formats.angles_table import read_angles_table
from headsway.twin.cohort import synthetic_raw_trial
from headsway.twin.spec import CohortSpec
from test_damage import KINDS, _angles, _damage

AMP = 1.0


@pytest.fixture(scope="module")
def raw(tmp_path_factory):
    rt = synthetic_raw_trial(CohortSpec(n_subjects=1, seed=77), 0, "EC", AMP)
    p = tmp_path_factory.mktemp("raw") / "S01_EC_1_1.tsv.gz"
    write_raw_trial(p, rt.t_raw_s, rt.platform_deg, rt.markers_mm, rt.meta, rt.command_deg)
    return p, rt


def test_check_of_a_good_file_prints_what_it_found(raw, capsys):
    p, rt = raw
    assert main(["check", str(p)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"{p}: ok"
    text = "\n".join(out)
    assert "markers: 9 (head m1-m3, chest m4-m6, hip m7, knee m8-m9)" in text
    # the numbers of the file itself: its rows, its rate, its duration and amplitude
    n = rt.t_raw_s.size
    rate = (n - 1) / (rt.t_raw_s[-1] - rt.t_raw_s[0])
    samples = next(ln for ln in out if ln.strip().startswith("samples:"))
    assert samples.split()[1] == str(n) and f"at {rate:.2f} Hz" in samples
    _, q = ingest(read_raw_trial(p), IngestSettings())
    assert f"{q.duration_s:.2f} s" in samples
    platform = next(ln for ln in out if ln.strip().startswith("platform:"))
    pp = float(platform.split()[1])
    track = rt.platform_deg[np.isfinite(rt.platform_deg)]
    assert abs(pp - np.ptp(track)) < 0.01 and "stimulus 1 deg" in platform
    assert f"legs {q.leg_length_m:.3f} m, trunk {q.trunk_length_m:.3f} m" in text


def _words(text: str) -> str:
    return re.sub(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?", "#", text)


def _check_cases(seeds):
    return [(k, s) for k in KINDS for s in seeds]


def _check_agrees_with_the_damage_verdict(raw, tmp_path, capsys, kind, seed):
    """A damaged file the workflow's reader refuses (the damage tests' verdict) is refused
    by ``check`` with that reason; one it reads, ``check`` reads (or refuses for the one
    thing it reads that the damage tests give: the header's amplitude)."""
    p, _ = raw
    bad = tmp_path / f"{kind}_{seed}.tsv"
    bad.write_bytes(_damage(gzip.decompress(p.read_bytes()), kind, seed))
    try:
        _angles(bad)
        reason = None
    except ValueError as exc:
        reason = str(exc)
    status = main(["check", str(bad)])
    out = capsys.readouterr().out
    if reason is not None:
        assert status == 2, (kind, seed, reason)
        # the same reason; its numbers may differ in a last digit (the workflow's ingested
        # file keeps 6 decimals, the damage tests' reader does not round)
        assert f"{bad}: refused: " in out and _words(reason) in _words(out), (kind, seed, out)
    elif status != 0:
        assert "amplitude_deg" in out, (kind, seed, out)
    else:
        assert out.startswith(f"{bad}: ok")


@pytest.mark.parametrize(("kind", "seed"), _check_cases([3]))
def test_check_refuses_each_damage_with_its_reason(raw, tmp_path, capsys, kind, seed):
    _check_agrees_with_the_damage_verdict(raw, tmp_path, capsys, kind, seed)


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "seed"), _check_cases(range(10, 16)))
def test_check_agrees_with_the_damage_tests_more_seeds(raw, tmp_path, capsys, kind, seed):
    _check_agrees_with_the_damage_verdict(raw, tmp_path, capsys, kind, seed)


def test_check_goes_on_after_a_refused_file_and_exits_2(raw, tmp_path, capsys):
    p, _ = raw
    assert main(["check", str(tmp_path / "none.tsv"), str(p)]) == 2
    cap = capsys.readouterr()
    assert f"{tmp_path / 'none.tsv'}: refused:" in cap.out and f"{p}: ok" in cap.out
    assert "1 of 2 file(s) refused" in cap.err


def test_the_amplitude_comes_from_the_header_or_the_option_never_both_differing(
    raw, tmp_path, capsys
):
    p, rt = raw
    meta = {k: v for k, v in rt.meta.items() if k != "amplitude_deg"}
    bare = tmp_path / "bare.tsv"
    write_raw_trial(bare, rt.t_raw_s, rt.platform_deg, rt.markers_mm, meta, rt.command_deg)
    assert main(["check", str(bare)]) == 2
    assert "no amplitude_deg in its header; give --amplitude-deg" in capsys.readouterr().out
    assert main(["check", str(bare), "--amplitude-deg", "1"]) == 0
    capsys.readouterr()
    assert main(["check", str(p), "--amplitude-deg", "0.5"]) == 2
    assert "header says amplitude_deg 1, --amplitude-deg 0.5" in capsys.readouterr().out
    # the platform track is checked against the amplitude, as in the workflow
    assert main(["check", str(bare), "--amplitude-deg", "2"]) == 2
    assert "refused" in capsys.readouterr().out


def test_angles_writes_the_table_of_the_ingested_trial(raw, tmp_path):
    p, rt = raw
    out = tmp_path / "angles.tsv.gz"
    assert main(["angles", str(p), "-o", str(out)]) == 0
    tab = read_angles_table(out)
    assert float(tab.meta["amplitude_deg"]) == AMP
    assert tab.meta["subject"] == rt.meta["subject"] and tab.meta["vision"] == "EC"
    ref = _angles(p)  # the reader, ingestion and alignment in memory (no uniform file)
    assert abs(float(tab.meta["onset_s"]) - ref.meta["onset_s"]) < 1e-4
    for col in ("legs_deg", "trunk_deg", "head_deg"):
        # the workflow's uniform file keeps 6 decimals of a mm: the angles agree to that
        np.testing.assert_allclose(tab.columns[col], ref.columns[col], atol=1e-5)


def test_fit_and_frf_of_a_raw_file_say_which_command_comes_first(raw, tmp_path, capsys):
    p, _ = raw
    assert main(["fit", "--trial", str(p), "-o", str(tmp_path / "f.json")]) == 2
    err = capsys.readouterr().err
    assert f"run 'headsway angles {p} -o ANGLES.tsv.gz' first" in err
    assert not (tmp_path / "f.json").exists()
    stim = tmp_path / "s.csv"
    assert main(["prts", "-o", str(stim)]) == 0
    assert (
        main(["frf", "--stimulus", str(stim), "--response", str(p), "-o", str(tmp_path / "r")]) == 2
    )
    assert "headsway angles" in capsys.readouterr().err


def test_version_is_the_installed_distributions():
    r = subprocess.run([sys.executable, "-m", "headsway", "--version"], capture_output=True,
                       text=True, timeout=60)  # fmt: skip
    assert r.returncode == 0
    assert r.stdout.strip() == f"headsway {importlib.metadata.version('headsway')}"


def test_every_option_of_every_command_has_help():
    parser = tools._parser()
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    missing = []
    for name, sub in subs.choices.items():
        for action in sub._actions:
            if not isinstance(action, argparse._HelpAction) and not action.help:
                missing.append(f"{name} {'/'.join(action.option_strings) or action.dest}")
    assert missing == []
    assert {"check", "angles", "prts", "frf", "fit", "stage"} <= set(subs.choices)
