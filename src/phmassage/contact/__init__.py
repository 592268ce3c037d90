"""phmassage.contact: surfaces, signed distance and contact kinematics (PHYSICS.md §5)."""

from .surfaces import AbstractSurface, Capsule, ClosestPoint, Ellipsoid, Plane, Sphere

__all__ = ["AbstractSurface", "ClosestPoint", "Plane", "Sphere", "Ellipsoid", "Capsule"]
