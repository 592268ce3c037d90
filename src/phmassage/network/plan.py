"""Per-mode evaluation plans: the network's hot paths as generated functions (docs/developer.md).

A :class:`ModePlan` holds, for one network mode, the functions ``simulate`` and the reports call
at every point: ẋ with the ledger powers (stacked or as a pair), ẋ alone, the storages, the
switching functions and the port inputs and outputs (for ``port_values`` and the Jacobian).
:func:`build_mode_plan` writes each as Python source, unrolled over the components with every
slice, index array, mode entry, signal name and bound method fixed, and compiles it once
(``compile``/``exec``): no loop over components, no per-call branching on the kind of component,
no context built twice, one output buffer per call.  The generic evaluation of
:class:`~phmassage.network.Network` (its *reference path*, run when ``network.plan`` or
``network.caching`` is off) makes the same calls with the same arguments in the same order, so the
plan's results are the same floats, bit for bit (``tests/unit/test_network_plan.py``).

Each generated function evaluates a point as the reference path does: the point's caches from the
:class:`~.workspace.Workspace` (shared with every other call at the same point), the contexts of
the point reused when another call built them, else built once each (a publisher's with empty
signals, a subscriber's with the signals it reads), then the port outputs in evaluation order
(``U = sign · Y[src]``, or the causal plan of :mod:`.general`), then the components' evaluations.
A plan is built at the first use of its mode and kept with the network; ``ModePlan.source`` is its
text.
"""

from __future__ import annotations

import functools
import linecache
import types
import zlib
from dataclasses import dataclass
from typing import final

import numpy as np

from ..system import AbstractPHSystem, make_context
from .workspace import key_bytes

__all__ = ["ModePlan", "PlanSpec", "build_mode_plan", "signal_getter"]

_EMPTY = types.MappingProxyType({})
_F64 = np.dtype(np.float64)


def signal_getter(comp, names: tuple):
    """``f(x, ctx)``: a dict holding (at least) the signals `names` of `comp`.

    ``comp.signals`` itself unless the component overrides :meth:`AbstractPHSystem.signal`;
    then one ``signal`` call per name.
    """
    if getattr(type(comp), "signal", None) in (None, AbstractPHSystem.signal):
        return comp.signals
    signal = comp.signal
    if len(names) == 1:
        (name,) = names

        def one(x, ctx):
            return {name: signal(name, x, ctx)}

        return one

    def some(x, ctx):
        return {name: signal(name, x, ctx) for name in names}

    return some


@final
@dataclass(frozen=True, eq=False)
class PlanSpec:
    """What a network's plans are generated from (mode-independent; built with the network).

    Attributes
    ----------
    slots : tuple of Slot
        The components (:mod:`.wiring`).
    src, sign : ndarray
        ``U = sign · Y[src]`` (unused when `general` is set).
    sources : tuple of (slice, callable)
        The exported ports' sources, written into ``Y``.
    ny : int
        Length of ``Y``.
    zero_pad : bool
        Whether ``Y`` ends with a zero some input reads.
    exported : tuple of slice
        The exported ports' slices in ``U`` and ``Y`` (their supplied powers ``uᵀy``).
    n_states : int
    workspace : Workspace
        The network's cache of the last point.
    general : GeneralInputs or None
        The causal plans of a network with elements or loops.
    switch_signals : mapping
        Publisher slot index → ``f(x, ctx)`` giving the signals the switched components read.
    port_index : mapping
        Full port name → ``(slice in U and Y, PowerPort)``.
    """

    slots: tuple
    src: np.ndarray
    sign: np.ndarray
    sources: tuple
    ny: int
    zero_pad: bool
    exported: tuple
    n_states: int
    workspace: object
    general: object
    switch_signals: types.MappingProxyType
    port_index: types.MappingProxyType


