"""Surfaces: closest points, Gauss map, shape operators, support (PHYSICS.md §5).

Oracles: closed forms, a bounded minimization over a parametrization (scipy), finite differences
of the normal along the surface.
"""

from __future__ import annotations

import dataclasses
import doctest
import importlib
import math

import numpy as np
import pytest
from scipy.optimize import minimize
from tests.helpers import assert_close

from phmassage import ParameterError
from phmassage.contact import AbstractSurface, Capsule, Ellipsoid, Plane, Sphere

surfaces_module = importlib.import_module("phmassage.contact.surfaces")


def test_doctests():
    result = doctest.testmod(surfaces_module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 0


def test_plane_and_sphere_closed_forms(rng):
    x = rng.normal(size=3)
    cp = Plane().closest_point(x)
    assert cp.point.tolist() == [x[0], x[1], 0.0] and cp.distance == x[2]
    assert Plane().shape_operator(cp.point).tolist() == np.zeros((3, 3)).tolist()
    assert Plane().is_flat_at(cp.point) and Plane().is_convex_at(cp.point)
    s = Sphere(0.3)
    cp = s.closest_point(x)
    assert_close(cp.point, 0.3 * x / np.linalg.norm(x), atol=1e-16)
    assert abs(cp.distance - (np.linalg.norm(x) - 0.3)) < 1e-15
    n = cp.normal
    assert_close(s.shape_operator(cp.point), (np.eye(3) - np.outer(n, n)) / 0.3, atol=1e-14)
    assert not s.is_flat_at(cp.point) and s.is_convex_at(cp.point)
    assert_close(x, cp.point + cp.distance * cp.normal, atol=1e-15)


def _ellipsoid_reference(axes, x):
    """Distance from x to the ellipsoid by a Nelder–Mead search over (polar, azimuth) from a grid start."""
    a = np.asarray(axes)
    th, ph = np.meshgrid(np.linspace(0, np.pi, 91), np.linspace(0, 2 * np.pi, 181))
    point = lambda t, p: np.stack(
        [a[0] * np.sin(t) * np.cos(p), a[1] * np.sin(t) * np.sin(p), a[2] * np.cos(t)], -1
    )
    grid = point(th, ph).reshape(-1, 3)
    j = int(np.argmin(np.linalg.norm(grid - x, axis=1)))
    f = lambda q: float(np.sum((point(q[0], q[1]) - x) ** 2))
    res = minimize(
        f,
        [th.reshape(-1)[j], ph.reshape(-1)[j]],
        method="Nelder-Mead",
        options={"xatol": 1e-13, "fatol": 1e-18, "maxiter": 4000},
    )
    return math.sqrt(res.fun)


def test_ellipsoid_closest_point_inside_and_outside(rng):
    # Oracle: bounded 2-D minimization; agreement to 1e-9 m (the minimizer's accuracy).
    axes = (0.9, 0.5, 0.3)
    e = Ellipsoid(axes)
    a2 = np.square(axes)
    queries = [rng.normal(size=3) * s for s in (0.1, 0.3, 1.0, 3.0) for _ in range(4)]
    queries += [
        np.array([0.2, 0.1, 0.0]),
        np.array([0.0, 0.0, 0.0]),
        np.array([1.5, 0.0, 0.0]),
        np.array([0.0, 0.1, 1e-9]),
    ]  # principal planes and the degenerate interior case
    for x in queries:
        cp = e.closest_point(x)
        assert abs(np.sum(cp.point**2 / a2) - 1.0) < 1e-14, "closest point off the surface"
        inside = np.sum(x**2 / a2) < 1.0
        assert (cp.distance < 0) == inside
        assert abs(abs(cp.distance) - _ellipsoid_reference(axes, x)) < 1e-9
        # x − p is along the normal (first-order optimality)
        assert_close(x - cp.point, cp.distance * cp.normal, atol=1e-13)


def test_ellipsoid_reduces_to_sphere(rng):
    e, s = Ellipsoid((0.4, 0.4, 0.4)), Sphere(0.4)
    for _ in range(10):
        x = rng.normal(size=3)
        a, b = e.closest_point(x), s.closest_point(x)
        assert_close(a.point, b.point, atol=1e-15)
        assert abs(a.distance - b.distance) < 1e-15
        assert_close(e.shape_operator(a.point), s.shape_operator(b.point), atol=1e-13)


@pytest.mark.parametrize(
    "surface", [Sphere(0.25), Ellipsoid((0.9, 0.5, 0.3)), Capsule(0.2, 0.4)], ids=lambda s: type(s).__name__
)
def test_shape_operator_is_the_derivative_of_the_normal(surface, rng):
    # S t = d/ds n(proj(p + s t)) at s = 0 for tangent t; central differences, h = 1e-6 (~1e-10).
    h = 1e-6
    for _ in range(10):
        p = surface.closest_point(rng.normal(size=3)).point
        if isinstance(surface, Capsule) and abs(abs(p[2]) - surface.half_length) < 1e-3:
            continue  # the curvature jumps at the seam of cylinder and cap
        n = surface.normal(p)
        S = surface.shape_operator(p)
        assert_close(S, S.T, atol=1e-14)
        assert_close(S @ n, np.zeros(3), atol=1e-13)
        assert surface.is_convex_at(p)
        t = np.cross(n, rng.normal(size=3))
        fd = (
            surface.normal(surface.closest_point(p + h * t).point)
            - surface.normal(surface.closest_point(p - h * t).point)
        ) / (2 * h)
        assert_close(S @ t, fd, atol=1e-8 * max(1.0, np.linalg.norm(S)))


def test_capsule(rng):
    c = Capsule(0.1, 0.3)
    cp = c.closest_point([0.0, 0.0, 0.5])  # beyond the top cap
    assert_close(cp.point, [0.0, 0.0, 0.4], atol=1e-16) and abs(cp.distance - 0.1) < 1e-15
    cp = c.closest_point([0.05, 0.0, 0.0])  # inside the cylinder
    assert_close(cp.point, [0.1, 0.0, 0.0], atol=1e-16) and abs(cp.distance + 0.05) < 1e-15
    assert_close(c.shape_operator([0.0, 0.0, 0.4]), np.diag([10.0, 10.0, 0.0]), atol=1e-13)


@pytest.mark.parametrize(
    "surface", [Sphere(0.25), Ellipsoid((0.9, 0.5, 0.3)), Capsule(0.2, 0.4)], ids=lambda s: type(s).__name__
)
def test_support(surface, rng):
    # ⟨d, support(d)⟩ ≥ ⟨d, p⟩ for points p of the surface, and the normal there is along d.
    samples = [surface.closest_point(rng.normal(size=3)).point for _ in range(200)]
    for _ in range(10):
        d = rng.normal(size=3)
        s = surface.support(d)
        assert max(float(d @ p) for p in samples) <= float(d @ s) + 1e-14
        assert abs(surface.closest_point(s).distance) < 1e-14
    assert_close(Plane().support([0.0, 0.0, 2.0]), np.zeros(3), atol=0.0)


def test_errors_name_the_argument():
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ParameterError, match="`radius`"):
            Sphere(bad)
    with pytest.raises(ParameterError, match="`semi_axes`"):
        Ellipsoid((1.0, 0.0, 1.0))
    with pytest.raises(ParameterError, match="`semi_axes`"):
        Ellipsoid((1.0, 2.0))
    with pytest.raises(ParameterError, match="`radius`"):
        Capsule(-0.1, 0.3)
    with pytest.raises(ParameterError, match="`half_length`"):
        Capsule(0.1, 0.0)
    with pytest.raises(ParameterError, match="`direction`"):
        Sphere(1.0).support(np.zeros(3))
    with pytest.raises(ParameterError, match="`direction`"):
        Plane().support([1.0, 0.0, 0.0])
    with pytest.raises(ParameterError, match="`x`"):
        Sphere(1.0).closest_point([1.0, 2.0])
    with pytest.raises(ParameterError, match="`p`"):
        Ellipsoid((1.0, 2.0, 3.0)).normal(np.zeros((3, 3)))


def test_frozen_and_comparable():
    s = Sphere(0.5)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.radius = 1.0
    assert Ellipsoid([1, 2, 3]) == Ellipsoid((1.0, 2.0, 3.0))
    assert hash(Ellipsoid((1.0, 2.0, 3.0))) == hash(Ellipsoid((1.0, 2.0, 3.0)))
    assert isinstance(Plane(), AbstractSurface)
    with pytest.raises(TypeError):
        AbstractSurface()
