"""Surfaces of the bodies in contact, each in its own frame (PHYSICS.md §5).

A surface is the boundary of a closed convex body; ``normal(p)`` is the outward unit normal
(the Gauss map) and ``shape_operator(p)`` its differential, the Weingarten map ``dn`` written
as a symmetric 3×3 matrix that acts on the tangent plane and annihilates the normal (⪰ 0 for
convex bodies). All points, directions and results are in the surface's own frame, in m.

Subclass obligations (:class:`AbstractSurface`): ``_closest_point(x)``, ``_normal(p)``,
``_shape_operator(p)``, ``_support(d)``, all unchecked on float arrays of shape (3,); the public
methods validate and call them. Concrete surfaces are frozen dataclasses validated in
``__post_init__``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._validation import as_vector, require_positive
from ..errors import ParameterError

__all__ = ["ClosestPoint", "AbstractSurface", "Plane", "Sphere", "Ellipsoid", "Capsule"]

_EZ = np.array([0.0, 0.0, 1.0])
_EZ.setflags(write=False)


class ClosestPoint(NamedTuple):
    """The closest surface point to a query point x, in the surface's frame."""

    point: np.ndarray  # p, shape (3,), m
    normal: np.ndarray  # n(p), outward unit normal, shape (3,)
    distance: float  # signed distance of x: > 0 outside, < 0 inside, m; x = p + distance·n


class AbstractSurface(ABC):
    """A closed convex surface in its own frame (PHYSICS.md §5).

    Subclasses implement ``_closest_point``, ``_normal``, ``_shape_operator`` and ``_support``
    on unchecked float arrays; the public methods here validate the arguments and delegate.
    """

    is_convex: bool = True

    def closest_point(self, x) -> ClosestPoint:
        """The closest surface point to `x`, its outward normal and the signed distance of `x`.

        Parameters
        ----------
        x : array_like, shape (3,)
            Query point in the surface's frame, m.

        Returns
        -------
        ClosestPoint
            ``(point, normal, distance)`` with ``x = point + distance·normal``.
        """
        return self._closest_point(as_vector("x", x, 3))

    def normal(self, p) -> np.ndarray:
        """Outward unit normal n(p) (the Gauss map) at a surface point `p` (local frame)."""
        return self._normal(as_vector("p", p, 3))

    def shape_operator(self, p) -> np.ndarray:
        """Weingarten map ``dn`` at a surface point `p`: symmetric 3×3, zero on the normal, ⪰ 0 if convex."""
        return self._shape_operator(as_vector("p", p, 3))

    def support(self, direction) -> np.ndarray:
        """A point of the body maximizing ``⟨direction, p⟩`` (the support mapping)."""
        d = as_vector("direction", direction, 3)
        if not float(d @ d) > 0.0:
            raise ParameterError(f"`direction` must be a nonzero vector; got {d}.")
        return self._support(d)

    def is_flat_at(self, p, tol: float = 1e-12) -> bool:
        """True if the shape operator at `p` vanishes (to `tol`, 1/m)."""
        return bool(np.max(np.abs(self.shape_operator(p))) <= tol)

    def is_convex_at(self, p, tol: float = 1e-12) -> bool:
        """True if the shape operator at `p` is positive semidefinite (to `tol`, 1/m)."""
        return bool(np.linalg.eigvalsh(self.shape_operator(p))[0] >= -tol)

    @abstractmethod
    def _closest_point(self, x: np.ndarray) -> ClosestPoint: ...

    @abstractmethod
    def _normal(self, p: np.ndarray) -> np.ndarray: ...

    @abstractmethod
    def _shape_operator(self, p: np.ndarray) -> np.ndarray: ...

    @abstractmethod
    def _support(self, d: np.ndarray) -> np.ndarray: ...


def _tangent_projector(n):
    return np.eye(3) - np.outer(n, n)


