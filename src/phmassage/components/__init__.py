"""phmassage.components: the physical elements and the controller as PH systems (docs/developer.md).

Each implements :class:`phmassage.system.AbstractPHSystem` and states its storage function and
dissipation in its docstring, with the PHYSICS.md equation it implements.
"""

from .arm import ArmParams, FlexibleJointArm
from .controller import ImpedanceController, TankParams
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
