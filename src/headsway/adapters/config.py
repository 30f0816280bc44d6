"""The workflow's configuration as the package's settings objects.

Every section of ``config.yaml`` is one frozen dataclass of the layer it configures, and
its defaults are that dataclass's (nowhere else: the JSON Schema
``workflow/schemas/config.schema.yaml`` and the shipped ``config.yaml`` repeat them for
readers, and a test checks that they agree):

==================  ==============================================
``stimulus``        :class:`headsway.experiment.stimulus.PRTSStimulus`
``raw_format``      :class:`headsway.data.raw.RawFormat`
``ingest``          :class:`headsway.data.ingest.IngestSettings`
``frf``             :class:`headsway.experiment.frf.FRFSettings`
``anthropometrics`` :class:`headsway.model.parameters.Anthropometrics`
``fit``             :class:`headsway.model.fit_settings.FitSettings`
``variants``        name -> :class:`headsway.model.variants.Variant`
``recovery``        :class:`headsway.statistics.settings.RecoverySettings`
``statistics``      :class:`headsway.statistics.settings.StatisticsSettings`
``frf_statistics``  :class:`headsway.statistics.settings.FRFStatisticsSettings`
``population``      :class:`headsway.statistics.settings.PopulationSettings`
``cohorts``         name -> :class:`CohortConfig`
==================  ==============================================

:func:`settings` builds them all from a config mapping (the workflow does, once, at
start-up), checking what a schema cannot (a variant that frees a parameter it also fixes,
nesting, a missing sample sheet), with messages that name the config key.
:func:`headsway.adapters.plain.section` turns a section back into plain data, complete
with every default, which is what a workflow rule passes to its job (a rule's ``params``
must be plain data for Snakemake to notice a change), and
:func:`headsway.adapters.plain.from_plain` turns it into the stage's objects again.
"""

from __future__ import annotations

import datetime
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ..data.ingest import IngestSettings
from ..data.raw import RawFormat
from ..experiment.frf import FRFSettings
from ..experiment.stimulus import PRTSStimulus
from ..formats.names import check_name, check_unique_names
from ..model.fit_settings import FitSettings
from ..model.parameters import Anthropometrics
from ..model.variants import BUILTIN_VARIANTS, Variant, Variants, variant_order
from ..statistics.settings import (
    FRFStatisticsSettings,
    PopulationSettings,
    RecoverySettings,
    StatisticsSettings,
)
from ..twin.spec import CohortSpec
from .plain import ConfigError, build, section

__all__ = [
    "SECTIONS",
    "CohortConfig",
    "ConfigError",
    "Settings",
    "build",
    "check_names",
    "cohorts",
    "load_yaml",
    "section",
    "settings",
    "variants",
]


def _classes() -> dict[str, type]:
    """Section name -> its settings class."""
    return {
        "stimulus": PRTSStimulus,
        "raw_format": RawFormat,
        "ingest": IngestSettings,
        "frf": FRFSettings,
        "anthropometrics": Anthropometrics,
        "fit": FitSettings,
        "recovery": RecoverySettings,
        "statistics": StatisticsSettings,
        "frf_statistics": FRFStatisticsSettings,
        "population": PopulationSettings,
    }


#: The sections that are one settings object each (``variants`` and ``cohorts`` are
#: mappings of them).
SECTIONS = (
    "stimulus",
    "raw_format",
    "ingest",
    "frf",
    "anthropometrics",
    "fit",
    "recovery",
    "statistics",
    "frf_statistics",
    "population",
)


def variants(spec: Mapping | None) -> Variants:
    """Variants by name from ``config["variants"]``, names and nesting checked."""
    if not spec:
        raise ConfigError("config key variants: at least one variant is needed")
    check_names({"variants": spec})
    out = {}
    for name, v in spec.items():
        try:
            check_name(str(name), "variant name", file_stem=True)
            out[name] = Variant.from_mapping(str(name), v or {})
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"config key variants.{name}: {exc}") from exc
    try:
        check_unique_names(out, "variant")
    except ValueError as exc:
        raise ConfigError(f"config key variants: {exc}") from exc
    try:
        variant_order(out)
    except ValueError as exc:
        raise ConfigError(f"config key variants: {exc}") from exc
    return Variants(out)


