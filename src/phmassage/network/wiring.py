"""How a network joins its components: everything resolved once, at build, into index arrays.

Connecting a ``flow_out`` port ``a`` to an ``effort_out`` port ``b`` is the junction

    f_a = f_b,      e_a = −e_b                         (docs/conventions.md)

so that ``e_aᵀf_a + e_bᵀf_b = 0``: the effort_out component's input is the flow the flow_out
component returns, and the flow_out component's input is minus the effort the effort_out component
returns.  Every port output is stacked into one vector

    Y = [port outputs of all components (n_inputs) | values of the exported ports' sources | 0]

and every port input is ``U = sign · Y[src]`` (:class:`Wiring`): no reduction, look-up by port name
or validation happens per call.  A :class:`Slot` holds what the network knows of one component
(its state and input slices, its mode entry, its signal inputs, whether it has feed-through).
"""

from __future__ import annotations

import types
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..ports import PowerPort
from ..system import AbstractPHSystem

__all__ = ["Slot", "Wiring", "make_slots", "wire"]


@dataclass(frozen=True, slots=True, eq=False)
class Slot:
    """One component of a network, as the evaluation needs it (resolved at build).

    Attributes
    ----------
    name : str
        The component's name in the network.
    comp : AbstractPHSystem
    index : int
        Its position in the network's component order.
    xs, us : slice
        Its state in the network state; its port inputs in ``U`` (and outputs in ``Y``).
    n_u : int
        ``comp.n_inputs``.
    mode_pos : int
        Its entry in a network mode, −1 for an unswitched component.
    feedthrough : bool
        Whether its outputs read its inputs (it declares ``feedthrough``).
    sig_in : tuple of (str, int, str)
        Per signal input: its own input name, the publisher's slot index, the published name.
    publishes : bool
        Whether any of its signal outputs is wired.
    """

    name: str
    comp: AbstractPHSystem
    index: int
    xs: slice
    us: slice
    n_u: int
    mode_pos: int
    feedthrough: bool
    sig_in: tuple
    publishes: bool


@dataclass(frozen=True, eq=False)
class Wiring:
    """The power connections and exports as index arrays: ``U = sign · Y[src]``.

    Attributes
    ----------
    port_index : mapping
        Full port name → ``(slice in U and Y, PowerPort)``.
    src, sign : ndarray (n_inputs,)
        Where each port input is read in ``Y``, and its sign (−1 for the input of a flow_out
        port connected to an effort_out one).
    sources : tuple of (slice, callable)
        The slots of ``Y`` holding each driven exported port's ``source(t)``.
    ny : int
        Length of ``Y``: the outputs, the source values and one trailing zero.
    zero_pad : bool
        Whether some input reads the trailing zero (an export with zero input).
    """

    port_index: Mapping[str, tuple[slice, PowerPort]]
    src: np.ndarray
    sign: np.ndarray
    sources: tuple
    ny: int
    zero_pad: bool


def wire(components: Mapping, uslices: Mapping, power, exports: Mapping) -> Wiring:
    """The :class:`Wiring` of `power` connections ``(flow_out, effort_out)`` and `exports`.

    `uslices` gives each component's slice of ``U``; `exports` maps each exported port to its
    source (None for zero input).  Checked by the builder before.
    """
    port_index: dict[str, tuple[slice, PowerPort]] = {}
    for name, comp in components.items():
        base = uslices[name].start
        j = 0
        for p in comp.ports:
            port_index[f"{name}.{p.name}"] = (slice(base + j, base + j + p.dim), p)
            j += p.dim
    n_u = sum(sl.stop - sl.start for sl in uslices.values())
    src = np.empty(n_u, dtype=np.intp)
    sign = np.ones(n_u)
    for fo, eo in power:
        sf, _ = port_index[fo]
        se, _ = port_index[eo]
        src[se] = np.arange(sf.start, sf.stop)  # effort_out input = flow of flow_out port
        src[sf] = np.arange(se.start, se.stop)  # flow_out input = − effort of effort_out port
        sign[sf] = -1.0
    sources = []
    j = n_u
    for p, fn in exports.items():
        sl, port = port_index[p]
        if fn is None:
            src[sl] = -1  # the trailing zero
        else:
            src[sl] = np.arange(j, j + port.dim)
            sources.append((slice(j, j + port.dim), fn))
            j += port.dim
    zero_pad = bool(np.any(src < 0))
    src[src < 0] = j
    return Wiring(types.MappingProxyType(port_index), src, sign, tuple(sources), j + 1, zero_pad)


def make_slots(components: Mapping, xslices: Mapping, uslices: Mapping, signals, switched) -> tuple:
    """One :class:`Slot` per component, in order; `signals` are the ``(output, input)`` pairs."""
    names = list(components)
    published: dict[str, set] = {}
    sig_in: dict[str, list] = {}
    for out, inp in signals:
        oc, _, on = out.rpartition(".")
        ic, _, iname = inp.rpartition(".")
        published.setdefault(oc, set()).add(on)
        sig_in.setdefault(ic, []).append((iname, names.index(oc), on))
    slots = []
    for i, name in enumerate(names):
        comp = components[name]
        slots.append(
            Slot(
                name=name,
                comp=comp,
                index=i,
                xs=xslices[name],
                us=uslices[name],
                n_u=comp.n_inputs,
                mode_pos=switched.index(name) if comp.modes else -1,
                feedthrough=bool(comp.has_feedthrough),
                sig_in=tuple(sig_in.get(name, ())),
                publishes=name in published,
            )
        )
    return tuple(slots)
