"""Charts and Montana's contact equations at Δ = 0 (PHYSICS.md §5; Murray–Li–Sastry ch. 5).

Oracles, one per test (named again in each docstring):

1. chart forms: central finite differences of the chart point f(α) and of its Gauss frame, and
   the surfaces' own shape operators (K is the shape operator in the chart frame);
2. closed forms: MLS's sphere chart (M, K, T); sphere rolling on a plane and sphere on sphere,
   both as MLS's hand-reduced rate formulas and as rigid-body closed forms of the contact points
   (PHYSICS.md §5, "Closed forms") mapped through the inverse charts;
3. the Δ ≠ 0 equations at Δ = 0: ``contact_velocities``' ṗ₁, ṗ₂ equal the chart derivatives
   times α̇ for random contact-preserving twists; α̇ and ψ̇ also against central differences of
   the closest points' chart coordinates and contact angle under T_12(t) = exp(tV̂) T_12(0);
4. integration (scipy ``solve_ivp``) of the rates beside the rigid motion of the bodies: the
   contact points from the integrated (α₁, α₂, ψ) stay the bodies' closest points.
"""

from __future__ import annotations

import doctest
import importlib
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from tests.helpers import assert_close, finite_difference_jacobian

from phmassage import ParameterError
from phmassage.contact import (
    AbstractSurface,
    Capsule,
    ClosestPoint,
    Ellipsoid,
    MontanaRates,
    Plane,
    Sphere,
    contact_pose,
    contact_velocities,
    montana_rates,
    relative_twist,
    signed_distance,
)
from phmassage.lie import exp3, exp6, hat3, inverse

montana_module = importlib.import_module("phmassage.contact.montana")
kinematics_module = importlib.import_module("phmassage.contact.kinematics")

R1 = 0.1  # head radius, m
# Chart finite-difference step (chart units: rad, or m for the plane and the capsule's arc length
# s). Truncation ≈ H²/6·|third derivative|: ≲ 2e-11 for f on unit-sized charts, but for the normal
# along s on a capsule cap of radius r = 0.1 m, |∂³n/∂s³| = 1/r³ gives H²/(6r³) ≈ 1.7e-8 (the
# largest measured error); rounding ≈ 1e-16/H ≈ 1e-11 per unit of the differenced vector.
H_CHART = 1e-5
CHART_TOL = 1e-7  # acceptance for M, K, T against differences (measured ≤ 1.7e-8, capsule caps)
EXACT_TOL = 1e-12  # closed forms evaluated in floating point (measured ≲ 1e-14 on O(10) entries)
H_TIME = 1e-6  # time step of the central differences along T_12(t), s
FD_TOL = 1e-7  # acceptance of α̇, ψ̇ against those differences (measured ≤ 6e-10)
CONTACT_TOL = 1e-8  # integrated contact points vs closest points, m (measured ≤ 2e-12 with rtol 1e-12)

# (surface, chart coordinates) samples away from the chart boundaries and the capsule's seams.
CHART_CASES = [
    (Plane(), (0.3, -1.2)),
    (Sphere(0.3), (0.0, 0.0)),
    (Sphere(0.3), (0.9, -2.5)),
    (Sphere(0.3), (-1.2, 3.0)),
    (Ellipsoid((0.4, 0.3, 0.2)), (0.35, 0.7)),
    (Ellipsoid((0.4, 0.3, 0.2)), (-1.1, -2.0)),
    (Ellipsoid((0.3, 0.3, 0.5)), (0.6, 1.0)),  # a spheroid: its chart is orthogonal
    (Capsule(0.1, 0.3), (0.12, 0.4)),  # cylinder
    (Capsule(0.1, 0.3), (0.36, -1.0)),  # upper cap, latitude 0.6
    (Capsule(0.1, 0.3), (-0.42, 2.2)),  # lower cap, latitude −1.2
]


def _orthogonal(surface):
    if isinstance(surface, Ellipsoid):
        return surface.semi_axes[0] == surface.semi_axes[1]
    return True


def _case_id(case):
    return f"{type(case[0]).__name__}-{case[1][0]:+.2f}"


def _psi(F1, R_12, F2):
    """The contact angle ψ from the frames: x₂ = cos ψ x₁ − sin ψ y₁ (frame-1 coordinates)."""
    X2 = R_12 @ F2[:, 0]
    return math.atan2(-float(F1[:, 1] @ X2), float(F1[:, 0] @ X2))


def _wrap(angle):
    return (angle + math.pi) % (2 * math.pi) - math.pi


def _keep_contact(V, point, normal):
    """Remove from V = (v, ω) the normal velocity of body 2's material point at `point`."""
    V = np.array(V, dtype=float)
    U = V[:3] + np.cross(V[3:], point)
    V[:3] -= float(normal @ U) * normal
    return V


def _random_rotation(rng):
    return exp3(rng.uniform(-math.pi, math.pi) * _unit(rng.normal(size=3)))