@dataclass(frozen=True)
class Plane(AbstractSurface):
    """The plane z = 0 of its own frame, bounding the half-space z ≤ 0; outward normal +z.

    Examples
    --------
    >>> cp = Plane().closest_point([1.0, 2.0, 0.5])
    >>> cp.point.tolist(), cp.normal.tolist(), cp.distance
    ([1.0, 2.0, 0.0], [0.0, 0.0, 1.0], 0.5)
    >>> Plane().is_flat_at([0.0, 0.0, 0.0])
    True
    """

    def _closest_point(self, x):
        return ClosestPoint(np.array([x[0], x[1], 0.0]), _EZ.copy(), float(x[2]))

    def _normal(self, p):
        return _EZ.copy()

    def _shape_operator(self, p):
        return np.zeros((3, 3))

    def _support(self, d):
        # The half-space z ≤ 0 is unbounded in every direction but +z.
        if abs(d[0]) > 0.0 or abs(d[1]) > 0.0 or d[2] <= 0.0:
            raise ParameterError(
                "`direction` must point along +z for a Plane (its half-space is unbounded "
                f"otherwise); got {d}."
            )
        return np.zeros(3)


@dataclass(frozen=True)
class Sphere(AbstractSurface):
    """Sphere of the given radius centred at the origin of its frame.

    Examples
    --------
    >>> s = Sphere(0.5)
    >>> cp = s.closest_point([0.0, 2.0, 0.0])
    >>> cp.point.tolist(), cp.distance
    ([0.0, 0.5, 0.0], 1.5)
    >>> (s.shape_operator([0.0, 0.0, 0.5]) + 0.0).tolist()
    [[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 0.0]]
    """

    radius: float  # r, m

    def __post_init__(self):
        object.__setattr__(self, "radius", require_positive("radius", self.radius))

    def _closest_point(self, x):
        norm = math.sqrt(float(x @ x))
        n = x / norm if norm > 0.0 else _EZ.copy()  # the centre: every point is closest; take +z
        return ClosestPoint(self.radius * n, n, norm - self.radius)

    def _normal(self, p):
        norm = math.sqrt(float(p @ p))
        return p / norm if norm > 0.0 else _EZ.copy()

    def _shape_operator(self, p):
        n = self._normal(p)
        return _tangent_projector(n) / self.radius

    def _support(self, d):
        return d * (self.radius / math.sqrt(float(d @ d)))


