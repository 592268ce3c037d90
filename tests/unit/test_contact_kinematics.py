"""Signed distance and Montana's contact equations with Δ ≠ 0 (PHYSICS.md §5).

Oracles: the closed forms of §5 (sphere–plane, sphere–sphere) and central finite differences of
the closest points under T_12(t) = exp(tV̂) T_12(0), frame 1 held fixed.
"""

from __future__ import annotations

import doctest
import importlib

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from tests.helpers import assert_close
from tests.helpers import pose as _pose
from tests.strategies import poses, rotations, twists, unit_vectors, vectors

from phmassage import ParameterError
from phmassage.contact import (
    Capsule,
    ContactGeometry,
    Ellipsoid,
    Plane,
    Sphere,
    contact_velocities,
    relative_twist,
    signed_distance,
)
from phmassage.lie import exp6, hat6, inverse

kinematics_module = importlib.import_module("phmassage.contact.kinematics")

R1 = 0.1  # head radius, m
# Finite-difference step, s: truncation ~H²·|d³/dt³| (up to ~1e-8 when the centre is 0.1 m from
# sphere 2's centre and the normal turns fast), rounding ~1e-16·|x|/H ≈ 1e-10.
H = 2e-6
FD_TOL = 1e-7  # acceptance tolerance of the velocity equations against finite differences