@final
class ModePlan:
    """The evaluations of a network in one mode, each one generated function of ``(t, x)``.

    Attributes
    ----------
    mode : tuple of int
    rhs_and_powers_stacked : callable
        ``(t, x) -> ndarray (n_states + n_powers,)``: ẋ then the ledger powers.
    rhs_and_powers : callable
        ``(t, x) -> (xdot, powers)``, two new arrays.
    rhs : callable
        ``(t, x) -> xdot`` (the components' ``state_derivative``).
    storages : callable
        ``(t, x) -> ndarray (n_components,)``: H of every component.
    switching_functions : callable
        ``(t, x) -> ndarray``: the switched components' switching functions.
    inputs : callable
        ``(t, x) -> (contexts, U, Y)``: the port inputs and outputs and the contexts of the point.
    source : str
        The generated text (of the functions above; :meth:`port_values` adds its own).
    """

    __slots__ = (
        "mode",
        "rhs_and_powers_stacked",
        "rhs_and_powers",
        "rhs",
        "storages",
        "switching_functions",
        "inputs",
        "source",
        "_spec",
        "_ports",
    )

    def __init__(self, mode, functions: dict, source: str, spec: PlanSpec):
        self.mode = mode
        for name in self.__slots__[1:-3]:
            setattr(self, name, functions[name])
        self.source = source
        self._spec = spec
        self._ports: dict = {}

    def port_values(self, t, x, ports: tuple) -> dict:
        """``{"comp.port": (input, output)}`` of `ports` (checked names) at ``(t, x)``, new arrays.

        Only the outputs the ports depend on are evaluated (their owners, the sources of their
        inputs and, for a feed-through owner, the sources of its own inputs; a network with causal
        plans evaluates every output), and only the contexts and signals those need: a function
        generated at the first call for this tuple of ports.
        """
        fn = self._ports.get(ports)
        if fn is None:
            fn = self._ports[ports] = _port_function(self._spec, self.mode, ports, self.inputs)
        return fn(t, x)

    def __repr__(self) -> str:
        return f"ModePlan(mode={self.mode})"


# ---------------------------------------------------------------------------------------------- source
def _sl(s: slice) -> str:
    return f"{s.start}:{s.stop}"