@dataclass(frozen=True)
class Ellipsoid(AbstractSurface):
    """Ellipsoid ``Σ (x_i / a_i)² = 1`` with the given semi-axes along the axes of its frame.

    The closest point solves ``p_i = a_i² x_i / (a_i² + t)`` for the Lagrange multiplier t by a
    safeguarded Newton iteration that is monotone from below (the secular function is convex and
    decreasing), written in ``u = t + a_min²`` so that no cancellation occurs near the smallest
    axis; the degenerate interior case (x on a principal plane of the smallest axis, Eberly)
    is handled in closed form. Works inside and outside.

    Examples
    --------
    >>> e = Ellipsoid((3.0, 2.0, 1.0))
    >>> cp = e.closest_point([0.0, 0.0, 2.0])
    >>> cp.point.tolist(), cp.distance
    ([0.0, 0.0, 1.0], 1.0)
    >>> cp = e.closest_point([0.5, 0.0, 0.0])   # inside, nearest the smallest axis
    >>> bool(abs(cp.distance + 0.9842509842514764) < 1e-14)
    True
    """

    semi_axes: tuple[float, float, float]  # (a, b, c), m
    _a2: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        axes = as_vector("semi_axes", self.semi_axes, 3)
        require_positive("semi_axes", axes)
        object.__setattr__(self, "semi_axes", tuple(float(a) for a in axes))
        a2 = axes * axes
        a2.setflags(write=False)
        object.__setattr__(self, "_a2", a2)

    def _closest_point(self, x):
        a2 = self._a2
        m = int(np.argmin(a2))
        d = a2 - a2[m]  # d_i = a_i² − a_min² ≥ 0
        x2 = x * x
        level = float(np.sum(x2 / a2))
        small = d <= 0.0  # axes equal to the smallest one
        if level < 1.0 and not np.any(x[small] != 0.0):
            big = ~small
            f0 = float(np.sum(a2[big] * x2[big] / (d[big] * d[big]))) if np.any(big) else 0.0
            if f0 <= 1.0:  # degenerate interior case: u = 0
                p = np.zeros(3)
                p[big] = a2[big] * x[big] / d[big]
                rest = max(0.0, 1.0 - float(np.sum(p[big] ** 2 / a2[big])))
                p[m] = math.sqrt(a2[m] * rest)
                return self._finish(x, p, level)
        a2l, dl, x2l = a2.tolist(), d.tolist(), x2.tolist()
        lo = max(math.sqrt(a2l[i] * x2l[i]) - dl[i] for i in range(3))
        if level >= 1.0:
            lo = max(lo, a2l[m])  # outside: t ≥ 0
        u = max(lo, 0.0)
        terms = [i for i in range(3) if x2l[i] > 0.0]
        for _ in range(100):
            f = -1.0
            df = 0.0
            for i in terms:
                q = dl[i] + u
                r = a2l[i] * x2l[i] / (q * q)
                f += r
                df += r / q
            if f <= 0.0 or df == 0.0:
                break
            u_new = u + f / (2.0 * df)  # Newton, monotone from below on a convex decreasing f
            if not u_new > u:
                break
            u = u_new
        p = a2 * x / (d + u)
        return self._finish(x, p, level)

    def _finish(self, x, p, level):
        n = self._normal(p)
        diff = x - p
        dist = math.sqrt(float(diff @ diff))
        return ClosestPoint(p, n, dist if level >= 1.0 else -dist)

    def _normal(self, p):
        g = p / self._a2
        return g / math.sqrt(float(g @ g))

    def _shape_operator(self, p):
        g = p / self._a2
        norm = math.sqrt(float(g @ g))
        n = g / norm
        P = _tangent_projector(n)
        return P @ np.diag(1.0 / self._a2) @ P / norm

    def _support(self, d):
        w = self._a2 * d
        return w / math.sqrt(float(d @ w))


@dataclass(frozen=True)
class Capsule(AbstractSurface):
    """Capsule: the points at distance `radius` from the axis segment z ∈ [−half_length, half_length].

    Examples
    --------
    >>> c = Capsule(0.1, 0.3)
    >>> cp = c.closest_point([0.5, 0.0, 0.2])
    >>> cp.point.tolist(), round(cp.distance, 12)
    ([0.1, 0.0, 0.2], 0.4)
    >>> np.round(c.shape_operator([0.1, 0.0, 0.0]), 12).tolist()
    [[0.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 0.0]]
    """

    radius: float  # r, m
    half_length: float  # h, half the length of the axis segment, m

    def __post_init__(self):
        object.__setattr__(self, "radius", require_positive("radius", self.radius))
        object.__setattr__(self, "half_length", require_positive("half_length", self.half_length))

    def _axis_point(self, x):
        return np.array([0.0, 0.0, min(self.half_length, max(-self.half_length, float(x[2])))])

    def _closest_point(self, x):
        q = self._axis_point(x)
        r = x - q
        norm = math.sqrt(float(r @ r))
        if norm > 0.0:
            n = r / norm
        else:  # on the axis segment: take +x in the cylinder, the cap's pole at an end
            n = np.array([1.0, 0.0, 0.0])
        return ClosestPoint(q + self.radius * n, n, norm - self.radius)

    def _normal(self, p):
        r = p - self._axis_point(p)
        norm = math.sqrt(float(r @ r))
        return r / norm if norm > 0.0 else np.array([1.0, 0.0, 0.0])

    def _shape_operator(self, p):
        n = self._normal(p)
        if abs(float(p[2])) <= self.half_length:  # cylinder: curvature 1/r around the axis only
            e = np.cross(_EZ, n)
            return np.outer(e, e) / self.radius
        return _tangent_projector(n) / self.radius

    def _support(self, d):
        q = np.array([0.0, 0.0, self.half_length if d[2] >= 0.0 else -self.half_length])
        return q + d * (self.radius / math.sqrt(float(d @ d)))
