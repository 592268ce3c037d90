"""Networks of PH components joined by power-conserving junctions (docs/developer.md, "network").

A :class:`NetworkBuilder` collects named components (:class:`~phmassage.system.AbstractPHSystem`),
connects power ports of complementary causality and signal outputs to signal inputs, exports the
remaining power ports to sources, and :meth:`NetworkBuilder.build` returns a frozen
:class:`Network`.

Connecting a ``flow_out`` port ``a`` to an ``effort_out`` port ``b`` is the junction

    f_a = f_b,      e_a = −e_b                         (PHYSICS.md §1, docs/conventions.md)

so that ``e_aᵀf_a + e_bᵀf_b = 0``: the effort_out component's input is the flow the flow_out
component returns, and the flow_out component's input is minus the effort the effort_out component
returns.  The junction is a constant Dirac structure (:meth:`Network.interconnection_dirac`).

Everything the right-hand side needs is resolved at :meth:`NetworkBuilder.build` into index arrays:
``rhs`` stacks every port output into one vector ``Y`` and forms every port input as
``U = sign · Y[source]`` (plus exported sources), so no reduction, dictionary look-up by port
name or validation happens per call.

Evaluation order in :meth:`Network.rhs`: signals of all components that publish wired signals →
outputs of components without feedthrough → outputs of feedthrough components (inputs from the
first group and from sources only; a feedthrough → feedthrough connection is refused at build, it
would be an algebraic loop) → every ``state_derivative``.
"""

from __future__ import annotations

import dataclasses
import types
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .errors import ParameterError, PortError
from .linearization import fd_power_jacobian
from .ports import FLOW_OUT, PortKind, PowerPort, split_full_name
from .system import AbstractPHSystem, StateLayout, _make_context, check_structure

__all__ = ["NetworkBuilder", "Network", "NetworkEvaluation"]

_EMPTY_SIGNALS = types.MappingProxyType({})