@dataclass(frozen=True)
class Settings:
    """Every analysis setting of a run (all sections but ``cohorts``)."""

    stimulus: Any
    raw_format: Any
    ingest: Any
    frf: Any
    anthropometrics: Any
    fit: Any
    variants: Mapping[str, Any]
    recovery: Any
    statistics: Any
    frf_statistics: Any
    population: Any

    @classmethod
    def from_mapping(cls, config: Mapping) -> Settings:
        """From a config mapping: :func:`settings`."""
        return settings(config)

    def plain(self, name: str) -> dict:
        """Section ``name`` as plain data (:func:`section`); ``variants`` by name."""
        if name == "variants":
            return {k: section("variants", v) for k, v in self.variants.items()}
        return section(name, getattr(self, name))

    def refit_settings(self) -> dict:
        """The keyword arguments of :func:`headsway.twin.recovery.refit_subject` that come
        from the settings (the chain a synthetic trial is made and fitted with)."""
        return {
            "stimulus": self.stimulus,
            "variants": self.variants,
            "settings": self.fit,
            "anthro": self.anthropometrics,
            "ingest_settings": self.ingest,
            "frf": self.frf,
        }

    def check(self) -> None:
        """The workflow's cross-section checks: the recovery audit's variants and the
        hierarchically pooled ones must exist."""
        for key, names in (
            ("recovery.variants", self.recovery.variants),
            ("population.hierarchical_variants", self.population.hierarchical_variants),
        ):
            unknown = [v for v in names if v not in self.variants]
            if unknown:
                raise ConfigError(
                    f"config key {key}: {unknown} are not among the variants "
                    f"{sorted(self.variants)}"
                )


def settings(config: Mapping) -> Settings:
    """All settings of a config mapping (``cohorts`` aside: see :func:`cohorts`).

    A missing section takes its class's defaults; a missing ``variants`` section the
    built-in variants (:data:`headsway.model.variants.BUILTIN_VARIANTS`).
    """

    for k in config:
        if k not in (*SECTIONS, "variants", "cohorts", "reference_cohort"):
            raise ConfigError(f"config key {k}: unknown section")
    check_names(config)
    if "variants" in config:
        vs = variants(config["variants"])
    else:
        vs = Variants(BUILTIN_VARIANTS)
    classes = _classes()
    return Settings(
        **{name: build(classes[name], config.get(name), name) for name in SECTIONS}, variants=vs
    )


def load_yaml(path: str | Path) -> dict:
    """A config file (YAML, or JSON, which Snakemake also reads) as a mapping, strictly:
    a key given twice in any mapping, or a name that YAML reads as something other than
    text (``yes``, ``2024``, ``010``, a date), is a ConfigError naming the file, the line
    and the key (PyYAML would keep the last duplicate, and turn ``010`` into ``8``,
    without a word); so is a file that is not a YAML mapping."""
    try:
        with open(path, encoding="utf-8-sig") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot be read ({exc})") from None
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
        if node is not None:
            _check_duplicate_keys(node, loader, path)
            _check_yaml_names(node, path)
        cfg = loader.construct_document(node) if node is not None else None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f", line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{path}{where}: not valid YAML ({exc.__class__.__name__})") from None
    finally:
        loader.dispose()
    if cfg is None:
        return {}
    if not isinstance(cfg, dict):
        raise ConfigError(f"{path}: a config must be a mapping of sections")
    return cfg


_MERGE_TAG = "tag:yaml.org,2002:merge"
_STR_TAG = "tag:yaml.org,2002:str"


def _check_duplicate_keys(root, loader, source) -> None:
    stack = [root]
    while stack:
        node = stack.pop()
        if isinstance(node, yaml.MappingNode):
            seen: dict = {}
            for k, v in node.value:
                stack.append(v)
                if not isinstance(k, yaml.ScalarNode) or k.tag == _MERGE_TAG:
                    continue
                key = loader.construct_object(k)
                try:
                    if key in seen:
                        raise ConfigError(
                            f"{source}, line {k.start_mark.line + 1}: key {k.value!r} is given "
                            f"twice (first on line {seen[key]}); YAML would keep only the "
                            "last: give it once"
                        )
                    seen[key] = k.start_mark.line + 1
                except TypeError:  # an unhashable key: YAML's own error follows
                    continue
        elif isinstance(node, yaml.SequenceNode):
            stack.extend(node.value)


def _yaml_child(node, key: str):
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            if isinstance(k, yaml.ScalarNode) and k.value == key:
                return v
    return None


def _check_yaml_names(root, source) -> None:
    """Names (cohorts, variants and the places that name them) must be YAML text."""
    named: list[tuple[str, object]] = []  # (what, scalar node)
    for part, what in (("cohorts", "cohort name"), ("variants", "variant name")):
        sec = _yaml_child(root, part)
        if isinstance(sec, yaml.MappingNode):
            named += [(what, k) for k, _ in sec.value]
    ref = _yaml_child(root, "reference_cohort")
    if ref is not None:
        named.append(("reference_cohort", ref))
    rv = _yaml_child(_yaml_child(root, "recovery"), "variants")
    if isinstance(rv, yaml.SequenceNode):
        named += [("recovery.variants entry", x) for x in rv.value]
    vs = _yaml_child(root, "variants")
    if isinstance(vs, yaml.MappingNode):
        for k, v in vs.value:
            nests = _yaml_child(v, "nests")
            if nests is not None and nests.tag != "tag:yaml.org,2002:null":
                named.append((f"variants.{k.value}.nests", nests))
    for what, n in named:
        if isinstance(n, yaml.ScalarNode) and n.tag != _STR_TAG:
            value = yaml.SafeLoader("").construct_object(n)
            raise ConfigError(
                f"{source}, line {n.start_mark.line + 1}: {what} {n.value} is read by YAML "
                f"as {_shown(value)}; quote it: '{n.value}'"
            )


