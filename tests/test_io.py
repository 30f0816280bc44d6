"""Angles table and two-column CSV: round trips, atomic writes, named errors."""

import gzip

import numpy as np
import pytest

from headsway.formats.angles_table import read_angles_table, write_angles_table
from headsway.formats.files import atomic_write
from headsway.formats.two_column import read_two_column_csv


def _cols(n=50, fs=100.0):
    t = np.arange(n) / fs
    return {
        "time_s": t,
        "stimulus_deg": np.sin(t),
        "legs_deg": t * 0.1,
        "trunk_deg": t * 0.2,
        "head_deg": np.cos(t) / 3,
        "platform_deg": np.sin(t) * 0.99,
    }


@pytest.mark.parametrize("name", ["a.tsv", "a.tsv.gz"])
def test_angles_table_round_trip_is_exact(tmp_path, name):
    cols = _cols()
    meta = {"fs_hz": 100.0, "amplitude_deg": 0.5, "subject": "S07", "onset_s": 0.123456789}
    p = tmp_path / name
    write_angles_table(p, meta, cols)
    tab = read_angles_table(p)
    for k, v in cols.items():
        np.testing.assert_array_equal(tab[k], v)
    assert tab.meta["subject"] == "S07" and tab.onset_s() == 0.123456789
    # byte-identical on a rewrite (gzip without a time stamp)
    first = p.read_bytes()
    write_angles_table(p, meta, cols)
    assert p.read_bytes() == first
    if name.endswith(".gz"):
        assert gzip.decompress(first).startswith(b"# fs_hz: 100.0\n")


def test_onset_defaults_to_the_sample_before_the_first_nonzero_stimulus(tmp_path):
    cols = _cols()
    cols["stimulus_deg"] = np.where(np.arange(50) >= 20, 1.0, 0.0)
    p = tmp_path / "a.tsv"
    write_angles_table(p, {"fs_hz": 100.0, "amplitude_deg": 1.0}, cols)
    assert read_angles_table(p).onset_s() == pytest.approx(0.19)


@pytest.mark.parametrize(
    "mutate,match",
    [
        (lambda s: s.replace("# fs_hz: 100.0\n", ""), "fs_hz"),
        (lambda s: s.replace("head_deg", "nose_deg"), "missing column"),
        (lambda s: s.replace("0.01\t", "0.001\t", 1), "does not increase|not uniform"),
        (lambda s: s.rsplit("\n", 3)[0] + "\n1.0\tnan\t0\t0\t0\t0\n", "NaN"),
        (lambda s: s.rsplit("\n", 3)[0] + "\n1.0\t0\t0\n", "fields"),
        (lambda s: s.replace("# fs_hz: 100.0", "# fs_hz: fast"), "not a number"),
    ],
)
def test_bad_tables_name_the_file_and_problem(tmp_path, mutate, match):
    p = tmp_path / "a.tsv"
    write_angles_table(p, {"fs_hz": 100.0, "amplitude_deg": 1.0}, _cols())
    p.write_text(mutate(p.read_text()))
    with pytest.raises(ValueError, match=match) as e:
        read_angles_table(p)
    assert str(p) in str(e.value)


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    p = tmp_path / "out.tsv"
    with pytest.raises(RuntimeError), atomic_write(p) as f:
        f.write("partial")
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="NaN"):
        cols = _cols()
        cols["head_deg"][3] = np.nan
        write_angles_table(p, {"fs_hz": 100.0, "amplitude_deg": 1.0}, cols)
    assert list(tmp_path.iterdir()) == []


def test_two_column_csv(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("time,value\n0.0,1.5\n0.01 , 2.5 \n")
    t, v = read_two_column_csv(p)
    assert t.tolist() == [0.0, 0.01] and v.tolist() == [1.5, 2.5]
    p.write_text("0,1\n0.01,abc\n")
    with pytest.raises(ValueError, match=r"x.csv:2: non-numeric"):
        read_two_column_csv(p)
    p.write_text("0,1\n0.01,2,3\n")
    with pytest.raises(ValueError, match=r"x.csv:2: expected 2"):
        read_two_column_csv(p)


def test_outputs_get_the_usual_permissions(tmp_path):
    import os
    import stat

    p = tmp_path / "x.tsv"
    with atomic_write(p) as f:
        f.write("x")
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~umask
