"""The port-Hamiltonian system interface every component implements (docs/physics.md §1).

A component is an explicit input–state–output PH system

    ẋ = (J(x) − R(x)) ∂H/∂x + g(x) u,        y = g(x)ᵀ ∂H/∂x (+ feedthrough),

whose input ``u`` and output ``y`` are the stacked inputs and outputs of its power ports, in the
order of :attr:`AbstractPHSystem.ports` (see :mod:`phmassage.ports` for causality).  Its power
balance is

    dH/dt = −∂Hᵀ R ∂H + yᵀu (+ ∂H/∂t + P_nonpassive),

and the three right-hand terms are reported separately so that a ledger can book them
(`dissipated_power`, the port powers ``uᵀy``, `time_power`, `nonpassive_power`).

Contract for subclasses
-----------------------
**Five members are enough**: ``state_layout`` (tuple of ``(name, size)``), ``ports`` (tuple of
PowerPort), ``hamiltonian(x, ctx)``, ``grad_hamiltonian(x, ctx)`` and ``structure(x, ctx) -> (J,
R, g)``.  Everything else has a default built from them.

* **Direct feed-through** (resistive or lossless elements whose outputs read their inputs) is
  declared by ``feedthrough(x, ctx) -> (S, P)`` with S skew and P ⪰ 0, so that
  ``y = gᵀ∂H/∂x + (S + P) u``; the default outputs and dissipated power
  (``∂HᵀR∂H + uᵀPu``) follow.  :attr:`~AbstractPHSystem.has_feedthrough` is derived from that
  declaration (True exactly when the class defines ``feedthrough``), never a flag to forget.  An
  element with a *nonlinear* resistive law (the contact interface) declares ``feedthrough`` as
  its incremental ``∂y/∂u`` at ``u = 0`` split into skew and symmetric parts and overrides
  ``outputs`` and ``dissipated_power`` with its law.
* **Optional, for speed** (a test compares each override with the default): ``outputs``,
  ``state_derivative``, ``dissipated_power``, ``state_derivative_and_powers``,
  ``local_jacobian``, ``signal_jacobians``.
* **Optional physics hooks**: ``time_power`` (∂H/∂t of moving setpoints), ``nonpassive_power``
  (terms neither stored, dissipated nor exchanged), ``default_state``.
* **Signals** (optional part): ``signal_outputs``/``signal_inputs`` with ``signals(x, ctx)``
  (and ``signal(name, x, ctx)`` when one is much cheaper than all).
* **Switching** (optional part): ``modes``, ``switching_function(x, ctx)``, ``mode_for(value)``,
  ``reset(x, new_mode, ctx)``; ``is_contact = True`` (looked up with ``getattr``) when the
  switching function is a contact's signed distance Δ, m, so that simulate's penetration limit
  guards it.
* **Workspace hooks** (optional, looked up with ``getattr``): ``bind_kernels(kind)`` (the law
  kernels of the network's kind, at build) and ``reset_workspace()`` (forget a warm start, before
  every run: :meth:`phmassage.network.Network.reset_workspace`).

Attributes vs properties: what is fixed at construction and cheap (``state_layout``, ``ports``,
``modes``, ``signal_inputs``, ``signal_outputs``) is a plain attribute, of the class or set in
``__init__``; what is derived from other members (``n_states``, ``n_inputs``, ``layout``,
``has_feedthrough``) is a read-only property.  A subclass may still define ``state_layout`` or
``ports`` as a property when it derives them; :meth:`~AbstractPHSystem.missing_members` reports
either when it is not declared at all.

All methods are pure functions of ``(t, x, u, signals)``: components keep parameters on
``self`` (frozen) and scratch workspace in private attributes, never state, and hold no memo of
past calls.  ``ctx`` carries the time, the discrete mode, the input signals and the
**evaluation cache** of the point, owned by the network (:func:`cached`): one evaluation per
component per network call, whatever the number of methods that need it.  ``ctx`` may be
``None`` for components that need none of these; disabling the cache has no effect other than
speed.
"""

from __future__ import annotations

import numbers
from abc import ABC
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from .errors import ParameterError, PortError
from .linearization import LocalJacobian, fd_local_jacobian, fd_signal_jacobians
from .ports import PowerPort, SignalPort

__all__ = ["AbstractPHSystem", "Context", "StateLayout", "cached", "check_structure", "make_context"]


