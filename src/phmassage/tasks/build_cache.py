"""A per-process cache of the parts of a scenario build that depend on few parameters.

:func:`~phmassage.tasks.scenarios.build_scenario` keeps here what is costly to build and depends
only on values a sweep point usually does not change, keyed by exactly those values:

``"arm_model"``
    the Pinocchio model parsed from the bundled URDF (keyed by the file name); every arm gets its
    own copy of it (``FlexibleJointArm.from_model``);
``"gravity_samples"``
    the configurations the impedance controller's contraction and convexity checks sample, and
    the gravity Hessian there (:func:`~phmassage.components.controller.contraction.sample_gravity`),
    keyed by the model (they depend on its gravity and joint limits only);
``"joint_reference"``
    the head targets of the joint reference and their inverse kinematics
    (:func:`~phmassage.tasks.ik.solve_head_path`), ~94 % of the build of a 10-s scenario, keyed
    by the arm's model and head frame, every value that defines the compensated head reference
    (task, motion parameters, site pose, head radius, start point, ramp time, compliance
    feed-forward, elastic tissue law), the sample times, the start posture and the tolerance.

A hit returns the very numbers a miss computes (the same functions on the same inputs), so the
cache never changes a result: a sweep over ``controller.damping`` solves the inverse kinematics
once per process instead of once per point. The cached arrays are read-only; each kind keeps its
:data:`MAX_ENTRIES` most recently used entries. :func:`clear` empties it (e.g. after editing the
bundled URDF in a running session), :func:`info` counts hits and misses.

>>> from phmassage.tasks import build_cache
>>> build_cache.clear()
>>> build_cache.lookup("example", (1, 2.0), lambda: "built")
'built'
>>> build_cache.lookup("example", (1, 2.0), lambda: "built again")
'built'
>>> build_cache.info()["example"]
CacheInfo(hits=1, misses=1, entries=1)
>>> build_cache.clear()
"""

from __future__ import annotations

import dataclasses
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import NamedTuple, TypeVar

import numpy as np

__all__ = ["MAX_ENTRIES", "CacheInfo", "clear", "info", "values", "lookup", "fingerprint"]

#: entries kept per kind (least recently used dropped first)
MAX_ENTRIES = 32

T = TypeVar("T")


class CacheInfo(NamedTuple):
    """Use of one kind of entry since the last :func:`clear`."""

    hits: int
    misses: int
    entries: int


_LOCK = threading.Lock()
_STORE: dict[str, OrderedDict] = {}
_COUNTS: dict[str, list[int]] = {}  # kind -> [hits, misses]


def clear() -> None:
    """Drop every entry and reset the counts."""
    with _LOCK:
        _STORE.clear()
        _COUNTS.clear()


def info() -> dict[str, CacheInfo]:
    """Hits, misses and entries of each kind used since the last :func:`clear`."""
    with _LOCK:
        return {k: CacheInfo(c[0], c[1], len(_STORE.get(k, ()))) for k, c in _COUNTS.items()}


def values(kind: str) -> list:
    """The stored values of `kind`, least recently used first (to inspect the cache)."""
    with _LOCK:
        return list(_STORE.get(kind, {}).values())


def lookup(kind: str, key: Hashable | None, compute: Callable[[], T]) -> T:
    """The value of `kind` stored under `key`, else ``compute()`` stored there and returned.

    `key` must hold every value the result depends on (:func:`fingerprint` makes one of numbers,
    arrays and parameter records); None computes without storing. The value is shared by every
    later hit: store only what nobody modifies (read-only arrays, frozen records).
    """
    if key is None:
        return compute()
    with _LOCK:
        store = _STORE.setdefault(kind, OrderedDict())
        counts = _COUNTS.setdefault(kind, [0, 0])
        if key in store:
            store.move_to_end(key)
            counts[0] += 1
            return store[key]
        counts[1] += 1
    value = compute()  # outside the lock: a slow build does not block other threads
    with _LOCK:
        store = _STORE.setdefault(kind, OrderedDict())
        store[key] = value
        store.move_to_end(key)
        while len(store) > MAX_ENTRIES:
            store.popitem(last=False)
    return value


def fingerprint(value) -> Hashable | None:
    """A hashable key equal for equal values, bit for bit: floats by their exact bits (``-0.0`` is
    not ``0.0``), arrays by dtype, shape and bytes, frozen dataclasses by type and fields, tuples
    and lists element-wise; None for anything else (:func:`lookup` then stores nothing).

    >>> fingerprint((1.0, np.array([0.5, 2.0]))) == fingerprint((1.0, np.array([0.5, 2.0])))
    True
    >>> fingerprint(0.0) == fingerprint(-0.0), fingerprint(lambda d: d)
    (False, None)
    """
    if value is None or isinstance(value, bool | int | str):
        return (type(value).__name__, value)
    if isinstance(value, float | np.floating):
        return ("float", float(value).hex())
    if isinstance(value, np.ndarray):
        if value.dtype == object:
            return None
        return ("array", value.dtype.str, value.shape, np.ascontiguousarray(value).tobytes())
    if isinstance(value, tuple | list):
        parts = tuple(fingerprint(v) for v in value)
        return None if any(p is None for p in parts) else ("seq", parts)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        if not type(value).__dataclass_params__.frozen:
            return None
        fields = tuple(fingerprint(getattr(value, f.name)) for f in dataclasses.fields(value))
        if any(p is None for p in fields):
            return None
        return (type(value).__module__, type(value).__qualname__, fields)
    return None
