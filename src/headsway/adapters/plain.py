"""Plain data to settings objects and back, at the boundary of a job.

A workflow rule passes its settings as plain data (Snakemake compares a rule's params
with the last run's, and a shell job's arguments are JSON): :func:`section` turns a
settings object into that form, every configurable field filled in, and
:func:`from_plain` turns a stage function's plain arguments back into the objects its
annotations name (a class's own ``from_mapping`` where it has one, such as
:class:`headsway.model.variants.Variants`, else :func:`build`), once, in the command
runner or the script adapter, so that stage functions take settings objects and never
dicts.

Nothing here imports a settings class: the classes come from the stage's annotations,
so a stage's code closure holds only the modules of the settings it uses.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import fields
from typing import Any

__all__ = ["NOT_CONFIGURED", "ConfigError", "build", "call", "from_plain", "section"]


class ConfigError(ValueError):
    """A configuration error; the message names the key."""


#: Fields of a settings class that are not configuration (set per trial).
NOT_CONFIGURED = {"stimulus": ("pp_deg",)}


def _tuples(v: Any) -> Any:
    """Lists (YAML's sequences) as tuples, recursively: settings are immutable."""
    if isinstance(v, list | tuple):
        return tuple(_tuples(x) for x in v)
    return v


def build(cls: type, spec: Mapping | None, key: str):
    """Settings object ``cls`` of config section ``key`` from its mapping (missing keys
    take the class's defaults).  Stages import the class they need and call this, so a
    stage's code closure holds only that class's module.

    Raises
    ------
    ConfigError
        Naming ``key`` and the entry for an unknown entry or an invalid value.
    """
    if spec is not None and not isinstance(spec, Mapping):
        raise ConfigError(
            f"config key {key}: expected a mapping of settings, got {type(spec).__name__} {spec!r}"
        )
    spec = dict(spec or {})
    names = {f.name for f in fields(cls)} - set(NOT_CONFIGURED.get(key, ()))
    unknown = sorted(set(spec) - names)
    if unknown:
        raise ConfigError(
            f"config key {key}: unknown entr(y/ies) {unknown}; allowed {sorted(names)}"
        )
    for f in fields(cls):
        if f.name in spec:
            _check_type(f"{key}.{f.name}", f.default, spec[f.name])
    try:
        if hasattr(cls, "from_mapping"):
            return cls.from_mapping(spec)
        return cls(**{k: _tuples(v) for k, v in spec.items()})
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"config key {key}: {exc}") from exc


def _check_type(key: str, default: Any, value: Any) -> None:
    """A value of the kind of the field's default (a number for a number, a list for a
    tuple), or ConfigError naming the key: a wrong type would otherwise fail deep inside
    a job, or compare a string with a number."""
    want = None
    if isinstance(default, bool):
        ok, want = isinstance(value, bool), "true or false"
    elif isinstance(default, int):
        ok, want = isinstance(value, int) and not isinstance(value, bool), "a whole number"
    elif isinstance(default, float):
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        want = "a number"
    elif isinstance(default, str):
        ok, want = isinstance(value, str), "a string"
    elif isinstance(default, tuple):
        ok, want = isinstance(value, list | tuple), "a list"
    else:
        return
    if not ok:
        raise ConfigError(f"config key {key}: expected {want}, got {value!r}")


def _plain(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {str(k) if not isinstance(k, int) else k: _plain(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    return v


def section(name: str, obj) -> dict:
    """Section ``name``'s settings object as plain data (every configurable field, lists
    for tuples), the inverse of :func:`build`; for ``"variants"``, a
    :class:`~headsway.model.variants.Variant` without its name."""
    drop = {"name"} if name == "variants" else set(NOT_CONFIGURED.get(name, ()))
    return {f.name: _plain(getattr(obj, f.name)) for f in fields(obj) if f.name not in drop}


def from_plain(fn: Callable, kwargs: Mapping) -> dict:
    """The keyword arguments of stage function ``fn`` with each settings argument built
    from its plain form, by the parameter's annotation: by the class's own
    ``from_mapping`` where it has one (a cohort's settings, the variants), else by
    :func:`build` (the parameter is named after its config section, which an error
    names).  An argument already of its annotated type, ``None`` for an optional one, and
    every argument that is not a setting pass as they are.

    Raises
    ------
    ConfigError
        Naming the config section and the entry that is wrong.
    """
    hints = typing.get_type_hints(fn)
    return {k: _from_plain(hints.get(k), v, k) for k, v in kwargs.items()}


def call(fn: Callable, *args, **kwargs):
    """``fn(*args, **kwargs)`` with its keyword arguments from plain data
    (:func:`from_plain`): what a workflow script calls its stage with."""
    return fn(*args, **from_plain(fn, kwargs))


def _from_plain(hint: Any, value: Any, key: str) -> Any:
    optional = False
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        optional = len(args) < len(typing.get_args(hint))
        hint = args[0] if len(args) == 1 else None
    if not isinstance(hint, type) or isinstance(value, hint) or (value is None and optional):
        return value
    if dataclasses.is_dataclass(hint) and (value is None or not hasattr(hint, "from_mapping")):
        return build(hint, value, key)  # None: the section's defaults
    if hasattr(hint, "from_mapping"):
        # a class that reads its own plain form (a cohort's, the variants, the whole
        # config's settings): the form came from a config checked at the run's start
        if not isinstance(value, Mapping):
            raise ConfigError(
                f"config key {key}: expected a mapping of settings, got "
                f"{type(value).__name__} {value!r}"
            )
        try:
            return hint.from_mapping(value)
        except ConfigError:
            raise
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"config key {key}: {exc}") from exc
    return value
