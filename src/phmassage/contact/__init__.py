"""phmassage.contact: surfaces, signed distance and contact kinematics (PHYSICS.md §5)."""

from .kinematics import (
    ContactGeometry,
    ContactVelocities,
    contact_velocities,
    relative_twist,
    signed_distance,
)
from .surfaces import AbstractSurface, Capsule, ClosestPoint, Ellipsoid, Plane, Sphere

__all__ = [
    "AbstractSurface",
    "ClosestPoint",
    "Plane",
    "Sphere",
    "Ellipsoid",
    "Capsule",
    "ContactGeometry",
    "ContactVelocities",
    "signed_distance",
    "contact_velocities",
    "relative_twist",
]