def _shown(value) -> str:

    if isinstance(value, bool):
        return f"{'true' if value else 'false'} (a boolean)"
    if value is None:
        return "nothing (null)"
    if isinstance(value, datetime.date):
        return f"{value.isoformat()} (a date)"
    if isinstance(value, int | float):
        return f"{value!r} (a number)"
    return f"{value!r} (not text)"


def check_names(config: Mapping) -> None:
    """The names of a parsed config are text: a cohort or variant name, the reference
    cohort, a recovery variant or a variant's ``nests`` that YAML read as a boolean,
    number or date is a ConfigError with the advice to quote it (the workflow checks what
    Snakemake parsed; :func:`load_yaml` says the same with the line)."""
    named: list[tuple[str, Any]] = []
    for part, what in (("cohorts", "cohort name"), ("variants", "variant name")):
        if isinstance(config.get(part), Mapping):
            named += [(what, k) for k in config[part]]
    if "reference_cohort" in config:
        named.append(("reference_cohort", config["reference_cohort"]))
    rec = config.get("recovery")
    if isinstance(rec, Mapping) and isinstance(rec.get("variants"), list):
        named += [("recovery.variants entry", x) for x in rec["variants"]]
    pop = config.get("population")
    if isinstance(pop, Mapping) and isinstance(pop.get("hierarchical_variants"), list):
        named += [
            ("population.hierarchical_variants entry", x) for x in pop["hierarchical_variants"]
        ]
    if isinstance(config.get("variants"), Mapping):
        for k, v in config["variants"].items():
            if isinstance(v, Mapping) and v.get("nests") is not None:
                named.append((f"variants.{k}.nests", v["nests"]))
    for what, n in named:
        if not isinstance(n, str):
            raise ConfigError(
                f"config: {what} {n!r} is not text but {_shown(n)} (YAML reads yes, no, on, "
                "off, numbers and dates so); quote it in the config file"
            )


@dataclass(frozen=True)
class CohortConfig:
    """One entry of ``config["cohorts"]``."""

    name: str
    sheet: Path | None  # external cohort's sample sheet
    synthetic: Mapping | None  # generator settings
    raw_format: Mapping | None = None  # a recorded cohort's own raw_format keys

    def format_of(self, run: RawFormat) -> RawFormat:
        """How this cohort's raw files are read: a synthetic cohort's are the project's
        own format (the run's ``raw_format`` describes another lab's files, not the
        twin's); a recorded cohort's are the run's ``raw_format`` with the cohort's own
        keys over it (a multi-site study: each site's export)."""
        if self.synthetic is not None:
            return RawFormat()
        if not self.raw_format:
            return run
        own = {**section("raw_format", run), **self.raw_format}
        return build(RawFormat, own, f"cohorts.{self.name}.raw_format")


def cohorts(spec: Mapping | None, base: Path = Path(".")) -> dict[str, CohortConfig]:
    """Cohorts by name; an external cohort's sheet must exist, a synthetic one's settings
    must build a :class:`~headsway.twin.spec.CohortSpec`."""

    if not spec:
        raise ConfigError("config key cohorts: at least one cohort is needed")
    out = {}

    check_names({"cohorts": spec})
    try:
        check_unique_names(spec, "cohort")
    except ValueError as exc:
        raise ConfigError(f"config key cohorts: {exc}") from exc
    for name, c in spec.items():
        key = f"cohorts.{name}"
        try:
            check_name(str(name), "cohort name", file_stem=True)
        except ValueError as exc:
            raise ConfigError(f"config key {key}: {exc}") from exc
        c = dict(c or {})
        if ("trials" in c) == ("synthetic" in c):
            raise ConfigError(f"config key {key}: give exactly one of 'trials' or 'synthetic'")
        if "raw_format" in c and "trials" not in c:
            raise ConfigError(
                f"config key {key}.raw_format: a synthetic cohort's files are the project's "
                "own format; raw_format belongs to a cohort with a sample sheet"
            )
        if "trials" in c:
            p = (base / c["trials"]).resolve()
            if not p.exists():
                raise ConfigError(
                    f"config key {key}.trials: sample sheet {c['trials']!r} does not exist"
                )
            own = dict(c.get("raw_format") or {})
            cohort = CohortConfig(name, p, None, own or None)
            cohort.format_of(RawFormat())  # its keys checked (ConfigError naming them)
            out[name] = cohort
        else:
            try:
                CohortSpec.from_mapping(c["synthetic"] or {})
            except (TypeError, ValueError) as exc:
                raise ConfigError(f"config key {key}.synthetic: {exc}") from exc
            out[name] = CohortConfig(name, None, dict(c["synthetic"] or {}))
    return out
