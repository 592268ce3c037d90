"""Dotted-name parameter overrides for scenarios (``--set tissue.stiffness=6e3``).

A scenario's configuration is a mapping from section names (``"tissue"``, ``"human"``, …) to
frozen parameter dataclasses. :func:`apply_overrides` returns a new mapping with the named fields
replaced; each replaced record is rebuilt through its constructor, so its own validation runs, and
any error is re-raised naming the dotted parameter. Nothing is modified in place, so a failure
leaves no half-applied configuration behind.

Values are typed by the field they replace (:func:`coerce_value`): a boolean field takes only
``true/false/yes/no/on/off/1/0`` (any case) or a bool; a number field a real number or its text,
never a word or a bool; a vector field a number (every entry) or exactly as many entries as its
current value; a text field text. Each refusal names the dotted parameter, and a name given twice
is refused too (``--set human.mass=30 --set human.mass=40`` is an error, not "the last wins").
"""

from __future__ import annotations

import contextlib
import dataclasses
import difflib
import numbers
from collections.abc import Iterable, Mapping

import numpy as np

from ..errors import ParameterError

__all__ = [
    "parameter_names",
    "apply_overrides",
    "override_items",
    "parse_assignment",
    "parse_value",
    "coerce_value",
    "naming_overrides",
    "BOOL_WORDS",
]

#: the words (lower case) a boolean parameter accepts, and their values
BOOL_WORDS = {
    **dict.fromkeys(("true", "yes", "on", "1"), True),
    **dict.fromkeys(("false", "no", "off", "0"), False),
}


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


def _number(name: str, value) -> float:
    """A real number from a number or its text; words, bools and None are refused."""
    if isinstance(value, str):
        try:
            return float(value.strip())
        except ValueError:
            raise ParameterError(f"`{name}` must be a number; got {value!r}.") from None
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise ParameterError(f"`{name}` must be a number; got {value!r}.")
    return float(value)


def _shape(value):
    try:
        return np.shape(value)
    except ValueError:  # ragged nesting
        return "a ragged nesting"


def _entries(name: str, value) -> list:
    """The entries of a vector value: a list, tuple or array, or the text ``"1,2,3"``."""
    if isinstance(value, str):
        return [p for p in value.strip().strip("[]()").split(",") if p.strip()]
    if isinstance(value, np.ndarray):
        return list(value.reshape(-1)) if value.ndim > 0 else [value.item()]
    if isinstance(value, list | tuple):
        return [e for row in value for e in (row if isinstance(row, list | tuple | np.ndarray) else [row])]
    return [value]


def coerce_value(name: str, value, current):
    """`value` typed like `current`, the value of the field `name` it replaces.

    Parameters
    ----------
    name : str
        Dotted parameter name, for the messages.
    value : object
        The new value: a Python value, or text as typed on the command line.
    current : object
        The field's present value; its type decides: bool, number, numpy array (same shape; a
        number fills every entry), text. A field whose value is None takes `value` as it is
        (the record checks it).

    Raises
    ------
    ParameterError
        Naming `name`, for a value of the wrong kind or a vector of the wrong length.

    Examples
    --------
    >>> coerce_value("site.compensate", "off", True)
    False
    >>> coerce_value("human.mass", "12.5", 30.0)
    12.5
    >>> coerce_value("human.mass", True, 30.0)
    Traceback (most recent call last):
    ...
    phmassage.errors.ParameterError: `human.mass` must be a number; got True.
    >>> coerce_value("arm.stiffness", "1,2,3", np.ones(4))
    Traceback (most recent call last):
    ...
    phmassage.errors.ParameterError: `arm.stiffness` must have 4 entries (as now) or be one number; got 3.
    """
    if current is None:
        return value
    if isinstance(current, bool | np.bool_):
        if isinstance(value, bool | np.bool_):
            return bool(value)
        key = value.strip().lower() if isinstance(value, str) else value
        if isinstance(key, numbers.Integral) and key in (0, 1):
            return bool(key)
        if isinstance(key, str) and key in BOOL_WORDS:
            return BOOL_WORDS[key]
        raise ParameterError(
            f"`{name}` must be true or false (true/false, yes/no, on/off, 1/0); got {value!r}."
        )
    if isinstance(current, str):
        if not isinstance(value, str):
            raise ParameterError(f"`{name}` must be text; got {value!r}.")
        return value.strip()
    if isinstance(current, np.ndarray):
        entries = _entries(name, value)
        if len(entries) == 1 and not (isinstance(value, np.ndarray | list | tuple) and np.ndim(value) > 0):
            return np.full(current.shape, _number(name, entries[0]))
        if len(entries) != current.size:
            raise ParameterError(
                f"`{name}` must have {current.size} entries (as now) or be one number; got {len(entries)}."
            )
        nested = isinstance(value, np.ndarray | list | tuple)
        if nested and _shape(value) not in (current.shape, (current.size,)):
            raise ParameterError(
                f"`{name}` must have shape {current.shape} (or {current.size} entries); got {_shape(value)}."
            )
        return np.array([_number(name, e) for e in entries], dtype=float).reshape(current.shape)
    if isinstance(current, numbers.Real):
        return _number(name, value)
    return value


