"""A network with an ideal constraint port: zero flow, free effort (docs/physics.md, "Rolling head").

A *constraint port* is a power port whose flow must vanish and whose effort λ is whatever makes
it vanish (van der Schaft & Jeltsema 2014, §2.6, §4.3):

    ẋ = f(x) + B(x) λ,      c(x) = 0,

with ``c`` the port's flow (an output of its component, a function of the state only) and
``B λ`` the response of the whole network to the effort λ fed into the port.  The constraint
forces do no work on the constraint, ``λᵀc = 0``: the port's power is the **constraint power**,
booked as its own ledger line (the port is exported: ``supplied.<component>.<port>``) and zero to
solver accuracy.

:class:`ConstrainedNetwork` wraps a built :class:`~phmassage.network.Network` in which the port
is exported with a :class:`ConstraintInput` as its source, and finds λ at every evaluation from
the time derivative of the constraint with a Baumgarte term that keeps the drift small:

    ċ = C(f + Bλ) = −β c    ⇒    (C B) λ = −(C f + β c),      C = ∂c/∂x.

Everything the network returns is affine in λ (port efforts enter the components' state
equations and powers linearly), so ``B`` (with its power rows) is the difference of two
evaluations per effort component; ``c`` is affine in the momenta λ moves (twists are linear in
momenta at fixed positions), so ``C B`` is one more difference per component, exact up to
round-off; ``C f`` is a central difference along the free flow.  When the constraint becomes
active at a switch (contact made) the state is projected onto it by the impulse
``Λ = −(C B)⁻¹ c`` (a perfectly plastic tangential impact), and the kinetic energy it removes is
booked as the reset energy ``reset.constraint``.

The wrapper is a :class:`~phmassage.simulate.SimulableNetwork`: everything else (components,
layout, storages, switching functions, …) is the wrapped network's.  It has no
``jacobian_and_powers`` (implicit solvers difference by themselves: ``sim.jacobian = "solver"``).
"""

from __future__ import annotations

from typing import final

import numpy as np

from ..errors import ParameterError, PortError

__all__ = ["ConstraintInput", "ConstrainedNetwork"]


@final
class ConstraintInput:
    """The source of an exported constraint port: the effort λ its network sets (workspace).

    ``source(t)`` returns the current value; :class:`ConstrainedNetwork` sets it before every
    evaluation and puts it back to zero after (it is scratch, not state).

    >>> src = ConstraintInput(3)
    >>> src(0.0).tolist()
    [0.0, 0.0, 0.0]
    """

    __slots__ = ("value",)

    def __init__(self, dim: int):
        self.value = np.zeros(int(dim))

    def __call__(self, t: float) -> np.ndarray:
        return self.value


def _wrapped_switch(name: str) -> property:
    """The wrapped network's switch `name`, read and set through (``__getattr__`` only reads)."""
    return property(
        lambda self: getattr(self._network, name),
        lambda self, value: setattr(self._network, name, value),
        doc=f"The wrapped network's :attr:`~phmassage.network.Network.{name}` (settable).",
    )