# ---------------------------------------------------------------------------------------------- builder
class NetworkBuilder:
    """Collects components and connections; :meth:`build` returns a frozen :class:`Network`.

    Examples
    --------
    >>> from phmassage.components.linear import Mass, Spring
    >>> builder = NetworkBuilder()
    >>> builder.add("spring", Spring(100.0))
    >>> builder.add("mass", Mass(2.0))
    >>> builder.connect("spring.right", "mass.left")
    >>> builder.export("spring.left")      # wall: zero velocity
    >>> builder.export("mass.right")       # free end: zero force
    >>> network = builder.build()
    >>> network.layout.names
    ('spring.x', 'mass.p')
    >>> network.rhs(0.0, np.array([0.01, 0.0]), ())
    array([ 0., -1.])
    """

    def __init__(self):
        self._components: dict[str, AbstractPHSystem] = {}
        self._power: list[tuple[str, str]] = []  # (flow_out full name, effort_out full name)
        self._signals: list[tuple[str, str]] = []  # (output full name, input full name)
        self._exports: dict[str, Callable | None] = {}
        self._used_ports: dict[str, str] = {}  # full port name -> what uses it (for messages)
        self._wired_inputs: dict[str, str] = {}

    # ------------------------------------------------------------------ declaration
    def add(self, name: str, component: AbstractPHSystem) -> None:
        """Add `component` under `name` (no '.')."""
        if not isinstance(name, str) or not name or "." in name:
            raise ParameterError(f"`name` must be a non-empty string without '.'; got {name!r}.")
        if name in self._components:
            raise ParameterError(f"a component named `{name}` was already added.")
        if not isinstance(component, AbstractPHSystem):
            raise ParameterError(
                f"`component` must be an AbstractPHSystem; got {type(component).__name__} for `{name}`."
            )
        self._components[name] = component
        return None

    def _lookup(self, full_name: str):
        comp_name, port_name = split_full_name(full_name)
        comp = self._components.get(comp_name)
        if comp is None:
            raise PortError(
                f"unknown component `{comp_name}` in `{full_name}`; added: "
                f"{', '.join(self._components) or '(none)'}."
            )
        for p in comp.ports:
            if p.name == port_name:
                return comp, p, "power"
        for s in comp.signal_outputs:
            if s.name == port_name:
                return comp, s, "signal output"
        for s in comp.signal_inputs:
            if s.name == port_name:
                return comp, s, "signal input"
        known = [p.name for p in comp.ports] + [s.name for s in comp.signal_outputs + comp.signal_inputs]
        raise PortError(f"unknown port `{full_name}`; `{comp_name}` has {', '.join(known) or 'no ports'}.")

    @staticmethod
    def _describe(port, what: str) -> str:
        if what == "power":
            return f"power port, dim {port.dim}"
        return f"{what}, size {port.size}"

    def connect(self, a: str, b: str) -> None:
        """Connect two ports given as ``"component.port"``.

        Power ports must have complementary causality (``flow_out`` ↔ ``effort_out``), equal
        dimension and the same kind (GENERIC matches any); the junction is ``f_a = f_b``,
        ``e_a = −e_b``.  A signal output may feed any number of signal inputs of equal size; each
        signal input is wired once.

        Raises
        ------
        PortError
            Unknown component or port, mismatch of dimension, kind or causality, a port used twice.
        """
        _, pa, wa = self._lookup(a)
        _, pb, wb = self._lookup(b)
        if wa == "power" and wb == "power":
            if pa.dim != pb.dim:
                raise PortError(
                    f"cannot connect `{a}` (power port, dim {pa.dim}) to `{b}` (dim {pb.dim}): "
                    "dimensions differ."
                )
            if pa.kind != pb.kind and PortKind.GENERIC not in (pa.kind, pb.kind):
                raise PortError(
                    f"cannot connect `{a}` ({pa.kind.name.lower()} port) to `{b}` "
                    f"({pb.kind.name.lower()} port): kinds differ."
                )
            if pa.causality == pb.causality:
                hint = "effort_out" if pa.causality == FLOW_OUT else "flow_out"
                raise PortError(
                    f"cannot connect `{a}` to `{b}`: both are {pa.causality} ports; one side must be "
                    f"{hint} (a junction needs one effort source and one flow source)."
                )
            for full in (a, b):
                if full in self._used_ports:
                    raise PortError(f"port `{full}` is already {self._used_ports[full]}.")
            if a == b:
                raise PortError(f"cannot connect `{a}` to itself.")
            fo, eo = (a, b) if pa.causality == FLOW_OUT else (b, a)
            self._power.append((fo, eo))
            self._used_ports[a] = f"connected to `{b}`"
            self._used_ports[b] = f"connected to `{a}`"
            return None
        if {wa, wb} == {"signal output", "signal input"}:
            (out, po), (inp, pi) = ((a, pa), (b, pb)) if wa == "signal output" else ((b, pb), (a, pa))
            if po.size != pi.size:
                raise PortError(
                    f"cannot connect `{out}` (signal output, size {po.size}) to `{inp}` "
                    f"(size {pi.size}): sizes differ."
                )
            if inp in self._wired_inputs:
                raise PortError(f"signal input `{inp}` is already wired to `{self._wired_inputs[inp]}`.")
            self._signals.append((out, inp))
            self._wired_inputs[inp] = out
            return None
        raise PortError(
            f"cannot connect `{a}` ({self._describe(pa, wa)}) to `{b}` ({self._describe(pb, wb)}): "
            "connect a power port to a power port, or a signal output to a signal input."
        )

    def export(self, port: str, source: Callable | None = None) -> None:
        """Leave power port `port` open to the environment, driven by ``source(t)``.

        Parameters
        ----------
        port : str
            ``"component.port"`` of a power port.
        source : callable or None
            ``source(t) -> ndarray (dim,)``, the port's *input* (an effort for a flow_out port, a
            flow for an effort_out port); None means zero input (a free end for a force input, a
            wall for a velocity input).  The power ``uᵀy`` it supplies is reported per exported port.
        """
        _, p, what = self._lookup(port)
        if what != "power":
            raise PortError(f"only power ports can be exported; `{port}` is a {what}.")
        if port in self._used_ports:
            raise PortError(f"port `{port}` is already {self._used_ports[port]}.")
        if source is not None and not callable(source):
            raise ParameterError(
                f"`source` must be a callable source(t) or None; got {type(source).__name__}."
            )
        self._exports[port] = source
        self._used_ports[port] = "exported"
        return None

    # ------------------------------------------------------------------ build
    def build(self) -> Network:
        """Check the wiring and return the frozen :class:`Network`.

        Raises
        ------
        PortError
            A power port neither connected nor exported, a signal input not wired, or a
            feedthrough → feedthrough connection (algebraic loop).
        """
        if not self._components:
            raise PortError("the network has no components; add some with `builder.add(name, component)`.")
        for cname, comp in self._components.items():
            for p in comp.ports:
                full = f"{cname}.{p.name}"
                if full not in self._used_ports:
                    raise PortError(
                        f"port `{full}` ({p.causality}, dim {p.dim}) is neither connected nor exported; "
                        f"connect it or call `builder.export('{full}')`."
                    )
            for s in comp.signal_inputs:
                full = f"{cname}.{s.name}"
                if full not in self._wired_inputs:
                    raise PortError(
                        f"signal input `{full}` (size {s.size}) is not wired; connect a signal output to it."
                    )
        for fo, eo in self._power:
            ca, cb = self._components[fo.split(".")[0]], self._components[eo.split(".")[0]]
            if ca.has_feedthrough and cb.has_feedthrough:
                raise PortError(
                    f"cannot connect `{fo}` to `{eo}`: both components have feedthrough, which makes an "
                    "algebraic loop; put a storage element (mass, spring) between them."
                )
        return Network(dict(self._components), list(self._power), list(self._signals), dict(self._exports))


# ---------------------------------------------------------------------------------------------- results
@dataclass(frozen=True)
class NetworkEvaluation:
    """Everything about one network state, by name (for ledgers, reports and tests).

    Attributes
    ----------
    t : float
        Time, s.
    xdot : ndarray (n_states,)
        The right-hand side.
    storage : dict[str, float]
        H of each component, J.
    storage_rate : dict[str, float]
        ``∂H/∂x · ẋ + ∂H/∂t`` of each component, W (equals dH/dt for components whose H depends
        on their own state only).
    dissipated, time_power, nonpassive : dict[str, float]
        Per component, W.
    port_power : dict[str, float]
        ``uᵀy`` of every power port by full name: power into its owner, W.
    supplied : dict[str, float]
        Power supplied to the network through each exported port (``uᵀy`` into its owner), W.
    inputs, outputs : dict[str, ndarray]
        Every power port's input and output by full name.
    signals : dict[str, ndarray]
        Every wired signal output by full name.
    """

    t: float
    xdot: np.ndarray
    storage: dict
    storage_rate: dict
    dissipated: dict
    time_power: dict
    nonpassive: dict
    port_power: dict
    supplied: dict
    inputs: dict
    outputs: dict
    signals: dict = field(default_factory=dict)

    @property
    def total_storage(self) -> float:
        return float(sum(self.storage.values()))

    @property
    def total_dissipated(self) -> float:
        return float(sum(self.dissipated.values()))

    @property
    def total_supplied(self) -> float:
        return float(sum(self.supplied.values()))

    @property
    def power_residual(self) -> float:
        """``Σ dH/dt + Σ P_diss − Σ P_supplied − Σ ∂H/∂t − Σ P_nonpassive`` (0 for a sound network), W.

        ``storage_rate`` already contains ``∂H/∂t``, so only the non-passive term is subtracted.
        Meaningful when every component's H depends on its own state only.
        """
        return float(
            sum(self.storage_rate.values())
            + self.total_dissipated
            - self.total_supplied
            - sum(self.nonpassive.values())
        )