@final
class _Writer:
    """The source of one plan and the namespace its names refer to."""

    def __init__(self, spec: PlanSpec, mode: tuple):
        self.spec, self.mode = spec, mode
        self.ns = {
            "_ws": spec.workspace,
            "_nd": np.ndarray,
            "_F64": _F64,
            "_key_bytes": key_bytes,
            "_ctx": make_context,
            "_E": _EMPTY,
            "_empty": np.empty,
            "_array": np.array,
            "_MODE": mode,
        }
        self.lines: list[str] = []

    def const(self, name: str, value) -> str:
        """Bind `name` to `value` in the namespace (once: a second binding must be the same value)."""
        if name in self.ns:
            old = self.ns[name]
            same = np.array_equal(old, value) if isinstance(value, np.ndarray) else old == value
            if not same:
                raise RuntimeError(f"plan name `{name}` bound twice to different values")
            return name
        self.ns[name] = value
        return name

    def emit(self, *lines: str, indent: int = 1) -> None:
        self.lines.extend("    " * indent + ln for ln in lines)

    def comp_mode(self, s) -> int:
        return 0 if s.mode_pos < 0 else int(self.mode[s.mode_pos])

    # ------------------------------------------------------------------ blocks
    def views(self) -> None:
        for s in self.spec.slots:
            self.emit(f"x{s.index} = x[{_sl(s.xs)}]")

    def point(self) -> None:
        """``caches`` and ``got`` (the contexts, or None) of the point: :meth:`Workspace.caches_at
        <.workspace.Workspace.caches_at>` written out (the same key, the same fresh dicts)."""
        fresh = ", ".join("{}" for _ in self.spec.slots)
        self.emit(
            "is_f64 = type(x) is _nd and (x.dtype is _F64 or x.dtype == _F64)",
            "key = (t, _MODE, x.tobytes() if is_f64 else _key_bytes(x))",
            "if _ws.key == key:",
            "    caches = _ws.caches",
            "    got = _ws.contexts",
            "elif _ws.enabled:",
            f"    caches = _ws.caches = [{fresh}]",
            "    _ws.key = key",
            "    _ws.switching = got = _ws.contexts = None",
            "else:",
            "    caches = _ws.none",
            "    got = None",
        )

    def build_contexts(self, slots, publishers, indent: int, view=True, prefix="_pub") -> None:
        """Contexts of `slots` (with their signals) after calling `publishers` ``{index: fn}``."""
        subscribers = {s.index for s in slots if s.sig_in}
        for s in slots:
            if s.index not in subscribers or s.index in publishers:
                self.emit(f"c{s.index} = _ctx(t, {self.comp_mode(s)}, _E, caches[{s.index}])", indent=indent)
        for i, fn in publishers.items():
            s = self.spec.slots[i]
            xi = f"x{i}" if view else f"x[{_sl(s.xs)}]"
            self.emit(f"p{i} = {self.const(f'{prefix}{i}', fn)}({xi}, c{i})", indent=indent)
        for s in slots:
            if s.sig_in:
                sig = ", ".join(f"{iname!r}: p{j}[{on!r}]" for iname, j, on in s.sig_in)
                self.emit(
                    f"c{s.index} = _ctx(t, {self.comp_mode(s)}, {{{sig}}}, caches[{s.index}])", indent=indent
                )

    def contexts(self) -> None:
        """The point's caches and contexts: reused when another call at the point built them."""
        slots = self.spec.slots
        pubs = {s.index: s.comp.signals for s in slots if s.publishes}
        names = ", ".join(f"c{s.index}" for s in slots)
        published = ", ".join(f"p{s.index}" if s.publishes else "None" for s in slots) if pubs else None
        self.point()
        self.emit("if got is None:")
        self.build_contexts(slots, pubs, 2)
        self.emit(f"_ws.contexts = ([{names}], {'[' + published + ']' if published else None})", indent=2)
        self.emit("else:")
        self.emit(f"({names}{',' if len(slots) == 1 else ''}), _ = got", indent=2)

    def at_point(self, *, inputs: bool = True) -> None:
        """The state views and the contexts of the point, then (unless not `inputs`) its ``U``, ``Y``."""
        self.views()
        self.contexts()
        if inputs:
            self.inputs()

    def outputs(self, slots, view: bool = True) -> None:
        """``Y`` at the point: the sources, then the outputs of `slots` without feedthrough, then
        those with (their inputs read from ``Y``), in slot order; `view`: the states as ``x{i}``."""
        spec = self.spec
        self.emit(f"Y = _empty({spec.ny})")
        if spec.zero_pad:
            self.emit("Y[-1] = 0.0")
        for k, (sl, fn) in enumerate(spec.sources):
            self.emit(f"Y[{_sl(sl)}] = {self.const(f'_source{k}', fn)}(t)")
        for ft in (False, True):
            for s in slots:
                if s.n_u and s.feedthrough == ft:
                    out = self.const(f"_out{s.index}", s.comp.outputs)
                    u = _signed(self, f"_src{s.index}", f"_sign{s.index}", s.us) if ft else "None"
                    xi = f"x{s.index}" if view else f"x[{_sl(s.xs)}]"
                    self.emit(f"Y[{_sl(s.us)}] = {out}({xi}, {u}, c{s.index})")

    def inputs(self) -> None:
        """``U`` and ``Y`` at the point, in evaluation order."""
        spec = self.spec
        slots = spec.slots
        if spec.general is not None:
            xs = ", ".join(f"x{s.index}" for s in slots)
            cs = ", ".join(f"c{s.index}" for s in slots)
            self.const("_general_inputs", spec.general.inputs)
            self.emit(f"U, Y = _general_inputs(t, _MODE, [{xs}], [{cs}])")
            return
        self.outputs(slots)
        self.emit(f"U = Y[{self.const('_SRC', spec.src)}]")
        self.emit(f"U *= {self.const('_SIGN', spec.sign)}")

    def results(self, stacked: bool) -> None:
        """Every component's ``(ẋ, P_diss, P_time, P_nonpassive)``, written into the outputs."""
        spec = self.spec
        slots, n = spec.slots, spec.n_states
        for s in slots:
            fn = self.const(f"_sdp{s.index}", s.comp.state_derivative_and_powers)
            i = s.index
            self.emit(f"f{i}, d{i}, q{i}, m{i} = {fn}(x{i}, U[{_sl(s.us)}], c{i})")
        supplied = [f"U[{_sl(sl)}] @ Y[{_sl(sl)}]" for sl in spec.exported]
        powers = [f"{k}{s.index}" for k in "dqm" for s in slots] + supplied
        n_p = len(powers)
        if stacked:
            self.emit(f"out = _empty({n + n_p})")
            xd, p0 = "out", n
        else:
            self.emit(f"out = _empty({n})", f"powers = _empty({n_p})")
            xd, p0 = "out", 0
        for s in slots:
            if s.xs.stop > s.xs.start:
                self.emit(f"{xd}[{_sl(s.xs)}] = f{s.index}")
        target = "out" if stacked else "powers"
        self.emit(f"{target}[{p0}:{p0 + n_p}] = ({', '.join(powers)},)")
        self.emit("return out" if stacked else "return out, powers")

    def function(self, name: str, body) -> str:
        start = len(self.lines)
        self.lines.append(f"def {name}(t, x):")
        body()
        return "\n".join(self.lines[start:])


