"""envs/headsway.yaml pins every runtime dependency of pyproject.toml, at a version that
satisfies its lower bound, and nothing the package does not declare."""

import re
import tomllib
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
CONDA_NAMES = {"pyyaml": "pyyaml"}


def _v(s: str) -> tuple[int, ...]:
    return tuple(int(x) for x in re.findall(r"\d+", s)[:3])


def test_conda_env_pins_the_declared_dependencies():
    deps = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]
    lower = {}
    for d in deps:
        m = re.match(r"([A-Za-z0-9_.-]+)\s*>=\s*([0-9.]+)", d)
        assert m, f"dependency {d!r} should give a lower bound"
        lower[m.group(1).lower()] = _v(m.group(2))
    env = yaml.safe_load((REPO / "envs/headsway.yaml").read_text())
    pinned = {}
    for d in env["dependencies"]:
        if isinstance(d, str) and "=" in d:
            name, ver = d.split("=", 1)
            pinned[name.lower()] = _v(ver)
    assert "python" in pinned
    for name, lo in lower.items():
        conda = CONDA_NAMES.get(name, name)
        assert conda in pinned, f"{name} is not pinned in envs/headsway.yaml"
        assert pinned[conda] >= lo, f"{name} pinned below pyproject's bound"
    extra = set(pinned) - {CONDA_NAMES.get(n, n) for n in lower} - {"python", "pip"}
    assert not extra, f"envs/headsway.yaml pins undeclared packages {extra}"
    assert any(isinstance(d, dict) and "pip" in d for d in env["dependencies"])


def test_the_licence_file_is_the_declared_licence():
    meta = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    text = (REPO / "LICENSE").read_text()
    assert meta["license"] == "MIT" and text.startswith("MIT License")
    assert meta["license-files"] == ["LICENSE"]


def test_the_version_has_one_place():
    """The distribution's version is the package's ``__version__`` (pyproject reads it)."""
    import importlib.metadata

    import headsway

    meta = tomllib.loads((REPO / "pyproject.toml").read_text())
    assert "version" not in meta["project"] and meta["project"]["dynamic"] == ["version"]
    assert meta["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "headsway.__version__"}
    assert importlib.metadata.version("headsway") == headsway.__version__