# ---------------------------------------------------------------------------------------------- network
class _Workspace:
    """The network's scratch: the evaluation caches of the last point (not state, not parameters).

    ``key`` is ``(t, mode, x bytes)`` of that point, ``caches`` one dict per component (handed
    to it as ``ctx.cache``), ``switching`` the switching-function values there.  ``enabled``
    False turns caching off (:attr:`Network.caching`); that changes nothing but speed.
    """

    __slots__ = ("key", "caches", "switching", "enabled", "none")

    def __init__(self, n_slots: int):
        self.key = None
        self.caches = None
        self.switching = None
        self.enabled = True
        self.none = [None] * n_slots


class _Slot:
    """Per-component data precomputed at build (private; immutable by convention)."""

    __slots__ = (
        "name",
        "comp",
        "xs",
        "us",
        "ys",
        "mode_pos",
        "feedthrough",
        "sig_in",
        "publishes",
        "n_u",
        "_i",
    )


def _signal_getter(comp, names: tuple):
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


class Network:
    """A frozen network of PH components (build it with :class:`NetworkBuilder`).

    Attributes
    ----------
    layout : StateLayout
        Names ``"component.entry"`` and slices of the flat state.
    n_states : int
    components : mapping
        Read-only ordered mapping name → component.
    switched_components : tuple of str
        Names of the switched components, in the order of the entries of a network mode.
    connections : tuple of (str, str)
        Power connections ``(flow_out port, effort_out port)``.
    signal_connections : tuple of (str, str)
        ``(signal output, signal input)``.
    exported : tuple of str
        Exported power ports.
    mode_data : mapping
        Per switched component, the per-mode Dirac data it holds (its ``junction`` or
        ``switched_dirac`` attribute, reduced once at its construction), or None.

    Notes
    -----
    A network mode is a tuple with one mode index per switched component (``()`` when none is
    switched); component ``i`` of ``switched_components`` sees ``Context(t, mode[i], signals)``,
    every other component mode 0.
    """

    def __init__(self, components, power, signals, exports):
        self._components = components
        self.components = types.MappingProxyType(components)
        self.connections = tuple(power)
        self.signal_connections = tuple(signals)
        self._exports = exports
        self.exported = tuple(exports)

        names = list(components)
        entries = []
        self._xslices: dict[str, slice] = {}
        self._uslices: dict[str, slice] = {}
        i_x = i_u = 0
        for name in names:
            comp = components[name]
            n = comp.n_states
            self._xslices[name] = slice(i_x, i_x + n)
            for entry, size in comp.state_layout:
                entries.append((f"{name}.{entry}", size))
            i_x += n
            nu = comp.n_inputs
            self._uslices[name] = slice(i_u, i_u + nu)
            i_u += nu
        self.layout = StateLayout(entries)
        self.n_states = self.layout.n
        if self.n_states != i_x:
            raise ParameterError("a component's `state_layout` does not add up to its `n_states`.")
        self.n_inputs = i_u
        self.switched_components = tuple(n for n in names if components[n].modes)

        # full port name -> (global slice in U / Y, port)
        self._port_index: dict[str, tuple[slice, PowerPort]] = {}
        for name in names:
            comp = components[name]
            base = self._uslices[name].start
            j = 0
            for p in comp.ports:
                self._port_index[f"{name}.{p.name}"] = (slice(base + j, base + j + p.dim), p)
                j += p.dim

        self._exported_slices = tuple(self._port_index[p][0] for p in self.exported)
        # Y = [port outputs (n_inputs) | source values of exported ports | 0]; U = sign · Y[src].
        src = np.empty(i_u, dtype=np.intp)
        sign = np.ones(i_u)
        for fo, eo in power:
            sf, _ = self._port_index[fo]
            se, _ = self._port_index[eo]
            src[se] = np.arange(sf.start, sf.stop)  # effort_out input = flow of flow_out port
            src[sf] = np.arange(se.start, se.stop)  # flow_out input = − effort of effort_out port
            sign[sf] = -1.0
        sources = []
        j = i_u
        for p, fn in exports.items():
            sl, port = self._port_index[p]
            if fn is None:
                src[sl] = -1  # the trailing zero
            else:
                src[sl] = np.arange(j, j + port.dim)
                sources.append((slice(j, j + port.dim), fn))
                j += port.dim
        self._ny = j + 1
        self._zero_pad = bool(np.any(src < 0))  # some input reads the trailing zero of Y
        src[src < 0] = j
        self._src = src
        self._sign = sign
        self._sources = tuple(sources)

        # signals: which components publish wired outputs, and where each input comes from.
        published: dict[str, set] = {}
        sig_in: dict[str, list] = {}
        for out, inp in signals:
            oc, on = out.split(".")
            ic, iname = inp.split(".")
            published.setdefault(oc, set()).add(on)
            sig_in.setdefault(ic, []).append((iname, names.index(oc), on))

        slots = []
        for name in names:
            comp = components[name]
            s = _Slot()
            s._i = len(slots)
            s.name = name
            s.comp = comp
            s.xs = self._xslices[name]
            s.us = self._uslices[name]
            s.ys = s.us
            s.n_u = comp.n_inputs
            s.mode_pos = self.switched_components.index(name) if comp.modes else -1
            s.feedthrough = bool(comp.has_feedthrough)
            s.sig_in = tuple(sig_in.get(name, ()))
            s.publishes = name in published
            slots.append(s)
        self._slots = tuple(slots)
        # Hot-path call tables (bound methods, slot indices and slices, resolved once).  The hot
        # path slices the state once per component (``xv[i] = x[xs_i]``) and indexes by slot.
        self._x_slices = tuple(s.xs for s in slots)
        self._plain_calls = tuple((s.comp.outputs, s._i, s.ys) for s in slots if not s.feedthrough and s.n_u)
        ft_calls = []
        for s in slots:
            if s.feedthrough and s.n_u:
                sg = sign[s.us].copy()
                # an all-(+1) sign is left out: Y[src] * 1.0 is Y[src], bit for bit
                ft_calls.append(
                    (s.comp.outputs, s._i, s.ys, src[s.us].copy(), None if np.all(sg == 1.0) else sg)
                )
        self._ft_calls = tuple(ft_calls)
        self._sd_calls = tuple((s.comp.state_derivative, s._i, s.us) for s in slots if s.xs.stop > s.xs.start)
        # Components that need their own Context (switched or reading signals); the rest share one.
        self._own_ctx = tuple((s._i, s.mode_pos, s.sig_in) for s in slots if s.mode_pos >= 0 or s.sig_in)
        self._publishers = tuple((s._i, s.comp.signals, s.xs, s.mode_pos) for s in slots if s.publishes)
        self._n_slots = len(slots)
        self._sdp_calls = tuple((s._i, s.comp.state_derivative_and_powers, s.us) for s in slots)
        self._x_owners = tuple(s._i for s in slots if s.xs.stop > s.xs.start)  # slots whose ẋ is kept
        self._hamiltonians = tuple(s.comp.hamiltonian for s in slots)
        self._n_powers = 3 * len(slots) + len(self.exported)
        # the publishers and contexts the switching functions need (a subset, for the event hot path)
        # (each publisher asked only for the signals the switched components read, through
        # `signal` when the component overrides it)
        feeds: dict[int, list] = {}
        for s in slots:
            if s.mode_pos >= 0:
                for _, j, on in s.sig_in:
                    if on not in feeds.setdefault(j, []):
                        feeds[j].append(on)
        self._switch_publishers = tuple(
            (i, _signal_getter(slots[i].comp, tuple(feeds[i])), xs, mpos)
            for i, _, xs, mpos in self._publishers
            if i in feeds
        )
        self._switch_ctx = tuple(c for c in self._own_ctx if slots[c[0]].mode_pos >= 0)
        self._switch_calls = tuple(
            (s.comp.switching_function, s.xs, s._i)
            for s in sorted(slots, key=lambda s: s.mode_pos)
            if s.mode_pos >= 0
        )
        self._slot_modes = tuple(s.mode_pos for s in slots)
        self._workspace = _Workspace(len(slots))

        data = {}
        for name in self.switched_components:
            comp = components[name]
            data[name] = getattr(comp, "junction", None) or getattr(comp, "switched_dirac", None)
        self.mode_data = types.MappingProxyType(data)

    @property
    def caching(self) -> bool:
        """Whether components' evaluations are cached per point (default True).

        Turning it off is for tests and debugging: results are the same but for round-off in
        iterative solves warm-started from the previous call (the controller's static equivalent).
        """
        return self._workspace.enabled

    @caching.setter
    def caching(self, value: bool) -> None:
        ws = self._workspace
        ws.enabled = bool(value)
        ws.key = ws.caches = ws.switching = None

    # ------------------------------------------------------------------ states and modes
    def initial_state(self) -> np.ndarray:
        """Concatenated ``default_state()`` of every component."""
        x = np.zeros(self.n_states)
        for s in self._slots:
            x[s.xs] = s.comp.default_state()
        return x

    def initial_mode(self, x: np.ndarray | None = None, t: float = 0.0) -> tuple[int, ...]:
        """The mode each switched component's switching function gives at state `x`.

        Parameters
        ----------
        x : ndarray (n_states,), optional
            State; default :meth:`initial_state`.
        t : float
            Time, s.
        """
        if not self.switched_components:
            return ()
        x = self.initial_state() if x is None else self._check_state(x)
        mode = tuple(0 for _ in self.switched_components)
        values = self.switching_functions(t, x, mode)
        return tuple(
            int(self._components[n].mode_for(float(v))) for n, v in zip(self.switched_components, values)
        )

    def mode_names(self, mode) -> tuple[str, ...]:
        """Names of the modes in a network mode tuple, e.g. ``("contact",)``."""
        return tuple(self._components[n].modes[m] for n, m in zip(self.switched_components, mode))

    def component_slice(self, name: str) -> slice:
        """Slice of component `name`'s state in the network state."""
        try:
            return self._xslices[name]
        except KeyError:
            raise ParameterError(
                f"unknown component `{name}`; known: {', '.join(self._components)}."
            ) from None

    def _check_state(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n_states,):
            parts = ", ".join(f"{n} {c.n_states}" for n, c in self._components.items())
            raise ParameterError(
                f"`x` must have shape ({self.n_states},) for this network ({parts}); got {x.shape}."
            )
        return x

    def _check_mode(self, mode) -> tuple:
        mode = tuple(int(m) for m in mode)
        if len(mode) != len(self.switched_components):
            raise ParameterError(
                f"`mode` must have {len(self.switched_components)} entries (one per switched component: "
                f"{', '.join(self.switched_components) or 'none'}); got {mode}."
            )
        for n, m in zip(self.switched_components, mode):
            if not 0 <= m < len(self._components[n].modes):
                raise ParameterError(
                    f"mode {m} of `{n}` out of range; its modes are {self._components[n].modes}."
                )
        return mode

    # ------------------------------------------------------------------ hot path
    def _views(self, x):
        """``x[xs]`` of every component, in slot order (one slice each per evaluation)."""
        return [x[xs] for xs in self._x_slices]

    def _point_caches(self, t, x, mode):
        """The per-component evaluation caches of point ``(t, x, mode)`` (the network's workspace).

        One entry: the caches of the last point evaluated; a call at a new point starts fresh
        ones.  Every network method evaluating components at a point goes through here, so each
        component is evaluated once per point whatever the number of calls (rhs, Jacobian,
        storages, switching functions) that ask for it.  With caching off, no caches.
        """
        ws = self._workspace
        if not ws.enabled:
            return ws.none
        if type(x) is not np.ndarray or x.dtype != np.float64:
            x = np.asarray(x, dtype=float)
        key = (t, mode, x.tobytes())
        if ws.key == key:
            return ws.caches
        caches = [{} for _ in self._slot_modes]
        ws.key, ws.caches, ws.switching = key, caches, None
        return caches

    def _contexts(self, t, x, mode, publishers=None, own_ctx=None, xv=None):
        caches = self._point_caches(t, x, mode)
        ctxs = [
            _make_context(t, 0 if mpos < 0 else mode[mpos], _EMPTY_SIGNALS, c)
            for mpos, c in zip(self._slot_modes, caches)
        ]
        published = None
        publishers = self._publishers if publishers is None else publishers
        if publishers:
            published = [None] * self._n_slots
            for i, signals, xs, _ in publishers:
                published[i] = signals(x[xs] if xv is None else xv[i], ctxs[i])
        for i, mpos, sig_in in self._own_ctx if own_ctx is None else own_ctx:
            if sig_in:
                sig = {iname: published[j][on] for iname, j, on in sig_in}
                ctxs[i] = _make_context(t, mode[mpos] if mpos >= 0 else 0, sig, caches[i])
        return ctxs, published

    def _inputs(self, t, x, ctxs, xv=None):
        if xv is None:
            xv = self._views(x)
        Y = np.empty(self._ny)
        if self._zero_pad:
            Y[-1] = 0.0
        for sl, fn in self._sources:
            Y[sl] = fn(t)
        for out, i, ys in self._plain_calls:
            Y[ys] = out(xv[i], None, ctxs[i])
        for out, i, ys, src, sign in self._ft_calls:
            Y[ys] = out(xv[i], Y[src] if sign is None else Y[src] * sign, ctxs[i])
        U = Y[self._src]
        U *= self._sign
        return U, Y

    def rhs(self, t: float, x: np.ndarray, mode=()) -> np.ndarray:
        """ẋ of the whole network in network mode `mode` (a tuple; ``()`` when unswitched).

        Inputs are assumed valid (this runs ~10⁵ times per simulation); use :meth:`evaluate` for a
        checked, named evaluation.
        """
        xv = self._views(x)
        ctxs, _ = self._contexts(t, x, mode, xv=xv)
        U, _ = self._inputs(t, x, ctxs, xv)
        xdot = np.empty(self.n_states)
        xsl = self._x_slices
        for sd, i, us in self._sd_calls:
            xdot[xsl[i]] = sd(xv[i], U[us], ctxs[i])
        return xdot

    def _sdp(self, t, x, mode):
        """Per component ``(ẋ, P_diss, P_time, P_nonpassive)``, the powers as a list, in one pass."""
        xv = self._views(x)
        ctxs, _ = self._contexts(t, x, mode, xv=xv)
        U, Y = self._inputs(t, x, ctxs, xv)
        res = [fn(xv[k], U[us], ctxs[k]) for k, fn, us in self._sdp_calls]
        _, diss, tp, npow = zip(*res)
        powers = [*diss, *tp, *npow]
        for sl in self._exported_slices:
            powers.append(U[sl] @ Y[sl])
        return res, powers

    def _xdot_from(self, res, tail=None):
        """ẋ (with `tail` appended) from the per-component results of :meth:`_sdp`."""
        parts = [res[k][0] for k in self._x_owners]
        n = self.n_states
        if tail is not None:
            parts.append(tail)
            n += tail.shape[0]
        try:
            v = np.concatenate(parts) if parts else np.empty(0)
            if v.dtype == np.float64 and v.shape == (n,):
                return v
        except ValueError:
            pass
        # unusual component results (scalars, lists, other dtypes): assign, which casts and checks
        v = np.empty(n)
        xsl = self._x_slices
        for k in self._x_owners:
            v[xsl[k]] = res[k][0]
        if tail is not None:
            v[self.n_states :] = tail
        return v

    def rhs_and_powers(self, t: float, x: np.ndarray, mode=()):
        """ẋ and the ledger powers in one pass (for quadrature states of a ledger).

        Returns
        -------
        xdot : ndarray (n_states,)
        powers : ndarray (3 · n_components + n_exported,)
            Per component (in ``components`` order) the dissipated, time and non-passive powers,
            then per exported port (in ``exported`` order) the supplied power ``uᵀy``, W.
        """
        res, powers = self._sdp(t, x, mode)
        return self._xdot_from(res), np.array(powers, dtype=float)

    def rhs_and_powers_stacked(self, t: float, x: np.ndarray, mode=()) -> np.ndarray:
        """``np.concatenate(rhs_and_powers(t, x, mode))`` built as one array (``simulate``'s hot path).

        The entries after the first ``n_states`` are the powers named by :attr:`power_labels`.
        """
        res, powers = self._sdp(t, x, mode)
        return self._xdot_from(res, np.array(powers, dtype=float))

    _rhs_and_powers_flat = rhs_and_powers_stacked  # the former private name (simulate, until it moves)
    rhs_and_powers_stacked.stacks = rhs_and_powers  # what `simulate` checks before using it

    @property
    def power_labels(self) -> tuple[str, ...]:
        """Names of the ledger powers of :meth:`rhs_and_powers`, in order.

        ``"dissipated.<c>"`` for every component, then ``"time.<c>"``, ``"nonpassive.<c>"``, then
        ``"supplied.<port>"`` for every exported port.
        """
        comps = list(self._components)
        labels = [f"{kind}.{c}" for kind in ("dissipated", "time", "nonpassive") for c in comps]
        return tuple(labels + [f"supplied.{p}" for p in self.exported])

    def jacobian(self, t: float, x: np.ndarray, mode=()) -> np.ndarray:
        """∂ẋ/∂x (n_states, n_states) of the whole network in `mode`, by the chain rule.

        Composed from each component's :meth:`~phmassage.system.AbstractPHSystem.local_jacobian`
        (closed forms where a component has them, component-local forward differences otherwise)
        and its publishers' ``signal_jacobians``, through the interconnection in evaluation order:
        outputs of components without feedthrough, then those with feedthrough (whose inputs are
        earlier outputs), then the state derivatives (``U = sign · Y[src]``, see :meth:`rhs`).
        Signals enter along their publishers' tangent directions ``∂σ/∂x_pub``.  Exported ports'
        sources depend on time only.  Checked against whole-network differences in
        ``tests/unit/test_network_jacobian.py`` (and :func:`phmassage.simulate.check_jacobian`).
        """
        return self._jacobian(t, x, mode, False)[0]

    def jacobian_and_powers(self, t: float, x: np.ndarray, mode=()):
        """:meth:`jacobian` and ∂(powers)/∂x, the rows of :meth:`rhs_and_powers`' power vector.

        Returns
        -------
        J : ndarray (n_states, n_states)
        JP : ndarray (3 · n_components + n_exported, n_states)
            Per component the dissipated, time and non-passive powers, then the supplied power
            ``uᵀy`` of each exported port (``u`` from its time-only source), in the order of
            :meth:`rhs_and_powers`.
        """
        return self._jacobian(t, x, mode, True)

    def _jac_plan(self):
        """State-independent data of :meth:`_jacobian`, per slot (built once, on first use)."""
        plan = self.__dict__.get("_jac_plan_cache")
        if plan is not None:
            return plan
        src, sign = self._src, self._sign

        def signs(sl):
            sg = sign[sl]
            return None if np.all(sg == 1.0) else sg[:, None].copy()

        entries = []
        for s in self._slots:
            n_x = s.xs.stop - s.xs.start
            sig_keys = tuple((iname, (j, on)) for iname, j, on in s.sig_in)
            entries.append((s, s._i, s.xs, s.us, n_x, sig_keys, src[s.us].copy(), signs(s.us)))
        plain = tuple(e for e in entries if not e[0].feedthrough and e[0].n_u)
        ft = tuple(e for e in entries if e[0].feedthrough and e[0].n_u)
        owners = tuple(e for e in entries if e[4])
        exports = tuple(self._port_index[p][0] for p in self.exported)
        plan = (tuple(entries), plain, ft, owners, exports, signs(slice(None)))
        self.__dict__["_jac_plan_cache"] = plan
        return plan

    def _jacobian(self, t, x, mode, with_powers):
        N = self.n_states
        entries, plain, ft, owners, exports, sign_all = self._jac_plan()
        ctxs, _ = self._contexts(t, x, mode)
        U, Y = self._inputs(t, x, ctxs)
        slots = self._slots
        # tangent directions of every published signal: (|σ|, k) and the global columns they span
        # (a slice when contiguous, as they mostly are)
        tangents: dict[tuple[int, str], tuple[np.ndarray, object]] = {}
        for i, _, xs, _ in self._publishers:
            s = slots[i]
            n_xs = xs.stop - xs.start
            for name, S in s.comp.signal_jacobians(x[xs], ctxs[i]).items():
                S = np.asarray(S, dtype=float)
                S = S.reshape(S.shape[0], -1) if S.ndim > 1 else S.reshape(-1, n_xs)
                live = np.flatnonzero(S.any(axis=0))
                nl = live.size
                if nl == n_xs:
                    tangents[(i, name)] = (S, xs)
                    continue
                if nl and live[-1] - live[0] + 1 == nl:
                    a = xs.start + int(live[0])
                    tangents[(i, name)] = (S[:, live[0] : live[-1] + 1], slice(a, a + nl))
                else:
                    tangents[(i, name)] = (S[:, live], live + xs.start)
        local = [None] * len(slots)
        # per slot: its signal inputs that have tangents, as (name, columns)
        sig_cols = [()] * len(slots)
        for s, i, xs, us, n_x, sig_keys, _, _ in entries:
            if n_x == 0 and s.n_u == 0 and not (with_powers and sig_keys):
                continue
            sig = {}
            if sig_keys:
                cols = []
                for iname, key in sig_keys:
                    tg = tangents.get(key)
                    if tg is not None:
                        sig[iname] = tg[0]
                        cols.append((iname, tg[1]))
                sig_cols[i] = cols
            xi, ui = x[xs], U[us]
            L = s.comp.local_jacobian(xi, ui, ctxs[i], sig)
            if not all(
                type(b) is np.ndarray and b.dtype == np.float64 for b in (L.fu, L.yu, L.pu) if b is not None
            ):
                # the in-place products below need float arrays: a component may return lists or ints
                L = dataclasses.replace(
                    L,
                    **{
                        k: np.asarray(getattr(L, k), dtype=float)
                        for k in ("fu", "yu", "pu")
                        if getattr(L, k) is not None
                    },
                )
            if with_powers and (L.px is None or L.pu is None or (sig and L.ps is None)):
                px, pu, ps = fd_power_jacobian(s.comp, xi, ui, ctxs[i], sig)
                L = dataclasses.replace(L, px=px, pu=pu, ps=ps)
            local[i] = L

        def add_signals(block, i, blocks):
            if blocks:
                for iname, cols in sig_cols[i]:
                    d = blocks.get(iname)
                    if d is not None:
                        block[:, cols] += d

        dY = np.zeros((self._ny, N))
        for _, i, xs, us, _, _, _, _ in plain:
            L = local[i]
            dY[us, xs] = L.yx
            if sig_cols[i]:
                add_signals(dY[us], i, L.ys)
        for _, i, xs, us, _, _, src_s, sign_s in ft:
            L = local[i]
            dU_s = dY[src_s]
            if sign_s is not None:
                dU_s *= sign_s
            block = dY[us]
            L.yu.dot(dU_s, out=block)
            block[:, xs] += L.yx
            if sig_cols[i]:
                add_signals(block, i, L.ys)
        dU = dY[self._src]
        if sign_all is not None:
            dU *= sign_all
        J = np.empty((N, N))
        for s, i, xs, us, _, _, _, _ in owners:
            L = local[i]
            block = J[xs]
            if s.n_u:
                L.fu.dot(dU[us], out=block)
            else:
                block[:] = 0.0
            block[:, xs] += L.fx
            if sig_cols[i]:
                add_signals(block, i, L.fs)
        if not with_powers:
            return J, None
        nc = len(slots)
        JP = np.empty((3 * nc + len(exports), N))
        rows3 = JP[: 3 * nc].reshape(3, nc, N)
        for s, i, xs, us, _, _, _, _ in entries:
            L = local[i]
            rows = rows3[:, i]
            if L is None:
                rows[:] = 0.0
                continue
            if s.n_u:
                rows[:] = L.pu.dot(dU[us])
            else:
                rows[:] = 0.0
            rows[:, xs] += L.px
            if sig_cols[i]:
                add_signals(rows, i, L.ps)
        for j, sl in enumerate(exports):
            JP[3 * nc + j] = U[sl].dot(dY[sl]) + Y[sl].dot(dU[sl])
        return J, JP

    def storages(self, t: float, x: np.ndarray, mode=()) -> np.ndarray:
        """Stored energy H of every component (in ``components`` order), J; no inputs needed.

        The cheap path for ledgers that sample storages at many save points: only the contexts
        (signals) and each component's ``hamiltonian`` are evaluated.
        """
        xv = self._views(x)
        ctxs, _ = self._contexts(t, x, mode, xv=xv)
        return np.array([h(xv[k], ctxs[k]) for k, h in enumerate(self._hamiltonians)], dtype=float)

    def check_structures(self, t: float, x: np.ndarray, mode=()) -> None:
        """:func:`~phmassage.system.check_structure` on every component at ``(t, x, mode)``.

        Raises
        ------
        ParameterError
            Naming the first component whose J or S is not skew or whose R or P is not ⪰ 0.
        """
        ctxs, _ = self._contexts(t, x, mode)
        for s in self._slots:
            check_structure(s.comp, x[s.xs], ctxs[s._i], name=s.name)

    # ------------------------------------------------------------------ named evaluation
    def port_values(self, t: float, x: np.ndarray, mode=(), ports=None) -> dict[str, tuple]:
        """``{"comp.port": (input, output)}`` of the named ports (all if None), at one state.

        The cheap part of :meth:`evaluate` (signals and port outputs only, no storages or
        powers), for reports that need a few port quantities at many samples.
        """
        t = float(t)
        x = self._check_state(x)
        mode = self._check_mode(mode)
        names = list(self._port_index) if ports is None else list(ports)
        for p in names:
            if p not in self._port_index:
                raise PortError(f"unknown port `{p}`; known: {', '.join(self._port_index)}.")
        ctxs, _ = self._contexts(t, x, mode)
        U, Y = self._inputs(t, x, ctxs)
        return {p: (U[self._port_index[p][0]].copy(), Y[self._port_index[p][0]].copy()) for p in names}

    def evaluate(self, t: float, x: np.ndarray, mode=()) -> NetworkEvaluation:
        """A checked evaluation with every power, input and output by name (see NetworkEvaluation)."""
        t = float(t)
        x = self._check_state(x)
        mode = self._check_mode(mode)
        ctxs, published = self._contexts(t, x, mode)
        U, Y = self._inputs(t, x, ctxs)
        for p in self.exported:
            sl, port = self._port_index[p]
            if U[sl].shape != (port.dim,):
                raise PortError(f"the source of `{p}` must return shape ({port.dim},).")
        xdot = np.zeros(self.n_states)
        storage, rate, diss, tp, npow = {}, {}, {}, {}, {}
        for k, s in enumerate(self._slots):
            xc, uc, ctx = x[s.xs], U[s.us].copy(), ctxs[k]
            if s.xs.stop > s.xs.start:
                xdot[s.xs] = s.comp.state_derivative(xc, uc, ctx)
            storage[s.name] = float(s.comp.hamiltonian(xc, ctx))
            tp[s.name] = float(s.comp.time_power(xc, ctx))
            if s.xs.stop > s.xs.start:
                rate[s.name] = float(s.comp.grad_hamiltonian(xc, ctx) @ xdot[s.xs]) + tp[s.name]
            else:
                rate[s.name] = tp[s.name]
            diss[s.name] = float(s.comp.dissipated_power(xc, uc, ctx))
            npow[s.name] = float(s.comp.nonpassive_power(xc, uc, ctx))
        inputs, outputs, port_power = {}, {}, {}
        for full, (sl, _) in self._port_index.items():
            inputs[full] = U[sl].copy()
            outputs[full] = Y[sl].copy()
            port_power[full] = float(U[sl] @ Y[sl])
        supplied = {p: port_power[p] for p in self.exported}
        signals = {}
        if published is not None:
            for out, _ in self.signal_connections:
                c, n = out.split(".")
                signals[out] = np.array(published[list(self._components).index(c)][n], dtype=float)
        return NetworkEvaluation(
            t, xdot, storage, rate, diss, tp, npow, port_power, supplied, inputs, outputs, signals
        )

    # ------------------------------------------------------------------ switching
    def switching_functions(self, t: float, x: np.ndarray, mode=()) -> np.ndarray:
        """Switching-function values of the switched components (in ``switched_components`` order)."""
        if not self.switched_components:
            return np.zeros(0)
        # the make/break and penetration guards ask at the same (t, x, mode): kept with the point
        if type(x) is not np.ndarray or x.dtype != np.float64:
            x = np.asarray(x, dtype=float)
        mode = tuple(mode)
        ctxs, _ = self._contexts(t, x, mode, self._switch_publishers, self._switch_ctx)
        ws = self._workspace
        if ws.enabled and ws.switching is not None:
            return ws.switching.copy()
        out = np.array([sf(x[xs], ctxs[i]) for sf, xs, i in self._switch_calls], dtype=float)
        if ws.enabled:
            ws.switching = out.copy()
        return out

    def reset(self, t: float, x: np.ndarray, mode, new_mode):
        """Switch from `mode` to `new_mode`: call ``reset`` of every component whose mode changes.

        Returns
        -------
        x : ndarray
            State after the reset (a new array).
        mode : tuple of int
            `new_mode`, checked.
        removed : dict[str, float]
            Energy removed by each reset component, J (≥ 0).
        """
        x = self._check_state(x)
        mode = self._check_mode(mode)
        new_mode = self._check_mode(new_mode)
        ctxs, _ = self._contexts(float(t), x, mode)
        x_new = x.copy()
        removed = {}
        for s in self._slots:
            if s.mode_pos >= 0 and mode[s.mode_pos] != new_mode[s.mode_pos]:
                xc, e = s.comp.reset(x[s.xs].copy(), new_mode[s.mode_pos], ctxs[s._i])
                x_new[s.xs] = xc
                removed[s.name] = float(e)
        return x_new, new_mode, removed

    # ------------------------------------------------------------------ structure
    def port_slice(self, full_name: str) -> slice:
        """Slice of port `full_name` in the stacked network inputs/outputs."""
        try:
            return self._port_index[full_name][0]
        except KeyError:
            raise PortError(f"unknown port `{full_name}`; known: {', '.join(self._port_index)}.") from None

    def interconnection_dirac(self):
        """The junction of all connections as a :class:`~phmassage.dirac.kernel.KernelDirac`.

        Ports: every component power port (named ``"component.port"``, in component and port
        order), then for every exported port its environment side ``"env:component.port"``.  Each
        connection (and each export, with the environment as partner) contributes the rows
        ``f_a − f_b = 0`` and ``e_a + e_b = 0``; so ``EFᵀ + FEᵀ = 0`` and ``rank [F|E] = n``.
        """
        from .dirac.kernel import KernelDirac

        dims = {full: port.dim for full, (_, port) in self._port_index.items()}
        offsets = dict(self._port_index)
        n_comp = self.n_inputs
        j = n_comp
        for p in self.exported:
            d = self._port_index[p][1].dim
            offsets[f"env:{p}"] = (slice(j, j + d), None)
            dims[f"env:{p}"] = d
            j += d
        n = j
        pairs = list(self.connections) + [(p, f"env:{p}") for p in self.exported]
        F = np.zeros((n, n))
        E = np.zeros((n, n))
        r = 0
        for a, b in pairs:
            sa, sb = offsets[a][0], offsets[b][0]
            d = sa.stop - sa.start
            idx = np.arange(d)
            F[r + idx, sa.start + idx] = 1.0
            F[r + idx, sb.start + idx] = -1.0
            E[r + d + idx, sa.start + idx] = 1.0
            E[r + d + idx, sb.start + idx] = 1.0
            r += 2 * d
        return KernelDirac(E, F, port_dims=dims)

    def describe(self) -> str:
        """Components, state layout with slices, and wiring, as text (``print(network.describe())``)."""
        lines = [f"Network: {len(self._components)} components, {self.n_states} states"]
        lines.append("components:")
        for name, comp in self._components.items():
            extra = []
            if comp.has_feedthrough:
                extra.append("feedthrough")
            if comp.modes:
                extra.append("modes " + "/".join(comp.modes))
            lines.append(f"  {name}: {type(comp).__name__}" + (f" ({', '.join(extra)})" if extra else ""))
            for p in comp.ports:
                lines.append(f"    port {p.causality:10s} {p.describe()}")
            for sp in comp.signal_outputs:
                lines.append(f"    signal out {sp.name} (size {sp.size})")
            for sp in comp.signal_inputs:
                lines.append(f"    signal in  {sp.name} (size {sp.size})")
        lines.append("state layout:")
        for name, size in self.layout.entries:
            sl = self.layout.slice(name)
            lines.append(f"  [{sl.start}:{sl.stop}] {name} ({size})")
        lines.append("power connections (flow_out -> effort_out; f_a = f_b, e_a = -e_b):")
        for fo, eo in self.connections:
            lines.append(f"  {fo} <-> {eo}")
        if self.exported:
            lines.append("exported ports:")
            for p in self.exported:
                src = self._exports[p]
                lines.append(
                    f"  {p} <- {'zero input' if src is None else getattr(src, '__name__', 'source')}"
                )
        if self.signal_connections:
            lines.append("signals:")
            for out, inp in self.signal_connections:
                lines.append(f"  {out} -> {inp}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"Network({', '.join(self._components)}; {self.n_states} states)"
