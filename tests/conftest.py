"""Shared fixtures: the lab's reference data and synthetic trials with known truth."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).parent / "data"
#: Folders of a checkout that are not its files: runs, environments, caches.
NOT_SOURCES = frozenset({".git", "results", ".snakemake", ".venv", ".venv-ci", "__pycache__",
                         ".pytest_cache", ".hypothesis", ".ruff_cache"})  # fmt: skip
sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture(scope="session")
def comtest():
    """The lab fixture (tests/data/comtest, see its README for attribution)."""
    import yaml

    d = DATA / "comtest"
    stim = np.loadtxt(d / "prtsShort_1.csv", delimiter=",")
    resp = np.loadtxt(d / "com_PRTS_Sample_np_PF_110208_a1_1_c_z.csv", delimiter=",", skiprows=1)
    frf = yaml.safe_load((d / "pi_prts_frf.yaml").read_text())
    H = np.array([complex(v.replace(" ", "")) for v in frf["value"]])
    return {"dir": d, "stimulus": stim[:, 1], "time": stim[:, 0], "response": resp[:, 1], "H": H}
