"""Building a network: named components, connections and exports, checked once (:class:`NetworkBuilder`).

:meth:`NetworkBuilder.build` refuses what cannot run (an open port, an unwired signal input, an
algebraic loop) and what is not port-Hamiltonian: each component's ``structure`` (and declared
``feedthrough``) is checked with :func:`phmassage.system.check_structure` at a few sample states
(the network's initial state in its initial mode and two seeded perturbations of it).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..errors import ParameterError, PortError
from ..ports import FLOW_OUT, PortKind, split_full_name
from ..system import AbstractPHSystem
from .network import Network

__all__ = ["NetworkBuilder"]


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
        """Add `component` under `name` (no '.').

        Raises
        ------
        ParameterError
            A bad name, a name used twice, not an AbstractPHSystem, a component with states that
            does not define ``hamiltonian``, ``grad_hamiltonian`` and ``structure``, or a class that
            sets a ``has_feedthrough`` attribute (feed-through is declared by ``feedthrough``).
        """
        if not isinstance(name, str) or not name or "." in name:
            raise ParameterError(f"`name` must be a non-empty string without '.'; got {name!r}.")
        if name in self._components:
            raise ParameterError(f"a component named `{name}` was already added.")
        if not isinstance(component, AbstractPHSystem):
            raise ParameterError(
                f"`component` must be an AbstractPHSystem; got {type(component).__name__} for `{name}`."
            )
        _check_contract(name, component)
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
        ParameterError
            A component whose ``structure`` or ``feedthrough`` is not port-Hamiltonian (J or S not
            skew, R or P not symmetric ⪰ 0) at one of the sample states, naming the component
            and the matrix's eigenvalue (:func:`phmassage.system.check_structure`).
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
        network = Network(dict(self._components), list(self._power), list(self._signals), dict(self._exports))
        _check_sample_structures(network)
        return network


#: Seed and relative size of the perturbed sample states of the build-time structure check.
_SAMPLE_SEED = 20261213
_SAMPLE_PERTURBATION = 1e-3


def _check_contract(name: str, component: AbstractPHSystem) -> None:
    """Refuse a component that does not meet the contract (docs/developer.md, "The contract")."""
    cls = type(component)
    for klass in cls.__mro__:
        # a plain attribute is the old flag; a property deriving it from a declaration is fine
        flag = vars(klass).get("has_feedthrough", property())
        if klass is not AbstractPHSystem and not isinstance(flag, property):
            raise ParameterError(
                f"component `{name}` ({cls.__name__}): class {klass.__name__} sets `has_feedthrough`; "
                "declare `feedthrough(x, ctx) -> (S, P)` instead (feed-through is known from that "
                "declaration; without one the outputs do not read the inputs)."
            )
    missing = component.missing_members()
    if missing and missing[0] in ("state_layout", "ports"):
        raise ParameterError(
            f"component `{name}` ({cls.__name__}) does not declare "
            f"{', '.join(f'`{m}`' for m in missing)}; every component sets `state_layout` (tuple of "
            "(name, size)) and `ports` (tuple of PowerPort), e.g. as attributes in `__init__`."
        )
    if missing:
        raise ParameterError(
            f"component `{name}` ({cls.__name__}) has {component.n_states} states and does not define "
            f"{', '.join(f'`{m}`' for m in missing)}; a component with states implements "
            "`hamiltonian`, `grad_hamiltonian` and `structure` (x, ctx)."
        )


def _check_sample_structures(network: Network) -> None:
    """:meth:`Network.check_structures` at the initial state (initial mode) and two perturbations.

    The perturbations are seeded (the same build always checks the same states) and small,
    ``1e-3 (1 + |x₀|)`` per entry, so that a structure that degenerates at the often special
    initial state (zero velocities, a spring at rest) is also seen nearby.  The samples are
    evaluated through the network's contexts, so that signal inputs hold their values there.
    """
    x0 = network.initial_state()
    mode = network.initial_mode(x0)
    network.check_structures(0.0, x0, mode)
    rng = np.random.default_rng(_SAMPLE_SEED)
    for _ in range(2):
        x = x0 + _SAMPLE_PERTURBATION * (1.0 + np.abs(x0)) * rng.standard_normal(x0.size)
        try:
            network.check_structures(0.0, x, mode)
        except ParameterError:
            raise
        except Exception:  # noqa: BLE001 -- see below
            # A perturbed sample is not a state anyone chose: it may lie outside a component's
            # domain (a tank level below its floor, a deformation the law does not accept, a
            # solve that does not converge there), and the component is right to fail there.
            # Only the verdict of `check_structure` (a ParameterError) says something about the
            # structure; any other failure says nothing about it, so that sample is skipped.
            continue
