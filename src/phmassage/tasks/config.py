"""Dotted-name parameter overrides for scenarios (``--set tissue.stiffness=6e3``).

A scenario's configuration is a mapping from section names (``"tissue"``, ``"human"``, …) to
frozen parameter dataclasses. :func:`apply_overrides` returns a new mapping with the named fields
replaced; each replaced record is rebuilt through its constructor, so its own validation runs, and
any error is re-raised naming the dotted parameter. Nothing is modified in place, so a failure
leaves no half-applied configuration behind.
"""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Iterable, Mapping

import numpy as np

from ..errors import ParameterError

__all__ = ["parameter_names", "apply_overrides", "parse_assignment", "parse_value"]


def parameter_names(config: Mapping[str, object]) -> list[str]:
    """All dotted names ``section.field`` that can be overridden."""
    names = []
    for section, record in config.items():
        if dataclasses.is_dataclass(record):
            names.extend(f"{section}.{f.name}" for f in dataclasses.fields(record) if f.init)
    return names


def parse_value(text: str):
    """Parse ``"6e3"`` → 6000.0, ``"true"`` → True, ``"1,2,3"`` → array, else the string."""
    t = text.strip()
    low = t.lower()
    if low in ("true", "yes", "on"):
        return True
    if low in ("false", "no", "off"):
        return False
    if low in ("none", "null"):
        return None
    if "," in t:
        parts = [p for p in t.strip("[]()").split(",") if p.strip()]
        try:
            return np.array([float(p) for p in parts])
        except ValueError:
            return tuple(p.strip() for p in parts)
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        return t


def parse_assignment(text: str) -> tuple[str, object]:
    """Split ``"name=value"`` into the dotted name and the parsed value."""
    if "=" not in text:
        raise ParameterError(f"`--set` takes name=value; got {text!r}.")
    name, value = text.split("=", 1)
    name = name.strip()
    if not name:
        raise ParameterError(f"`--set` takes name=value; got {text!r}.")
    return name, parse_value(value)


def apply_overrides(config: Mapping[str, object], overrides: Iterable[tuple[str, object]] | Mapping):
    """Return a copy of `config` with the dotted overrides applied and validated.

    Raises
    ------
    ParameterError
        For an unknown name (listing close matches) or a value the record refuses (naming the
        dotted parameter).
    """
    items = list(overrides.items()) if isinstance(overrides, Mapping) else list(overrides)
    known = parameter_names(config)
    by_section: dict[str, dict[str, object]] = {}
    for name, value in items:
        if name not in known:
            close = difflib.get_close_matches(name, known, n=4, cutoff=0.5)
            hint = f" Close matches: {', '.join(close)}." if close else f" Known: {', '.join(known)}."
            raise ParameterError(f"unknown parameter `{name}`.{hint}")
        section, field = name.split(".", 1)
        by_section.setdefault(section, {})[field] = value
    out = dict(config)
    for section, changes in by_section.items():
        record = config[section]
        for field, value in changes.items():
            old = getattr(record, field)
            if isinstance(old, np.ndarray) and np.ndim(value) == 0 and value is not None:
                changes[field] = np.full_like(old, float(value))
        try:
            out[section] = dataclasses.replace(record, **changes)
        except ParameterError as exc:
            names = ", ".join(f"`{section}.{f}`" for f in changes)
            raise ParameterError(f"invalid value for {names}: {exc}") from exc
        except (TypeError, ValueError) as exc:
            names = ", ".join(f"`{section}.{f}`" for f in changes)
            raise ParameterError(f"invalid value for {names}: {exc}") from exc
    return out
