"""The workflow's configuration as the package's dataclasses.

The JSON Schema (``workflow/schemas/config.schema.yaml``) checks types and fills
defaults; this module builds the objects and checks what a schema cannot (a variant
that frees a parameter it also fixes, nesting, a missing sample sheet), with messages
that name the config key.  Everything here is plain data in, plain data out.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path

__all__ = [
    "ConfigError",
    "anthropometrics",
    "fit_settings",
    "ingest_settings",
    "stimulus",
    "variants",
]


class ConfigError(ValueError):
    """A configuration error; the message names the key."""


def _build(cls, spec: Mapping | None, key: str, convert=None):
    spec = dict(spec or {})
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(spec) - names)
    if unknown:
        raise ConfigError(
            f"config key {key}: unknown entr(y/ies) {unknown}; allowed {sorted(names)}"
        )
    if convert:
        spec = convert(spec)
    try:
        return cls(**spec)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"config key {key}: {exc}") from exc


def stimulus(spec: Mapping | None):
    """:class:`~headsway.stimulus.PRTSStimulus` from ``config["stimulus"]`` (amplitude set
    per trial)."""
    from .stimulus import PRTSStimulus

    def conv(d):
        for k in ("feedback", "initial"):
            if k in d:
                d[k] = tuple(int(v) for v in d[k])
        if "band_groups" in d:
            d["band_groups"] = tuple((int(a), int(b)) for a, b in d["band_groups"])
        return d

    return _build(PRTSStimulus, spec, "stimulus", conv)


def ingest_settings(spec: Mapping | None):
    from .ingest import IngestSettings

    def conv(d):
        for k in ("leg_length_range_m", "trunk_length_range_m"):
            if k in d:
                d[k] = tuple(d[k])
        return d

    return _build(IngestSettings, spec, "ingest", conv)


def fit_settings(spec: Mapping | None):
    from .fitting import FitSettings

    return _build(FitSettings, spec, "fit")


def anthropometrics(spec: Mapping | None):
    from .model import Anthropometrics

    return _build(Anthropometrics, spec, "anthropometrics")


def variants(spec: Mapping | None) -> dict:
    """Variants by name from ``config["variants"]``, nesting checked."""
    from .analysis import variant_order
    from .model import Variant

    if not spec:
        raise ConfigError("config key variants: at least one variant is needed")
    out = {}
    for name, v in spec.items():
        try:
            out[name] = Variant.from_mapping(str(name), v or {})
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"config key variants.{name}: {exc}") from exc
    try:
        variant_order(out)
    except ValueError as exc:
        raise ConfigError(f"config key variants: {exc}") from exc
    return out


@dataclass(frozen=True)
class CohortConfig:
    """One entry of ``config["cohorts"]``."""

    name: str
    sheet: Path | None  # external cohort's sample sheet
    synthetic: Mapping | None  # generator settings


def cohorts(spec: Mapping | None, base: Path = Path(".")) -> dict[str, CohortConfig]:
    """Cohorts by name; an external cohort's sheet must exist, a synthetic one's settings
    must build a :class:`~headsway.cohort.CohortSpec`."""
    from .cohort import CohortSpec

    if not spec:
        raise ConfigError("config key cohorts: at least one cohort is needed")
    out = {}
    for name, c in spec.items():
        key = f"cohorts.{name}"
        c = dict(c or {})
        if ("trials" in c) == ("synthetic" in c):
            raise ConfigError(f"config key {key}: give exactly one of 'trials' or 'synthetic'")
        if "trials" in c:
            p = (base / c["trials"]).resolve()
            if not p.exists():
                raise ConfigError(
                    f"config key {key}.trials: sample sheet {c['trials']!r} does not exist"
                )
            out[name] = CohortConfig(name, p, None)
        else:
            try:
                CohortSpec.from_mapping(c["synthetic"] or {})
            except (TypeError, ValueError) as exc:
                raise ConfigError(f"config key {key}.synthetic: {exc}") from exc
            out[name] = CohortConfig(name, None, dict(c["synthetic"] or {}))
    return out
