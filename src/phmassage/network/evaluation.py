"""The checked, named evaluation of a network state (:meth:`.Network.evaluate`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["NetworkEvaluation"]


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
