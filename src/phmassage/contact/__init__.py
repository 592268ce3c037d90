"""phmassage.contact: surfaces, signed distance, contact kinematics, Montana's Δ = 0 form.

See docs/physics.md §5.
"""

from .kinematics import (
    ContactGeometry,
    ContactVelocities,
    contact_velocities,
    relative_twist,
    signed_distance,
)
from .montana import MontanaRates, contact_pose, montana_rates
from .surfaces import (
    AbstractSurface,
    Capsule,
    ChartForms,
    ChartPoint,
    ClosestPoint,
    Ellipsoid,
    Plane,
    Sphere,
)

__all__ = [
    "AbstractSurface",
    "ClosestPoint",
    "ChartPoint",
    "ChartForms",
    "Plane",
    "Sphere",
    "Ellipsoid",
    "Capsule",
    "ContactGeometry",
    "ContactVelocities",
    "signed_distance",
    "contact_velocities",
    "relative_twist",
    "MontanaRates",
    "montana_rates",
    "contact_pose",
]
