"""One default per setting: the settings classes against the schema and the shipped
config.yaml; the config round trip; file formats and identifiers against their one
definition."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
import yaml

from headsway.adapters import config as hcfg
from headsway.adapters.plain import NOT_CONFIGURED
from headsway.model.parameters import PARAM_NAMES
from headsway.model.variants import BUILTIN_VARIANTS

REPO = Path(__file__).resolve().parents[1]
SCHEMA = yaml.safe_load((REPO / "workflow/schemas/config.schema.yaml").read_text())
SHIPPED = yaml.safe_load((REPO / "config.yaml").read_text())


def _norm(v):
    """Tuples and lists alike, ints and floats alike."""
    if isinstance(v, list | tuple):
        return [_norm(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _norm(x) for k, x in v.items()}
    if isinstance(v, int | float) and not isinstance(v, bool):
        return float(v)
    return v


def _defaults(cls, section):
    out = {}
    for f in dataclasses.fields(cls):
        if f.name in NOT_CONFIGURED.get(section, ()):
            continue
        if f.default is not dataclasses.MISSING:
            out[f.name] = f.default
        elif f.default_factory is not dataclasses.MISSING:
            out[f.name] = f.default_factory()
    return out


@pytest.mark.parametrize("section", hcfg.SECTIONS)
def test_schema_lists_every_setting_with_the_classes_default(section):
    cls = hcfg._classes()[section]
    props = SCHEMA["properties"][section]["properties"]
    defaults = _defaults(cls, section)
    assert set(props) == set(defaults), f"{section}: schema {sorted(props)}"
    for k, d in defaults.items():
        if d is None:  # "not set": the schema has no default to give
            assert "default" not in props[k], (section, k)
            continue
        assert "default" in props[k], f"{section}.{k}: the schema gives no default"
        assert _norm(props[k]["default"]) == _norm(d), (section, k)


@pytest.mark.parametrize("section", hcfg.SECTIONS)
def test_shipped_config_shows_the_defaults(section):
    cls = hcfg._classes()[section]
    defaults = _defaults(cls, section)
    for k, v in (SHIPPED.get(section) or {}).items():
        assert k in defaults, f"config.yaml {section}.{k} is not a setting"
        assert _norm(v) == _norm(defaults[k]), f"config.yaml {section}.{k} = {v}"


def test_shipped_variants_are_the_builtin_ones():
    vs = hcfg.variants(SHIPPED["variants"])
    assert set(vs) == set(BUILTIN_VARIANTS)
    # descriptions too: they are part of the fits' params, so a run of a user's file with
    # --replace-workflow-config (built-in variants) must not rerun the shipped config's fits
    for name, v in vs.items():
        assert v == BUILTIN_VARIANTS[name], name


def test_settings_round_trip_through_plain_data():
    s = hcfg.settings(SHIPPED)
    for name in hcfg.SECTIONS:
        plain = s.plain(name)
        yaml.safe_dump(plain)  # plain data: what a rule's params must be
        assert hcfg.build(type(getattr(s, name)), plain, name) == getattr(s, name), name
    again = hcfg.variants(s.plain("variants"))
    assert again == s.variants


def test_an_unknown_key_names_the_section_and_key():
    with pytest.raises(hcfg.ConfigError, match=r"config key fit: unknown .*n_start"):
        hcfg.settings({"fit": {"n_start": 3}})
    with pytest.raises(hcfg.ConfigError, match="config key fitt: unknown section"):
        hcfg.settings({"fitt": {}})
    with pytest.raises(hcfg.ConfigError, match="config key statistics: alpha"):
        hcfg.settings({"statistics": {"alpha": 2.0}})


def test_recovery_variants_must_exist():
    s = hcfg.settings({"variants": {"x": {"theta_fs_deg_s": 0.0}}})
    with pytest.raises(hcfg.ConfigError, match=r"recovery\.variants"):
        s.check()


def test_yaml_errors_name_the_file_and_line(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("fit:\n  n_starts: [3\n")
    with pytest.raises(hcfg.ConfigError, match=r"c.yaml, line \d+: not valid YAML"):
        hcfg.load_yaml(p)
    p.write_text("- a\n- b\n")
    with pytest.raises(hcfg.ConfigError, match="a mapping"):
        hcfg.load_yaml(p)


def test_file_columns_name_the_models_parameters():
    from headsway.formats.fits import FIT_COLUMNS
    from headsway.formats.sheets import TRUTH_COLUMNS

    assert FIT_COLUMNS[4:11] == PARAM_NAMES  # io may not import the model layer
    assert TRUTH_COLUMNS[4:11] == PARAM_NAMES
    from headsway.formats.fits import RECOVERY_COLUMNS

    assert RECOVERY_COLUMNS[3:-1] == FIT_COLUMNS


def test_one_function_makes_the_ids():
    from headsway.formats.names import subject_id, trial_id
    from headsway.formats.sheets import SheetRow

    assert subject_id(0) == "S01" and subject_id(18) == "S19"
    assert trial_id("S01", "EO", 0.5, 1) == "S01_EO_0.5_1"
    assert trial_id("007", "EC", 1, 2) == "007_EC_1_2"
    assert SheetRow("S01", "EO", 1.0, Path("x"), 1, "").trial_id == "S01_EO_1_1"


def test_defaults_of_low_level_functions_are_the_settings():
    """Functions below the settings take their defaults from the settings classes."""
    import inspect

    from headsway.experiment.frf import FRFSettings, frf
    from headsway.model.simulation import prepare_inputs
    from headsway.statistics.recovery_audit import recovery, table2_check
    from headsway.statistics.settings import RecoverySettings, StatisticsSettings

    assert inspect.signature(frf).parameters["discard_cycles"].default == (
        FRFSettings.discard_cycles
    )
    assert inspect.signature(prepare_inputs).parameters["lowpass_hz"].default == (
        FRFSettings.lowpass_hz
    )
    r = inspect.signature(recovery).parameters
    assert r["max_median_rel_error"].default == RecoverySettings.max_median_rel_error
    assert r["min_correlation"].default == RecoverySettings.min_correlation
    n = inspect.signature(table2_check).parameters["n_se"].default
    assert n == StatisticsSettings.table2_n_se and not math.isnan(n)


def test_schema_lists_every_synthetic_cohort_setting():
    from headsway.twin.spec import CohortSpec

    props = SCHEMA["properties"]["cohorts"]["additionalProperties"]["properties"]["synthetic"]
    fields = {f.name for f in dataclasses.fields(CohortSpec)}
    assert set(props["properties"]) == fields | {"preset"}
    # its defaults are CohortSpec's alone: the schema repeats none
    assert not any("default" in p for p in props["properties"].values())


@pytest.mark.parametrize("bad", ["..", "", "a/b", "S{01}", "../../../../ESCAPED", ".hidden"])
def test_names_that_would_escape_or_break_file_paths_are_refused(bad, tmp_path):
    """Hostile input: cohort and variant names and subject ids become file paths."""
    from headsway.formats.names import NAME_PATTERN
    from headsway.formats.sheets import read_sample_sheet

    with pytest.raises(hcfg.ConfigError, match="not a valid name"):
        hcfg.cohorts({bad: {"synthetic": {"n_subjects": 1}}})
    with pytest.raises(hcfg.ConfigError, match="not a valid name"):
        hcfg.variants({bad: {"theta_fs_deg_s": 0.0}})
    (tmp_path / "a.tsv").write_text("x")
    sheet = tmp_path / "trials.tsv"
    sheet.write_text(f"subject\tvision\tamplitude_deg\tpath\n{bad}\tEO\t1\ta.tsv\n")
    with pytest.raises(
        ValueError, match=r"trials.tsv:2: (subject .* not a valid name|subject is empty)"
    ):
        read_sample_sheet(sheet)
    # the schema says the same as the package
    assert SCHEMA["properties"]["cohorts"]["propertyNames"]["pattern"] == NAME_PATTERN
    assert SCHEMA["properties"]["variants"]["propertyNames"]["pattern"] == NAME_PATTERN


def test_a_sheet_path_must_stay_in_the_sheets_folder(tmp_path):
    from headsway.formats.sheets import read_sample_sheet

    (tmp_path / "outside.tsv").write_text("x")
    (tmp_path / "lab").mkdir()
    sheet = tmp_path / "lab" / "trials.tsv"
    sheet.write_text("subject\tvision\tamplitude_deg\tpath\nS01\tEO\t1\t../outside.tsv\n")
    with pytest.raises(ValueError, match="lies outside the sample sheet's folder"):
        read_sample_sheet(sheet)


@pytest.mark.parametrize(
    "stimulus,match",
    [
        ({"n_stages": 5}, "n_stages = 5 entries"),
        ({"feedback": [0, 0, 0, 0]}, "not maximal length"),
        ({"n_stages": 30, "feedback": [0] * 30, "initial": [1] * 30}, "n_stages must be"),
    ],
)
def test_a_stimulus_that_cannot_be_made_stops_at_start_up(stimulus, match):
    """Hostile input: a register that does not fit its taps is a config error naming the
    key when the settings are built, not a crash inside a job (nor an endless loop)."""
    with pytest.raises(hcfg.ConfigError, match=rf"config key stimulus: .*{match}"):
        hcfg.settings({"stimulus": stimulus})


def test_a_cohort_reads_its_files_in_its_own_format(tmp_path):
    """A recorded cohort's raw_format keys go over the run's; a synthetic cohort's files are
    the project's own format whatever the run's says; a wrong key is named."""
    from headsway.adapters.config import cohorts
    from headsway.adapters.plain import ConfigError
    from headsway.data.raw import RawFormat

    (tmp_path / "a.tsv").write_text("subject\tvision\tamplitude_deg\tpath\n")
    run = RawFormat(units="m", axes={"x": "y", "y": "-x", "z": "z"})
    cs = cohorts(
        {
            "a": {"trials": "a.tsv", "raw_format": {"axes": {"x": "x", "y": "y", "z": "z"}}},
            "b": {"trials": "a.tsv"},
            "twin": {"synthetic": {"n_subjects": 1}},
        },
        base=tmp_path,
    )
    a = cs["a"].format_of(run)
    assert dict(a.axes) == {"x": "x", "y": "y", "z": "z"} and a.units == "m"
    assert cs["b"].format_of(run) == run
    assert cs["twin"].format_of(run) == RawFormat()
    with pytest.raises(ConfigError, match=r"cohorts\.a\.raw_format: unknown entr.*unit\b"):
        cohorts({"a": {"trials": "a.tsv", "raw_format": {"unit": "m"}}}, base=tmp_path)
    with pytest.raises(ConfigError, match=r"cohorts\.t\.raw_format: a synthetic cohort"):
        cohorts({"t": {"synthetic": {"n_subjects": 1}, "raw_format": {}}}, base=tmp_path)
