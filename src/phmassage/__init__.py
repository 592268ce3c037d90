"""phmassage: port-Hamiltonian modeling and simulation of robotic massage.

Conventions (docs/conventions.md): SI units, twists V = (v, ω) and wrenches W = (f, τ) linear
first as in Pinocchio, power Wᵀ V into the body, storage ports f_x = −ẋ, e_x = ∂H/∂x.
"""

from __future__ import annotations

from . import _clock  # noqa: F401  (first: it notes when the package import began, for run timing)

# isort: split
from ._lazy import lazy_getattr
from .errors import *  # noqa: F403  (the exception hierarchy, listed in errors.__all__)
from .errors import __all__ as _error_names

# Heavy names (Pinocchio, scipy's integrators) are imported on first use, so that
# ``import phmassage`` and ``phmassage --version`` stay quick.
_LAZY = {
    "NetworkBuilder": "network",
    "Network": "network",
    "simulate": "simulate",
    "SimulationResult": "simulate",
    "EnergyLedger": "simulate",
    "Guard": "simulate",
    "KernelDirac": "dirac",
    "FlexibleJointArm": "components",
    "ArmParams": "components",
    "HumanBody": "components",
    "HumanParams": "components",
    "HuntCrossleyParams": "components",
    "HuntCrossleyContact": "components",
    "KelvinVoigtParams": "components",
    "ContactInterface": "components",
    "ImpedanceController": "components",
    "build_scenario": "tasks",
    "run_task": "tasks",
    "simulate_scenario": "tasks",
    "linearize": "analysis",
    "find_equilibrium": "analysis",
    "SymbolicComponent": "symbolic",
}


_lazy_names = lazy_getattr(__name__, _LAZY, globals())


def __getattr__(name: str):
    # __version__ too is read on first use: importlib.metadata costs a run 40-100 ms
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            value = version("phmassage")
        except PackageNotFoundError:  # pragma: no cover - a source tree without install
            value = "0.0.0+unknown"
        globals()["__version__"] = value
        return value
    return _lazy_names(name)


__all__ = [*sorted(_LAZY), "__version__", *_error_names]  # noqa: F405 (__version__: __getattr__)
