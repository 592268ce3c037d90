"""phmassage.simulate: the event/restart loop, its result and the energy ledger (docs/developer.md).

>>> from phmassage.simulate import simulate, Guard, SimulationResult, EnergyLedger
"""

from __future__ import annotations

from .guards import Guard, network_guards
from .ledger import EnergyLedger
from .policies import EventPolicy, LimitPolicy, SavePolicy, SolverPolicy
from .protocol import SimulableNetwork
from .result import Event, SimulationResult, SimulationStats
from .solve import METHODS, check_jacobian, simulate

__all__ = [
    "simulate",
    "Guard",
    "SimulationResult",
    "EnergyLedger",
    "Event",
    "SimulationStats",
    "METHODS",
    "check_jacobian",
    "network_guards",
    "SimulableNetwork",
    "SolverPolicy",
    "SavePolicy",
    "EventPolicy",
    "LimitPolicy",
]
