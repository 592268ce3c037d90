"""Which of a network's callbacks made a run or a build fail: the diagnosis behind a failure message.

A run fails at the simulate boundary (:mod:`phmassage.simulate.run`) when a call into the network
raises or returns NaN; a build fails when a user callback raises at the initial state of the
sample checks (:mod:`.checks`).  The error a user sees should say *which* callback did it (an
exported port's source, a component's method, an element's switching function, a user guard), at
what time, with the original exception chained; nothing of this is paid on the hot path: it is
worked out once, after the failure, from the exception's traceback and, when the traceback shows
no user code (a source's value of the wrong shape fails in the network's own assignment), by
calling each source once more at the failure time.

* :func:`find_culprit` reads the traceback: the innermost frame that runs a source, a switching
  function or a user guard (by code object), or a method of one of ``network.components`` (by
  ``self``), and the time and state of the innermost network call (its locals ``t`` and ``x``).
* :func:`probe_sources` calls every exported port's source at one time and reports the first that
  raises or returns something the port cannot take (not a float array of the port's size, or
  not finite).

Both read the network only through public members, looked up with ``getattr`` (a
:class:`~phmassage.network.Network` has them; another
:class:`~phmassage.simulate.protocol.SimulableNetwork` may not, and then gets the generic
message): ``components``, ``declaration.exports`` (port → source), ``elements`` (name → element
with ``switching_function``) and ``port_slice(port)``.
"""

from __future__ import annotations

import os
import traceback
from numbers import Real
from typing import NamedTuple

import numpy as np

__all__ = ["Culprit", "find_culprit", "probe_sources"]


class Culprit(NamedTuple):
    """The callback that raised, and where the failing call was made."""

    what: str  # e.g. "the source of exported port `s.left` (<lambda>, model.py:12)"
    t: float | None  # time of the failing network call, s (None: not seen in the traceback)
    x: np.ndarray | None  # network state of that call (None: not seen)


def _sources(network) -> dict:
    exports = getattr(getattr(network, "declaration", None), "exports", None) or {}
    return {p: fn for p, fn in exports.items() if fn is not None}


def _where(code, line) -> str:
    return f"{code.co_name}, {os.path.basename(code.co_filename)}:{line}"


def _callbacks(network, guards) -> tuple[dict, dict]:
    """``(by code object, by object id)`` of the network's callbacks: what each is called."""
    by_code, by_id = {}, {}

    def add(fn, label):
        code = getattr(fn, "__code__", None)
        if code is not None:
            by_code.setdefault(code, label)
        elif callable(fn):  # a callable object: its __call__ runs with self = fn
            by_id.setdefault(id(fn), label)

    for port, fn in _sources(network).items():
        add(fn, f"the source of exported port `{port}`")
    for name, element in (getattr(network, "elements", None) or {}).items():
        sf = getattr(element, "switching_function", None)
        if sf is not None:
            add(sf, f"the switching function of `{name}`")
    for g in guards:
        add(g.fn, f"guard `{g.name}`")
        if g.reset is not None:
            add(g.reset, f"the reset of guard `{g.name}`")
    for name, comp in (getattr(network, "components", None) or {}).items():
        by_id.setdefault(id(comp), f"component `{name}`")
    return by_code, by_id


def find_culprit(network, error: BaseException, guards=()) -> Culprit | None:
    """The callback of `network` (or of the user `guards`) in whose code `error` was raised.

    Returns None when the traceback runs through none of them (a failure of the library itself,
    or a value of the wrong shape that only the network's own code trips over:
    :func:`probe_sources`).  ``t`` and ``x`` are read from the innermost frame whose locals hold a
    real ``t`` and a state ``x`` of shape ``(network.n_states,)`` (the network's entry points).

    Examples
    --------
    >>> from phmassage.simulate import Guard
    >>> from phmassage.simulate.toys import Oscillator
    >>> net, g = Oscillator(), Guard("wall", lambda t, x, mode: 1 / int(x[0]), -1)
    >>> try:
    ...     g(0.0, [0.0], ())
    ... except ZeroDivisionError as exc:
    ...     print(find_culprit(net, exc, [g]).what.split(" (")[0])
    guard `wall`
    """
    by_code, by_id = _callbacks(network, guards)
    n = getattr(network, "n_states", None)
    what = t = x = None
    for frame, line in reversed(list(traceback.walk_tb(error.__traceback__))):  # innermost first
        code, f_locals = frame.f_code, frame.f_locals
        if what is None:
            what = _frame_label(code, line, f_locals.get("self"), by_code, by_id)
        if t is None:
            tt, xx = f_locals.get("t"), f_locals.get("x")
            if isinstance(tt, Real) and isinstance(xx, np.ndarray) and xx.shape == (n,):
                t, x = float(tt), xx.copy()
        if what is not None and t is not None:
            break
    return None if what is None else Culprit(what, t, x)


def _frame_label(code, line, owner, by_code, by_id) -> str | None:
    """What a traceback frame runs, if it is one of the callbacks (None otherwise)."""
    label = by_code.get(code)
    if label is not None:
        return f"{label} ({_where(code, line)})"
    label = by_id.get(id(owner)) if owner is not None else None
    if label is None:
        return None
    return f"{label} ({type(owner).__name__}.{code.co_name}, {os.path.basename(code.co_filename)}:{line})"


def probe_sources(network, t: float) -> str | None:
    """The first exported source that fails at time `t`, and how (None: they all give a value).

    A source must return a float array of its port's size (or a float, broadcast over it) with
    finite entries.

    Examples
    --------
    >>> from phmassage.components.linear import Mass
    >>> from phmassage.network import NetworkBuilder
    >>> b = NetworkBuilder()
    >>> b.add("m", Mass(1.0, ports=("p",)))
    >>> b.export("m.p", lambda t: [1.0, 2.0])
    >>> probe_sources(b.build(), 0.0)
    'the source of exported port `m.p` returned shape (2,) for a port of dim 1 (it must return shape (1,))'
    """
    port_slice = getattr(network, "port_slice", None)
    for port, fn in _sources(network).items():
        label = f"the source of exported port `{port}`"
        try:
            value = fn(t)
        except Exception as exc:  # the first call that raises: the one to report
            return f"{label} raised {type(exc).__name__} ({exc})"
        if value is None:
            return f"{label} returned None (it must return the port's input, an array)"
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            return f"{label} returned {type(value).__name__} {value!r:.40}, not numbers"
        if port_slice is not None:
            sl = port_slice(port)
            dim = sl.stop - sl.start
            if arr.shape not in ((), (dim,)):
                must = f"it must return shape ({dim},)"
                return f"{label} returned shape {arr.shape} for a port of dim {dim} ({must})"
        if not np.all(np.isfinite(arr)):
            return f"{label} returned {value!r:.60} at t = {t:.6g} s, not finite"
    return None