def test_doctests():
    result = doctest.testmod(kinematics_module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 0


def _finite_difference_check(surface_2, T_w1, T_w2, V):
    """Compare contact_velocities with central differences of signed_distance; return the max error."""
    head = Sphere(R1)
    T_12 = inverse(T_w1) @ T_w2

    def at(t):
        return signed_distance(head, T_w1, surface_2, T_w1 @ exp6(t * V) @ T_12)

    g0, gp, gm = at(0.0), at(H), at(-H)
    cv = contact_velocities(head, T_w1, surface_2, T_w2, V)
    R12 = T_12[:3, :3]
    errors = {
        "delta_dot": abs((gp.delta - gm.delta) / (2 * H) - cv.delta_dot),
        "p1_dot": float(np.max(np.abs((gp.p1 - gm.p1) / (2 * H) - cv.p1_dot))),
        "v2": float(np.max(np.abs(R12 @ (gp.p2 - gm.p2) / (2 * H) - cv.v2))),
        "p2_dot": float(np.max(np.abs((gp.p2 - gm.p2) / (2 * H) - cv.p2_dot))),
    }
    assert max(errors.values()) < FD_TOL, (errors, g0.delta)
    # the velocities are tangent: v₂ and ṗ₁ are orthogonal to the common normal N₂
    N2 = T_w1[:3, :3].T @ g0.normal
    assert abs(N2 @ cv.v2) < 1e-12 and abs(N2 @ cv.p1_dot) < 1e-12
    return g0


@given(
    T_w2=poses(),
    R_w1=rotations(),
    V=twists(),
    ab=vectors(2, 1.0),
    delta=st.floats(-2.0 * R1, R1),  # down to a centre below the plane
)
def test_sphere_plane_velocities_by_finite_differences(T_w2, R_w1, V, ab, delta):
    c2 = np.array([ab[0], ab[1], R1 + delta])
    T_w1 = _pose(R_w1, T_w2[:3, :3] @ c2 + T_w2[:3, 3])
    g = _finite_difference_check(Plane(), T_w1, T_w2, V)
    assert abs(g.delta - delta) < 1e-12


@given(T_w2=poses(), R_w1=rotations(), V=twists(), n=unit_vectors(), delta=st.floats(-0.3, 0.1))
def test_sphere_sphere_velocities_by_finite_differences(T_w2, R_w1, V, n, delta):
    r2 = 0.3  # |c₂| = r₂ + r₁ + Δ ∈ [0.1, 0.5]: centre outside or inside sphere 2
    c2 = (r2 + R1 + delta) * n
    T_w1 = _pose(R_w1, T_w2[:3, :3] @ c2 + T_w2[:3, 3])
    g = _finite_difference_check(Sphere(r2), T_w1, T_w2, V)
    assert abs(g.delta - delta) < 1e-12


@given(T_w2=poses(), R_w1=rotations(), V=twists(), d=unit_vectors(), delta=st.floats(-R1 - 0.05, 0.1))
def test_sphere_ellipsoid_velocities_by_finite_differences(T_w2, R_w1, V, d, delta):
    # The centre lies on the normal line at the support point, at most 0.05 m inside (less than
    # the smallest radius of curvature, 0.18 m): its closest point is unique.
    e = Ellipsoid((0.5, 0.4, 0.3))
    p = e.support(d)
    c2 = p + (R1 + delta) * e.normal(p)
    T_w1 = _pose(R_w1, T_w2[:3, :3] @ c2 + T_w2[:3, 3])
    g = _finite_difference_check(e, T_w1, T_w2, V)
    assert abs(g.delta - delta) < 1e-12


def test_sphere_capsule_velocities_by_finite_differences(rng):
    c = Capsule(0.2, 0.4)
    for _ in range(10):
        phi, z = rng.uniform(0, 2 * np.pi), rng.uniform(-0.6, 0.6)
        if abs(abs(z) - 0.4) < 0.05:
            continue  # the seam of cylinder and cap (curvature jumps)
        if abs(z) < 0.4:  # on the cylinder
            p = np.array([0.2 * np.cos(phi), 0.2 * np.sin(phi), z])
        else:  # on a cap
            p = c.support([np.cos(phi), np.sin(phi), np.sign(z)])
        T_w2 = exp6(rng.normal(size=6))
        c2 = p + (R1 + rng.uniform(-0.08, 0.1)) * c.normal(p)
        T_w1 = _pose(exp6(rng.normal(size=6))[:3, :3], T_w2[:3, :3] @ c2 + T_w2[:3, 3])
        _finite_difference_check(c, T_w1, T_w2, rng.normal(size=6))


def test_closed_forms_sphere_plane(rng):
    # PHYSICS.md §5: Δ = ⟨n, c₁ − p₀⟩ − r₁, p₁ = c₁ − r₁n, p₂ = c₁ − ⟨n, c₁ − p₀⟩n (world), and
    # v₂ = −(r₁ + Δ)(ω × N₂) − ΠU, ṗ₁ = −r₁(ω × N₂), Δ̇ = −⟨N₂, U⟩ (frame 1). Tolerance 1e-12.
    for _ in range(50):
        T_w1, T_w2, V = exp6(rng.normal(size=6)), exp6(rng.normal(size=6)), rng.normal(size=6)
        c1, n, p0 = T_w1[:3, 3], T_w2[:3, 2], T_w2[:3, 3]
        g = signed_distance(Sphere(R1), T_w1, Plane(), T_w2)
        assert abs(g.delta - (n @ (c1 - p0) - R1)) < 1e-12
        assert_close(g.point_1, c1 - R1 * n, atol=1e-12)
        assert_close(g.point_2, c1 - (n @ (c1 - p0)) * n, atol=1e-12)
        assert_close(g.normal, n, atol=1e-15)
        assert_close(g.frame[:3, 2], n, atol=1e-15) and assert_close(g.frame[:3, 3], g.point_2, atol=0.0)
        R1w = T_w1[:3, :3]
        N2, P2 = R1w.T @ n, R1w.T @ (g.point_2 - c1)
        v, w = V[:3], V[3:]
        U = np.cross(w, P2) + v
        Pi = np.eye(3) - np.outer(N2, N2)
        cv = contact_velocities(Sphere(R1), T_w1, Plane(), T_w2, V)
        assert abs(cv.delta_dot + N2 @ U) < 1e-12
        assert_close(cv.v2, -(R1 + g.delta) * np.cross(w, N2) - Pi @ U, atol=1e-12)
        assert_close(cv.p1_dot, -R1 * np.cross(w, N2), atol=1e-12)
        cv0 = contact_velocities(Sphere(R1), T_w1, Plane(), T_w2, np.concatenate([v, np.zeros(3)]))
        assert_close(cv0.v2, -Pi @ v, atol=1e-12) and assert_close(cv0.p1_dot, np.zeros(3), atol=1e-12)


def test_sphere_plane_frame_kernel(rng):
    """The kernel on flat poses against the closed forms of PHYSICS.md §5 (1e-12) and the frame of
    :func:`phmassage.lie.split.contact_frame` (1e-15; its basis bitwise: ``tangent_basis``);
    ``signed_distance`` returns the kernel's floats; the unchecked path equals the checked one."""
    from phmassage.contact.kinematics import ContactFrame, plane_distance, sphere_plane_frame
    from phmassage.lie.split import contact_frame, tangent_basis

    for _ in range(50):
        T_w1, T_w2 = exp6(rng.normal(size=6)), exp6(rng.normal(size=6))
        c1, n, p0 = T_w1[:3, 3], T_w2[:3, 2], T_w2[:3, 3]
        H, S = T_w1.ravel().tolist(), T_w2.ravel().tolist()
        f = sphere_plane_frame(H, S, R1)
        assert isinstance(f, ContactFrame) and f.delta == plane_distance(H, S) - R1
        assert abs(f.delta - (n @ (c1 - p0) - R1)) < 1e-12
        assert_close(f.p_c, c1 - (n @ (c1 - p0)) * n, atol=1e-12)
        assert (f.x_c, f.y_c) == tangent_basis(*f.z_c)
        assert_close(f.matrix(), contact_frame(f.p_c, f.z_c), atol=1e-15)  # (it normalizes n)
        assert_close(f.matrix()[:3, :3].T @ f.matrix()[:3, :3], np.eye(3), atol=1e-15)
        g = signed_distance(Sphere(R1), T_w1, Plane(), T_w2)
        assert g.delta == f.delta and np.array_equal(g.frame, f.matrix())
        g2 = signed_distance(Sphere(R1), T_w1, Plane(), T_w2, check=False)
        assert g2.delta == g.delta and np.array_equal(g2.frame, g.frame)


def test_closed_forms_sphere_sphere(rng):
    # PHYSICS.md §5: u = (c₂ − c₁)/|c₂ − c₁|, Δ = |c₂ − c₁| − r₁ − r₂, p₁ = c₁ + r₁u, p₂ = c₂ − r₂u,
    # Δ̇ = ⟨u, ċ₂ − ċ₁⟩. Tolerance 1e-12.
    r2 = 0.25
    for _ in range(50):
        T_w1, T_w2, V = exp6(rng.normal(size=6)), exp6(rng.normal(size=6)), rng.normal(size=6)
        c1, c2 = T_w1[:3, 3], T_w2[:3, 3]
        u = (c2 - c1) / np.linalg.norm(c2 - c1)
        g = signed_distance(Sphere(R1), T_w1, Sphere(r2), T_w2)
        assert abs(g.delta - (np.linalg.norm(c2 - c1) - R1 - r2)) < 1e-12
        assert_close(g.point_1, c1 + R1 * u, atol=1e-12)
        assert_close(g.point_2, c2 - r2 * u, atol=1e-12)
        assert_close(g.normal, -u, atol=1e-15)
        # frame 1 fixed: ċ₁ = 0, ċ₂ = ω × c₂ + v in frame 1
        c2_1 = T_w1[:3, :3].T @ (c2 - c1)
        c2_dot = np.cross(V[3:], c2_1) + V[:3]
        cv = contact_velocities(Sphere(R1), T_w1, Sphere(r2), T_w2, V)
        assert abs(cv.delta_dot - (c2_1 / np.linalg.norm(c2_1)) @ c2_dot) < 1e-12


def test_general_path_agrees_with_the_closed_forms(rng):
    # An Ellipsoid with equal semi-axes takes the general closest-point path.
    for _ in range(20):
        T_w1, T_w2 = exp6(rng.normal(size=6)), exp6(rng.normal(size=6))
        a = signed_distance(Sphere(R1), T_w1, Sphere(0.3), T_w2)
        b = signed_distance(Sphere(R1), T_w1, Ellipsoid((0.3, 0.3, 0.3)), T_w2)
        for name in ("point_1", "point_2", "normal", "frame", "p1", "p2", "n1", "n2"):
            assert_close(getattr(a, name), getattr(b, name), atol=1e-12, what=name)
        assert abs(a.delta - b.delta) < 1e-12
        # local quantities are consistent with the world ones
        assert_close(T_w1[:3, :3] @ a.p1 + T_w1[:3, 3], a.point_1, atol=1e-14)
        assert_close(T_w2[:3, :3] @ a.p2 + T_w2[:3, 3], a.point_2, atol=1e-14)
        assert_close(a.n1, -(T_w1[:3, :3].T @ a.normal), atol=1e-15)


def test_relative_twist_by_finite_differences(rng):
    # T_wi(t) = exp(tV̂_i) T_wi: (Ṫ_12 T_12⁻¹)^∨ = relative_twist; central differences, h = 1e-6.
    T_w1, T_w2 = exp6(rng.normal(size=6)), exp6(rng.normal(size=6))
    V1, V2 = rng.normal(size=6), rng.normal(size=6)
    T12 = lambda t: inverse(exp6(t * V1) @ T_w1) @ exp6(t * V2) @ T_w2
    h = 1e-6
    dT = (T12(h) - T12(-h)) / (2 * h)
    assert_close(hat6(relative_twist(T_w1, V1, V2)), dT @ inverse(T12(0.0)), atol=1e-8)


def test_errors_name_the_argument():
    head, T = Sphere(R1), np.eye(4)
    bad = np.eye(4)
    bad[:3, :3] *= 1.01
    with pytest.raises(ParameterError, match="`T_w1`"):
        signed_distance(head, bad, Plane(), T)
    last = np.eye(4)
    last[3, 2] = 0.5
    with pytest.raises(ParameterError, match="`T_w2`"):
        signed_distance(head, T, Plane(), last)
    with pytest.raises(ParameterError, match="`T_w2`"):
        signed_distance(head, T, Plane(), np.eye(3))
    with pytest.raises(ParameterError, match="`surface_1`"):
        signed_distance(Plane(), T, Plane(), T)
    with pytest.raises(ParameterError, match="`surface_2`"):
        signed_distance(head, T, "floor", T)
    with pytest.raises(ParameterError, match="`V`"):
        contact_velocities(head, T, Plane(), T, np.zeros(3))
    with pytest.raises(ParameterError, match="`geometry`"):
        contact_velocities(head, T, Plane(), T, np.zeros(6), geometry=1.0)
    with pytest.raises(ParameterError, match="`V_w2`"):
        relative_twist(T, np.zeros(6), np.zeros(7))
    assert isinstance(signed_distance(head, T, Plane(), T), ContactGeometry)
