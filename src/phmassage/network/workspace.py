"""The network's workspace: the evaluation caches of the last point (the library's one cache).

Every :class:`~phmassage.network.Network` method that evaluates components at a point ``(t, x,
mode)`` builds their contexts through :meth:`Workspace.caches_at` (the per-mode plans of
:mod:`.plan` write its steps out inline: the same key, the same fresh dicts), so a component asked for
signals, outputs, ẋ and powers, storage and Jacobian blocks at the same point sees the same
``ctx.cache`` dict (:func:`phmassage.system.cached`); a call at a new point starts fresh dicts.
It is scratch, not state and not parameters: turning it off (``network.caching = False``) changes
nothing but speed (and round-off of solves warm-started from the previous call).
"""

from __future__ import annotations

import numpy as np

__all__ = ["Workspace", "key_bytes"]

_F64 = np.dtype(np.float64)


def key_bytes(x) -> bytes:
    """The bytes of `x` as float64, the state part of a point's key."""
    return np.asarray(x, dtype=float).tobytes()


class Workspace:
    """The evaluation caches of the last point a network evaluated.

    Attributes
    ----------
    key : tuple or None
        ``(t, mode, x bytes)`` of that point.
    caches : list of dict or None
        One dict per component, handed to it as ``ctx.cache``.
    switching : ndarray or None
        The switching-function values at that point.
    enabled : bool
        False turns caching off (:attr:`Network.caching`).
    none : list
        ``[None] * n_components``: the caches handed out when caching is off.
    """

    __slots__ = ("key", "caches", "switching", "contexts", "enabled", "none")

    def __init__(self, n_slots: int):
        self.key = None
        self.caches = None
        self.switching = None
        self.contexts = None  # (ctxs, published) of the point, built with every publisher
        self.enabled = True
        self.none = [None] * n_slots

    def clear(self) -> None:
        """Forget the last point."""
        self.key = self.caches = self.switching = self.contexts = None

    def caches_at(self, t, x, mode) -> list:
        """The per-component caches of point ``(t, x, mode)``: the last point's, or fresh ones.

        One entry: a call at a new point drops the caches of the previous one.  With caching off,
        a list of None.  The per-mode plans (:mod:`.plan`) write the same steps out inline.
        """
        if not self.enabled:
            return self.none
        is_f64 = type(x) is np.ndarray and (x.dtype is _F64 or x.dtype == _F64)
        key = (t, mode, x.tobytes() if is_f64 else key_bytes(x))
        if self.key == key:
            return self.caches
        caches = [{} for _ in self.none]
        self.key, self.caches, self.switching, self.contexts = key, caches, None, None
        return caches
