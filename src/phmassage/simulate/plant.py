"""The ODE a run integrates, ``y = (x, q)``, and the Jacobians an implicit solver is given.

``q`` holds ∫P for every ledger power line (``network.power_labels``), integrated by the solver
with its own error control and kept out of ``result.x``: the right-hand side is ẋ and the
powers in one pass (:meth:`SimulableNetwork.rhs_and_powers_stacked
<phmassage.simulate.protocol.SimulableNetwork.rhs_and_powers_stacked>`).
"""

from __future__ import annotations

import math
import time
from typing import final

import numpy as np

from ..errors import ParameterError, PHMassageError
from .policies import SolverPolicy
from .result import SimulationStats

__all__ = ["Plant", "NonFiniteRHS", "RaisedRHS", "LimitReached", "fd_jacobian", "make_jacobian"]


class NonFiniteRHS(Exception):
    """The right-hand side returned NaN or ±inf (``t``, ``x`` and the returned vector ``out``)."""

    def __init__(self, t, x, out):
        super().__init__("non-finite right-hand side")
        self.t, self.x, self.out = t, x, out


class RaisedRHS(NonFiniteRHS):
    """The right-hand side raised (``t``, ``x`` and the exception ``error``).

    A value out of float range inside a component (``g·g`` overflowing in a kernel, say) shows
    as an ArithmeticError rather than as a NaN; any other exception comes from a callback (a
    source, a component): the run reports which (:mod:`.blame`), with the exception chained.
    """

    def __init__(self, t, x, error: Exception):
        super().__init__(t, x, np.full(x.shape, np.nan))
        self.error = error


class LimitReached(Exception):
    """A limit of :class:`~.policies.LimitPolicy` was reached (``t``, ``x``, and which one)."""

    def __init__(self, t, x, which: str):
        super().__init__(which)
        self.t, self.x, self.which = t, x, which


#: the wall clock is read once every this many right-hand sides (a power of two)
_CLOCK_EVERY = 16


@final
class Plant:
    """ẏ = (ẋ, P) of a network in the current mode, with call counting and the NaN/Inf check.

    Parameters
    ----------
    network : SimulableNetwork
    mode : tuple of int
        The mode the right-hand side :meth:`f` is evaluated in (the run sets :attr:`mode` at
        every switch).

    Attributes
    ----------
    n, nq : int
        Sizes of ``x`` and of the quadratures ``q``.
    labels : tuple of str
        The ledger lines of ``q`` (``network.power_labels``).
    calls : int
        Right-hand-side evaluations so far (finite-difference Jacobians included).
    progress : Progress or None
        Advanced from :meth:`f` when set.
    """

    def __init__(self, network, mode):
        self.n = int(network.n_states)
        self.labels = tuple(network.power_labels)
        self.nq = len(self.labels)
        self.mode = mode
        self.calls = 0
        self.progress = None
        self._stacked = network.rhs_and_powers_stacked
        self._split = network.rhs_and_powers

    def powers(self, t, x, mode):
        """ẋ and the ledger powers at ``(t, x, mode)``, as float arrays."""
        self.calls += 1
        xdot, p = self._split(t, x, mode)
        return np.asarray(xdot, dtype=float), np.asarray(p, dtype=float)

    def f(self, t, y):
        """ẏ at ``(t, y)`` in :attr:`mode` (scipy's ``fun``); raises NonFiniteRHS on NaN or inf,
        RaisedRHS (with the exception) when the network raises."""
        x = y[: self.n]
        self.calls += 1
        try:  # free unless raised (3.11)
            out = self._stacked(t, x, self.mode)
        except PHMassageError:
            raise  # the library's own errors as they are (a sweep point's time limit fires here)
        except Exception as exc:  # diagnosed by the run, once (.blame)
            raise RaisedRHS(t, x.copy(), exc) from exc
        # out·out is finite iff every entry is, unless it overflows (|entries| > 1e154): then look
        if not math.isfinite(out.dot(out)):
            if not np.all(np.isfinite(out)):
                raise NonFiniteRHS(t, x.copy(), out)
        pr = self.progress
        if pr is not None and t > pr.next_t:
            pr.update(t)
        return out

    def limited(self, limits, clock=time.perf_counter):
        """:meth:`f` checking the limits of `limits` (a LimitPolicy) first; the wall clock starts now.

        The plain :meth:`f` is what an unlimited run integrates: the limits cost nothing then.
        """
        max_calls = limits.max_rhs_calls if limits.max_rhs_calls is not None else math.inf
        deadline = clock() + limits.timeout_s if limits.timeout_s is not None else math.inf
        f, n = self.f, self.n

        def f_limited(t, y):
            if self.calls >= max_calls:
                raise LimitReached(t, y[:n].copy(), "max_rhs_calls")
            if self.calls % _CLOCK_EVERY == 0 and clock() > deadline:
                raise LimitReached(t, y[:n].copy(), "timeout_s")
            return f(t, y)

        return f_limited