def _unit(x):
    return x / np.linalg.norm(x)


def _random_pose(rng):
    T = np.eye(4)
    T[:3, :3] = _random_rotation(rng)
    T[:3, 3] = rng.normal(scale=0.5, size=3)
    return T


def test_doctests():
    result = doctest.testmod(montana_module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 0


# ----------------------------------------------------------------------------- 1. chart forms


def chart_form_errors(surface, alpha):
    """Max errors of chart, chart_forms against finite differences and the shape operator."""
    alpha = np.asarray(alpha, dtype=float)
    point, frame = surface.chart(alpha)
    M, K, T = surface.chart_forms(alpha)
    E = frame[:, :2]
    x, y, n = frame.T
    J_f = finite_difference_jacobian(lambda a: surface.chart(a).point, alpha, H_CHART)
    J_n = finite_difference_jacobian(lambda a: surface.chart(a).frame[:, 2], alpha, H_CHART)
    J_x = finite_difference_jacobian(lambda a: surface.chart(a).frame[:, 0], alpha, H_CHART)
    M_inv = np.linalg.inv(M)
    S = surface.shape_operator(point)
    errors = {
        "on surface": abs(surface.closest_point(point).distance),
        "normal = Gauss map": float(np.max(np.abs(n - surface.normal(point)))),
        "frame orthonormal": float(np.max(np.abs(frame.T @ frame - np.eye(3)))),
        "n = x × y": float(np.max(np.abs(np.cross(x, y) - n))),
        "[x y]M = df": float(np.max(np.abs(E @ M - J_f))),
        "MᵀM = first fundamental form": float(np.max(np.abs(M.T @ M - J_f.T @ J_f))),
        "x = f_u/‖f_u‖": float(np.max(np.abs(x - J_f[:, 0] / np.linalg.norm(J_f[:, 0])))),
        "K = [x y]ᵀ dn M⁻¹": float(np.max(np.abs(K - E.T @ J_n @ M_inv))),
        "K = [x y]ᵀ S [x y]": float(np.max(np.abs(K - E.T @ S @ E))),
        "T = yᵀ dx M⁻¹": float(np.max(np.abs(T - y @ J_x @ M_inv))),
        "chart_coordinates ∘ chart": float(
            np.max(np.abs(_wrap_alpha(surface.chart_coordinates(point) - alpha)))
        ),
    }
    if _orthogonal(surface):  # MLS's definitions verbatim
        lengths = np.linalg.norm(J_f, axis=0)
        D_inv = np.diag(1.0 / lengths)
        errors.update(
            {
                "f_u ⟂ f_v": abs(float(J_f[:, 0] @ J_f[:, 1])) / float(lengths @ lengths),
                "M = diag(‖f_u‖, ‖f_v‖)": float(np.max(np.abs(M - np.diag(lengths)))),
                "y = f_v/‖f_v‖": float(np.max(np.abs(y - J_f[:, 1] / lengths[1]))),
                "K (MLS)": float(np.max(np.abs(K - E.T @ J_n @ D_inv))),
                "T (MLS)": float(np.max(np.abs(T - y @ J_x @ D_inv))),
            }
        )
    return errors


def _wrap_alpha(d):
    d = np.array(d, dtype=float)
    d[1] = _wrap(d[1])  # the second coordinate is a longitude on every curved chart
    return d


@pytest.mark.parametrize("case", CHART_CASES, ids=_case_id)
def test_chart_forms_against_finite_differences(case):
    """Oracle: central differences of f(α), n(α), x(α) (step H_CHART) and shape_operator(f(α))."""
    surface, alpha = case
    errors = chart_form_errors(surface, alpha)
    worst = max(errors, key=errors.get)
    assert errors[worst] < CHART_TOL, (worst, errors)


def test_chart_closed_forms():
    """Oracle: MLS ch. 5's sphere chart (M = diag(r, r cos u), K = I/r, T = (0, −tan u/r)), the
    plane's identity chart and the capsule's cylinder and caps (M = diag(1, ρ))."""
    r = 0.3
    for u, v in [(0.0, 0.0), (0.7, -1.9), (-1.3, 2.8)]:
        M, K, T = Sphere(r).chart_forms([u, v])
        assert_close(M, np.diag([r, r * math.cos(u)]), atol=EXACT_TOL, what="sphere M")
        assert_close(K, np.eye(2) / r, atol=EXACT_TOL * 10, what="sphere K")
        assert_close(T, [0.0, -math.tan(u) / r], atol=EXACT_TOL * 10, what="sphere T")
        point, frame = Sphere(r).chart([u, v])
        expected = r * np.array([math.cos(u) * math.cos(v), -math.cos(u) * math.sin(v), math.sin(u)])
        assert_close(point, expected, atol=EXACT_TOL, what="sphere f")
        assert_close(frame[:, 2], point / r, atol=EXACT_TOL, what="outward normal")
    M, K, T = Plane().chart_forms([0.4, -2.0])
    assert M.tolist() == np.eye(2).tolist() and not np.any(K) and not np.any(T)
    assert Plane().chart([0.4, -2.0]).point.tolist() == [0.4, -2.0, 0.0]
    cap = Capsule(0.1, 0.3)
    M, K, T = cap.chart_forms([0.2, 1.0])  # cylinder
    assert_close(M, np.diag([1.0, 0.1]), atol=EXACT_TOL, what="cylinder M")
    assert_close(K, np.diag([0.0, 10.0]), atol=EXACT_TOL * 10, what="cylinder K")
    assert_close(T, [0.0, 0.0], atol=EXACT_TOL, what="cylinder T")
    theta = 0.8
    M, K, T = cap.chart_forms([-(0.3 + 0.1 * theta), 1.0])  # lower cap, latitude −θ
    assert_close(M, np.diag([1.0, 0.1 * math.cos(theta)]), atol=EXACT_TOL, what="cap M")
    assert_close(K, np.eye(2) * 10.0, atol=EXACT_TOL * 10, what="cap K")
    assert_close(T, [0.0, math.tan(theta) / 0.1], atol=EXACT_TOL * 10, what="cap T")


# ----------------------------------------------------------------------------- 2. closed forms


def _sphere_alpha_rate(p, p_dot, r):
    """α̇ of the MLS sphere chart from ṗ: u = asin(z/r), v = atan2(−y, x) differentiated by hand."""
    x, y, z = p
    u = math.asin(z / r)
    return np.array([p_dot[2] / (r * math.cos(u)), (y * p_dot[0] - x * p_dot[1]) / (x * x + y * y)])


def _random_contact(rng, surface_2, lat=1.2):
    alpha_1 = np.array([rng.uniform(-lat, lat), rng.uniform(-math.pi, math.pi)])
    if isinstance(surface_2, Plane):
        alpha_2 = rng.uniform(-1.0, 1.0, size=2)
    elif isinstance(surface_2, Capsule):
        h, r = surface_2.half_length, surface_2.radius
        s = rng.choice(
            [rng.uniform(-0.9 * h, 0.9 * h), math.copysign(h + r * rng.uniform(0.1, 1.2), rng.normal())]
        )
        alpha_2 = np.array([s, rng.uniform(-math.pi, math.pi)])
    else:
        alpha_2 = np.array([rng.uniform(-lat, lat), rng.uniform(-math.pi, math.pi)])
    return alpha_1, alpha_2, rng.uniform(-math.pi, math.pi)


def test_sphere_rolling_on_plane_closed_form(rng):
    """Oracles: MLS ch. 5's example (sphere of radius ρ on a plane): u̇₁ = −ω_My,
    v̇₁ = ω_Mx / cos u₁, α̇₂ = R_ψ(ρ[−ω_My; ω_Mx] + [v_Mx; v_My]), ψ̇ = ω_Mz − ω_Mx tan u₁; and the
    rigid-body closed forms with the plane as the world: p₂ = c − ρe_z, ṗ₂ = ċ; p₁ = −ρR_w1ᵀe_z,
    ṗ₁ = ρR_w1ᵀ(ω × e_z), mapped through the inverse sphere chart."""
    head, plane = Sphere(R1), Plane()
    for _ in range(20):
        alpha_1, alpha_2, psi = _random_contact(rng, plane)
        T_w1 = inverse(contact_pose(head, alpha_1, plane, alpha_2, psi))  # frame 2 = world
        c = T_w1[:3, 3]
        omega = rng.normal(size=3)  # world angular velocity of the head, rad/s
        c_dot = np.array([*rng.normal(scale=0.2, size=2), 0.0])  # rolling, sliding: contact kept
        V = relative_twist(T_w1, np.concatenate([c_dot - np.cross(omega, c), omega]), np.zeros(6))
        rates = montana_rates(head, alpha_1, plane, alpha_2, psi, V)
        v_M, w_M = rates.twist[:3], rates.twist[3:]
        u1 = alpha_1[0]
        c_psi, s_psi = math.cos(psi), math.sin(psi)
        R_psi = np.array([[c_psi, -s_psi], [-s_psi, -c_psi]])
        assert abs(v_M[2]) < EXACT_TOL
        assert_close(
            rates.alpha_dot_1, [-w_M[1], w_M[0] / math.cos(u1)], atol=EXACT_TOL * 10, what="α̇₁ (MLS)"
        )
        mls_2 = R_psi @ (R1 * np.array([-w_M[1], w_M[0]]) + v_M[:2])
        assert_close(rates.alpha_dot_2, mls_2, atol=EXACT_TOL, what="α̇₂ (MLS)")
        assert abs(rates.psi_dot - (w_M[2] - w_M[0] * math.tan(u1))) < EXACT_TOL * 10
        # rigid-body closed forms, independent of the charts' forms
        R_w1 = T_w1[:3, :3]
        p1 = -R1 * (R_w1.T @ np.array([0.0, 0.0, 1.0]))
        p1_dot = R1 * (R_w1.T @ np.cross(omega, [0.0, 0.0, 1.0]))
        assert_close(head.chart(alpha_1).point, p1, atol=EXACT_TOL, what="p₁")
        assert_close(rates.alpha_dot_1, _sphere_alpha_rate(p1, p1_dot, R1), atol=1e-11, what="α̇₁ (rigid)")
        assert_close(rates.alpha_dot_2, c_dot[:2], atol=EXACT_TOL, what="α̇₂ = ċ (rigid)")
    # pure rolling about the world y axis at Ω: the plane point advances ρΩ per second along x
    Omega = 2.0
    T_w1 = inverse(contact_pose(head, [0.3, 0.5], plane, [0.0, 0.0], 0.4))
    c = T_w1[:3, 3]
    omega = np.array([0.0, Omega, 0.0])
    c_dot = R1 * np.cross(omega, [0.0, 0.0, 1.0])  # no slip: ċ + ω × (−ρe_z) = 0
    V = relative_twist(T_w1, np.concatenate([c_dot - np.cross(omega, c), omega]), np.zeros(6))
    rates = montana_rates(head, [0.3, 0.5], plane, [0.0, 0.0], 0.4, V)
    assert_close(rates.alpha_dot_2, [R1 * Omega, 0.0], atol=EXACT_TOL, what="rolling distance")
    assert_close(rates.twist[:3], np.zeros(3), atol=EXACT_TOL, what="no slip: v_M = 0")
    assert_close(np.linalg.norm(rates.alpha_dot_1 * [1.0, math.cos(0.3)]), Omega, atol=EXACT_TOL)


def test_sphere_on_sphere_closed_form(rng):
    """Oracles: K₁ + K̃₂ = (1/ρ₁ + 1/ρ₂)I gives α̇₁ = M₁⁻¹k([−ω_My; ω_Mx] − v_Mt/ρ₂),
    α̇₂ = M₂⁻¹R_ψk([−ω_My; ω_Mx] + v_Mt/ρ₁), k = ρ₁ρ₂/(ρ₁ + ρ₂), ψ̇ = ω_Mz − sin u₁ v̇₁ − sin u₂ v̇₂;
    and PHYSICS.md §5's closed form p₁ = ρ₁u, p₂ = c₂ − ρ₂u with u = c₂/|c₂| (frame 1) under
    ċ₂ = ω × c₂ + v, mapped through the inverse sphere charts."""
    r2 = 0.25
    head, ball = Sphere(R1), Sphere(r2)
    k = R1 * r2 / (R1 + r2)
    for _ in range(20):
        alpha_1, alpha_2, psi = _random_contact(rng, ball)
        T_12 = contact_pose(head, alpha_1, ball, alpha_2, psi)
        p1, F1 = head.chart(alpha_1)
        V = _keep_contact(rng.normal(size=6), p1, F1[:, 2])
        rates = montana_rates(head, alpha_1, ball, alpha_2, psi, V)
        v_t, w = rates.twist[:2], rates.twist[3:]
        c_psi, s_psi = math.cos(psi), math.sin(psi)
        R_psi = np.array([[c_psi, -s_psi], [-s_psi, -c_psi]])
        M1 = np.diag([R1, R1 * math.cos(alpha_1[0])])
        M2 = np.diag([r2, r2 * math.cos(alpha_2[0])])
        rot = np.array([-w[1], w[0]])
        a1 = np.linalg.solve(M1, k * (rot - v_t / r2))
        a2 = np.linalg.solve(M2, R_psi @ (k * (rot + v_t / R1)))
        assert_close(rates.alpha_dot_1, a1, rtol=1e-12, atol=EXACT_TOL, what="α̇₁")
        assert_close(rates.alpha_dot_2, a2, rtol=1e-12, atol=EXACT_TOL, what="α̇₂")
        psi_dot = w[2] - math.sin(alpha_1[0]) * a1[1] - math.sin(alpha_2[0]) * a2[1]
        assert abs(rates.psi_dot - psi_dot) < 1e-11
        # rigid-body closed forms of the contact points
        c2, R_12 = T_12[:3, 3], T_12[:3, :3]
        dist = np.linalg.norm(c2)
        assert abs(dist - R1 - r2) < EXACT_TOL
        u = c2 / dist
        u_dot = (np.eye(3) - np.outer(u, u)) @ (np.cross(V[3:], c2) + V[:3]) / dist
        p2 = -r2 * (R_12.T @ u)
        p2_dot = r2 * (R_12.T @ (np.cross(V[3:], u) - u_dot))
        assert_close(
            _sphere_alpha_rate(R1 * u, R1 * u_dot, R1), rates.alpha_dot_1, atol=1e-10, what="α̇₁ rigid"
        )
        assert_close(_sphere_alpha_rate(p2, p2_dot, r2), rates.alpha_dot_2, atol=1e-10, what="α̇₂ rigid")


# ------------------------------------------------------------ 3. the Δ ≠ 0 equations at Δ = 0

SURFACES_2 = [Plane(), Sphere(0.3), Ellipsoid((0.4, 0.3, 0.2)), Capsule(0.15, 0.2)]


def consistency_errors(rng, surface_2):
    """Max errors of montana_rates against contact_velocities and time differences (oracle 3)."""
    head = Sphere(R1)
    alpha_1, alpha_2, psi = _random_contact(rng, surface_2)
    T_12 = contact_pose(head, alpha_1, surface_2, alpha_2, psi)
    T_w1 = _random_pose(rng)
    T_w2 = T_w1 @ T_12
    p1, F1 = head.chart(alpha_1)
    V = _keep_contact(rng.normal(size=6), p1, F1[:, 2])
    rates = montana_rates(head, alpha_1, surface_2, alpha_2, psi, V)
    g = signed_distance(head, T_w1, surface_2, T_w2)
    cv = contact_velocities(head, T_w1, surface_2, T_w2, V, geometry=g)
    J_1 = finite_difference_jacobian(lambda a: head.chart(a).point, alpha_1, H_CHART)
    J_2 = finite_difference_jacobian(lambda a: surface_2.chart(a).point, alpha_2, H_CHART)
    M_1 = head.chart_forms(alpha_1).M
    F2 = surface_2.chart(alpha_2).frame
    M_2 = surface_2.chart_forms(alpha_2).M

    def coordinates(t):
        T = exp6(t * V) @ T_12
        gt = signed_distance(head, np.eye(4), surface_2, T)
        a1, a2 = head.chart_coordinates(gt.p1), surface_2.chart_coordinates(gt.p2)
        angle = _psi(head.chart(a1).frame, T[:3, :3], surface_2.chart(a2).frame)
        return a1, a2, angle

    (a1p, a2p, sp), (a1m, a2m, sm) = coordinates(H_TIME), coordinates(-H_TIME)
    return {
        "Δ": abs(g.delta),
        "Δ̇": abs(cv.delta_dot),
        "ṗ₁ = df₁ α̇₁": float(np.max(np.abs(J_1 @ rates.alpha_dot_1 - cv.p1_dot))),
        "ṗ₂ = df₂ α̇₂": float(np.max(np.abs(J_2 @ rates.alpha_dot_2 - cv.p2_dot))),
        "ṗ₁ = [x₁ y₁]M₁α̇₁": float(np.max(np.abs(F1[:, :2] @ M_1 @ rates.alpha_dot_1 - cv.p1_dot))),
        "ṗ₂ = [x₂ y₂]M₂α̇₂": float(np.max(np.abs(F2[:, :2] @ M_2 @ rates.alpha_dot_2 - cv.p2_dot))),
        "α̇₁ (time differences)": float(
            np.max(np.abs(_wrap_alpha(a1p - a1m) / (2 * H_TIME) - rates.alpha_dot_1))
        ),
        "α̇₂ (time differences)": float(
            np.max(np.abs(_wrap_alpha(a2p - a2m) / (2 * H_TIME) - rates.alpha_dot_2))
        ),
        "ψ̇ (time differences)": abs(_wrap(sp - sm) / (2 * H_TIME) - rates.psi_dot),
        "ψ at t = 0": abs(_wrap(_psi(F1, T_12[:3, :3], F2) - psi)),
    }


@pytest.mark.parametrize("surface_2", SURFACES_2, ids=lambda s: type(s).__name__)
def test_consistency_with_contact_velocities(rng, surface_2):
    """Oracle: contact_velocities (Δ ≠ 0 equations) at Δ = 0 for random contact-preserving twists:
    ṗ₁ = (∂f₁/∂α₁)α̇₁ and ṗ₂ = (∂f₂/∂α₂)α̇₂ with the chart derivatives by central differences; and
    α̇, ψ̇ against central differences of the closest points' chart coordinates and of ψ along
    T_12(t) = exp(tV̂)T_12(0)."""
    for _ in range(15):
        errors = consistency_errors(rng, surface_2)
        worst = max(errors, key=errors.get)
        assert errors[worst] < FD_TOL, (worst, errors)


# ----------------------------------------------------------------------------- 4. integration


def rolling_on_plane_errors(*, sliding: bool):
    """Integrate Montana's rates for a head rolling (and, if `sliding`, sliding and spinning) on the
    floor under a closed-form world motion; return the max contact-point and angle errors."""
    head, plane = Sphere(R1), Plane()
    alpha_1_0, alpha_2_0, psi_0 = np.array([0.2, -0.4]), np.array([0.05, -0.1]), 0.7
    T_w1_0 = inverse(contact_pose(head, alpha_1_0, plane, alpha_2_0, psi_0))  # floor = world
    R_0, c_0 = T_w1_0[:3, :3], T_w1_0[:3, 3]
    omega = np.array([0.6, -0.5, 0.8 if sliding else 0.0])  # world angular velocity, rad/s
    e_z = np.array([0.0, 0.0, 1.0])

    def centre(t):  # c(t) and ċ(t): at height ρ; rolling without slip unless `sliding`
        roll = R1 * np.cross(omega, e_z)
        if not sliding:
            return c_0 + t * roll, roll
        wobble = np.array([0.03 * math.sin(3.0 * t), -0.02 * (1.0 - math.cos(2.0 * t)), 0.0])
        wobble_dot = np.array([0.09 * math.cos(3.0 * t), -0.04 * math.sin(2.0 * t), 0.0])
        return c_0 + t * (roll + [0.04, 0.01, 0.0]) + wobble, roll + [0.04, 0.01, 0.0] + wobble_dot

    def pose(t):
        T = np.eye(4)
        T[:3, :3] = exp3(t * omega) @ R_0
        T[:3, 3] = centre(t)[0]
        return T

    def rhs(t, y):
        T_w1 = pose(t)
        c, c_dot = centre(t)
        V = relative_twist(T_w1, np.concatenate([c_dot - np.cross(omega, c), omega]), np.zeros(6))
        # the solver's trial stages sit off the trajectory by the local error, where V's normal
        # velocity at the (trial) contact is not exactly zero: skip that check inside the RHS
        r = montana_rates(head, y[0:2], plane, y[2:4], y[4], V, normal_tol=math.inf)
        return np.concatenate([r.alpha_dot_1, r.alpha_dot_2, [r.psi_dot]])

    times = np.linspace(0.0, 1.0, 11)
    y0 = np.concatenate([alpha_1_0, alpha_2_0, [psi_0]])
    sol = solve_ivp(rhs, (0.0, 1.0), y0, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=times)
    assert sol.success, sol.message
    return _compare_with_closest_points(head, plane, sol, lambda t, _: pose(t), np.eye(4))


def _compare_with_closest_points(surface_1, surface_2, sol, pose_1, T_w2):
    """Max errors between the integrated contact coordinates and the bodies' closest points."""
    errors = {"p₁ (m)": 0.0, "p₂ (m)": 0.0, "ψ (rad)": 0.0, "T_12": 0.0, "Δ (m)": 0.0, "max |u₁|": 0.0}
    for t, y in zip(sol.t, sol.y.T):
        T_w1 = pose_1(t, y)
        T_12 = inverse(T_w1) @ T_w2
        g = signed_distance(surface_1, T_w1, surface_2, T_w2)
        p1, F1 = surface_1.chart(y[0:2])
        p2, F2 = surface_2.chart(y[2:4])
        F1_true = surface_1.chart(surface_1.chart_coordinates(g.p1)).frame
        F2_true = surface_2.chart(surface_2.chart_coordinates(g.p2)).frame
        T_montana = contact_pose(surface_1, y[0:2], surface_2, y[2:4], y[4])
        errors["p₁ (m)"] = max(errors["p₁ (m)"], float(np.max(np.abs(p1 - g.p1))))
        errors["p₂ (m)"] = max(errors["p₂ (m)"], float(np.max(np.abs(p2 - g.p2))))
        errors["ψ (rad)"] = max(errors["ψ (rad)"], abs(_wrap(_psi(F1_true, T_12[:3, :3], F2_true) - y[4])))
        errors["T_12"] = max(errors["T_12"], float(np.max(np.abs(T_montana - T_12))))
        errors["Δ (m)"] = max(errors["Δ (m)"], abs(g.delta))
        errors["max |u₁|"] = max(errors["max |u₁|"], abs(float(y[0])))
    return errors


@pytest.mark.parametrize("sliding", [False, True], ids=["rolling", "sliding-spinning"])
def test_integrated_rolling_sphere_on_plane_stays_in_contact(sliding):
    """Oracle: signed_distance's closest points of the moved head (closed-form world motion, floor
    fixed) against the contact points f₁(α₁(t)), f₂(α₂(t)) and ψ(t) integrated by solve_ivp
    (DOP853, rtol 1e-12) from Montana's rates over 1 s; also T_12 = contact_pose(α₁, α₂, ψ)."""
    errors = rolling_on_plane_errors(sliding=sliding)
    assert errors.pop("max |u₁|") < 1.3  # the contact stayed inside the head's chart
    worst = max(errors, key=errors.get)
    assert errors[worst] < CONTACT_TOL, (worst, errors)


def integrated_general_errors(surface_1, surface_2, alpha_2_0=(0.25, -0.6)):
    """Integrate the relative pose T_12 (Ṫ = V̂T, V kept contact-preserving by the closest points
    of the pose) together with Montana's rates; compare the two at the save points. Returns the
    max errors and the solution."""
    head_is_sphere = isinstance(surface_1, Sphere)

    def geometry(T_12):
        """Contact point P (frame 1) and common normal N₂ of the pose, without any chart."""
        if head_is_sphere:  # unchecked: the solver's trial poses are not exactly rigid
            g = kinematics_module.signed_distance(surface_1, np.eye(4), surface_2, T_12, check=False)
            return g.point_2, g.normal
        N2 = T_12[:3, 2]  # surface_2 is then the floor: n₂ = e_z
        return surface_1.support(-N2), N2

    def twist(t, T_12):
        raw = np.array([0.04, -0.03 * math.cos(t), 0.02, 0.5 * math.sin(2.0 * t), -0.7, 0.4 * math.cos(t)])
        P, N2 = geometry(T_12)
        return _keep_contact(raw, P, N2)

    def rhs(t, y):
        T_12 = np.eye(4)
        T_12[:3, :3] = y[:9].reshape(3, 3)
        T_12[:3, 3] = y[9:12]
        V = twist(t, T_12)
        T_dot = np.zeros((4, 4))
        T_dot[:3, :3] = hat3(V[3:])
        T_dot[:3, 3] = V[:3]
        T_dot = T_dot @ T_12
        r = montana_rates(surface_1, y[12:14], surface_2, y[14:16], y[16], V, normal_tol=math.inf)
        return np.concatenate(
            [T_dot[:3, :3].ravel(), T_dot[:3, 3], r.alpha_dot_1, r.alpha_dot_2, [r.psi_dot]]
        )

    alpha_1_0, alpha_2_0, psi_0 = np.array([0.15, 0.3]), np.array(alpha_2_0, dtype=float), -0.9
    T_0 = contact_pose(surface_1, alpha_1_0, surface_2, alpha_2_0, psi_0)
    y0 = np.concatenate([T_0[:3, :3].ravel(), T_0[:3, 3], alpha_1_0, alpha_2_0, [psi_0]])
    times = np.linspace(0.0, 1.0, 6)
    sol = solve_ivp(rhs, (0.0, 1.0), y0, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=times)
    assert sol.success, sol.message
    errors = {"p₁ (m)": 0.0, "p₂ (m)": 0.0, "T_12": 0.0, "Δ (m)": 0.0, "RᵀR − I": 0.0}
    for y in sol.y.T:
        T_12 = np.eye(4)
        T_12[:3, :3] = y[:9].reshape(3, 3)
        T_12[:3, 3] = y[9:12]
        if head_is_sphere:
            g = signed_distance(surface_1, np.eye(4), surface_2, T_12)
            p1_true, p2_true, delta = g.p1, g.p2, g.delta
        else:  # the ellipsoid head's closest point to the floor, and its foot on the floor
            p1_true, _ = geometry(T_12)
            foot = (inverse(T_12) @ np.append(p1_true, 1.0))[:3]
            delta = float(foot[2])
            p2_true = np.array([foot[0], foot[1], 0.0])
        p1 = surface_1.chart(y[12:14]).point
        p2 = surface_2.chart(y[14:16]).point
        T_montana = contact_pose(surface_1, y[12:14], surface_2, y[14:16], y[16])
        errors["p₁ (m)"] = max(errors["p₁ (m)"], float(np.max(np.abs(p1 - p1_true))))
        errors["p₂ (m)"] = max(errors["p₂ (m)"], float(np.max(np.abs(p2 - p2_true))))
        errors["T_12"] = max(errors["T_12"], float(np.max(np.abs(T_montana - T_12))))
        errors["Δ (m)"] = max(errors["Δ (m)"], abs(delta))
        errors["RᵀR − I"] = max(
            errors["RᵀR − I"], float(np.max(np.abs(T_12[:3, :3].T @ T_12[:3, :3] - np.eye(3))))
        )
    return errors, sol


@pytest.mark.parametrize(
    "surface_1, surface_2, alpha_2_0",
    [
        (Sphere(R1), Ellipsoid((0.4, 0.3, 0.2)), (0.25, -0.6)),
        (Sphere(R1), Capsule(0.15, 0.2), (0.205, -0.6)),  # starts on the cap, crosses onto the cylinder
        (Ellipsoid((0.12, 0.08, 0.05)), Plane(), (0.25, -0.6)),
    ],
    ids=["sphere-ellipsoid", "sphere-capsule", "ellipsoid-plane"],
)
def test_integrated_rates_follow_the_rigid_motion(surface_1, surface_2, alpha_2_0):
    """Oracle: the relative pose integrated from Ṫ_12 = V̂T_12 (V made contact-preserving with the
    pose's own closest points: signed_distance, or the support point of the ellipsoid head on the
    floor) against contact_pose and the chart points of the integrated (α₁, α₂, ψ) (DOP853,
    rtol 1e-12, 1 s); non-orthogonal charts (the ellipsoid) on either body, and the capsule's seam
    (K₂ jumps there) crossed."""
    errors, sol = integrated_general_errors(surface_1, surface_2, alpha_2_0)
    if isinstance(surface_2, Capsule):
        assert sol.y[14, -1] < surface_2.half_length < sol.y[14, 0]
    worst = max(errors, key=errors.get)
    assert errors[worst] < CONTACT_TOL, (worst, errors)


# ----------------------------------------------------------------------------- errors


class _Uncharted(AbstractSurface):
    """A unit sphere without a chart (tests only)."""

    def _closest_point(self, x):
        return Sphere(1.0)._closest_point(x)

    def _normal(self, p):
        return Sphere(1.0)._normal(p)

    def _shape_operator(self, p):
        return Sphere(1.0)._shape_operator(p)

    def _support(self, d):
        return Sphere(1.0)._support(d)


def test_errors_name_the_argument():
    """Oracle: the documented ParameterError messages (STYLE.md §5) name the bad argument."""
    head, plane = Sphere(R1), Plane()
    ok = dict(surface_1=head, alpha_1=[0.1, 0.2], surface_2=plane, alpha_2=[0.0, 0.0], psi=0.3)
    p1, F1 = head.chart([0.1, 0.2])
    V = _keep_contact([0.1, 0.2, 0.3, 0.4, 0.5, 0.6], p1, F1[:, 2])
    assert isinstance(montana_rates(**ok, V=V), MontanaRates)
    bad = [
        ({"surface_1": _Uncharted()}, "`surface_1`"),
        ({"surface_2": "plane"}, "`surface_2`"),
        ({"alpha_1": [0.1, 0.2, 0.3]}, "`alpha_1`"),
        ({"alpha_1": [math.pi / 2, 0.0]}, "`alpha_1`"),  # the pole: singular
        ({"alpha_1": [2.0, 0.0]}, "`alpha_1`"),  # beyond the pole: the chart's normal points inwards
        ({"alpha_2": [float("nan"), 0.0]}, "`alpha_2`"),
        ({"psi": float("inf")}, "`psi`"),
        ({"psi": "north"}, "`psi`"),
    ]
    for change, name in bad:
        with pytest.raises(ParameterError, match=name):
            montana_rates(**{**ok, **change}, V=V)
        with pytest.raises(ParameterError, match=name):
            contact_pose(**{**ok, **change})
    with pytest.raises(ParameterError, match="`V`"):
        montana_rates(**ok, V=V[:5])
    lifting = V + np.concatenate([F1[:, 2], np.zeros(3)]) * 1e-3  # separates at 1 mm/s
    with pytest.raises(ParameterError, match="`V` must keep the bodies in contact"):
        montana_rates(**ok, V=lifting)
    assert isinstance(montana_rates(**ok, V=lifting, normal_tol=math.inf), MontanaRates)
    for tol in (-1.0, "tight", float("nan")):
        with pytest.raises(ParameterError, match="`normal_tol`"):
            montana_rates(**ok, V=V, normal_tol=tol)
    with pytest.raises(ParameterError, match="K₁ \\+ K̃₂ is singular"):
        montana_rates(plane, [0.0, 0.0], plane, [1.0, 2.0], 0.0, np.zeros(6))
    with pytest.raises(TypeError):
        montana_rates(**ok, V=V, tolerance=1e-3)


def test_chart_errors():
    """Oracle: the documented errors of chart, chart_forms and chart_coordinates."""
    s = Sphere(0.5)
    for method in (s.chart, s.chart_forms):
        with pytest.raises(ParameterError, match="`alpha`"):
            method([0.1])
        with pytest.raises(ParameterError, match="`alpha` must lie inside the chart of Sphere"):
            method([-math.pi / 2, 1.0])
    with pytest.raises(ParameterError, match="`p` must be a point of the surface"):
        s.chart_coordinates([0.0, 0.0, 0.6])
    with pytest.raises(ParameterError, match="`p` .* singular point"):
        s.chart_coordinates([0.0, 0.0, 0.5])
    with pytest.raises(ParameterError, match="`tol`"):
        s.chart_coordinates([0.5, 0.0, 0.0], tol=-1.0)
    with pytest.raises(ParameterError, match="`alpha` must lie inside the chart of Capsule"):
        Capsule(0.1, 0.3).chart([0.3 + 0.1 * math.pi / 2 + 1e-3, 0.0])
    with pytest.raises(ParameterError, match="`p` .* singular point"):
        Ellipsoid((0.4, 0.3, 0.2)).chart_coordinates([0.0, 0.0, -0.2])
    blob = _Uncharted()
    assert not blob.has_chart and all(x.has_chart for x in (Plane(), s, Ellipsoid((1, 2, 3)), Capsule(1, 1)))
    for call in (lambda: blob.chart([0.0, 0.0]), lambda: blob.chart_forms([0.0, 0.0])):
        with pytest.raises(NotImplementedError, match="no chart"):
            call()
    with pytest.raises(NotImplementedError, match="no chart"):
        blob.chart_coordinates([1.0, 0.0, 0.0])
    assert isinstance(blob.closest_point([2.0, 0.0, 0.0]), ClosestPoint)  # the rest still works