def parse_assignment(text: str) -> tuple[str, object]:
    """Split ``"name=value"`` into the dotted name and the parsed value."""
    if "=" not in text:
        raise ParameterError(f"`--set` takes name=value; got {text!r}.")
    name, value = text.split("=", 1)
    name = name.strip()
    if not name:
        raise ParameterError(f"`--set` takes name=value; got {text!r}.")
    return name, parse_value(value)


def override_items(overrides) -> list[tuple[str, object]]:
    """The ``(name, value)`` pairs of `overrides`: a mapping, or an iterable of pairs or of
    ``"name=value"`` texts (parsed as ``--set`` parses them; one text alone is one assignment).

    >>> override_items(["tissue.stiffness=6e3", ("sim.duration", 2.0)])
    [('tissue.stiffness', 6000.0), ('sim.duration', 2.0)]

    Raises
    ------
    ParameterError
        For an entry that is neither a ``(name, value)`` pair with a text name nor a
        ``"name=value"`` text, naming `overrides`.
    """
    if isinstance(overrides, Mapping):
        return list(overrides.items())
    if isinstance(overrides, str):
        overrides = [overrides]
    try:
        entries = list(overrides)
    except TypeError:
        raise ParameterError(
            f"`overrides` must be a mapping or an iterable of (name, value) pairs; got {overrides!r}."
        ) from None
    items = []
    for entry in entries:
        if isinstance(entry, str):
            if "=" not in entry:
                raise ParameterError(f"`overrides` entries as text take name=value; got {entry!r}.")
            items.append(parse_assignment(entry))
        elif isinstance(entry, (tuple, list)) and len(entry) == 2 and isinstance(entry[0], str):
            items.append((entry[0], entry[1]))
        else:
            raise ParameterError(
                f"`overrides` entries must be (name, value) pairs or 'name=value' texts; got {entry!r}."
            )
    return items


def apply_overrides(config: Mapping[str, object], overrides: Iterable[tuple[str, object]] | Mapping):
    """Return a copy of `config` with the dotted overrides applied and validated.

    Raises
    ------
    ParameterError
        For an unknown name (listing close matches) or a value the record refuses (naming the
        dotted parameter); an override the record's other values make void (its
        ``check_overrides(given, section)``: ``sim.jacobian`` with an explicit ``sim.method``).
    """
    items = override_items(overrides)
    known = parameter_names(config)
    by_section: dict[str, dict[str, object]] = {}
    given: dict[str, object] = {}
    for name, value in items:
        if name not in known:
            close = difflib.get_close_matches(name, known, n=4, cutoff=0.5)
            hint = f" Close matches: {', '.join(close)}." if close else f" Known: {', '.join(known)}."
            raise ParameterError(f"unknown parameter `{name}`.{hint}")
        if name in given:
            raise ParameterError(
                f"`{name}` is set twice ({given[name]!r} and {value!r}); give each parameter once."
            )
        given[name] = value
        section, field = name.split(".", 1)
        by_section.setdefault(section, {})[field] = coerce_value(name, value, getattr(config[section], field))
    out = dict(config)
    for section, changes in by_section.items():
        record = config[section]
        try:
            out[section] = dataclasses.replace(record, **changes)
        except (TypeError, ValueError) as exc:  # ParameterError is a ValueError
            names = ", ".join(f"`{section}.{f}`" for f in _at_fault(record, changes))
            raise ParameterError(f"invalid value for {names}: {exc}") from exc
        check = getattr(out[section], "check_overrides", None)
        if check is not None:  # a setting the record holds but its other values make void
            check(set(changes), section)
    return out


def _at_fault(record, changes: dict) -> list[str]:
    """The fields of `changes` the record refuses: those refused on their own (each replaced
    alone); else, when only a combination is refused (``tank.initial_energy`` below a new
    ``tank.min_energy``), those without which the others pass; else all of them."""

    def refused(fields) -> bool:
        try:
            dataclasses.replace(record, **{f: changes[f] for f in fields})
        except (TypeError, ValueError):
            return True
        return False

    if len(changes) == 1:
        return list(changes)
    alone = [f for f in changes if refused([f])]
    if alone:
        return alone
    needed = [f for f in changes if not refused([g for g in changes if g != f])]
    return needed or list(changes)


@contextlib.contextmanager
def naming_overrides(section: str, given):
    """Name the dotted parameter in a :class:`ParameterError` a component raises while it is built.

    A component's own checks name its argument (```head_frame` 'abc' is not a frame``); when
    that argument is the field of `section` that an override set (`given`: the overridden dotted
    names), the error is re-raised as :func:`apply_overrides` words its own: ``invalid value for
    `arm.head_frame`: …``.

    >>> with naming_overrides("arm", {"arm.head_frame"}):
    ...     raise ParameterError("`head_frame` 'abc' is not a frame.")
    Traceback (most recent call last):
    ...
    phmassage.errors.ParameterError: invalid value for `arm.head_frame`: `head_frame` 'abc' is not a frame.
    """
    try:
        yield
    except ParameterError as exc:
        text = str(exc)
        field = text[1:].split("`", 1)[0] if text.startswith("`") else None
        if field is None or f"{section}.{field}" not in set(given):
            raise
        raise ParameterError(f"invalid value for `{section}.{field}`: {text}") from exc
