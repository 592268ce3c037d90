"""The port-Hamiltonian system interface every component implements (PHYSICS.md §1).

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
Must define: ``state_layout`` (tuple of ``(name, size)``), ``ports`` (tuple of PowerPort),
``hamiltonian``, ``grad_hamiltonian``, ``structure``.  May override for speed or for elements that
are not of the plain ``(J, R, g)`` form (resistive feedthrough, elements whose storage depends on
signals from other components): ``outputs``, ``state_derivative``, ``dissipated_power``,
``time_power``, ``nonpassive_power``, ``signals`` (and ``signal``, one of them),
``default_state``; switched elements define
``modes``, ``switching_function`` and ``reset``.  ``local_jacobian`` and ``signal_jacobians``
(the blocks of a network Jacobian, :mod:`phmassage.linearization`) default to component-local
forward differences; components with closed forms override them.

All methods are pure in their arguments: components keep parameters on ``self`` (frozen) and
scratch workspace in private attributes, never state.  ``ctx`` carries the time, the discrete
mode and the input signals; it may be ``None`` for components that need none of them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from .linearization import LocalJacobian, fd_local_jacobian, fd_signal_jacobians
from .ports import PowerPort, SignalPort

__all__ = ["AbstractPHSystem", "Context", "StateLayout"]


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
    """

    t: float = 0.0
    mode: int = 0
    signals: dict = field(default_factory=dict)


_new_object = object.__new__
_set_t = Context.t.__set__
_set_mode = Context.mode.__set__
_set_signals = Context.signals.__set__


def _make_context(t, mode, signals) -> Context:
    """``Context(t, mode, signals)`` without the frozen dataclass ``__init__`` (the network's hot path).

    Sets the three slots through their member descriptors (what ``object.__setattr__`` in the
    generated ``__init__`` ends in), about half the cost; the result is an ordinary, equal, frozen
    :class:`Context`.
    """
    ctx = _new_object(Context)
    _set_t(ctx, t)
    _set_mode(ctx, mode)
    _set_signals(ctx, signals)
    return ctx


class StateLayout:
    """Names and slices of the entries of a flat state vector.

    >>> layout = StateLayout([("q", 2), ("p", 2)])
    >>> layout.n, layout.slice("p")
    (4, slice(2, 4, None))
    """

    def __init__(self, entries):
        self.entries: tuple[tuple[str, int], ...] = tuple((str(n), int(s)) for n, s in entries)
        self._slices: dict[str, slice] = {}
        i = 0
        for name, size in self.entries:
            if name in self._slices:
                raise ValueError(f"duplicate state name {name!r}")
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

            from .errors import ParameterError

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


class AbstractPHSystem(ABC):
    """Abstract base of every PH component; see the module docstring for the contract."""

    #: Signals this component publishes (functions of its own state).
    signal_outputs: tuple[SignalPort, ...] = ()
    #: Signals this component reads, wired by the network builder.
    signal_inputs: tuple[SignalPort, ...] = ()
    #: True if ``outputs`` depends on ``u`` (resistive elements, contact interfaces).
    has_feedthrough: bool = False
    #: Names of the discrete modes; empty for an unswitched component.
    modes: tuple[str, ...] = ()

    # ------------------------------------------------------------------ declaration
    @property
    @abstractmethod
    def state_layout(self) -> tuple[tuple[str, int], ...]:
        """Tuple of ``(name, size)`` in state order."""

    @property
    @abstractmethod
    def ports(self) -> tuple[PowerPort, ...]:
        """Power ports in the order their inputs are stacked in ``u``."""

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
        from .errors import PortError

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
    @abstractmethod
    def hamiltonian(self, x: np.ndarray, ctx: Context | None = None) -> float:
        """Stored energy H(x), J."""

    @abstractmethod
    def grad_hamiltonian(self, x: np.ndarray, ctx: Context | None = None) -> np.ndarray:
        """∂H/∂x, analytic, shape (n_states,)."""

    @abstractmethod
    def structure(self, x: np.ndarray, ctx: Context | None = None):
        """``(J, R, g)``: J skew (n, n), R symmetric PSD (n, n), g (n, n_inputs)."""

    # ------------------------------------------------------------------ evaluation
    def outputs(self, x: np.ndarray, u: np.ndarray | None = None, ctx: Context | None = None) -> np.ndarray:
        """Port outputs y = gᵀ ∂H/∂x, stacked in port order."""
        _, _, g = self.structure(x, ctx)
        return g.T @ self.grad_hamiltonian(x, ctx)

    def state_derivative(self, x: np.ndarray, u: np.ndarray, ctx: Context | None = None) -> np.ndarray:
        """ẋ = (J − R) ∂H/∂x + g u."""
        J, R, g = self.structure(x, ctx)
        return (J - R) @ self.grad_hamiltonian(x, ctx) + g @ u

    def dissipated_power(self, x: np.ndarray, u: np.ndarray, ctx: Context | None = None) -> float:
        """Power dissipated inside the component, W (≥ 0): ∂Hᵀ R ∂H by default."""
        _, R, _ = self.structure(x, ctx)
        e = self.grad_hamiltonian(x, ctx)
        return float(e @ R @ e)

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
        """``(ẋ, P_diss, P_time, P_nonpassive)`` in one call (the network's hot path).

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
