"""The stage functions of the workflow (headsway.adapters.stages): they take settings
objects, converted once from the rules' plain data by their annotations
(headsway.adapters.plain.from_plain), each keyword named after its config section; the
stage modules import at the top and build nothing themselves."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import pkgutil
import types
import typing
from importlib import import_module
from pathlib import Path

import pytest

from headsway.adapters import config as hcfg
from headsway.adapters import stages
from headsway.adapters.plain import ConfigError, call, from_plain
from headsway.experiment.design import Design
from headsway.model.variants import Variants
from headsway.twin.spec import CohortSpec

REPO = Path(__file__).resolve().parents[1]
ADAPTERS = REPO / "src" / "headsway" / "adapters"
NAMES = sorted(m.name for m in pkgutil.iter_modules(stages.__path__) if m.name != "common")
DEFAULT = hcfg.settings(hcfg.load_yaml(REPO / "config.yaml"))


def _stage(name):
    return getattr(import_module(f"{stages.__name__}.{name}"), name)


def _settings_params(fn):
    """(parameter, annotated class) of every settings argument of a stage."""
    hints = typing.get_type_hints(fn)
    out = []
    for p in inspect.signature(fn).parameters:
        h = hints.get(p)
        if typing.get_origin(h) in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(h) if a is not type(None)]
            h = args[0] if len(args) == 1 else None
        if isinstance(h, type) and (dataclasses.is_dataclass(h) or hasattr(h, "from_mapping")):
            out.append((p, h))
    return out


def test_there_is_a_module_per_rule_and_it_holds_the_rules_function():
    rules = set()
    for f in (REPO / "workflow" / "rules").glob("*.smk"):
        rules |= {ln.split()[1].rstrip(":") for ln in f.read_text().splitlines()
                  if ln.startswith("rule ")}  # fmt: skip
    assert set(NAMES) <= rules, set(NAMES) - rules
    assert len(NAMES) >= 24
    for name in NAMES:
        assert callable(_stage(name)), name


@pytest.mark.parametrize("name", NAMES)
def test_every_settings_argument_converts_from_its_plain_form(name):
    """The plain form the workflow passes (every key filled in) becomes the run's own
    settings object; the keyword is the config section's name (``synthetic`` for a
    cohort's generator settings, ``settings`` for the whole config of the report)."""
    fn = _stage(name)
    params = _settings_params(fn)
    for p, cls in params:
        if cls is Variants:
            assert p == "variants", (name, p)
            plain, want = DEFAULT.plain("variants"), DEFAULT.variants
        elif cls is CohortSpec:
            assert p == "synthetic", (name, p)
            want = CohortSpec.from_mapping({"n_subjects": 3, "seed": 5, "preset": "clean"})
            plain = hcfg.section("synthetic", want)
        elif cls is hcfg.Settings:
            assert p == "settings", (name, p)
            plain, want = hcfg.load_yaml(REPO / "config.yaml"), DEFAULT
        elif cls is Design:  # a cohort's design, from its sample sheet
            assert p == "design", (name, p)
            plain, want = (
                {"visions": ["EC"], "amplitudes_deg": [0.5, 1]},
                Design(("EC",), (0.5, 1.0)),
            )
        else:
            assert p in hcfg.SECTIONS and isinstance(getattr(DEFAULT, p), cls), (name, p, cls)
            plain, want = DEFAULT.plain(p), getattr(DEFAULT, p)
        got = from_plain(fn, {p: plain})[p]
        assert type(got) is type(want) and got == want, (name, p)
        # an object passes as it is
        assert from_plain(fn, {p: want})[p] is want
    if name not in (
        "collect_recovery",
        "excluded",
        "export",
        "figure_errors",
        "figure_frf",
        "figure_frf_between",
        "figure_population",
        "figures_trials",
        "angles",
    ):
        assert params, f"stage {name} takes no settings"  # fmt: skip


def test_a_wrong_plain_setting_is_named_and_the_rest_pass_untouched():
    fit = _stage("fit")
    with pytest.raises(ConfigError, match=r"config key fit: unknown entr.*n_start"):
        from_plain(fit, {"fit": {"n_start": 3}})
    with pytest.raises(ConfigError, match=r"config key fit\.n_starts: expected a whole number"):
        from_plain(fit, {"fit": {"n_starts": "3"}})
    with pytest.raises(ConfigError, match=r"config key variants: .*variant ii"):
        from_plain(fit, {"variants": {"ii": {"free": ["no_such_parameter"]}}})
    with pytest.raises(ConfigError, match=r"config key variants: expected a mapping"):
        from_plain(fit, {"variants": ["ii"]})
    # a missing section is its defaults; an optional argument stays None; paths and names
    # are not settings
    kw = from_plain(fit, {"frf": None, "nested_json": None, "variant": "ii", "angles_path": "a"})
    assert kw["frf"] == type(DEFAULT.frf)() and kw["nested_json"] is None
    assert (kw["variant"], kw["angles_path"]) == ("ii", "a")
    st = _stage("statistics")
    assert from_plain(st, {"synthetic": None})["synthetic"] is None


def test_a_script_stage_runs_from_plain_data(tmp_path):
    """What a workflow script does (``plain.call``), on a stage: the same rows as the
    stage called with the objects."""
    from headsway.formats.rows import read_rows

    rec = [{"cohort": "c", "subject": "S01", "vision": "EO", "amplitude_deg": 1.0, "trial": 1,
            "path": str(tmp_path / "none.tsv")}]  # fmt: skip
    (tmp_path / "none.tsv").write_text("t\n1\n")
    call(_stage("excluded"), rec, str(tmp_path / "a.tsv"))
    assert read_rows(tmp_path / "a.tsv") == []


def _function_imports(path: Path) -> list[int]:
    tree = ast.parse(path.read_text())
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            out += [n.lineno for n in ast.walk(node) if isinstance(n, ast.Import | ast.ImportFrom)]
    return out


def test_stages_and_adapters_import_at_the_top_and_build_nothing():
    """No stage calls ``build`` or reads the config itself, and no adapter imports inside a
    function (the command's client starts light by loading a subcommand's module by name:
    ``tests/test_zygote.py``)."""
    for path in sorted(ADAPTERS.rglob("*.py")):
        rel = path.relative_to(ADAPTERS).as_posix()
        assert _function_imports(path) == [], f"{rel}: imports inside a function"
        if rel.startswith("stages/"):
            text = path.read_text()
            for word in ("build(", "from_plain(", "settings(config", "build_variants"):
                assert word not in text, f"{rel}: {word}"