@dataclass(frozen=True, slots=True)
class Context:
    """What a component may read besides its own state and inputs.

    Attributes
    ----------
    t : float
        Time, s.
    mode : int
        The component's own discrete mode (index into its ``modes``); 0 for unswitched ones.
    signals : dict[str, ndarray]
        Input signals by the component's own signal-input names.
    cache : dict or None
        The evaluation cache of this point, owned by the network: a fresh dict for every new
        ``(t, x, mode)`` the network evaluates, shared by all calls the network makes to the
        component at that point (signals, outputs, state derivative, powers, storage, Jacobian
        blocks).  ``None`` (a context made by hand) disables caching.  Read and fill it through
        :func:`cached` only; keys are the component's own names for functions of the point
        (never of a perturbed state: :func:`phmassage.linearization.fd_local_jacobian` drops it).
    """

    t: float = 0.0
    mode: int = 0
    signals: dict = field(default_factory=dict)
    cache: dict | None = field(default=None, compare=False, repr=False)

    def without_cache(self) -> Context:
        """The same context with caching disabled (for evaluations at perturbed states)."""
        return self if self.cache is None else make_context(self.t, self.mode, self.signals)


_EMPTY = np.zeros(0)
_EMPTY.setflags(write=False)
_EMPTY_2 = np.zeros((0, 0))
_EMPTY_2.setflags(write=False)

_new_object = object.__new__
_set_t = Context.t.__set__
_set_mode = Context.mode.__set__
_set_signals = Context.signals.__set__
_set_cache = Context.cache.__set__


def make_context(t, mode, signals, cache=None) -> Context:
    """``Context(t, mode, signals, cache)`` without the frozen dataclass ``__init__`` (the hot path).

    Sets the slots through their member descriptors (what ``object.__setattr__`` in the
    generated ``__init__`` ends in), about half the cost; the result is an ordinary, equal, frozen
    :class:`Context`.
    """
    ctx = _new_object(Context)
    _set_t(ctx, t)
    _set_mode(ctx, mode)
    _set_signals(ctx, signals)
    _set_cache(ctx, cache)
    return ctx


_MISSING = object()


def cached(ctx: Context | None, key, compute, *args):
    """``compute(*args)``, evaluated once per evaluation point and `key` when the network caches.

    The one caching mechanism of the library: the network owns the cache (``ctx.cache``, one
    per component and evaluation point) and its lifetime; a component only names what it
    stores.  With ``ctx`` None or without a cache, `compute` is simply called.

    On a hot path, pass the function and its arguments (``cached(ctx, "pass", self._pass_of,
    x, u, ctx)``, a bound method) rather than a ``lambda``: no closure is made per call, and
    on a hit nothing is called.  ``cached(ctx, key, lambda: ...)`` is the same with no `args`.

    >>> calls = []
    >>> ctx = Context(cache={})
    >>> cached(ctx, "k", lambda: calls.append(1) or 2.0), cached(ctx, "k", lambda: calls.append(1) or 2.0)
    (2.0, 2.0)
    >>> len(calls), cached(ctx, "m", max, 1.0, 3.0), cached(ctx, "m", max, 0.0, 0.0)
    (1, 3.0, 3.0)
    """
    cache = None if ctx is None else ctx.cache
    if cache is None:
        return compute(*args)
    value = cache.get(key, _MISSING)  # not try/except: a miss (once per point and key) raises nothing
    if value is _MISSING:
        value = cache[key] = compute(*args)
    return value


def _min_symmetric_eigenvalue(A) -> float:
    A = np.asarray(A, dtype=float)
    if A.size == 0:
        return 0.0
    return float(np.linalg.eigvalsh(0.5 * (A + A.T))[0])


def _shape_text(shape) -> str:
    return "(" + ", ".join(str(k) for k in shape) + ("," if len(shape) == 1 else "") + ")"