def _rhs_body(w: _Writer, stacked: bool):
    def body():
        w.at_point()
        w.results(stacked)

    return body


def _xdot_body(w: _Writer):
    def body():
        w.at_point()
        w.emit(f"out = _empty({w.spec.n_states})")
        for s in w.spec.slots:
            if s.xs.stop > s.xs.start:
                fn = w.const(f"_sd{s.index}", s.comp.state_derivative)
                w.emit(f"out[{_sl(s.xs)}] = {fn}(x{s.index}, U[{_sl(s.us)}], c{s.index})")
        w.emit("return out")

    return body


def _inputs_body(w: _Writer):
    def body():
        w.at_point()
        w.emit(f"return [{', '.join(f'c{s.index}' for s in w.spec.slots)}], U, Y")

    return body


def _storages_body(w: _Writer):
    def body():
        w.at_point(inputs=False)
        hs = []
        for s in w.spec.slots:
            fn = w.const(f"_h{s.index}", s.comp.hamiltonian)
            hs.append(f"{fn}(x{s.index}, c{s.index})")
        w.emit(f"return _array([{', '.join(hs)}], dtype=float)")

    return body


def _switching_body(w: _Writer):
    """The switched components' switching functions; only the publishers they read are asked."""
    spec = w.spec
    switched = sorted((s for s in spec.slots if s.mode_pos >= 0), key=lambda s: s.mode_pos)
    needed = sorted({s.index for s in switched} | set(spec.switch_signals))
    slots = [spec.slots[i] for i in needed]

    def body():
        w.point()
        w.emit("sw = _ws.switching", "if sw is not None:")
        w.emit("return sw.copy()", indent=2)
        w.emit("if got is None:")
        w.build_contexts([s if s.mode_pos >= 0 else _no_signals(s) for s in slots],
                         dict(spec.switch_signals), 2, view=False, prefix="_swpub")  # fmt: skip
        w.emit("else:")
        for s in switched:
            w.emit(f"c{s.index} = got[0][{s.index}]", indent=2)
        values = []
        for s in switched:
            fn = w.const(f"_sf{s.index}", s.comp.switching_function)
            values.append(f"{fn}(x[{_sl(s.xs)}], c{s.index})")
        w.emit(f"out = _array([{', '.join(values)}], dtype=float)")
        w.emit("_ws.switching = out.copy()", "return out")

    return body


@final
@dataclass(frozen=True)
class _Unsubscribed:
    """A slot seen without its signal inputs (a publisher the switching functions only ask)."""

    index: int
    mode_pos: int
    sig_in: tuple = ()


def _no_signals(s):
    return _Unsubscribed(s.index, s.mode_pos)


@functools.lru_cache(maxsize=64)
def _compiled(source: str):
    """The code object of a plan's `source`, compiled once per process and text.

    The text names every value it uses (bound methods, index arrays) and fixes only the network's
    structure, so networks of the same structure (a sweep worker's points, rebuilt scenarios)
    share it; compiling is most of the cost of generating a plan (~5 ms a mode).
    """
    name = f"<phmassage plan {zlib.crc32(source.encode()):08x}>"
    linecache.cache[name] = (len(source), None, source.splitlines(True), name)  # tracebacks show it
    return compile(source, name, "exec")


