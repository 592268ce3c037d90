"""phmassage: port-Hamiltonian modeling and simulation of robotic massage.

Conventions (docs/conventions.md): SI units, twists V = (v, ω) and wrenches W = (f, τ) linear
first as in Pinocchio, power Wᵀ V into the body, storage ports f_x = −ẋ, e_x = ∂H/∂x.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from .errors import (
    DiracError,
    EnergyBalanceError,
    ParameterError,
    PHMassageError,
    PHMassageWarning,
    PortError,
    SimulationError,
)

try:
    __version__ = version("phmassage")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0+unknown"

__all__ = [
    "__version__",
    "PHMassageError",
    "ParameterError",
    "PortError",
    "DiracError",
    "SimulationError",
    "EnergyBalanceError",
    "PHMassageWarning",
]
