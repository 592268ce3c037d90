"""Triangle meshes of the drawn shapes: arm primitives, the head sphere, the body and its surface.

Every mesh is closed and consistently oriented: each triangle ``(a, b, c)`` is counter-clockwise
seen from outside (its normal ``(b − a) × (c − a)`` points out), so a renderer may cull the
triangles that face away from the camera.  Vertices are in the shape's own frame, in m;
cylinders and capsules lie along z, centred at the origin (as in URDF).

Surfaces of revolution are built by :func:`lathe` from a meridian profile; the body's surface
(:func:`surface_mesh`) is a thick patch for a :class:`~phmassage.contact.surfaces.Plane` and the
closed body itself for a sphere, an ellipsoid or a capsule (any other convex surface: the
support points of a sphere of directions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..contact.surfaces import Capsule, Ellipsoid, Plane, Sphere
from ..errors import ParameterError

__all__ = [
    "TriangleMesh",
    "lathe",
    "box",
    "cylinder",
    "sphere",
    "capsule",
    "slab",
    "shape_mesh",
    "surface_mesh",
]


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """Vertices (V, 3), m, and triangles (F, 3) of vertex indices, outward counter-clockwise."""

    vertices: np.ndarray
    faces: np.ndarray

    def transformed(self, T) -> TriangleMesh:
        """The mesh moved by the pose T (4×4): vertices ``R v + p``."""
        T = np.asarray(T, dtype=float)
        return TriangleMesh(self.vertices @ T[:3, :3].T + T[:3, 3], self.faces)

    def signed_volume(self) -> float:
        """Enclosed volume, m³ (divergence theorem): > 0 for outward orientation.

        >>> round(box((1.0, 2.0, 3.0)).signed_volume(), 12)
        6.0
        """
        a, b, c = (self.vertices[self.faces[:, k]] for k in range(3))
        return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def lathe(radii, heights, n_segments: int = 20) -> TriangleMesh:
    """The surface of revolution about z of the meridian ``(radii[k], heights[k])``, bottom to top.

    The first and last points must lie on the axis (radius 0): they become the two poles.

    >>> m = lathe([0.0, 1.0, 1.0, 0.0], [-1.0, -1.0, 1.0, 1.0], 64)   # a cylinder r 1, L 2
    >>> round(m.signed_volume(), 2)  # π r² L, less the polygon's deficit
    6.27
    """
    r = np.asarray(radii, dtype=float)
    z = np.asarray(heights, dtype=float)
    if r.shape != z.shape or r.size < 3 or r[0] != 0.0 or r[-1] != 0.0:
        raise ParameterError("`radii` must start and end on the axis (0) and match `heights`.")
    phi = 2.0 * np.pi * np.arange(n_segments) / n_segments
    rings = [
        np.column_stack([rk * np.cos(phi), rk * np.sin(phi), np.full(n_segments, zk)])
        for rk, zk in zip(r[1:-1], z[1:-1])
    ]
    vertices = np.vstack([[0.0, 0.0, z[0]], *rings, [0.0, 0.0, z[-1]]])
    top = len(vertices) - 1
    j = np.arange(n_segments)
    jn = (j + 1) % n_segments
    faces = [np.column_stack([np.zeros(n_segments, int), 1 + jn, 1 + j])]  # bottom fan, normal −z
    for k in range(len(rings) - 1):
        a, b = 1 + k * n_segments, 1 + (k + 1) * n_segments
        faces.append(np.column_stack([a + j, a + jn, b + jn]))
        faces.append(np.column_stack([a + j, b + jn, b + j]))
    last = 1 + (len(rings) - 1) * n_segments
    faces.append(np.column_stack([last + j, last + jn, np.full(n_segments, top)]))  # top fan
    return TriangleMesh(vertices, np.vstack(faces).astype(np.int64))


def box(size) -> TriangleMesh:
    """A box of edge lengths ``(x, y, z)``, m, centred at the origin."""
    h = np.asarray(size, dtype=float) / 2.0
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float) * h
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = [(a, b, c) for a, b, c, d in quads] + [(a, c, d) for a, b, c, d in quads]
    return TriangleMesh(corners, np.array(faces, dtype=np.int64))


def cylinder(radius: float, length: float, n_segments: int = 20) -> TriangleMesh:
    """A closed cylinder along z, radius and length in m, centred at the origin."""
    h = length / 2.0
    return lathe([0.0, radius, radius, 0.0], [-h, -h, h, h], n_segments)


def sphere(radius: float, n_segments: int = 20, n_rings: int = 10) -> TriangleMesh:
    """A UV sphere of `radius`, m, with `n_rings` bands from pole to pole."""
    theta = np.linspace(-np.pi / 2.0, np.pi / 2.0, n_rings + 1)
    r = radius * np.cos(theta)
    r[0] = r[-1] = 0.0
    return lathe(r, radius * np.sin(theta), n_segments)


def capsule(radius: float, length: float, n_segments: int = 20, n_rings: int = 5) -> TriangleMesh:
    """A capsule along z: a cylinder of `length` between the centres of two hemispheres, m."""
    theta = np.linspace(0.0, np.pi / 2.0, n_rings + 1)
    h = length / 2.0
    r = np.concatenate([radius * np.cos(theta[::-1]), radius * np.cos(theta)])
    z = np.concatenate([-h - radius * np.sin(theta[::-1]), h + radius * np.sin(theta)])
    r[0] = r[-1] = 0.0
    return lathe(r, z, n_segments)


def slab(x_range, y_range, thickness: float, n_cells: int = 12) -> TriangleMesh:
    """A patch of the plane z = 0 over ``x_range × y_range`` with a body of `thickness` below, m.

    The top face is an `n_cells` × `n_cells` grid (so a painter's sort sees small faces near the
    head), the sides and bottom are single strips.
    """
    xs = np.linspace(x_range[0], x_range[1], n_cells + 1)
    ys = np.linspace(y_range[0], y_range[1], n_cells + 1)
    n = n_cells + 1
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    top = np.column_stack([X.ravel(), Y.ravel(), np.zeros(n * n)])
    bottom = top - [0.0, 0.0, thickness]
    vertices = np.vstack([top, bottom])
    idx = np.arange(n * n).reshape(n, n)  # idx[i, j]: x index i, y index j
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = [np.column_stack([a, b, c]), np.column_stack([a, c, d])]  # top, normal +z
    o = n * n
    faces += [np.column_stack([a + o, c + o, b + o]), np.column_stack([a + o, d + o, c + o])]  # bottom
    ring = np.concatenate([idx[:, 0], idx[-1, 1:], idx[-2::-1, -1], idx[0, -2:0:-1]])  # CCW from +z
    rn = np.roll(ring, -1)
    faces += [np.column_stack([ring, ring + o, rn + o]), np.column_stack([ring, rn + o, rn])]
    return TriangleMesh(vertices, np.vstack(faces).astype(np.int64))


def shape_mesh(kind: str, size) -> TriangleMesh:
    """The mesh of a URDF-style primitive: ``box (x, y, z)``, ``cylinder`` / ``capsule``
    ``(radius, length)`` along z, ``sphere (radius,)``, m."""
    if kind == "box":
        return box(size)
    if kind == "cylinder":
        return cylinder(*size)
    if kind == "capsule":
        return capsule(*size)
    if kind == "sphere":
        return sphere(size[0])
    raise ParameterError(f"`kind` must be box, cylinder, capsule or sphere; got {kind!r}.")


def surface_mesh(surface, *, extent=None, thickness: float = 0.06) -> TriangleMesh:
    """The drawn body of a contact surface, in the surface's own frame.

    Parameters
    ----------
    surface : AbstractSurface
        ``Plane`` (a patch with a body of `thickness` below), ``Sphere``, ``Ellipsoid``, ``Capsule``
        (the closed body), or any convex surface (its support points over a sphere of directions).
    extent : tuple (x_min, x_max, y_min, y_max), optional
        The plane patch, m; default ±0.2 m.
    thickness : float
        Depth of the body under a plane patch, m.

    Examples
    --------
    >>> m = surface_mesh(Plane(), extent=(-0.1, 0.1, -0.2, 0.2), thickness=0.05)
    >>> round(m.signed_volume(), 6)
    0.004
    """
    if isinstance(surface, Plane):
        x0, x1, y0, y1 = extent if extent is not None else (-0.2, 0.2, -0.2, 0.2)
        return slab((x0, x1), (y0, y1), thickness)
    if isinstance(surface, Sphere):
        return sphere(surface.radius, 32, 16)
    if isinstance(surface, Ellipsoid):
        unit = sphere(1.0, 32, 16)
        return TriangleMesh(unit.vertices * np.asarray(surface.semi_axes, float), unit.faces)
    if isinstance(surface, Capsule):
        return capsule(surface.radius, 2.0 * surface.half_length, 32, 8)
    unit = sphere(1.0, 32, 16)
    points = np.array([surface.support(d / math.sqrt(d @ d)) for d in unit.vertices])
    return TriangleMesh(points, unit.faces)