def build_mode_plan(spec: PlanSpec, mode: tuple) -> ModePlan:
    """The :class:`ModePlan` of network mode `mode` (a tuple of ints, checked by the caller)."""
    w = _Writer(spec, mode)
    bodies = {
        "rhs_and_powers_stacked": _rhs_body(w, True),
        "rhs_and_powers": _rhs_body(w, False),
        "rhs": _xdot_body(w),
        "storages": _storages_body(w),
        "inputs": _inputs_body(w),
    }
    if any(s.mode_pos >= 0 for s in spec.slots):
        bodies["switching_functions"] = _switching_body(w)
    texts = [w.function(name, body) for name, body in bodies.items()]
    source = "\n\n".join(texts) + "\n"
    ns = dict(w.ns)
    exec(_compiled(source), ns)  # noqa: S102 - our own generated text, from the network's resolved tables
    functions = {name: ns[name] for name in bodies}
    functions.setdefault("switching_functions", _no_switching)
    return ModePlan(mode, functions, source, spec)


def _needed_slots(spec: PlanSpec, ports: tuple) -> set:
    """The slots whose outputs `ports`' inputs and outputs depend on (pairwise wiring)."""
    owner = np.full(spec.ny, -1, dtype=np.intp)
    for s in spec.slots:
        owner[s.us] = s.index
    needed: set = set()

    def add(i):
        if i >= 0 and i not in needed:
            needed.add(i)
            s = spec.slots[i]
            if s.feedthrough:
                for j in spec.src[s.us]:
                    add(int(owner[j]))

    for p in ports:
        sl = spec.port_index[p][0]
        add(int(owner[sl.start]))
        for j in spec.src[sl]:
            add(int(owner[j]))
    return needed


def _port_function(spec: PlanSpec, mode: tuple, ports: tuple, inputs):
    """The generated ``(t, x) -> {port: (input, output)}`` of `ports` (see ModePlan.port_values)."""
    if spec.general is not None:  # causal plans: every output (the steps are not split)
        index = spec.port_index

        def every(t, x):
            _, U, Y = inputs(t, x)
            return {p: (U[index[p][0]].copy(), Y[index[p][0]].copy()) for p in ports}

        return every
    w = _Writer(spec, mode)
    slots = spec.slots
    needed = _needed_slots(spec, ports)
    feeds: dict[int, list] = {}
    for i in sorted(needed):
        for _, j, on in slots[i].sig_in:
            if on not in feeds.setdefault(j, []):
                feeds[j].append(on)
    pubs = {j: signal_getter(slots[j].comp, tuple(feeds[j])) for j in sorted(feeds)}
    with_ctx = [slots[i] if i in needed else _no_signals(slots[i]) for i in sorted(needed | set(pubs))]
    run = [s for s in slots if s.index in needed]

    def body():
        w.point()
        w.emit("if got is None:")
        w.build_contexts(with_ctx, pubs, 2, view=False)
        w.emit("else:")
        w.emit(*(f"c{s.index} = got[0][{s.index}]" for s in run), indent=2)
        w.outputs(run, view=False)
        items = []
        for k, p in enumerate(ports):
            sl = spec.port_index[p][0]
            items.append(f"{p!r}: ({_signed(w, f'_psrc{k}', f'_psign{k}', sl)}, Y[{_sl(sl)}].copy())")
        w.emit("return {" + ", ".join(items) + "}")

    source = w.function("port_values", body)
    ns = dict(w.ns)
    exec(_compiled(source), ns)  # noqa: S102 - generated here
    return ns["port_values"]


def _signed(w: _Writer, src_name: str, sign_name: str, sl: slice) -> str:
    """``Y[src] * sign`` of the inputs in `sl` (the sign left out where it is all +1)."""
    spec = w.spec
    text = f"Y[{w.const(src_name, spec.src[sl].copy())}]"
    sg = spec.sign[sl]
    if not np.all(sg == 1.0):  # Y[src] * 1.0 is Y[src], bit for bit
        text += f" * {w.const(sign_name, sg.copy())}"
    return text


def _no_switching(t, x):
    return np.zeros(0)
