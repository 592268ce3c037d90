"""The frozen network: its right-hand side, ledger powers, Jacobian and named evaluations.

Built by :class:`~phmassage.network.NetworkBuilder` (docs/developer.md, "network").  Everything
the right-hand side needs is resolved at build: ``rhs`` stacks every port output into one vector
``Y`` and forms every port input from it, by index arrays ``U = sign · Y[src]`` (:mod:`.wiring`)
for a network of pairwise connections, or by the causal plan of its mode (:mod:`.general`) for a
network with interconnection elements or feed-through loops.

Evaluation order in :meth:`Network.rhs`: signals of all components that publish wired signals →
outputs of components without feedthrough → outputs of feedthrough components (pairwise: inputs
from the first group and from sources only; with a causal plan: in its order, a loop solved
last) → every ``state_derivative``.  Each component is evaluated through a
:class:`~phmassage.system.Context` holding the network's cache of the point (:mod:`.workspace`).

The hot paths run the per-mode plans of :mod:`.plan` (generated functions making these calls,
unrolled); the methods below are also the generic *reference path* they are tested against, run
when :attr:`Network.plan` or :attr:`Network.caching` is off.
"""

from __future__ import annotations

import contextlib
import itertools
import types

import numpy as np

from ..errors import ParameterError, PortError
from ..system import StateLayout, check_structure, make_context
from .declaration import Declaration, owner
from .describe import describe, interconnection_dirac
from .elements import ModeCarrier
from .evaluation import NetworkEvaluation
from .general import GeneralInputs, needs_general
from .jacobian import JacobianPlan, compose_jacobian
from .plan import PlanSpec, build_mode_plan, signal_getter
from .wiring import make_slots, wire
from .workspace import Workspace

__all__ = ["Network", "NetworkEvaluation"]

