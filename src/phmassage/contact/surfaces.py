"""Surfaces of the bodies in contact, each in its own frame (docs/physics.md §5).

A surface is the boundary of a closed convex body; ``normal(p)`` is the outward unit normal
(the Gauss map) and ``shape_operator(p)`` its differential, the Weingarten map ``dn`` written
as a symmetric 3×3 matrix that acts on the tangent plane and annihilates the normal (⪰ 0 for
convex bodies). All points, directions and results are in the surface's own frame, in m.

Subclass obligations (:class:`AbstractSurface`): ``_closest_point(x)``, ``_normal(p)``,
``_shape_operator(p)``, ``_support(d)``, all unchecked on float arrays of shape (3,); the public
methods validate and call them. Concrete surfaces are frozen dataclasses validated in
``__post_init__``.

Charts (Montana's Δ = 0 contact form, docs/physics.md §5; Murray–Li–Sastry ch. 5): a surface with
``has_chart`` implements ``_chart_jet(alpha)`` (the chart point f(α) and its first and second
partial derivatives, closed form) and ``_chart_coordinates(p)`` (its inverse); the base class turns
the jet into the normalized Gauss frame ``(x, y, n)`` and the metric, curvature and torsion forms
``(M, K, T)`` (:meth:`AbstractSurface.chart`, :meth:`AbstractSurface.chart_forms`). The charts are
oriented so that ``n = x × y`` is the outward normal:

* Plane: α = (u, v), f = (u, v, 0); all of ℝ²; orthogonal (M = I, K = 0, T = 0).
* Sphere: α = (u, v) latitude and longitude as in MLS, f = r(cos u cos v, −cos u sin v, sin u);
  domain |u| < π/2 (the poles are singular); orthogonal, M = diag(r, r cos u), K = I/r,
  T = (0, −tan u / r).
* Ellipsoid: α = (u, v), f = (a cos u cos v, −b cos u sin v, c sin u); |u| < π/2; orthogonal only
  if a = b. Otherwise the frame is Gram–Schmidt (x = f_u/‖f_u‖, y = n × x) and M = [x y]ᵀ[f_u f_v]
  is upper triangular, the Cholesky factor of the first fundamental form G = MᵀM; K and T are
  then defined by dn = [x y] K M dα and ⟨y, dx⟩ = T M dα, which is all Montana's equations use.
* Capsule: α = (s, φ), s the arc length along a meridian from the equator z = 0 and φ the
  longitude, f = (ρ(s) cos φ, −ρ(s) sin φ, z(s)) with ρ = r, z = s on the cylinder |s| ≤ h and
  ρ = r cos θ, z = ±h + r sin θ, θ = (s ∓ h)/r on the caps; |s| < h + πr/2; orthogonal,
  M = diag(1, ρ). K jumps across |s| = h (as the shape operator does); the cylinder takes s = ±h.

For orthogonal charts these are MLS's definitions: M = diag(‖f_u‖, ‖f_v‖),
K = [x y]ᵀ[∂n/∂u/‖f_u‖, ∂n/∂v/‖f_v‖], T = yᵀ[∂x/∂u/‖f_u‖, ∂x/∂v/‖f_v‖].
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._validation import as_vector, require_positive
from ..errors import ParameterError

__all__ = [
    "ClosestPoint",
    "ChartPoint",
    "ChartForms",
    "AbstractSurface",
    "Plane",
    "Sphere",
    "Ellipsoid",
    "Capsule",
]

_EZ = np.array([0.0, 0.0, 1.0])
_EZ.setflags(write=False)


class ClosestPoint(NamedTuple):
    """The closest surface point to a query point x, in the surface's frame."""

    point: np.ndarray  # p, shape (3,), m
    normal: np.ndarray  # n(p), outward unit normal, shape (3,)
    distance: float  # signed distance of x: > 0 outside, < 0 inside, m; x = p + distance·n


class ChartPoint(NamedTuple):
    """A point f(α) of a surface chart and its normalized Gauss frame, in the surface's frame."""

    point: np.ndarray  # f(α), shape (3,), m
    frame: np.ndarray  # [x y n], shape (3, 3): x = f_u/‖f_u‖, y = n × x, n the outward unit normal