def _checked_member(label: str, member: str, value, shape: tuple, why: str, skip_nonfinite: bool):
    """`value` as a float array of `shape` (any empty shape for an empty one), or ParameterError.

    Returns None for a non-finite value when `skip_nonfinite` (the sample is outside the domain).
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{label}: `{member}` must be numeric ({why}); got {type(value).__name__} at the sampled state."
        ) from None
    if arr.shape != shape and not (arr.size == 0 and 0 in shape):
        raise ParameterError(
            f"{label}: `{member}` must be {why}, shape {_shape_text(shape)}; got shape "
            f"{_shape_text(arr.shape)} at the sampled state."
        )
    if not np.all(np.isfinite(arr)):
        if skip_nonfinite:
            return None
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        where = f" entry {bad} =" if bad else ""
        raise ParameterError(
            f"{label}: `{member}` must be finite; got{where} {arr[bad]} at the sampled state."
        )
    return arr


def _check_matrix(label: str, member: str, M: np.ndarray, kind: str, tol: float) -> None:
    """`M` skew (`kind` "skew") or symmetric ⪰ 0 ("psd") to `tol` relative to its largest entry."""
    if M.size == 0:
        return
    scale = max(1.0, float(np.max(np.abs(M))))
    if kind == "skew":
        err = np.abs(M + M.T)
        if err.max() > tol * scale:
            i, j = np.unravel_index(int(np.argmax(err)), err.shape)
            raise ParameterError(
                f"{label}: `{member}` must be skew-symmetric; entry ({i}, {j}) + ({j}, {i}) = "
                f"{M[i, j] + M[j, i]:.3e} at the sampled state."
            )
        return
    asym = np.abs(M - M.T)
    if asym.max() > tol * scale:
        i, j = np.unravel_index(int(np.argmax(asym)), asym.shape)
        raise ParameterError(
            f"{label}: `{member}` must be symmetric; entry ({i}, {j}) − ({j}, {i}) = "
            f"{M[i, j] - M[j, i]:.3e} at the sampled state."
        )
    lam = _min_symmetric_eigenvalue(M)
    if lam < -tol * scale:
        raise ParameterError(
            f"{label}: `{member}` must be positive semidefinite (dissipation ≥ 0); it has "
            f"the eigenvalue {lam:.6g} at the sampled state."
        )


def check_structure(
    component, x, ctx=None, *, name: str | None = None, tol: float = 1e-9, skip_nonfinite: bool = False
) -> None:
    """Refuse a component whose members are not a port-Hamiltonian system at `x`.

    Checks the shapes of ``H`` (a scalar), ``∂H/∂x`` (n,), ``J``, ``R`` (n, n), ``g`` (n, m)
    and, for a declared feed-through, ``S``, ``P`` (m, m), with n the states of
    ``state_layout`` and m the inputs of ``ports``; that every entry is finite; and
    ``J = −Jᵀ``, ``R = Rᵀ ⪰ 0``, ``S = −Sᵀ``, ``P = Pᵀ ⪰ 0``, each to `tol` relative to the
    matrix's largest entry (at least 1).  With `skip_nonfinite`, a non-finite value ends the
    check without an error (the builder's perturbed samples, which may lie outside a
    component's domain).

    Raises
    ------
    ParameterError
        Naming the component, the member, and the expected and actual shape, the non-finite
        entry, or the offending eigenvalue or entry.

    >>> from phmassage.components.linear import Damper
    >>> check_structure(Damper(2.0), np.zeros(0), name="damper")  # passes silently
    """
    label = f"component `{name}`" if name else f"component {type(component).__name__}"
    n, m = component.n_states, component.n_inputs
    members = [
        ("hamiltonian", component.hamiltonian(x, ctx), (), "a real scalar"),
        ("grad_hamiltonian", component.grad_hamiltonian(x, ctx), (n,), "a vector, one entry per state"),
    ]
    J, R, g = component.structure(x, ctx)
    square = f"an n_states × n_states matrix (n_states = {n} from `state_layout`)"
    members += [
        ("J", J, (n, n), square),
        ("R", R, (n, n), square),
        ("g", g, (n, m), f"an n_states × n_inputs matrix ({n} from `state_layout`, {m} from `ports`)"),
    ]
    if _declares_feedthrough(component):
        S, P = component.feedthrough(x, ctx)
        inputs = f"an n_inputs × n_inputs matrix (n_inputs = {m} from `ports`)"
        members += [("S", S, (m, m), inputs), ("P", P, (m, m), inputs)]
    arrays = {}
    for member, value, shape, why in members:
        arr = _checked_member(label, member, value, shape, why, skip_nonfinite)
        if arr is None:
            return
        arrays[member] = arr
    for member, kind in (("J", "skew"), ("R", "psd"), ("S", "skew"), ("P", "psd")):
        if member in arrays:
            _check_matrix(label, member, arrays[member], kind, tol)


def _layout_entries(entries, what: str) -> tuple[tuple[str, int], ...]:
    """`entries` as a tuple of ``(name, size)``; ParameterError for anything else (see StateLayout)."""
    if isinstance(entries, str | bytes) or not isinstance(entries, Iterable):
        raise ParameterError(f"`{what}` must be a tuple of (name, size) pairs; got {entries!r}.")
    out = []
    for item in entries:
        if not (isinstance(item, tuple | list) and len(item) == 2 and isinstance(item[0], str) and item[0]):
            raise ParameterError(
                f"`{what}` must be a tuple of (name, size) pairs with non-empty names; got the entry "
                f"{item!r}."
            )
        name, size = item
        if isinstance(size, bool | np.bool_) or not isinstance(size, numbers.Integral) or size < 0:
            raise ParameterError(
                f"`{what}` entry `{name}` has size {size!r}; sizes are non-negative integers."
            )
        out.append((name, int(size)))
    return tuple(out)


class StateLayout:
    """Names and slices of the entries of a flat state vector.

    Parameters
    ----------
    entries : sequence of (str, int)
        ``(name, size)`` in state order: distinct non-empty names, sizes non-negative integers.
    what : str
        The argument's name in the messages (``"state_layout"``, ``"state_names"``).

    Raises
    ------
    ParameterError
        An entry that is not a ``(name, size)`` pair, a size that is not a non-negative integer,
        a name given twice.

    >>> layout = StateLayout([("q", 2), ("p", 2)])
    >>> layout.n, layout.slice("p")
    (4, slice(2, 4, None))
    >>> StateLayout([("a", 3), ("b", -1)])
    Traceback (most recent call last):
    ...
    phmassage.errors.ParameterError: `state_layout` entry `b` has size -1; sizes are non-negative integers.
    """

    def __init__(self, entries, *, what: str = "state_layout"):
        self.entries: tuple[tuple[str, int], ...] = _layout_entries(entries, what)
        self._slices: dict[str, slice] = {}
        i = 0
        for name, size in self.entries:
            if name in self._slices:
                raise ParameterError(f"`{what}` names the state `{name}` twice; state names are distinct.")
            self._slices[name] = slice(i, i + size)
            i += size
        self.n = i

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self.entries)

    def slice(self, name: str) -> slice:
        try:
            return self._slices[name]
        except KeyError:
            import difflib

            close = difflib.get_close_matches(name, list(self._slices), n=3)
            hint = f" Close matches: {', '.join(close)}." if close else ""
            raise ParameterError(
                f"unknown state `{name}`; known: {', '.join(self._slices) or '(none)'}.{hint}"
            ) from None

    def entry_names(self) -> list[str]:
        """One label per scalar entry: "q[0]", "q[1]", ..."""
        out = []
        for name, size in self.entries:
            out.extend([name] if size == 1 else [f"{name}[{k}]" for k in range(size)])
        return out

    def __len__(self) -> int:
        return self.n

    def __repr__(self) -> str:
        return f"StateLayout({list(self.entries)})"


def _declares_feedthrough(component) -> bool:
    return type(component).feedthrough is not AbstractPHSystem.feedthrough


class AbstractPHSystem(ABC):
    """Abstract base of every PH component; see the module docstring for the contract."""

    #: Signals this component publishes (functions of its own state).
    signal_outputs: tuple[SignalPort, ...] = ()
    #: Signals this component reads, wired by the network builder.
    signal_inputs: tuple[SignalPort, ...] = ()
    #: Names of the discrete modes; empty for an unswitched component.
    modes: tuple[str, ...] = ()

    # ------------------------------------------------------------------ declaration
    #: Tuple of ``(name, size)`` in state order.  Required: a class attribute, an instance
    #: attribute set in ``__init__``, or a property when derived from other members.
    state_layout: tuple[tuple[str, int], ...]
    #: Power ports in the order their inputs are stacked in ``u``.  Required, like ``state_layout``.
    ports: tuple[PowerPort, ...]

    @property
    def has_feedthrough(self) -> bool:
        """True when the outputs read the inputs: the class declares :meth:`feedthrough`."""
        return _declares_feedthrough(self)

    @property
    def n_states(self) -> int:
        return sum(size for _, size in self.state_layout)

    @property
    def n_inputs(self) -> int:
        return sum(p.dim for p in self.ports)

    @property
    def layout(self) -> StateLayout:
        return StateLayout(self.state_layout)

    def port(self, name: str) -> PowerPort:
        for p in self.ports:
            if p.name == name:
                return p
        raise PortError(
            f"unknown port `{name}`; this component has {', '.join(p.name for p in self.ports) or 'none'}."
        )

    def port_slice(self, name: str) -> slice:
        """Slice of port `name` within the stacked ``u`` (and ``y``)."""
        i = 0
        for p in self.ports:
            if p.name == name:
                return slice(i, i + p.dim)
            i += p.dim
        self.port(name)  # raises PortError for an unknown name
        raise AssertionError("unreachable")

    def default_state(self) -> np.ndarray:
        """A state to start from (zeros unless overridden)."""
        return np.zeros(self.n_states)

    # ------------------------------------------------------------------ PH structure
    def hamiltonian(self, x: np.ndarray, ctx: Context | None = None) -> float:
        """Stored energy H(x), J.  Required for a component with states; 0 for a stateless one."""
        self._require_stateless("hamiltonian")
        return 0.0

    def grad_hamiltonian(self, x: np.ndarray, ctx: Context | None = None) -> np.ndarray:
        """∂H/∂x, analytic, shape (n_states,).  Required for a component with states."""
        self._require_stateless("grad_hamiltonian")
        return _EMPTY

    def structure(self, x: np.ndarray, ctx: Context | None = None):
        """``(J, R, g)``: J skew (n, n), R symmetric PSD (n, n), g (n, n_inputs).

        Required for a component with states; empty matrices for a stateless one.
        """
        self._require_stateless("structure")
        return _EMPTY_2, _EMPTY_2, np.zeros((0, self.n_inputs))

    def _require_stateless(self, member: str) -> None:
        if self.n_states:
            raise ParameterError(
                f"{type(self).__name__} has {self.n_states} states and must define `{member}` "
                "(a component with states implements hamiltonian, grad_hamiltonian and structure)."
            )

    def missing_members(self) -> tuple[str, ...]:
        """The contract members this component must define and does not (empty when complete)."""
        undeclared = tuple(m for m in ("state_layout", "ports") if not hasattr(self, m))
        if undeclared or not self.n_states:
            return undeclared
        members = ("hamiltonian", "grad_hamiltonian", "structure")
        return tuple(m for m in members if getattr(type(self), m) is getattr(AbstractPHSystem, m))

    def feedthrough(self, x: np.ndarray, ctx: Context | None = None):
        """``(S, P)``, (m, m) each: the direct feed-through ``y = gᵀ∂H/∂x + (S + P)u``.

        Declare it (override) for an element whose outputs read its inputs: S skew (lossless,
        e.g. a gyrating coupling), P symmetric ⪰ 0 (resistive, dissipating ``uᵀPu``).  Not
        declared means no feed-through; the base method is never called then.
        """
        raise NotImplementedError(f"{type(self).__name__} declares no feed-through")

    # ------------------------------------------------------------------ evaluation
    def outputs(self, x: np.ndarray, u: np.ndarray | None = None, ctx: Context | None = None) -> np.ndarray:
        """Port outputs ``y = gᵀ ∂H/∂x (+ (S + P) u)``, stacked in port order."""
        _, _, g = self.structure(x, ctx)
        y = np.asarray(g, dtype=float).T @ self.grad_hamiltonian(x, ctx)
        if _declares_feedthrough(self):
            S, P = self.feedthrough(x, ctx)
            u = np.zeros(self.n_inputs) if u is None else np.asarray(u, dtype=float)
            y = y + (np.asarray(S, dtype=float) + np.asarray(P, dtype=float)) @ u
        return y

    def state_derivative(self, x: np.ndarray, u: np.ndarray, ctx: Context | None = None) -> np.ndarray:
        """ẋ = (J − R) ∂H/∂x + g u."""
        J, R, g = self.structure(x, ctx)
        return (J - R) @ self.grad_hamiltonian(x, ctx) + g @ u

    def dissipated_power(self, x: np.ndarray, u: np.ndarray, ctx: Context | None = None) -> float:
        """Power dissipated inside the component, W (≥ 0): ``∂HᵀR∂H (+ uᵀPu)`` by default."""
        _, R, _ = self.structure(x, ctx)
        e = self.grad_hamiltonian(x, ctx)
        p = float(e @ np.asarray(R, dtype=float) @ e) if e.size else 0.0
        if _declares_feedthrough(self):
            _, P = self.feedthrough(x, ctx)
            u = np.asarray(u, dtype=float)
            p += float(u @ np.asarray(P, dtype=float) @ u)
        return p

    def time_power(self, x: np.ndarray, ctx: Context | None = None) -> float:
        """∂H/∂t, W: power injected by explicit time dependence (moving setpoints); 0 by default."""
        return 0.0

    def nonpassive_power(self, x: np.ndarray, u: np.ndarray, ctx: Context | None = None) -> float:
        """Power of terms that are neither storage, dissipation nor port power (e.g. variant C), W."""
        return 0.0

    def signals(self, x: np.ndarray, ctx: Context | None = None) -> dict[str, np.ndarray]:
        """Values of ``signal_outputs`` by name."""
        return {}

    def signal(self, name: str, x: np.ndarray, ctx: Context | None = None) -> np.ndarray:
        """The value of one of ``signal_outputs``, `name` (``signals(x, ctx)[name]`` by default).

        Components override it when one signal is much cheaper than all of them (the network's
        switching functions ask only for the signals the switched components read).
        """
        return self.signals(x, ctx)[name]

    def state_derivative_and_powers(self, x: np.ndarray, u: np.ndarray, ctx: Context | None = None):
        """``(ẋ, P_diss, P_time, P_nonpassive)`` in one call (the hot path).

        The default calls :meth:`state_derivative` (only if the component has states),
        :meth:`dissipated_power`, :meth:`time_power` and :meth:`nonpassive_power`; components
        override it to share one evaluation.
        """
        xdot = self.state_derivative(x, u, ctx) if self.n_states else None
        return (
            xdot,
            self.dissipated_power(x, u, ctx),
            self.time_power(x, ctx),
            self.nonpassive_power(x, u, ctx),
        )

    # ------------------------------------------------------------------ linearization
    def local_jacobian(
        self, x: np.ndarray, u: np.ndarray, ctx: Context | None = None, signal_tangents: dict | None = None
    ) -> LocalJacobian:
        """Derivatives of ``(ẋ, y)`` w.r.t. x, u and the input signals (along `signal_tangents`).

        Default: component-local forward differences (:func:`phmassage.linearization.fd_local_jacobian`).
        """
        return fd_local_jacobian(self, x, u, ctx, signal_tangents)

    def signal_jacobians(self, x: np.ndarray, ctx: Context | None = None) -> dict[str, np.ndarray]:
        """``∂σ/∂x`` (|σ|, n_states) of each published signal; default forward differences."""
        if not self.signal_outputs:
            return {}
        return fd_signal_jacobians(self, x, ctx)

    # ------------------------------------------------------------------ switching
    def switching_function(self, x: np.ndarray, ctx: Context) -> float:
        """A scalar whose zero crossing switches the mode (Δ for a contact); only for switched ones."""
        raise NotImplementedError(f"{type(self).__name__} is not a switched component")

    def mode_for(self, value: float) -> int:
        """The mode a switching-function value belongs to (for a contact: 0 separated if Δ > 0)."""
        raise NotImplementedError(f"{type(self).__name__} is not a switched component")

    def reset(self, x: np.ndarray, new_mode: int, ctx: Context) -> tuple[np.ndarray, float]:
        """State after switching into `new_mode`, and the energy removed by the reset (J, ≥ 0)."""
        return x.copy(), 0.0

    # ------------------------------------------------------------------ checks
    def power_balance(self, x: np.ndarray, u: np.ndarray, ctx: Context | None = None) -> dict[str, float]:
        """Pointwise terms of the power balance, for tests.

        Returns ``dH_dt`` (∂H/∂x · ẋ + ∂H/∂t), ``port`` (uᵀy), ``dissipated``, ``time``,
        ``nonpassive`` and ``residual = dH_dt − port + dissipated − time − nonpassive``.
        Valid for components whose H depends on their own state only.
        """
        xdot = self.state_derivative(x, u, ctx)
        e = self.grad_hamiltonian(x, ctx)
        tp = self.time_power(x, ctx)
        dH = float(e @ xdot) + tp
        port = float(u @ self.outputs(x, u, ctx))
        diss = self.dissipated_power(x, u, ctx)
        npow = self.nonpassive_power(x, u, ctx)
        return {
            "dH_dt": dH,
            "port": port,
            "dissipated": diss,
            "time": tp,
            "nonpassive": npow,
            "residual": dH - port + diss - tp - npow,
        }