def fd_jacobian(plant: Plant, t, y, mode) -> np.ndarray:
    """Forward differences over the physical state only: n evaluations, rows for ẋ and the powers.

    Returns the (n + nq, n + nq) Jacobian of ẏ with zero quadrature columns (the quadratures do
    not feed back).
    """
    n, nq = plant.n, plant.nq
    x = y[:n]
    xdot0, p0 = plant.powers(t, x, mode)
    J = np.zeros((n + nq, n + nq))
    eps = np.sqrt(np.finfo(float).eps)
    for j in range(n):
        h = eps * max(1.0, abs(x[j]))
        xp = x.copy()
        xp[j] += h
        h = xp[j] - x[j]
        xd, p = plant.powers(t, xp, mode)
        J[:n, j] = (xd - xdot0) / h
        J[n:, j] = (p - p0) / h
    return J


def make_jacobian(solver: SolverPolicy, network, plant: Plant, stats: SimulationStats):
    """The ``jac`` of ``solve_ivp`` for `solver`'s Jacobian option, or None (the solver's own).

    ``None``/``"network"`` read ``network.jacobian_and_powers`` (None there: the solver's own
    differences for ``None``, a ParameterError for ``"network"``); its power rows, when given,
    fill the quadrature rows, otherwise these stay zero.  A user callable gives ∂ẋ/∂x only (a
    ParameterError if it raises or gives another shape than (n, n)).  Every call counts in
    ``stats.jac_calls``.
    """
    n, nq = plant.n, plant.nq
    jacobian = solver.jacobian
    if not solver.is_implicit or jacobian == "solver":
        return None
    if jacobian == "fd":

        def jac(t, y):
            stats.jac_calls += 1
            return fd_jacobian(plant, t, y, plant.mode)

        return jac
    if jacobian is None or jacobian == "network":
        with_powers = network.jacobian_and_powers
        if with_powers is None:
            if jacobian == "network":
                raise ParameterError("`jacobian='network'`: the network has no `jacobian_and_powers`.")
            return None

        def jac(t, y):
            # the power rows too: without them each Newton iteration leaves the quadratures
            # one iteration behind the state (docs/developer.md, "Jacobians")
            stats.jac_calls += 1
            Jx, JP = with_powers(t, y[:n], plant.mode)
            J = np.zeros((n + nq, n + nq))
            J[:n, :n] = Jx
            if JP is not None:
                J[n:, :n] = JP
            return J

        return jac

    expected = f"`jacobian` must be a callable (t, x, mode) -> ∂ẋ/∂x of shape ({n}, {n})"

    def jac(t, y):
        # a user's Jacobian of ẋ only: the quadrature rows are left zero (they do not feed back)
        stats.jac_calls += 1
        try:
            Jx = np.asarray(jacobian(t, y[:n], plant.mode), dtype=float)
        except Exception as exc:
            raise ParameterError(
                f"{expected}; at t = {t:.6g} s it raised {type(exc).__name__} ({exc})."
            ) from exc
        if Jx.shape != (n, n):  # a few calls per run: the check costs nothing
            raise ParameterError(f"{expected}; at t = {t:.6g} s it returned shape {Jx.shape}.")
        J = np.zeros((n + nq, n + nq))
        J[:n, :n] = Jx
        return J

    return jac