class ChartForms(NamedTuple):
    """Metric, curvature and torsion forms of a chart at α (docs/physics.md §5; MLS ch. 5)."""

    M: np.ndarray  # metric, (2, 2), m per chart unit: [x y]ᵀ[f_u f_v], upper triangular, G = MᵀM
    K: np.ndarray  # curvature form, (2, 2) symmetric, 1/m: the shape operator in the frame (x, y)
    T: np.ndarray  # torsion form, (2,) (a 1×2 row), 1/m: ⟨y, dx⟩ = T M dα


class AbstractSurface(ABC):
    """A closed convex surface in its own frame (docs/physics.md §5).

    Subclasses implement ``_closest_point``, ``_normal``, ``_shape_operator`` and ``_support``
    on unchecked float arrays; the public methods here validate the arguments and delegate.
    """

    is_convex: bool = True
    has_chart: bool = False  # True if the surface implements a chart (_chart_jet, _chart_coordinates)
    _chart_domain: str = ""  # the chart's domain in words, for error messages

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

    def chart(self, alpha) -> ChartPoint:
        """The chart point f(α) and its normalized Gauss frame ``[x y n]`` (docs/physics.md §5; MLS ch. 5).

        Parameters
        ----------
        alpha : array_like, shape (2,)
            Chart coordinates α = (u, v) (see the module docstring for each surface's chart).

        Returns
        -------
        ChartPoint
            ``(point, frame)``: f(α) in the surface's frame, m, and the 3×3 matrix with columns
            x = f_u/‖f_u‖, y = n × x (= f_v/‖f_v‖ for an orthogonal chart) and the outward normal n.

        Raises
        ------
        ParameterError
            If `alpha` is not a finite 2-vector or lies outside the chart's domain (a singular
            point such as a pole, or beyond it where the chart's normal would point inwards).
        NotImplementedError
            If the surface has no chart (``has_chart`` is False).

        Examples
        --------
        >>> c = Sphere(0.5).chart([0.0, 0.0])
        >>> (c.point + 0.0).tolist(), (c.frame + 0.0).tolist()
        ([0.5, 0.0, 0.0], [[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
        """
        alpha = self._checked_alpha("alpha", alpha)
        f, frame, _, _, _ = self._chart_all(alpha)
        return ChartPoint(f, frame)

    def chart_forms(self, alpha) -> ChartForms:
        """Metric M, curvature form K and torsion form T of the chart at α (docs/physics.md §5; MLS ch. 5).

        Parameters
        ----------
        alpha : array_like, shape (2,)
            Chart coordinates α = (u, v).

        Returns
        -------
        ChartForms
            ``(M, K, T)``: ``ṗ = [x y] M α̇`` for a point moving over the surface,
            ``ṅ = [x y] K M α̇`` and ``⟨y, ẋ⟩ = T M α̇``. For an orthogonal chart f(u, v) these are
            MLS's ``M = diag(‖f_u‖, ‖f_v‖)``, ``K = [x y]ᵀ[∂n/∂u/‖f_u‖, ∂n/∂v/‖f_v‖]``,
            ``T = yᵀ[∂x/∂u/‖f_u‖, ∂x/∂v/‖f_v‖]``; K is the shape operator written in the frame (x, y).

        Raises
        ------
        ParameterError
            If `alpha` is not a finite 2-vector or lies outside the chart's domain.
        NotImplementedError
            If the surface has no chart.

        Notes
        -----
        From the jet (f, f_u, f_v, f_uu, f_uv, f_vv) with x = f_u/‖f_u‖, n = f_u × f_v/‖f_u × f_v‖,
        y = n × x: ``M = [x y]ᵀ[f_u f_v]``, ``K = −M⁻ᵀ II M⁻¹`` with the second fundamental form
        ``II = [[⟨n, f_uu⟩, ⟨n, f_uv⟩], [⟨n, f_uv⟩, ⟨n, f_vv⟩]]`` (Weingarten), and
        ``T = [⟨y, f_uu⟩, ⟨y, f_uv⟩] M⁻¹ / ‖f_u‖``.

        Examples
        --------
        The MLS sphere at latitude π/3: M = diag(r, r cos u), K = I/r, T = (0, −tan u / r).

        >>> M, K, T = Sphere(0.5).chart_forms([math.pi / 3, 0.2])
        >>> [(np.round(F, 12) + 0.0).tolist() for F in (M, K, T)]
        [[[0.5, 0.0], [0.0, 0.25]], [[2.0, 0.0], [0.0, 2.0]], [0.0, -3.464101615138]]
        """
        alpha = self._checked_alpha("alpha", alpha)
        _, _, M, K, T = self._chart_all(alpha)
        return ChartForms(M, K, T)

    def chart_coordinates(self, p, tol: float = 1e-9) -> np.ndarray:
        """The chart coordinates α of a surface point `p`: the inverse of :meth:`chart`.

        Parameters
        ----------
        p : array_like, shape (3,)
            A point of the surface, in its frame, m.
        tol : float, optional
            How far from the surface `p` may lie, m.

        Returns
        -------
        ndarray, shape (2,)
            α with ``chart(α).point = p``; longitudes in (−π, π].

        Raises
        ------
        ParameterError
            If `p` is not on the surface (to `tol`) or is a singular point of the chart (a pole).
        NotImplementedError
            If the surface has no chart.

        Examples
        --------
        >>> Sphere(0.5).chart_coordinates([0.0, -0.5, 0.0]).tolist()   # latitude 0, longitude π/2
        [0.0, 1.5707963267948966]
        """
        self._require_chart()
        p = as_vector("p", p, 3)
        tol = require_positive("tol", tol, scalar=True)
        distance = self._closest_point(p).distance
        if not abs(distance) <= tol:
            raise ParameterError(
                f"`p` must be a point of the surface (to `tol` = {tol:g} m); got {p}, at signed distance "
                f"{distance:.3e} m."
            )
        alpha = self._chart_coordinates(p)
        if alpha is None:
            raise ParameterError(
                f"`p` = {p} is a singular point of the chart of {type(self).__name__} "
                f"(domain: {self._chart_domain})."
            )
        return alpha

    def _require_chart(self):
        if not self.has_chart:
            raise NotImplementedError(f"{type(self).__name__} has no chart (has_chart is False).")

    def _checked_alpha(self, name: str, alpha) -> np.ndarray:
        """Validate chart coordinates `alpha` (argument `name`): a finite 2-vector inside the domain."""
        self._require_chart()
        alpha = as_vector(name, alpha, 2)
        f, fu, fv = self._chart_jet(alpha)[:3]
        cross = _cross3(fu, fv)
        norm = math.sqrt(float(cross @ cross))
        scale = float(fu @ fu) + float(fv @ fv)
        if not (norm > 1e-12 * scale and float(cross @ self._normal(f)) > 0.5 * norm):
            raise ParameterError(
                f"`{name}` must lie inside the chart of {type(self).__name__} (domain: "
                f"{self._chart_domain}); got {alpha}, where the chart is singular or its normal "
                "points inwards."
            )
        return alpha

    def _chart_all(self, alpha):
        """Unchecked: (f, frame, M, K, T) at α from the jet (see :meth:`chart_forms`)."""
        f, fu, fv, fuu, fuv, fvv = self._chart_jet(alpha)
        lu = math.sqrt(float(fu @ fu))
        x = fu / lu
        n = _cross3(fu, fv)
        n = n / math.sqrt(float(n @ n))
        y = _cross3(n, x)
        m12 = float(x @ fv)
        m22 = float(y @ fv)
        M = np.array([[lu, m12], [0.0, m22]])
        Minv = np.array([[1.0 / lu, -m12 / (lu * m22)], [0.0, 1.0 / m22]])
        nuv = float(n @ fuv)
        II = np.array([[float(n @ fuu), nuv], [nuv, float(n @ fvv)]])
        K = -(Minv.T @ II @ Minv)
        K = 0.5 * (K + K.T)
        T = (np.array([float(y @ fuu), float(y @ fuv)]) / lu) @ Minv
        frame = np.empty((3, 3))
        frame[:, 0] = x
        frame[:, 1] = y
        frame[:, 2] = n
        return f, frame, M, K, T

    def _chart_jet(self, alpha: np.ndarray):
        """Unchecked: (f, f_u, f_v, f_uu, f_uv, f_vv) at α, each shape (3,). Charted surfaces override."""
        raise NotImplementedError(f"{type(self).__name__} has no chart.")

    def _chart_coordinates(self, p: np.ndarray):
        """Unchecked: α of a surface point p, (2,); None at a singular point. Charted surfaces override."""
        raise NotImplementedError(f"{type(self).__name__} has no chart.")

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


