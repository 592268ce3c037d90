"""What :func:`~phmassage.simulate.simulate` needs from a network: :class:`SimulableNetwork`.

:class:`phmassage.network.Network` implements it; so do the closed-form toys of
:mod:`phmassage.simulate.toys`.  Anything else with these members runs too: simulate reads a
network only through them (and :meth:`~phmassage.simulate.SimulationResult.evaluate` through
``evaluate``).

The ODE that simulate integrates is ``y = (x, q)``: the network state ``x`` and one energy
quadrature ``q`` per ledger power, so the right-hand side returns ẋ *and* the powers in one
pass (``rhs_and_powers_stacked``, its hot path).  The powers are named by ``power_labels``,
``"<kind>.<name>"`` with kind ``dissipated``, ``time``, ``nonpassive`` or ``supplied``
(:mod:`phmassage.simulate.ledger`).

Two members are **optional**, and a network says that it lacks one by setting it to ``None``
(never by leaving it out, which :func:`missing_members` reports):

* ``jacobian_and_powers(t, x, mode) -> (J, JP)``: ∂ẋ/∂x (n, n) and the rows of the powers
  ∂P/∂x (n_powers, n), or ``(J, None)`` when the power rows are not given (they are then left
  zero in the solver's Jacobian).  With ``None`` an implicit solver differences by itself
  (``jacobian="network"`` is refused).
* ``check_structures(t, x, mode)``: :func:`phmassage.system.check_structure` on every component,
  raising :class:`~phmassage.errors.ParameterError` naming the first that fails (what
  ``simulate(..., check_structure=True)`` calls).  With ``None`` that option is refused.

One more member may be left out altogether (it is looked up with ``getattr``):
``reset_workspace()``, called once before a run starts, forgets what earlier calls left in the
network's workspace (a solver's warm start), so that a run depends only on its arguments and two
runs of one network give the same floats (:meth:`phmassage.network.Network.reset_workspace`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..system import StateLayout

__all__ = ["SimulableNetwork", "MEMBERS", "missing_members"]


@runtime_checkable
class SimulableNetwork(Protocol):
    """The members a network needs for :func:`~phmassage.simulate.simulate` (module docstring).

    Attributes
    ----------
    n_states : int
        Size of the state ``x``.
    layout : StateLayout
        Names of the state entries (``"arm.q"``), for messages and ``result.state(name)``.
    components : Mapping[str, object]
        The components by name, in network order (the order of :meth:`storages`).  A switched
        component has ``modes`` (tuple of mode names) and ``mode_for(value) -> int`` (the mode
        whose region contains switching-function value ``value``); a contact also declares
        ``is_contact = True`` (its switching function is Δ: the penetration limit applies).
    switched_components : tuple of str
        Names of the switched components, in the order of the entries of a network mode.
    power_labels : tuple of str
        Names of the ledger powers, in the order of the power vector of
        :meth:`rhs_and_powers`.
    jacobian_and_powers : callable or None
        Optional (module docstring).
    check_structures : callable or None
        Optional (module docstring).
    """

    n_states: int
    layout: StateLayout
    components: Mapping[str, Any]
    switched_components: tuple[str, ...]
    power_labels: tuple[str, ...]
    jacobian_and_powers: Callable[[float, np.ndarray, tuple], tuple[np.ndarray, np.ndarray | None]] | None
    check_structures: Callable[[float, np.ndarray, tuple], None] | None

    def initial_state(self) -> np.ndarray:
        """The default ``x0``, shape (n_states,)."""

    def initial_mode(self) -> tuple[int, ...]:
        """The default ``mode0``: one mode index per switched component (``()`` when none)."""

    def rhs_and_powers(self, t: float, x: np.ndarray, mode: tuple) -> tuple[np.ndarray, np.ndarray]:
        """ẋ (n_states,) and the ledger powers (len(power_labels),), W, at ``(t, x, mode)``."""

    def rhs_and_powers_stacked(self, t: float, x: np.ndarray, mode: tuple) -> np.ndarray:
        """``np.concatenate(rhs_and_powers(t, x, mode))``: a new float64 array (the hot path)."""

    def storages(self, t: float, x: np.ndarray, mode: tuple) -> np.ndarray:
        """Stored energy H of every component, in ``components`` order, J."""

    def switching_functions(self, t: float, x: np.ndarray, mode: tuple) -> np.ndarray:
        """One switching-function value per switched component (Δ for a contact)."""

    def reset(
        self, t: float, x: np.ndarray, mode: tuple, new_mode: tuple
    ) -> tuple[np.ndarray, tuple[int, ...], dict[str, float]]:
        """Switch to ``new_mode``: the new state, the new mode and the energy removed per component, J."""

    def evaluate(self, t: float, x: np.ndarray, mode: tuple) -> Any:
        """A named evaluation (a NetworkEvaluation), read by ``SimulationResult.evaluate``."""


#: The member names of :class:`SimulableNetwork` (the optional ones included: they may be None).
MEMBERS = (
    "n_states",
    "layout",
    "components",
    "switched_components",
    "power_labels",
    "jacobian_and_powers",
    "check_structures",
    "initial_state",
    "initial_mode",
    "rhs_and_powers",
    "rhs_and_powers_stacked",
    "storages",
    "switching_functions",
    "reset",
    "evaluate",
)


def missing_members(network) -> tuple[str, ...]:
    """The members of :class:`SimulableNetwork` that `network` lacks (``()`` when it has them all).

    Examples
    --------
    >>> from phmassage.simulate.toys import Oscillator
    >>> missing_members(Oscillator()), missing_members(object())[:2]
    ((), ('n_states', 'layout'))
    """
    return tuple(name for name in MEMBERS if not hasattr(network, name))
