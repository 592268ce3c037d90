"""What a network is declared of, kept by the built network so that it can be used as a component.

A :class:`Declaration` is the builder's record at :meth:`~phmassage.network.NetworkBuilder.build`
(components, elements, connections, exports, exported signals).  Adding a built network to a
builder (``NetworkBuilder.add(name, network)``) copies its declaration with every name prefixed
by ``name.`` (:func:`prefixed`): the outer network is flat, so it runs as fast as one built by
hand, and its names run all the way through (``"robot.arm.q"``, ``"robot.arm.tool"``).  The
prefixed network's exports without a source are its ports, its exported signals its signals.
"""

from __future__ import annotations

import types
from collections.abc import Mapping
from dataclasses import dataclass

__all__ = ["Declaration", "prefixed", "owner"]


@dataclass(frozen=True, eq=False)
class Declaration:
    """A network's parts and wiring, by full name.

    Attributes
    ----------
    components : mapping name → AbstractPHSystem
        In order (names may contain dots: ``"robot.arm"`` for a component of a nested network).
    elements : mapping name → AbstractElement
        Junctions, transformers, gyrators, Dirac structures.
    power : tuple of (str, str)
        Component-to-component connections ``(flow_out port, effort_out port)``.
    bonds : tuple of (str, str)
        Connections with at least one element port.
    signals : tuple of (str, str)
        ``(signal output, signal input)``.
    exports : mapping port → source or None
        Exported power ports (``None``: zero input).
    exported_signals : tuple of str
        Signal outputs visible from outside.
    """

    components: Mapping
    elements: Mapping
    power: tuple
    bonds: tuple
    signals: tuple
    exports: Mapping
    exported_signals: tuple

    def __post_init__(self):
        for name in ("components", "elements", "exports"):
            object.__setattr__(self, name, types.MappingProxyType(dict(getattr(self, name))))
        for name in ("power", "bonds", "signals", "exported_signals"):
            object.__setattr__(self, name, tuple(getattr(self, name)))


def prefixed(declaration: Declaration, prefix: str) -> Declaration:
    """`declaration` with every component, element, port and signal name prefixed by ``prefix.``.

    An empty `prefix` returns the names unchanged.

    Examples
    --------
    >>> d = Declaration({"m": None}, {}, (), (), (), {"m.left": None}, ())
    >>> dict(prefixed(d, "osc").exports)
    {'osc.m.left': None}
    """
    if not prefix:
        return declaration

    def add(name: str) -> str:
        return f"{prefix}.{name}"

    def pairs(items):
        return tuple((add(a), add(b)) for a, b in items)

    return Declaration(
        components={add(n): c for n, c in declaration.components.items()},
        elements={add(n): e for n, e in declaration.elements.items()},
        power=pairs(declaration.power),
        bonds=pairs(declaration.bonds),
        signals=pairs(declaration.signals),
        exports={add(p): s for p, s in declaration.exports.items()},
        exported_signals=tuple(add(s) for s in declaration.exported_signals),
    )


def owner(full: str) -> tuple[str, str]:
    """``"robot.arm.tool"`` → ``("robot.arm", "tool")``: a full port name's owner and port."""
    head, _, port = full.rpartition(".")
    return head, port