def _cross3(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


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

    has_chart = True
    _chart_domain = "all of ℝ²"

    def _chart_jet(self, alpha):
        z = np.zeros(3)
        f = np.array([alpha[0], alpha[1], 0.0])
        return f, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), z, z, z

    def _chart_coordinates(self, p):
        return np.array([p[0], p[1]])


def _latitude_longitude_jet(a, b, c, alpha):
    """``(f, f_u, f_v, f_uu, f_uv, f_vv)`` of ``f(u, v) = (a cos u cos v, −b cos u sin v, c sin u)``."""
    cu, su = math.cos(alpha[0]), math.sin(alpha[0])
    cv, sv = math.cos(alpha[1]), math.sin(alpha[1])
    f = np.array([a * cu * cv, -b * cu * sv, c * su])
    fu = np.array([-a * su * cv, b * su * sv, c * cu])
    fv = np.array([-a * cu * sv, -b * cu * cv, 0.0])
    fuv = np.array([a * su * sv, b * su * cv, 0.0])
    fvv = np.array([-a * cu * cv, b * cu * sv, 0.0])
    return f, fu, fv, -f, fuv, fvv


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
        object.__setattr__(self, "radius", require_positive("radius", self.radius, scalar=True))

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

    has_chart = True
    _chart_domain = "latitude |u| < π/2, any longitude v"

    def _chart_jet(self, alpha):
        r = self.radius
        return _latitude_longitude_jet(r, r, r, alpha)

    def _chart_coordinates(self, p):
        rho = math.hypot(float(p[0]), float(p[1]))
        if not rho > 1e-12 * self.radius:
            return None
        return np.array([math.atan2(float(p[2]), rho), math.atan2(-float(p[1]), float(p[0]))])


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

    has_chart = True
    _chart_domain = "|u| < π/2, any v"

    def _chart_jet(self, alpha):
        return _latitude_longitude_jet(*self.semi_axes, alpha)

    def _chart_coordinates(self, p):
        a, b, c = self.semi_axes
        X, Y = float(p[0]) / a, -float(p[1]) / b
        rho = math.hypot(X, Y)
        if not rho > 1e-12:
            return None
        return np.array([math.atan2(float(p[2]) / c, rho), math.atan2(Y, X)])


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
        object.__setattr__(self, "radius", require_positive("radius", self.radius, scalar=True))
        half_length = require_positive("half_length", self.half_length, scalar=True)
        object.__setattr__(self, "half_length", half_length)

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

    has_chart = True
    _chart_domain = "|s| < half_length + π·radius/2, any longitude φ"

    def _chart_jet(self, alpha):
        r, h = self.radius, self.half_length
        s = float(alpha[0])
        q = min(h, max(-h, s))
        theta = (s - q) / r  # latitude on a cap, 0 on the cylinder
        ct, st = math.cos(theta), math.sin(theta)
        rho, z = r * ct, q + r * st
        drho, dz = -st, ct
        ddrho, ddz = (-ct / r, -st / r) if abs(s) > h else (0.0, 0.0)
        cp, sp = math.cos(alpha[1]), math.sin(alpha[1])
        f = np.array([rho * cp, -rho * sp, z])
        fs = np.array([drho * cp, -drho * sp, dz])
        fp = np.array([-rho * sp, -rho * cp, 0.0])
        fss = np.array([ddrho * cp, -ddrho * sp, ddz])
        fsp = np.array([-drho * sp, -drho * cp, 0.0])
        fpp = np.array([-rho * cp, rho * sp, 0.0])
        return f, fs, fp, fss, fsp, fpp

    def _chart_coordinates(self, p):
        r, h = self.radius, self.half_length
        rho = math.hypot(float(p[0]), float(p[1]))
        if not rho > 1e-12 * r:
            return None
        z = float(p[2])
        if abs(z) <= h:
            s = z
        else:
            s = math.copysign(h + r * math.atan2(abs(z) - h, rho), z)
        return np.array([s, math.atan2(-float(p[1]), float(p[0]))])