_EMPTY_SIGNALS = types.MappingProxyType({})
_F64 = np.dtype(np.float64)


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
        Component-to-component power connections ``(flow_out port, effort_out port)``.
    elements : mapping
        Interconnection elements by name (:mod:`.elements`); a switched one also appears among
        the components as a :class:`~.elements.ModeCarrier`.
    element_connections : tuple of (str, str)
        Connections with an element port.
    signal_connections : tuple of (str, str)
        ``(signal output, signal input)``.
    exported : tuple of str
        Exported power ports.
    exported_signals : tuple of str
        Signal outputs visible when the network is added to another.
    declaration : Declaration
        What it was built from (:mod:`.declaration`); ``NetworkBuilder.add(name, network)``
        copies it under ``name.``.
    mode_data : mapping
        Per switched component, the per-mode Dirac data it holds (its ``junction`` or
        ``switched_dirac`` attribute, reduced once at its construction), or None.

    Notes
    -----
    A network mode is a tuple with one mode index per switched component (``()`` when none is
    switched); component ``i`` of ``switched_components`` sees ``Context(t, mode[i], signals)``,
    every other component mode 0.
    """

    def __init__(self, declaration: Declaration):
        self.declaration = declaration
        #: the kind of law kernels the components run ("numba" or "python"; set by the builder)
        self.kernels = "python"
        components = dict(declaration.components)
        for name, el in declaration.elements.items():
            if el.modes:  # a switched element's mode, carried like a switched component's
                components[name] = ModeCarrier(el)
        power, signals, exports = declaration.power, declaration.signals, dict(declaration.exports)
        self._components = components
        self.components = types.MappingProxyType(components)
        self.connections = tuple(power)
        self.signal_connections = tuple(signals)
        self._exports = exports
        self.exported = tuple(exports)
        self.elements = declaration.elements
        self.element_connections = declaration.bonds
        self.exported_signals = declaration.exported_signals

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

        wiring = wire(components, self._uslices, power, exports)
        self._port_index = wiring.port_index  # full port name -> (global slice in U / Y, port)
        self._exported_slices = tuple(self._port_index[p][0] for p in self.exported)
        self._ny = wiring.ny
        self._zero_pad = wiring.zero_pad  # some input reads the trailing zero of Y
        self._src = wiring.src
        self._sign = wiring.sign
        self._sources = wiring.sources
        slots = make_slots(components, self._xslices, self._uslices, signals, self.switched_components)
        self._slots = slots
        self._general = None
        if needs_general(components, power, declaration.elements):
            # junctions, transformers, Dirac structures or feed-through loops: causal plans per mode
            self._general = GeneralInputs(
                slots, self._port_index, wiring, declaration, self.switched_components
            )
            self._inputs = self._general_inputs
        self._build_call_tables(slots)
        self._workspace = Workspace(len(slots))
        self._plan_spec = PlanSpec(
            slots,
            self._src,
            self._sign,
            self._sources,
            self._ny,
            self._zero_pad,
            self._exported_slices,
            self.n_states,
            self._workspace,
            self._general,
            types.MappingProxyType({i: getter for i, getter, _, _ in self._switch_publishers}),
            self._port_index,
        )
        self._mode_plans: dict = {}  # network mode -> ModePlan, generated at the mode's first use
        self._plan_on = True
        self._plans = self._mode_plans  # None while the plans are off (`plan` or `caching` False)
        self._jac_plan = JacobianPlan.build(slots, wiring, self._exported_slices, self.n_states)

        data = {}
        for name in self.switched_components:
            comp = components[name]
            data[name] = getattr(comp, "junction", None) or getattr(comp, "switched_dirac", None)
        self.mode_data = types.MappingProxyType(data)

    def _build_call_tables(self, slots) -> None:
        """The hot-path call tables: bound methods, slot indices and slices, resolved once.

        The hot path slices the state once per component (``xv[i] = x[xs_i]``) and indexes by slot.
        """
        src, sign = self._src, self._sign
        self._x_slices = tuple(s.xs for s in slots)
        self._plain_calls = tuple(
            (s.comp.outputs, s.index, s.us) for s in slots if not s.feedthrough and s.n_u
        )
        ft_calls = []
        for s in slots:
            if s.feedthrough and s.n_u:
                sg = sign[s.us].copy()
                # an all-(+1) sign is left out: Y[src] * 1.0 is Y[src], bit for bit
                ft_calls.append(
                    (s.comp.outputs, s.index, s.us, src[s.us].copy(), None if np.all(sg == 1.0) else sg)
                )
        self._ft_calls = tuple(ft_calls)
        self._sd_calls = tuple(
            (s.comp.state_derivative, s.index, s.us) for s in slots if s.xs.stop > s.xs.start
        )
        # Components that need their own Context (switched or reading signals); the rest share one.
        self._own_ctx = tuple((s.index, s.mode_pos, s.sig_in) for s in slots if s.mode_pos >= 0 or s.sig_in)
        self._publishers = tuple((s.index, s.comp.signals, s.xs, s.mode_pos) for s in slots if s.publishes)
        self._n_slots = len(slots)
        self._sdp_calls = tuple((s.index, s.comp.state_derivative_and_powers, s.us) for s in slots)
        self._x_owners = tuple(s.index for s in slots if s.xs.stop > s.xs.start)  # slots whose ẋ is kept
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
            (i, signal_getter(slots[i].comp, tuple(feeds[i])), xs, mpos)
            for i, _, xs, mpos in self._publishers
            if i in feeds
        )
        self._switch_ctx = tuple(c for c in self._own_ctx if slots[c[0]].mode_pos >= 0)
        self._switch_calls = tuple(
            (s.comp.switching_function, s.xs, s.index)
            for s in sorted(slots, key=lambda s: s.mode_pos)
            if s.mode_pos >= 0
        )
        self._slot_modes = tuple(s.mode_pos for s in slots)

    @property
    def caching(self) -> bool:
        """Whether components' evaluations are cached per point (default True).

        Turning it off is for tests and debugging: results are the same but for round-off in
        iterative solves warm-started from the previous call (the controller's static equivalent).
        """
        return self._workspace.enabled

    @caching.setter
    def caching(self, value: bool) -> None:
        self._workspace.enabled = bool(value)
        self._workspace.clear()
        self._plans = self._mode_plans if self._plan_on and self._workspace.enabled else None

    @property
    def plan(self) -> bool:
        """Whether the hot paths run the per-mode evaluation plans (default True; :mod:`.plan`).

        Off, or with :attr:`caching` off, every evaluation runs the generic reference path, which
        makes the same calls in the same order: the results are the same floats.
        """
        return self._plan_on

    @plan.setter
    def plan(self, value: bool) -> None:
        self._plan_on = bool(value)
        self.caching = self.caching  # clears the workspace and sets the plans on or off

    def mode_plan(self, mode=()):
        """The :class:`~.plan.ModePlan` of network mode `mode`, generated at its first use.

        Raises
        ------
        ParameterError
            For a `mode` that is not one of the network's modes.
        """
        try:
            return self._mode_plans[mode]
        except (KeyError, TypeError):
            mode = self._check_mode(mode)
        got = self._mode_plans.get(mode)
        if got is None:
            got = self._mode_plans[mode] = build_mode_plan(self._plan_spec, mode)
        return got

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

    def _contexts(self, t, x, mode, publishers=None, own_ctx=None, xv=None):
        ws = self._workspace
        caches = ws.caches_at(t, x, mode)
        if ws.contexts is not None:  # this point's contexts, signals published: the same again
            return ws.contexts
        full = publishers is None and own_ctx is None
        ctxs = [
            make_context(t, 0 if mpos < 0 else mode[mpos], _EMPTY_SIGNALS, c)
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
                ctxs[i] = make_context(t, mode[mpos] if mpos >= 0 else 0, sig, caches[i])
        if full and ws.enabled:
            ws.contexts = (ctxs, published)
        return ctxs, published

    def _inputs(self, t, x, ctxs, xv=None, mode=()):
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

    def _general_inputs(self, t, x, ctxs, xv=None, mode=()):
        """:meth:`_inputs` of a network with elements or loops (:mod:`.general`); set in ``__init__``."""
        return self._general.inputs(t, mode, self._views(x) if xv is None else xv, ctxs)

    def rhs(self, t: float, x: np.ndarray, mode=()) -> np.ndarray:
        """ẋ of the whole network in network mode `mode` (a tuple; ``()`` when unswitched).

        `x` is checked (a :class:`~phmassage.errors.ParameterError` naming `x` and the shape
        expected unless it is an array of shape ``(n_states,)``); `mode` is assumed valid.
        ``simulate`` integrates :meth:`rhs_and_powers_stacked`, which checks nothing (the hot path);
        :meth:`evaluate` is the checked, named evaluation.
        """
        x = self._check_state(x)
        if self._plans is not None:
            return self.mode_plan(mode).rhs(t, x)
        xv = self._views(x)
        ctxs, _ = self._contexts(t, x, mode, xv=xv)
        U, _ = self._inputs(t, x, ctxs, xv, mode)
        xdot = np.empty(self.n_states)
        xsl = self._x_slices
        for sd, i, us in self._sd_calls:
            xdot[xsl[i]] = sd(xv[i], U[us], ctxs[i])
        return xdot

    def _sdp(self, t, x, mode):
        """Per component ``(ẋ, P_diss, P_time, P_nonpassive)``, the powers as a list, in one pass."""
        xv = self._views(x)
        ctxs, _ = self._contexts(t, x, mode, xv=xv)
        U, Y = self._inputs(t, x, ctxs, xv, mode)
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
        if self._plans is not None:
            return self.mode_plan(mode).rhs_and_powers(t, x)
        res, powers = self._sdp(t, x, mode)
        return self._xdot_from(res), np.array(powers, dtype=float)

    def rhs_and_powers_stacked(self, t: float, x: np.ndarray, mode=()) -> np.ndarray:
        """``np.concatenate(rhs_and_powers(t, x, mode))`` built as one array (``simulate``'s hot path).

        The entries after the first ``n_states`` are the powers named by :attr:`power_labels`.
        """
        plans = self._plans
        if plans is not None:
            got = plans.get(mode) if type(mode) is tuple else None
            return (got or self.mode_plan(mode)).rhs_and_powers_stacked(t, x)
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
        `x` is checked as in :meth:`rhs`; the solver's :meth:`jacobian_and_powers` checks nothing.
        """
        return self._jacobian(t, self._check_state(x), mode, False)[0]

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

    def _jacobian(self, t, x, mode, with_powers):
        if self._plans is not None:
            ctxs, U, Y = self.mode_plan(mode).inputs(t, x)
        else:
            ctxs, _ = self._contexts(t, x, mode)
            U, Y = self._inputs(t, x, ctxs, None, mode)
        general = self._general
        if general is None:
            return compose_jacobian(self._jac_plan, x, U, Y, ctxs, with_powers)

        def tangents(local, sig_cols, add_signals):
            return general.tangents(mode, local, sig_cols, add_signals, self.n_states)

        return compose_jacobian(self._jac_plan, x, U, Y, ctxs, with_powers, tangents)

    def storages(self, t: float, x: np.ndarray, mode=()) -> np.ndarray:
        """Stored energy H of every component (in ``components`` order), J; no inputs needed.

        The cheap path for ledgers that sample storages at many save points: only the contexts
        (signals) and each component's ``hamiltonian`` are evaluated.
        """
        if self._plans is not None:
            return self.mode_plan(mode).storages(t, x)
        xv = self._views(x)
        ctxs, _ = self._contexts(t, x, mode, xv=xv)
        return np.array([h(xv[k], ctxs[k]) for k, h in enumerate(self._hamiltonians)], dtype=float)

    def reset_workspace(self) -> None:
        """Forget what earlier calls left behind, so that the next evaluation depends only on its
        arguments: the point caches, and the workspace of every component with the optional member
        ``reset_workspace()`` (the controller's warm start).

        :func:`~phmassage.simulate.simulate` calls it before it integrates, so that two runs of one
        built network give the same floats (a static-equivalent solve depends on its start to
        within its tolerance, and the solver carries that difference on).
        """
        self._workspace.clear()
        for comp in self._components.values():
            reset = getattr(comp, "reset_workspace", None)
            if reset is not None:
                reset()

    # ------------------------------------------------------------------ named evaluation
    def warm_up(self, t: float, x: np.ndarray) -> None:
        """Evaluate the hot paths once in every mode at `(t, x)`, so that compiled kernels are
        compiled or loaded from numba's cache now rather than inside a timed run.

        The values are discarded and errors of a mode that is meaningless at `x` (a contact mode
        out of contact) are ignored; the components' warm starts (the controller's static solver)
        move as in any evaluation and are forgotten afterwards (:meth:`reset_workspace`, which
        :func:`~phmassage.simulate.simulate` also calls), so a later run equals one without
        warm-up bit for bit.
        """
        x = self._check_state(x)
        choices = [range(len(self._components[n].modes)) for n in self.switched_components]
        for mode in itertools.islice(itertools.product(*choices), 16):
            with np.errstate(all="ignore"), contextlib.suppress(Exception):
                self.rhs_and_powers_stacked(t, x, mode)
                self.storages(t, x, mode)
                self.jacobian_and_powers(t, x, mode)
        self.reset_workspace()

    def check_structures(self, t: float, x: np.ndarray, mode=(), *, skip_nonfinite: bool = False) -> None:
        """Refuse a component whose structure is not port-Hamiltonian at the network state `x`.

        Each component's ``hamiltonian``, ``grad_hamiltonian``, ``structure`` (and declared
        ``feedthrough``) are checked with :func:`phmassage.system.check_structure` at its part of
        `x` (shapes, finite entries, J and S skew, R and P symmetric ⪰ 0), through the network's
        contexts (mode and signals at `x`); the builder does this at a few sample states, and
        ``simulate(..., check_structure=True)`` during a run.  With `skip_nonfinite`, a component
        whose values are not finite at `x` is skipped (the builder's perturbed samples).

        Raises
        ------
        ParameterError
            Naming the component, the member and its expected and actual shape, a non-finite
            entry, or the matrix (J, R, S or P) and its offending eigenvalue or entry.
        """
        t = float(t)
        x = self._check_state(x)
        mode = self._check_mode(mode)
        ctxs, _ = self._contexts(t, x, mode)
        for s in self._slots:
            check_structure(s.comp, x[s.xs], ctxs[s.index], name=s.name, skip_nonfinite=skip_nonfinite)

    def check_loops(self, t: float, x: np.ndarray, mode=()) -> None:
        """Refuse an algebraic loop that is not affine or not uniquely solvable at state `x`.

        For every combination of the modes of the switched elements (the other entries of `mode`
        kept); nothing to check for a network without loops.  The builder calls it at the
        initial state.

        Raises
        ------
        PortError
            Naming the loop's components (:mod:`.general`).
        """
        if self._general is None:
            return
        t = float(t)
        x = self._check_state(x)
        mode = self._check_mode(mode)
        rng = np.random.default_rng(20261213)
        for combo in self._general.plans:
            m = list(mode)
            for pos, v in zip(self._general.element_modes, combo):
                m[pos] = v
            m = tuple(m)
            ctxs, _ = self._contexts(t, x, m)
            self._general.check_loops(m, self._views(x), ctxs, rng)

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
        if self._plans is not None:
            return self.mode_plan(mode).port_values(t, x, tuple(names))
        ctxs, _ = self._contexts(t, x, mode)
        U, Y = self._inputs(t, x, ctxs, None, mode)
        return {p: (U[self._port_index[p][0]].copy(), Y[self._port_index[p][0]].copy()) for p in names}

    def evaluate(self, t: float, x: np.ndarray, mode=()) -> NetworkEvaluation:
        """A checked evaluation with every power, input and output by name (see NetworkEvaluation)."""
        t = float(t)
        x = self._check_state(x)
        mode = self._check_mode(mode)
        ctxs, published = self._contexts(t, x, mode)
        U, Y = self._inputs(t, x, ctxs, None, mode)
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
            order = list(self._components)
            for out, _ in self.signal_connections:
                c, n = owner(out)
                signals[out] = np.array(published[order.index(c)][n], dtype=float)
        return NetworkEvaluation(
            t, xdot, storage, rate, diss, tp, npow, port_power, supplied, inputs, outputs, signals
        )

    # ------------------------------------------------------------------ switching
    def switching_functions(self, t: float, x: np.ndarray, mode=()) -> np.ndarray:
        """Switching-function values of the switched components (in ``switched_components`` order)."""
        if not self.switched_components:
            return np.zeros(0)
        # the make/break and penetration guards ask at the same (t, x, mode): kept with the point
        if type(x) is not np.ndarray or x.dtype is not _F64:
            x = np.asarray(x, dtype=float)
        plans = self._plans
        if plans is not None:
            got = plans.get(mode) if type(mode) is tuple else None
            return (got or self.mode_plan(mode)).switching_functions(t, x)
        mode = tuple(mode)
        ws = self._workspace
        ws.caches_at(t, x, mode)  # a new point drops the values kept for the previous one
        if ws.enabled and ws.switching is not None:
            return ws.switching.copy()
        ctxs, _ = self._contexts(t, x, mode, self._switch_publishers, self._switch_ctx)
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
                xc, e = s.comp.reset(x[s.xs].copy(), new_mode[s.mode_pos], ctxs[s.index])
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

    def interconnection_dirac(self, mode=None):
        """The interconnection of all ports as a :class:`~phmassage.dirac.kernel.KernelDirac`.

        Ports: every component power port (named ``"component.port"``, in component and port
        order) with its component-side variables ``(f, e)`` (``eᵀf`` into the component), then
        for every exported port its environment side ``"env:component.port"``.  A pairwise
        connection (and each export, with the environment as partner) contributes the rows
        ``f_a − f_b = 0`` and ``e_a + e_b = 0``; the elements contribute their structures,
        joined to the component ports by the same pairing (docs/conventions.md).  So every
        ``(f, e)`` of a network state lies in it and the powers into the components sum to zero.

        Parameters
        ----------
        mode : tuple, optional
            The network mode, for switched elements; default the first mode of each.
        """
        rows = None
        if self._general is not None:
            g = self._general
            key = (0,) * len(g.element_modes) if mode is None else tuple(mode[i] for i in g.element_modes)
            F, E = g.rows[key]
            rows = (g.ports, F, E)
        return interconnection_dirac(self._port_index, self.connections, self.exported, rows)

    def describe(self) -> str:
        """Components, elements, state layout with slices, wiring and causality, as text.

        ``print(network.describe())``; for a network with elements, the causal steps of each mode
        (:mod:`.causality`).
        """
        return describe(
            self._components,
            self.layout,
            self.connections,
            self._exports,
            self.signal_connections,
            self.elements,
            self.element_connections,
            self._general.describe() if self._general is not None else (),
        )

    def __repr__(self) -> str:
        return f"Network({', '.join(self._components)}; {self.n_states} states)"