@final
class ConstrainedNetwork:
    """A network whose exported port `port` is an ideal constraint (module docstring).  Final.

    Parameters
    ----------
    network : Network
        Built with `port` exported and `source` as its source.
    port : str
        ``"component.port"``: a flow_out port whose flow is the constraint c (its component
        defines ``constraint_active(mode) -> bool``; the constraint holds only then).
    source : ConstraintInput
        The source the port was exported with.
    rate : float
        β, 1/s: the Baumgarte rate of the drift ``ċ = −βc``.

    Raises
    ------
    PortError
        If `port` is not an exported port of `network`.
    ParameterError
        If `source` is not a ConstraintInput of the port's dimension, or `rate` is not positive.
    """

    jacobian_and_powers = None  # implicit solvers difference by themselves
    mode_plan = None  # the wrapped network's plans evaluate it without the constraint effort

    def __init__(self, network, port: str, source: ConstraintInput, *, rate: float):
        if port not in network.exported:
            raise PortError(f"`port` must be an exported port of the network; got {port!r}.")
        dim = network.port_slice(port).stop - network.port_slice(port).start
        if not isinstance(source, ConstraintInput) or source.value.shape != (dim,):
            raise ParameterError(f"`source` must be the ConstraintInput({dim}) `{port}` was exported with.")
        if not float(rate) > 0.0:
            raise ParameterError(f"`rate` must be positive; got {rate!r}.")
        self._network = network
        self.port = port
        self.source = source
        self.rate = float(rate)
        self.dim = dim
        name = port.split(".", 1)[0]
        self._owner = network.components[name]
        self._mode_pos = (
            network.switched_components.index(name) if name in network.switched_components else -1
        )

    def __getattr__(self, name):
        # everything not about the constraint is the wrapped network's (not the private names:
        # they are looked up before __init__ has run when a copy or an unpickling builds one)
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self._network, name)

    def __repr__(self) -> str:
        return f"ConstrainedNetwork({self._network!r}, port={self.port!r}, rate={self.rate})"

    @property
    def network(self):
        """The wrapped network."""
        return self._network

    caching = _wrapped_switch("caching")
    plan = _wrapped_switch("plan")

    # ------------------------------------------------------------------ the multiplier
    def is_active(self, mode) -> bool:
        """Whether the constraint holds in network mode `mode`."""
        own = mode[self._mode_pos] if self._mode_pos >= 0 else 0
        return bool(self._owner.constraint_active(own))

    def slip(self, t: float, x: np.ndarray, mode) -> np.ndarray:
        """The constraint flow c at ``(t, x, mode)``.

        From the values of every port: the whole network is evaluated at the (perturbed) states of
        the multiplier, as at any other point, so that the warm-started solves of its components
        see the same sequence of points with or without the evaluation plans.
        """
        return self._network.port_values(t, x, mode)[self.port][1]

    def _response(self, t, x, mode):
        """``(F0, B)``: the stacked ẋ and powers at λ = 0, and their change per unit λ (columns)."""
        net, src = self._network, self.source
        src.value = np.zeros(self.dim)
        F0 = net.rhs_and_powers_stacked(t, x, mode)
        cols = []
        for i in range(self.dim):
            e = np.zeros(self.dim)
            e[i] = 1.0
            src.value = e
            cols.append(net.rhs_and_powers_stacked(t, x, mode) - F0)
        src.value = np.zeros(self.dim)
        return F0, np.column_stack(cols)

    def _slip_gain(self, t, x, mode, B, c) -> np.ndarray:
        """``C B`` (dim, dim): c is affine in the momenta B moves, so one difference per column."""
        n = x.shape[0]
        CB = np.empty((self.dim, self.dim))
        for i in range(self.dim):
            b = B[:n, i]
            s = 1.0 / max(float(np.max(np.abs(b))), 1e-300)
            CB[:, i] = (self.slip(t, x + s * b, mode) - c) / s
        return CB

    def multiplier(self, t: float, x: np.ndarray, mode):
        """``(F, λ)``: the stacked ẋ and powers with the constraint effort, and λ itself."""
        x = np.asarray(x, dtype=float)
        F0, B = self._response(t, x, mode)
        if not self.is_active(mode):
            return F0, np.zeros(self.dim)
        n = x.shape[0]
        c = self.slip(t, x, mode)
        CB = self._slip_gain(t, x, mode, B, c)
        f = F0[:n]
        h = 1e-6 / max(1.0, float(np.max(np.abs(f))))
        Cf = (self.slip(t, x + h * f, mode) - self.slip(t, x - h * f, mode)) / (2.0 * h)
        lam = np.linalg.solve(CB, -(Cf + self.rate * c))
        return F0 + B @ lam, lam

    # ------------------------------------------------------------------ SimulableNetwork
    def rhs_and_powers_stacked(self, t: float, x: np.ndarray, mode=()) -> np.ndarray:
        return self.multiplier(t, x, tuple(mode))[0]

    def rhs_and_powers(self, t: float, x: np.ndarray, mode=()):
        F = self.rhs_and_powers_stacked(t, x, mode)
        n = self._network.n_states
        return F[:n], F[n:]

    def rhs(self, t: float, x: np.ndarray, mode=()) -> np.ndarray:
        return self.rhs_and_powers_stacked(t, x, mode)[: self._network.n_states]

    def _with_multiplier(self, method, t, x, mode, *args):
        lam = self.multiplier(t, x, tuple(mode))[1]
        self.source.value = lam
        try:
            return method(t, x, mode, *args)
        finally:
            self.source.value = np.zeros(self.dim)

    def evaluate(self, t: float, x: np.ndarray, mode=()):
        """The network's :meth:`~phmassage.network.Network.evaluate` with the constraint effort."""
        return self._with_multiplier(self._network.evaluate, t, x, mode)

    def port_values(self, t: float, x: np.ndarray, mode=(), ports=None) -> dict:
        """The network's :meth:`~phmassage.network.Network.port_values` with the constraint effort."""
        return self._with_multiplier(self._network.port_values, t, x, mode, ports)

    def reset(self, t: float, x: np.ndarray, mode, new_mode):
        """The network's reset, then the projection onto the constraint if it becomes active.

        The impulse ``Λ = −(C B)⁻¹ c`` through the constraint port removes the slip at once; the
        kinetic energy it takes is returned as ``removed["constraint"]`` (≥ 0).
        """
        x_new, m_new, removed = self._network.reset(t, x, mode, new_mode)
        if not self.is_active(m_new):
            return x_new, m_new, removed
        _, B = self._response(t, x_new, m_new)
        n = x_new.shape[0]
        c = self.slip(t, x_new, m_new)
        impulse = np.linalg.solve(self._slip_gain(t, x_new, m_new, B, c), -c)
        projected = x_new + B[:n] @ impulse
        net = self._network
        lost = float(np.sum(net.storages(t, x_new, m_new)) - np.sum(net.storages(t, projected, m_new)))
        removed = dict(removed)
        removed["constraint"] = removed.get("constraint", 0.0) + lost
        return projected, m_new, removed
