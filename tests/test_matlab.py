"""MATLAB files (headsway.formats.matlab): a row table as a struct of columns, read back
by scipy.io.loadmat as the lab's MATLAB reads it; the same bytes on every write."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io as sio

from headsway.formats import matlab
from headsway.formats.matlab import field_name, table_struct, write_mat

ROWS = [
    {"subject": "007", "K_P": "1.5", "converged": "true", "at_bound": "", "x": ""},
    {"subject": "S02", "K_P": "2.25e-3", "converged": "false", "at_bound": "K_PD delay_s",
     "x": "-inf"},
]  # fmt: skip
COLUMNS = ("subject", "K_P", "converged", "at_bound", "x")


def test_a_table_reads_back_column_by_column(tmp_path):
    p = tmp_path / "t.mat"
    write_mat(p, {"t": table_struct(ROWS, COLUMNS), "name": "c1"}, "test")
    m = sio.loadmat(p, simplify_cells=True)
    t = m["t"]
    assert list(t) == list(COLUMNS) and m["name"] == "c1"
    assert list(t["subject"]) == ["007", "S02"]  # a name stays a name
    np.testing.assert_array_equal(t["K_P"], [1.5, 2.25e-3])
    assert list(t["converged"]) == [True, False]
    assert [str(x) if np.size(x) else "" for x in t["at_bound"]] == ["", "K_PD delay_s"]
    assert np.isnan(t["x"][0]) and t["x"][1] == -np.inf  # an empty number is NaN


def test_names_become_fields():
    assert field_name("ii_ht") == "ii_ht"
    assert field_name("my-variant.2") == "my_variant_2"
    assert field_name("2024") == "x_2024"


def test_the_same_content_is_the_same_bytes_whatever_the_time(tmp_path, monkeypatch):
    """scipy writes the time into the header text; the writer names itself instead."""
    out = []
    for i, stamp in enumerate(["Mon Jan  1 00:00:00 2024", "Tue Dec 31 23:59:59 2030"]):
        monkeypatch.setattr("time.asctime", lambda *a, s=stamp: s)
        p = tmp_path / f"{i}.mat"
        write_mat(p, {"t": table_struct(ROWS, COLUMNS)}, "cohort c, written by headsway")
        out.append(p.read_bytes())
    assert out[0] == out[1]
    assert out[0].startswith(b"MATLAB 5.0 MAT-file, cohort c, written by headsway ")
    with pytest.raises(ValueError, match="longer than 116"):
        write_mat(tmp_path / "x.mat", {}, "x" * 100)
    assert not (tmp_path / "x.mat").exists()
    assert matlab.TEXT_COLUMNS >= {"subject", "vision"}
