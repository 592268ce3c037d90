"""se(3) = R_xy ⊕ (se(2) × ℝ_z), contact frames and SE(2)×ℝ (PHYSICS.md §6).

Oracles: the SE(3) adjoint restricted by P, finite differences of the group matrix, the power identity.
"""

from __future__ import annotations

import doctest
import importlib
import math

import numpy as np
import pytest
from tests.helpers import assert_close, finite_difference_gradient

from phmassage import ParameterError
from phmassage.lie import (
    CONTACT_PROJECTION,
    ROLLING_PROJECTION,
    adjoint,
    contact_frame,
    inverse,
    lift,
    se2r_adjoint,
    se2r_body_velocity,
    se2r_coordinates,
    se2r_hat,
    se2r_left_fields,
    se2r_left_rate,
    se2r_matrix,
    se2r_right_fields,
    se2r_right_rate,
    split,
)

P = CONTACT_PROJECTION
# `phmassage.lie.split` is the function (re-exported); the module is reached through sys.modules.
split_module = importlib.import_module("phmassage.lie.split")


def test_doctests():
    result = doctest.testmod(split_module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 0


def test_projections():
    assert P.tolist() == np.eye(6)[[0, 1, 2, 5]].tolist()
    assert ROLLING_PROJECTION.tolist() == np.eye(6)[[3, 4]].tolist()
    stacked = np.vstack([P, ROLLING_PROJECTION])
    assert_close(stacked.T @ stacked, np.eye(6), atol=0.0)  # a permutation: the split is a direct sum
    with pytest.raises(ValueError):
        P[0, 0] = 2.0  # read-only constants


def test_split_lift(rng):
    V = rng.normal(size=6)
    xi, r = split(V)
    assert xi.tolist() == (P @ V).tolist() and r.tolist() == (ROLLING_PROJECTION @ V).tolist()
    assert lift(xi, r).tolist() == V.tolist()
    assert lift(xi).tolist() == (P.T @ xi).tolist()


def test_contact_frame(rng):
    for _ in range(50):
        p, n = rng.normal(size=3), rng.normal(size=3)
        T = contact_frame(p, n)
        R = T[:3, :3]
        assert_close(R.T @ R, np.eye(3), atol=1e-15)
        assert abs(np.linalg.det(R) - 1.0) < 1e-15
        assert_close(R[:, 2], n / np.linalg.norm(n), atol=1e-16)
        assert T[:3, 3].tolist() == p.tolist() and T[3].tolist() == [0.0, 0.0, 0.0, 1.0]
        t = rng.normal(size=3)
        T = contact_frame(p, n, tangent=t)
        x = t - (t @ n) * n / (n @ n)
        assert_close(T[:3, 0], x / np.linalg.norm(x), atol=4e-15)  # two roundings of the projection
        assert abs(np.linalg.det(T[:3, :3]) - 1.0) < 1e-15
    # the upward normal gives the world axes (deterministic and smooth near +z)
    assert_close(contact_frame(np.zeros(3), [0.0, 0.0, 1.0])[:3, :3], np.eye(3), atol=0.0)
    T0 = contact_frame(np.zeros(3), [0.0, 0.0, 1.0])
    T1 = contact_frame(np.zeros(3), [1e-7, -1e-7, 1.0])
    assert np.max(np.abs(T1 - T0)) < 2e-7
    # the other chart (n_z ≤ −1/2) is also a right-handed frame with z = n
    T = contact_frame(np.zeros(3), [0.0, 0.0, -1.0])
    assert_close(T[:3, 2], [0.0, 0.0, -1.0], atol=0.0)
    assert abs(np.linalg.det(T[:3, :3]) - 1.0) < 1e-15


def test_contact_frame_errors():
    with pytest.raises(ParameterError, match="`normal`"):
        contact_frame(np.zeros(3), np.zeros(3))
    with pytest.raises(ParameterError, match="`normal`"):
        contact_frame(np.zeros(3), [1.0, 0.0])
    with pytest.raises(ParameterError, match="`point`"):
        contact_frame([0.0, np.inf, 0.0], [0.0, 0.0, 1.0])
    with pytest.raises(ParameterError, match="`tangent`"):
        contact_frame(np.zeros(3), [0.0, 0.0, 1.0], tangent=[0.0, 0.0, 3.0])


def _random_g(rng):
    g = rng.normal(size=4)
    g[3] = rng.uniform(-math.pi, math.pi)
    return g


def test_se2r_matrix_coordinates(rng):
    for _ in range(20):
        g = _random_g(rng)
        G = se2r_matrix(g)
        assert_close(se2r_coordinates(G), g, atol=1e-15)
        assert_close(G, se2r_matrix(se2r_coordinates(G)), atol=1e-15)
    G = np.eye(4)
    G[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # about x
    with pytest.raises(ParameterError, match="`G`"):
        se2r_coordinates(G)
    with pytest.raises(ParameterError, match="`g`"):
        se2r_matrix([1.0, 2.0, 3.0])
    with pytest.raises(ParameterError, match="`xi`"):
        se2r_right_rate(np.zeros(4), np.zeros(6))


def test_se2r_adjoint_is_the_restricted_se3_adjoint(rng):
    for _ in range(20):
        g, xi = _random_g(rng), rng.normal(size=4)
        G = se2r_matrix(g)
        Ad = se2r_adjoint(g)
        assert_close(Ad, P @ adjoint(G) @ P.T, atol=1e-15)
        assert_close(se2r_hat(Ad @ xi), G @ se2r_hat(xi) @ inverse(G), atol=1e-14)
        g2 = _random_g(rng)
        assert_close(
            se2r_adjoint(se2r_coordinates(G @ se2r_matrix(g2))), Ad @ se2r_adjoint(g2), atol=1e-13
        )  # homomorphism


def test_right_and_left_rates_by_finite_differences(rng):
    # Ġ from ξ̂G equals the matrix derivative along ġ; central differences, h = 1e-6 (error ~1e-11).
    h = 1e-6
    for _ in range(20):
        g, xi = _random_g(rng), rng.normal(size=4)
        gdot = se2r_right_rate(g, xi)
        assert_close(gdot, [xi[0] - xi[3] * g[1], xi[1] + xi[3] * g[0], xi[2], xi[3]], atol=1e-15)
        dG = (se2r_matrix(g + h * gdot) - se2r_matrix(g - h * gdot)) / (2 * h)
        G = se2r_matrix(g)
        assert_close(dG, se2r_hat(xi) @ G, atol=1e-9, what="right form")
        xi_b = se2r_body_velocity(g, xi)
        assert_close(G @ se2r_hat(xi_b), se2r_hat(xi) @ G, atol=1e-14, what="ξ̂G = Gξ̂_b")
        assert_close(se2r_left_rate(g, xi_b), gdot, atol=1e-14, what="left form")
        assert_close(se2r_right_fields(g) @ xi, gdot, atol=1e-15)
        assert_close(se2r_left_fields(g) @ xi_b, gdot, atol=1e-14)
        assert_close(se2r_left_fields(g), se2r_right_fields(g) @ se2r_adjoint(g), atol=1e-15)
        assert_close(xi_b, np.linalg.solve(se2r_adjoint(g), xi), atol=1e-13)


def test_spring_wrenches_left_and_right(rng):
    # P = ½k_t(x² + y²) + ½k_φφ²: w_R = (k_t x, k_t y, 0, k_φφ), w_L = Ad_gᵀ w_R, and Ṗ = wᵀξ.
    k_t, k_phi = 300.0, 2.0
    potential = lambda g: 0.5 * k_t * (g[0] ** 2 + g[1] ** 2) + 0.5 * k_phi * g[3] ** 2
    for _ in range(20):
        g, xi = _random_g(rng), rng.normal(size=4)
        dP = finite_difference_gradient(potential, g)
        w_R = se2r_right_fields(g).T @ dP
        w_L = se2r_left_fields(g).T @ dP
        x, y, c, s = g[0], g[1], math.cos(g[3]), math.sin(g[3])
        assert_close(w_R, [k_t * x, k_t * y, 0.0, k_phi * g[3]], atol=1e-6)
        assert_close(w_L, [k_t * (x * c + y * s), k_t * (-x * s + y * c), 0.0, k_phi * g[3]], atol=1e-6)
        assert_close(w_L, se2r_adjoint(g).T @ w_R, atol=1e-9)
        xi_b = se2r_body_velocity(g, xi)
        assert_close(w_R @ xi, w_L @ xi_b, atol=1e-9)
        assert_close(w_R @ xi, dP @ se2r_right_rate(g, xi), atol=1e-9)
