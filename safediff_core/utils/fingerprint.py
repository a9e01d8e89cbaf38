"""Fingerprints: the names of cached datasets, runs and results, kept stable as configs grow.

A dataset folder, a run folder and a stored evaluation are found again by a digest of the settings that
shape them. A config that gains a field would change every digest if the field were simply included, and
every cached dataset, run and shipped model would silently stop matching. So a field added after the
first fingerprints is declared with :func:`added_field`: it enters a fingerprint only where it is set to
something else than its default. A field that was always there stays in, default or not. The rule lives
on the field itself, so a new field cannot forget one of several hand-kept lists.

:data:`FINGERPRINT_VERSION` says which rules made a digest. Version 1 is the format every committed
record and shipped model was named with; it adds nothing to the digested text, so version-1 names are
today's names (``tests/unit/test_fingerprints.py`` holds them against a pinned table). A change of a
default or of a field's meaning must bump it: :func:`versioned` then adds the version to every key,
and every earlier name is left behind on purpose.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

FINGERPRINT_VERSION = 1
"""The rules of every digest this package writes (the module docstring)."""

ADDED = "fingerprint_added"
"""Field metadata key: the field joined its config after the first fingerprints (:func:`added_field`)."""


def added_field(default: Any = dataclasses.MISSING, *, default_factory: Any = dataclasses.MISSING) -> Any:
    """A dataclass field that enters a fingerprint only where it differs from its default."""
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata={ADDED: True})
    return dataclasses.field(default=default, metadata={ADDED: True})


def field_default(field: dataclasses.Field) -> Any:
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return field.default


def left_out(obj: Any, field: dataclasses.Field) -> bool:
    """Whether ``field`` of the dataclass ``obj`` stays out of its fingerprint: an added field at its default."""
    return bool(field.metadata.get(ADDED)) and getattr(obj, field.name) == field_default(field)


def fingerprint_dict(obj: Any, exclude: tuple[str, ...] = ()) -> dict:
    """``dataclasses.asdict(obj)`` without the added fields at their defaults (nested configs alike) and
    without the fields named in ``exclude``."""
    return {
        f.name: _plain(getattr(obj, f.name))
        for f in dataclasses.fields(obj)
        if f.name not in exclude and not left_out(obj, f)
    }


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return fingerprint_dict(value)
    if isinstance(value, tuple | list):
        return type(value)(_plain(v) for v in value)
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    return value


def stable_repr(value: Any) -> str:
    """``repr(value)`` as dataclasses write it, without the added fields at their defaults (the text a
    dataset's fingerprint digests)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        parts = [
            f"{f.name}={stable_repr(getattr(value, f.name))}"
            for f in dataclasses.fields(value)
            if f.repr and not left_out(value, f)
        ]
        return f"{type(value).__qualname__}({', '.join(parts)})"
    if isinstance(value, tuple):
        inner = ", ".join(stable_repr(v) for v in value)
        return f"({inner},)" if len(value) == 1 else f"({inner})"
    if isinstance(value, list):
        return "[" + ", ".join(stable_repr(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{stable_repr(k)}: {stable_repr(v)}" for k, v in value.items()) + "}"
    return repr(value)


def versioned(key: list | tuple) -> list | tuple:
    """``key`` as :data:`FINGERPRINT_VERSION` digests it: unchanged at version 1, the version appended after."""
    if FINGERPRINT_VERSION == 1:
        return key
    return type(key)([*key, ("fingerprint_version", FINGERPRINT_VERSION)])
