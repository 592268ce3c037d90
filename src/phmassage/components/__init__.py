"""phmassage.components: the physical elements and the controller as PH systems (docs/developer.md).

Each implements :class:`phmassage.system.AbstractPHSystem` and states its storage function and
dissipation in its docstring, with the docs/physics.md equation it implements.

The arm (Pinocchio) and the controller are imported on first use (PEP 562), so that
``import phmassage.components.linear`` and ``import phmassage.components`` do not load Pinocchio.
"""

from __future__ import annotations

import importlib

from .ball import BallContactInterface, BallParams
from .human import HumanBody, HumanBody6, HumanParams, human_body
from .interface import ContactInterface
from .linear import Damper, LinearPHSystem, Mass, Spring
from .references import ConstantReference, FunctionReference, SampledReference
from .springs import (
    KineticFriction,
    KineticFrictionParams,
    SpatialDamper,
    SpatialSpring,
    TangentialSpringSlider,
    TangentialTissueParams,
)
from .tissue import HuntCrossleyContact, HuntCrossleyParams, KelvinVoigtContact, KelvinVoigtParams

# name -> submodule, imported on first access (Pinocchio is loaded by the arm only)
_LAZY = {
    "ArmParams": "arm",
    "FlexibleJointArm": "arm",
    "ImpedanceController": "controller",
    "TankParams": "controller",
}


def __getattr__(name: str):
    try:
        module = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "ArmParams",
    "FlexibleJointArm",
    "HumanParams",
    "HumanBody",
    "HumanBody6",
    "human_body",
    "HuntCrossleyParams",
    "HuntCrossleyContact",
    "KelvinVoigtParams",
    "KelvinVoigtContact",
    "SpatialSpring",
    "SpatialDamper",
    "KineticFrictionParams",
    "KineticFriction",
    "TangentialTissueParams",
    "TangentialSpringSlider",
    "ContactInterface",
    "BallParams",
    "BallContactInterface",
    "ImpedanceController",
    "TankParams",
    "ConstantReference",
    "FunctionReference",
    "SampledReference",
    "LinearPHSystem",
    "Mass",
    "Spring",
    "Damper",
]
