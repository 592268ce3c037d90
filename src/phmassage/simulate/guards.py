"""Guards: the zero crossings that switch the discrete mode (docs/physics.md §1, §6).

A guard is an object (name, function, direction, reset to the next mode), not attributes set on
a function; :func:`~phmassage.simulate.simulate` owns the stop–reset–restart loop.

A :class:`Guard` is a scalar function of ``(t, x, mode)`` whose zero crossing, in its
``direction``, stops the integration; ``reset`` then names the next mode (or ``None``: the run
stops there).  :func:`network_guards` builds, for the current mode, one make/break guard per
switched component of a network (on its switching function, Δ for a contact) and, optionally,
one penetration-limit guard per contact: a switched component that declares ``is_contact = True``
(its switching function is a signed distance Δ, m; :func:`is_contact`).  A generic switched
element (a clutch on a time switch, say) gets no penetration limit.

Trigger rule
------------
The direction of a make/break guard is chosen from the *current* mode, so that only the
crossing that leaves the mode's region counts: separated (Δ > 0) fires on Δ decreasing through
zero, contact (Δ ≤ 0) on Δ increasing through zero.  At the restart instant after a switch the
guard value is (nearly) zero and moves *into* the new mode's region, which is not a crossing in
the guard's direction, so the guard does not fire again (scipy's rule: ``up = g <= 0 <= g_new``,
``down = g >= 0 >= g_new``, restricted by direction).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import final

import numpy as np

from ..errors import ParameterError

__all__ = [
    "Guard",
    "SwitchingEntry",
    "SegmentEvents",
    "network_guards",
    "mode_region_sign",
    "mode_label",
    "mode_for_value",
    "is_contact",
    "mode_names",
    "NonFiniteSwitching",
    "NAN_SWITCHING_HINT",
]


class NonFiniteSwitching(Exception):
    """A switching function returned NaN (``t``, ``x``, and the entry ``index`` of the network's
    switching functions): its sign selects no mode, so the run stops there (:mod:`.run`)."""

    def __init__(self, t, x, index: int):
        super().__init__(f"switching function {index} returned nan")
        self.t, self.x, self.index = t, np.array(x, dtype=float), index


def _refuse_nan(t, x, values) -> None:
    """Raise NonFiniteSwitching for the first NaN among the switching-function `values`."""
    for i, v in enumerate(values):
        if v != v:
            raise NonFiniteSwitching(t, x, i)


#: what a NaN switching function is told (at the start of a run, :mod:`.solve`, and during it, :mod:`.run`)
NAN_SWITCHING_HINT = "a switching function must return a number whose sign selects the mode."


def _component(network, name: str):
    """Component `name` of `network`, or None for a network without a ``components`` mapping."""
    return network.components.get(name) if hasattr(network.components, "get") else None


@dataclass(frozen=True)
class Guard:
    """A zero-crossing condition that stops the integration and resets the mode.

    Parameters
    ----------
    name : str
        Name used in events and messages, e.g. ``"contact.make"``.
    fn : callable
        ``fn(t, x, mode) -> float``; ``x`` is the network state (without ledger quadratures).
    direction : {-1, 0, 1}
        ``-1`` fires on a positive → negative crossing, ``+1`` on negative → positive, ``0`` on both
        (scipy's convention).
    reset : callable or None
        ``reset(t, x, mode) -> new_mode``; ``None`` makes the guard a stop condition.
    component : str or None
        The switched component this guard belongs to (for the dwell rule and the ledger).
    kind : {"switch", "limit", "stop"}
        ``"switch"`` changes mode, ``"limit"`` reports an error (penetration limit), ``"stop"``
        ends the run successfully.

    Examples
    --------
    >>> g = Guard("floor", lambda t, x, mode: x[0], -1)
    >>> g.kind, g(0.0, [0.5], (0,))
    ('stop', 0.5)
    """

    name: str
    fn: Callable
    direction: int = 0
    reset: Callable | None = None
    component: str | None = None
    kind: str | None = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError(f"`name` must be a non-empty string; got {self.name!r}.")
        if not callable(self.fn):
            raise ParameterError(f"`fn` of guard `{self.name}` must be callable; got {self.fn!r}.")
        if self.direction not in (-1, 0, 1):
            raise ParameterError(
                f"`direction` of guard `{self.name}` must be -1, 0 or 1; got {self.direction!r}."
            )
        if self.reset is not None and not callable(self.reset):
            raise ParameterError(f"`reset` of guard `{self.name}` must be callable or None.")
        kind = self.kind or ("stop" if self.reset is None else "switch")
        if kind not in ("switch", "limit", "stop"):
            raise ParameterError(f"`kind` must be 'switch', 'limit' or 'stop'; got {kind!r}.")
        object.__setattr__(self, "kind", kind)

    def __call__(self, t, x, mode) -> float:
        return float(self.fn(t, np.asarray(x), mode))


def mode_names(network, name: str) -> tuple[str, ...]:
    """The mode names of switched component `name` (its ``modes``; the contact's by default).

    Examples
    --------
    >>> from phmassage.simulate.toys import PressedMass
    >>> mode_names(PressedMass(), "tissue")
    ('separated', 'contact')
    """
    comp = _component(network, name)
    return tuple(getattr(comp, "modes", ()) or ("separated", "contact"))


def is_contact(network, name: str) -> bool:
    """Does switched component `name` declare ``is_contact = True`` (its switching function is Δ)?

    A contact's switching function is the signed distance Δ (m, docs/physics.md §1), so that a
    depth ``−Δ`` can be limited (``simulate``'s ``max_penetration``); any other switched
    component (a :class:`~phmassage.dirac.switched.SwitchedDirac` element, a user's component
    without the attribute) is not a contact.

    Examples
    --------
    >>> from phmassage.simulate.toys import PressedMass
    >>> is_contact(PressedMass(), "tissue"), is_contact(PressedMass(), "body")
    (True, False)
    """
    comp = _component(network, name)
    return getattr(comp, "is_contact", False) is True


def mode_label(network, mode) -> str:
    """Human-readable mode: ``'contact'`` for one switched component, ``'a=contact, b=separated'``.

    Examples
    --------
    >>> class N:
    ...     switched_components = ("contact",)
    ...     components = {}
    >>> mode_label(N(), (1,))
    'contact'
    """
    names = tuple(getattr(network, "switched_components", ()))
    mode = tuple(mode) if mode is not None else ()
    if not names or not mode:
        return "unswitched" if not mode else str(mode)
    labels = []
    for name, m in zip(names, mode):
        modes = mode_names(network, name)
        labels.append(modes[m] if 0 <= m < len(modes) else str(m))
    if len(labels) == 1:
        return labels[0]
    return ", ".join(f"{n}={lab}" for n, lab in zip(names, labels))


def mode_region_sign(network, name: str, mode_index: int) -> int:
    """The sign of the switching function inside mode ``mode_index`` of component ``name``.

    Uses the component's ``mode_for(value)`` when it has one; otherwise the contact convention of
    docs/physics.md §1 (mode 0 = separated ⇔ Δ > 0, mode 1 = contact ⇔ Δ ≤ 0).
    """
    comp = _component(network, name)
    mode_for = getattr(comp, "mode_for", None)
    if mode_for is not None:
        try:
            if mode_for(1.0) == mode_index and mode_for(-1.0) != mode_index:
                return 1
            if mode_for(-1.0) == mode_index and mode_for(1.0) != mode_index:
                return -1
        except NotImplementedError:
            pass
    return 1 if mode_index == 0 else -1


def mode_for_value(network, name: str, value: float) -> int:
    """The mode of switched component `name` whose region contains switching-function `value`.

    Uses the component's ``mode_for(value)`` when it has one; otherwise the contact convention
    (mode 0 = separated ⇔ Δ > 0, mode 1 = contact).

    Examples
    --------
    >>> from phmassage.simulate.toys import PressedMass
    >>> mode_for_value(PressedMass(), "tissue", -1e-3)
    1
    """
    comp = _component(network, name)
    mode_for = getattr(comp, "mode_for", None)
    if mode_for is not None:
        try:
            return int(mode_for(value))
        except NotImplementedError:
            pass
    return 0 if value > 0 else 1


@final
@dataclass(frozen=True, eq=False)
class SwitchingEntry:
    """A guard function read from the network's switching functions: entry `index`, plus `offset`.

    ``entry(t, x, mode)`` is ``network.switching_functions(t, x, mode)[index] (+ offset)``;
    :meth:`of` gives the same number from a vector of switching-function values already computed,
    so that all the guards of a segment are checked from one call (:class:`SegmentEvents`).

    Examples
    --------
    >>> from phmassage.simulate.toys import PressedMass
    >>> net = PressedMass()
    >>> entry = SwitchingEntry(net, 0, 0.1)
    >>> x = net.initial_state()
    >>> bool(entry(0.0, x, (0,)) == entry.of(net.switching_functions(0.0, x, (0,))))
    True
    """

    network: object
    index: int
    offset: float | None = None  # added to the entry (the penetration limit); None: the entry itself

    def of(self, values):
        """This guard's value from the vector of switching-function values at the same point."""
        value = values[self.index]
        return value if self.offset is None else value + self.offset

    def __call__(self, t, x, mode):
        value = self.of(self.network.switching_functions(t, x, mode))
        if value != value:  # NaN selects no mode
            _refuse_nan(t, x, self.network.switching_functions(t, x, mode))
        return value


@final
class SegmentEvents:
    """A segment's guards as terminal events on the ODE state ``y = (x, q)``, with the restart rule.

    A sequence of scipy event functions ``event(t, y)`` (``terminal`` and ``direction``
    attributes), for ``solve_ivp`` and other solvers, and the same values as one vector:
    :meth:`values` evaluates all the guards whose function is a :class:`SwitchingEntry` of
    `network` from one ``network.switching_functions`` call, the others (user guards) one by one.

    Parameters
    ----------
    guards : sequence of Guard
    network : SimulableNetwork
    mode : tuple of int
        The segment's mode.
    n : int
        Number of network states (``x = y[:n]``).
    t0 : float
        Start of the segment, s.
    armed : sequence of float or None
        Per guard, the sign it takes at ``t0`` (restart rule of :mod:`.run`: the value
        ``sign × 1e-300`` at ``t == t0``), or None: its own value there.
    """

    def __init__(self, guards, network, mode, n: int, t0: float, armed):
        self.guards = tuple(guards)
        self.network, self.mode, self.n, self.t0 = network, tuple(mode), int(n), t0
        self.armed = tuple(armed)
        self.direction = np.array([g.direction for g in self.guards], dtype=float)
        own = [isinstance(g.fn, SwitchingEntry) and g.fn.network is network for g in self.guards]
        self._own = [(k, g.fn) for k, g in enumerate(self.guards) if own[k]]
        self._others = [k for k in range(len(self.guards)) if not own[k]]
        self._events = [_Event(self, k) for k in range(len(self.guards))]
        # every guard the network's own and none armed at t0: values() is one call and a list
        self._only_own = all(own) and bool(own)
        self._armed_own = any(self.armed[k] is not None for k, _ in self._own)
        self._entries = tuple(entry for _, entry in self._own)

    def __len__(self) -> int:
        return len(self.guards)

    def __getitem__(self, k):
        return self._events[k]

    def __iter__(self):
        return iter(self._events)

    def value(self, k: int, t, y):
        """Guard `k` at ``(t, y)`` (the restart rule applied)."""
        sign = self.armed[k]
        if sign is not None and t == self.t0:
            return sign * 1e-300
        return self.guards[k].fn(t, y[: self.n], self.mode)

    def values(self, t, y) -> list:
        """All the guards at ``(t, y)``, the network's own from one ``switching_functions`` call.

        The network's float64 values are read as Python floats (``tolist``: the same numbers); a
        NaN among them raises :class:`NonFiniteSwitching`.
        """
        if self._only_own and not (self._armed_own and t == self.t0):
            sf = _floats(self.network.switching_functions(t, y[: self.n], self.mode))
            if (total := sum(sf)) != total:  # a NaN (or +inf and -inf) among them
                _refuse_nan(t, y[: self.n], sf)
            return [entry.of(sf) for entry in self._entries]
        out = [None] * len(self.guards)
        at_start = t == self.t0
        pending = []
        for k, entry in self._own:
            sign = self.armed[k]
            if sign is not None and at_start:
                out[k] = sign * 1e-300
            else:
                pending.append((k, entry))
        if pending:
            sf = _floats(self.network.switching_functions(t, y[: self.n], self.mode))
            _refuse_nan(t, y[: self.n], sf)
            for k, entry in pending:
                out[k] = entry.of(sf)
        for k in self._others:
            out[k] = self.value(k, t, y)
        return out


_F64 = np.dtype(np.float64)


def _floats(values):
    """A float64 array of switching-function values as a list of floats (the same numbers; cheaper
    to index and compare), anything else as it is."""
    if type(values) is np.ndarray and values.dtype is _F64:
        return values.tolist()
    return values


@final
class _Event:
    """Guard `k` of a :class:`SegmentEvents` as a terminal scipy event function."""

    terminal = True

    def __init__(self, events: SegmentEvents, k: int):
        self._events, self._k = events, k
        self.direction = events.guards[k].direction

    def __call__(self, t, y):
        return self._events.value(self._k, t, y)


def network_guards(network, mode, *, max_penetration: float | None = None) -> list[Guard]:
    """Make/break guards for ``mode`` (one per switched component) and penetration limits.

    Parameters
    ----------
    network : Network
        Anything with ``switched_components``, ``components`` and
        ``switching_functions(t, x, mode) -> (k,)``.
    mode : tuple of int
        Current discrete mode, one entry per switched component.
    max_penetration : float or None
        Depth ``−Δ`` (m) of a contact beyond which the run is stopped with an error; ``None``: no
        limit.

    Returns
    -------
    list of Guard
        For component ``c`` in mode ``m``: ``"c.make"`` or ``"c.break"`` (direction leaving the
        region of ``m``) and, if a limit is given and ``c`` is a contact (:func:`is_contact`:
        its switching function is Δ), ``"c.penetration"`` (``Δ + max_penetration``, direction −1).
    """
    names = tuple(getattr(network, "switched_components", ()))
    guards = []
    for i, name in enumerate(names):
        sign = mode_region_sign(network, name, mode[i])

        def reset(t, x, mode, _i=i, _name=name, _sign=sign):
            value = network.switching_functions(t, x, mode)[_i]
            new = mode_for_value(network, _name, value)
            if new == mode[_i]:
                # located root on the old side by round-off: go to the other region anyway
                new = mode_for_value(network, _name, -float(_sign))
            out = list(mode)
            out[_i] = new
            return tuple(out)

        modes = mode_names(network, name)
        label = modes[mode[i]] if 0 <= mode[i] < len(modes) else str(mode[i])
        action = "make" if label == "separated" else ("break" if label == "contact" else f"leave_{label}")
        switch = SwitchingEntry(network, i)
        guards.append(Guard(f"{name}.{action}", switch, -sign, reset, component=name, kind="switch"))
        if max_penetration is not None and is_contact(network, name):
            limit = SwitchingEntry(network, i, max_penetration)
            guards.append(Guard(f"{name}.penetration", limit, -1, None, component=name, kind="limit"))
    return guards
