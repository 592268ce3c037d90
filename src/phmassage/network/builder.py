"""Building a network: named components, elements, connections and exports, checked once.

:class:`NetworkBuilder` collects components (:meth:`~NetworkBuilder.add`, which also takes a
built network), interconnection elements (:meth:`~NetworkBuilder.one_junction`,
:meth:`~NetworkBuilder.zero_junction`, :meth:`~NetworkBuilder.transformer`,
:meth:`~NetworkBuilder.gyrator`, :meth:`~NetworkBuilder.interconnect`; :mod:`.elements`),
connections and exports.  :meth:`NetworkBuilder.build` refuses what cannot run (an open port, an
unwired signal input, a causal conflict: :mod:`.causality`) and what is not port-Hamiltonian:
each component's ``structure`` (and declared ``feedthrough``) is checked with
:func:`phmassage.system.check_structure` at a few sample states (:mod:`.checks`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from ..errors import DiracError, ParameterError, PortError
from ..kernels import resolve_kind
from ..ports import FLOW_OUT, PortKind
from ..system import AbstractPHSystem
from .checks import check_contract, check_samples
from .declaration import Declaration, owner, prefixed
from .elements import AbstractElement, DiracElement, Gyrator, Junction, Transformer, check_element_dirac
from .network import Network

__all__ = ["NetworkBuilder"]


class NetworkBuilder:
    """Collects components, elements and connections; :meth:`build` returns a frozen :class:`Network`.

    Examples
    --------
    >>> import numpy as np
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

    The same oscillator with the mass and the spring on a common-velocity (1-) junction:

    >>> b = NetworkBuilder()
    >>> b.add("mass", Mass(2.0, ports=("p",)))
    >>> b.add("spring", Spring(100.0, ports=("p",)))
    >>> b.one_junction("v", 2)
    >>> b.connect("mass.p", "v.0")
    >>> b.connect("spring.p", "v.1")
    >>> b.build().rhs(0.0, np.array([0.0, 0.01]), ())
    array([-1.,  0.])
    """

    def __init__(self):
        self._components: dict[str, AbstractPHSystem] = {}
        self._elements: dict[str, AbstractElement] = {}
        self._groups: dict[str, Network] = {}  # networks added as components (their parts are flat)
        self._power: list[tuple[str, str]] = []  # (flow_out full name, effort_out full name)
        self._bonds: list[tuple[str, str]] = []  # connections with an element port
        self._signals: list[tuple[str, str]] = []  # (output full name, input full name)
        self._exports: dict[str, Callable | None] = {}
        self._open: set[str] = set()  # ports of added networks: exported at zero input until used here
        self._exported_signals: list[str] = []
        self._hidden: dict[str, str] = {}  # signal outputs inside an added network, not exported
        self._used_ports: dict[str, str] = {}  # full port name -> what uses it (for messages)
        self._wired_inputs: dict[str, str] = {}

    # ------------------------------------------------------------------ declaration
    def _new_name(self, name: str) -> str:
        if not isinstance(name, str) or not name or "." in name:
            raise ParameterError(f"`name` must be a non-empty string without '.'; got {name!r}.")
        if name in self._components or name in self._elements or name in self._groups:
            raise ParameterError(f"a component, element or network named `{name}` was already added.")
        return name

    def add(self, name: str, component) -> None:
        """Add `component` (an AbstractPHSystem, or a built :class:`Network`) under `name` (no '.').

        A network added as a component keeps its parts: its components and elements become
        ``"name.<inner name>"`` (layout ``"name.arm.q"``, ledger lines per inner component), its
        exported ports without a source become its ports (``"name.<inner port>"``, e.g.
        ``"osc.mass.right"``: connect them here, or leave them at zero input), its exported
        signals its signals; its exports with a source stay driven.  The build flattens: the
        network runs as fast as the same parts added one by one.  The inner components are
        shared with `network`, not copied (components are pure: parameters and workspace only).

        Raises
        ------
        ParameterError
            A bad name, a name used twice, not an AbstractPHSystem or Network, a component with
            states that does not define ``hamiltonian``, ``grad_hamiltonian`` and ``structure``,
            or a class that sets a ``has_feedthrough`` attribute (feed-through is declared by
            ``feedthrough``); a ``state_layout`` that is not a tuple of ``(name, size)`` pairs
            with distinct names and non-negative integer sizes.
        PortError
            ``ports`` not a tuple of PowerPort (or the signals not tuples of SignalPort), or a
            port or signal name declared twice by the component.
        """
        name = self._new_name(name)
        if isinstance(component, Network):
            self._merge(prefixed(component.declaration, name), name)
            self._groups[name] = component
            return None
        if not isinstance(component, AbstractPHSystem):
            raise ParameterError(
                f"`component` must be an AbstractPHSystem or a built Network; got "
                f"{type(component).__name__} for `{name}`."
            )
        check_contract(name, component)
        self._components[name] = component
        return None

    def include(self, network: Network, *, sources: bool = True) -> None:
        """Add the parts of a built `network` under their own names (``add`` without a prefix).

        Its components, elements and wiring join this builder as if added here one by one; its
        exported ports without a source may be connected (else they keep zero input), its
        exported signals read.  For assembling a network from parts that keep their names.
        With ``sources=False`` every exported port is open, its source dropped (for closing the
        network by another component, as :func:`phmassage.linearize` does).

        Raises
        ------
        ParameterError
            `network` is not a Network, or one of its names is already used here.
        """
        if not isinstance(network, Network):
            raise ParameterError(f"`network` must be a built Network; got {type(network).__name__}.")
        decl = network.declaration
        for n in list(decl.components) + list(decl.elements):
            if n in self._components or n in self._elements or n in self._groups:
                raise ParameterError(f"the included network's `{n}` is already in this builder.")
        if not sources:
            decl = dataclasses.replace(decl, exports=dict.fromkeys(decl.exports))
        self._merge(decl, "")

    def _merge(self, decl: Declaration, group: str) -> None:
        """Take the parts and wiring of a (prefixed) declaration."""
        where = f" inside network `{group}`" if group else " inside the included network"
        self._components.update(decl.components)
        self._elements.update(decl.elements)
        self._power.extend(decl.power)
        self._bonds.extend(decl.bonds)
        self._signals.extend(decl.signals)
        for a, b in list(decl.power) + list(decl.bonds):
            self._used_ports[a] = f"connected to `{b}`{where}"
            self._used_ports[b] = f"connected to `{a}`{where}"
        for out, inp in decl.signals:
            self._wired_inputs[inp] = out
        for p, source in decl.exports.items():
            self._exports[p] = source  # in its place: the ledger lines keep the inner order
            if source is None:
                self._open.add(p)  # a port of the added network: zero input unless used here
            else:
                self._used_ports[p] = f"driven by its source{where}"
        exported = set(decl.exported_signals)
        for cname, comp in decl.components.items():
            for sp in comp.signal_outputs:
                full = f"{cname}.{sp.name}"
                if full not in exported:
                    self._hidden[full] = group or "the included network"

    # ------------------------------------------------------------------ elements
    def _element(self, name: str, make: Callable[[], AbstractElement]) -> None:
        name = self._new_name(name)
        try:
            element = make()
        except DiracError as exc:
            raise DiracError(f"element `{name}`: {exc}") from None
        except ParameterError as exc:
            raise ParameterError(f"element `{name}`: {exc}") from None
        check_element_dirac(name, element)
        self._elements[name] = element

    def one_junction(self, name: str, n_ports: int, dim: int = 1, signs=None) -> None:
        """A common-flow junction: ``f_i = s_i f``, ``Σ s_i e_i = 0`` (ports ``name.0``, ``name.1``, …).

        Parameters
        ----------
        name : str
        n_ports : int
            Number of ports (≥ 2).
        dim : int
            Dimension of every port.
        signs : sequence of ±1, optional
            Orientation of each port; default all +1.
        """
        self._element(name, lambda: Junction("flow", n_ports, dim, signs))

    def zero_junction(self, name: str, n_ports: int, dim: int = 1, signs=None) -> None:
        """A common-effort junction: ``e_i = s_i e``, ``Σ s_i f_i = 0`` (ports ``name.0``, …).

        Parameters as :meth:`one_junction`.
        """
        self._element(name, lambda: Junction("effort", n_ports, dim, signs))

    def transformer(self, name: str, ratio) -> None:
        """A transformer ``f₁ = N f₀``, ``e₀ = −Nᵀ e₁`` on ports ``name.0``, ``name.1``.

        `ratio` is a nonzero scalar (1-D ports) or a matrix N (d₁ × d₀) that is not all zeros.
        """
        self._element(name, lambda: Transformer(ratio))

    def gyrator(self, name: str, modulus) -> None:
        """A gyrator ``e₁ = G f₀``, ``e₀ = −Gᵀ f₁`` on ports ``name.0``, ``name.1``.

        `modulus` is a nonzero scalar (1-D ports) or a matrix G (d₁ × d₀) that is not all zeros.
        """
        self._element(name, lambda: Gyrator(modulus))

    def interconnect(
        self, name: str, dirac, *, switching_function=None, mode_for=None, signal_inputs=()
    ) -> None:
        """Any Dirac structure as an element: its ports ``p`` become ``name.p``.

        Parameters
        ----------
        name : str
        dirac : KernelDirac, SwitchedDirac, or (E, F)
            The structure (a pair of matrices is checked here, with the ports ``"0"``, … of
            :class:`~phmassage.dirac.kernel.KernelDirac`); a SwitchedDirac has one structure per
            mode.
        switching_function : callable, optional
            For a SwitchedDirac: ``switching_function(t, signals) -> float``; a sign change
            switches the mode (an event of :func:`~phmassage.simulate.simulate`).
        mode_for : callable, optional
            ``mode_for(value) -> mode index``; default for two modes: 0 for a positive value.
        signal_inputs : sequence of SignalPort or (name, size)
            What the switching function reads (``connect("pub.signal", "name.signal")``).

        Raises
        ------
        DiracError
            Matrices that do not define a Dirac structure (naming the element).
        """
        from ..dirac.kernel import KernelDirac

        def make():
            d = dirac
            if isinstance(d, tuple) and len(d) == 2:
                d = KernelDirac(d[0], d[1])
            return DiracElement(
                d, switching_function=switching_function, mode_for=mode_for, signal_inputs=signal_inputs
            )

        self._element(name, make)

    # ------------------------------------------------------------------ lookup
    def _lookup(self, full_name: str):
        """``(owner, port, what)`` with what "power", "element", "signal output", "signal input"."""
        if not isinstance(full_name, str) or "." not in full_name:
            raise PortError(f"port names are written 'component.port'; got {full_name!r}.")
        head, port = owner(full_name)
        if not head or not port:
            raise PortError(f"port names are written 'component.port'; got {full_name!r}.")
        el = self._elements.get(head)
        if el is not None:
            if port in el.ports:
                return el, port, "element"
            for s in getattr(el, "signal_inputs", ()):
                if s.name == port:
                    return el, s, "signal input"
            raise PortError(
                f"unknown port `{full_name}`; the {el.kind.split(',')[0]} `{head}` has "
                f"{', '.join(f'`{head}.{p}`' for p in el.ports)}."
            )
        comp = self._components.get(head)
        if comp is None:
            group = head.split(".")[0]
            if group in self._groups:
                ports = sorted(
                    p for p in self._open if p.startswith(group + ".") and p not in self._used_ports
                )
                raise PortError(
                    f"unknown port `{full_name}`; `{group}` is a network, its open ports are "
                    f"{', '.join(f'`{p}`' for p in ports) or 'none'}."
                )
            raise PortError(
                f"unknown component `{head}` in `{full_name}`; added: "
                f"{', '.join(list(self._components) + list(self._elements)) or '(none)'}."
            )
        for p in comp.ports:
            if p.name == port:
                return comp, p, "power"
        for s in comp.signal_outputs:
            if s.name == port:
                if full_name in self._hidden:
                    raise PortError(
                        f"signal `{full_name}` is not exported by network `{self._hidden[full_name]}`; "
                        "export it there (`builder.export(...)`) to read it outside."
                    )
                return comp, s, "signal output"
        for s in comp.signal_inputs:
            if s.name == port:
                return comp, s, "signal input"
        known = [p.name for p in comp.ports] + [s.name for s in comp.signal_outputs + comp.signal_inputs]
        raise PortError(f"unknown port `{full_name}`; `{head}` has {', '.join(known) or 'no ports'}.")

    @staticmethod
    def _describe(port, what: str) -> str:
        if what == "power":
            return f"power port, dim {port.dim}"
        if what == "element":
            return "element port"
        return f"{what}, size {port.size}"

    # ------------------------------------------------------------------ connections
    def connect(self, a: str, b: str) -> None:
        """Connect two ports given as ``"component.port"`` (or ``"element.port"``).

        Two component power ports must have complementary causality (``flow_out`` ↔
        ``effort_out``), equal dimension and the same kind (GENERIC matches any); an element port
        (which has no causality) takes any component port or element port of its dimension.  The
        junction is ``f_a = f_b``, ``e_a = −e_b`` either way.  A signal output may feed any
        number of signal inputs of equal size; each signal input is wired once.

        Raises
        ------
        PortError
            Unknown component, element or port, mismatch of dimension, kind or causality, a port
            used twice, a port connected to itself.
        """
        oa, pa, wa = self._lookup(a)
        ob, pb, wb = self._lookup(b)
        if a == b:
            raise PortError(
                f"cannot connect `{a}` to itself: a connection joins two different ports "
                "(to close a port, export it: `builder.export(...)`)."
            )
        if "element" in (wa, wb) and {wa, wb} <= {"element", "power"}:
            self._bond(a, oa, pa, wa, b, ob, pb, wb)
            return None
        if wa == "power" and wb == "power":
            self._pair(a, pa, b, pb)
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
            "connect a power port to a power or element port, or a signal output to a signal input."
        )

    def _claim(self, a: str, b: str) -> None:
        for full in (a, b):
            if full in self._used_ports:
                raise PortError(f"port `{full}` is already {self._used_ports[full]}.")
        for full in (a, b):
            if full in self._open:  # a port of an added network: connected here instead
                self._open.discard(full)
                del self._exports[full]
        self._used_ports[a] = f"connected to `{b}`"
        self._used_ports[b] = f"connected to `{a}`"

    def _pair(self, a, pa, b, pb) -> None:
        if pa.dim != pb.dim:
            raise PortError(
                f"cannot connect `{a}` (power port, dim {pa.dim}) to `{b}` (dim {pb.dim}): dimensions differ."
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
                f"{hint} (a junction needs one effort source and one flow source), or join them "
                "through an element (`one_junction`, `zero_junction`, …)."
            )
        self._claim(a, b)
        self._power.append((a, b) if pa.causality == FLOW_OUT else (b, a))

    def _bond(self, a, oa, pa, wa, b, ob, pb, wb) -> None:
        da = oa.ports[pa] if wa == "element" else pa.dim
        db = ob.ports[pb] if wb == "element" else pb.dim
        if da != db:
            which = owner(a)[0] if wa == "element" else owner(b)[0]
            raise PortError(
                f"cannot connect `{a}` (dim {da}) to `{b}` (dim {db}): dimensions differ (element "
                f"`{which}`; give the element `dim={max(da, db)}` or a matrix of that size)."
            )
        self._claim(a, b)
        self._bonds.append((a, b))

    def export(self, port: str, source: Callable | None = None) -> None:
        """Leave power port `port` open to the environment, driven by ``source(t)``; or export a signal.

        Parameters
        ----------
        port : str
            ``"component.port"`` of a power port, or of a signal output (which a network using
            this one as a component may then read).
        source : callable or None
            ``source(t) -> ndarray (dim,)``, the port's *input* (an effort for a flow_out port, a
            flow for an effort_out port); None means zero input (a free end for a force input, a
            wall for a velocity input).  The power ``uᵀy`` it supplies is reported per exported
            port.  An exported port without a source is a port of the network when it is added
            to another.
        """
        _, p, what = self._lookup(port)
        if what == "signal output":
            if source is not None:
                raise ParameterError(f"a signal output (`{port}`) is exported without a `source`.")
            if port not in self._exported_signals:
                self._exported_signals.append(port)
            return None
        if what == "element":
            raise PortError(
                f"`{port}` is an element port; only component ports can be exported (an element has "
                "no causality for a source to drive): connect a component to it and export that "
                "component's port."
            )
        if what != "power":
            raise PortError(f"only power ports and signal outputs can be exported; `{port}` is a {what}.")
        if port in self._used_ports:
            raise PortError(f"port `{port}` is already {self._used_ports[port]}.")
        if source is not None and not callable(source):
            raise ParameterError(
                f"`source` must be a callable source(t) or None; got {type(source).__name__}."
            )
        self._open.discard(port)
        self._exports[port] = source
        self._used_ports[port] = "exported"
        return None

    # ------------------------------------------------------------------ build
    def build(self, *, kernels: str = "auto") -> Network:
        """Check the wiring and return the frozen :class:`Network`.

        Parameters
        ----------
        kernels : {"auto", "numba", "python"}
            How the components' law kernels run (:mod:`phmassage.kernels`): compiled by numba,
            as plain Python (the same functions; results equal to round-off), or ``"auto"``
            (the kind the environment variable ``PHMASSAGE_KERNELS`` names, else ``"python"``).
            Every component with the optional member ``bind_kernels(kind)`` is bound to the
            resolved kind (a component bound to two networks runs the kind of the last build);
            the network keeps it as ``kernels``.

        Raises
        ------
        PortError
            A power or element port neither connected nor exported, a signal input not wired, a
            causal conflict (dependent storages, naming the ports, the storages and the remedy)
            or an algebraic loop without a unique solution.
        DiracError
            An element or the composed interconnection that is not a Dirac structure.
        ParameterError
            A component whose members are not a port-Hamiltonian system at one of the sample
            states: H, ∂H/∂x, J, R, g, S or P of the wrong shape (expected against actual) or not
            finite, J or S not skew, R or P not symmetric ⪰ 0 (the matrix's eigenvalue), naming
            the component (:func:`phmassage.system.check_structure`); or a user callback (a
            component's member, an element's switching function) that raised at the initial
            state, naming it, with its exception as ``__cause__``.
        """
        kind = resolve_kind(kernels)
        if not self._components:
            raise PortError("the network has no components; add some with `builder.add(name, component)`.")
        for cname, comp in self._components.items():
            for p in comp.ports:
                full = f"{cname}.{p.name}"
                if full in self._used_ports or full in self._open:
                    continue
                raise PortError(
                    f"port `{full}` ({p.causality}, dim {p.dim}) is neither connected nor exported; "
                    f"connect it or call `builder.export('{full}')`."
                )
            for s in comp.signal_inputs:
                self._require_wired(f"{cname}.{s.name}", s.size)
        for ename, el in self._elements.items():
            for p, dim in el.ports.items():
                if f"{ename}.{p}" not in self._used_ports:
                    raise PortError(
                        f"port `{ename}.{p}` (dim {dim}) of the {el.kind.split(',')[0]} `{ename}` is "
                        "not connected; connect it to a component port or to another element's port."
                    )
            for s in getattr(el, "signal_inputs", ()):
                self._require_wired(f"{ename}.{s.name}", s.size)
        declaration = Declaration(
            components=self._components,
            elements=self._elements,
            power=self._power,
            bonds=self._bonds,
            signals=self._signals,
            exports=self._exports,
            exported_signals=self._exported_signals,
        )
        for comp in self._components.values():
            bind = getattr(comp, "bind_kernels", None)
            if bind is not None:
                bind(kind)
        network = Network(declaration)
        network.kernels = kind
        check_samples(network)
        # the sample checks evaluated the components: forget any warm start they moved, so that a
        # built network's first evaluation does not depend on which members the checks called
        network.reset_workspace()
        return network

    def _require_wired(self, full: str, size: int) -> None:
        if full not in self._wired_inputs:
            raise PortError(
                f"signal input `{full}` (size {size}) is not wired; connect a signal output to it."
            )
