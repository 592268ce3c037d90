"""SE(3), linear first (PHYSICS.md §1). Oracles: Pinocchio, ModernRobotics formulas permuted, closed forms."""

from __future__ import annotations

import doctest
import math

import numpy as np
import pinocchio as pin
import pytest
from tests.helpers import assert_close

from phmassage import ParameterError
from phmassage.lie import ad, adjoint, coad, coadjoint, exp3, exp6, hat3, hat6, inverse, log6, se3, vee6

# Π swaps the linear and angular halves: MR's (ω, v) = Π (v, ω).
PERM = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])


def _random_twists(rng, n=30):
    out = []
    for k in range(n):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        theta = [0.0, 1e-10, 1e-6, 5e-3, 0.3, 1.0, 2.5, math.pi - 1e-4, math.pi - 1e-9, math.pi][k % 10]
        out.append(np.concatenate([rng.normal(size=3), theta * u]))
    return out


def _mr_adjoint(T):
    """ModernRobotics Adjoint (angular first): [[R, 0], [p̂R, R]]."""
    R, p = T[:3, :3], T[:3, 3]
    return np.block([[R, np.zeros((3, 3))], [hat3(p) @ R, R]])


def _mr_ad(V_mr):
    """ModernRobotics ad of (ω, v): [[ω̂, 0], [v̂, ω̂]]."""
    w, v = V_mr[:3], V_mr[3:]
    return np.block([[hat3(w), np.zeros((3, 3))], [hat3(v), hat3(w)]])


def _mr_matrix_exp6(V_mr):
    """ModernRobotics MatrixExp6 of the twist (ω, v) (unit-axis form, θ = |ω|)."""
    w, v = V_mr[:3], V_mr[3:]
    theta = np.linalg.norm(w)
    T = np.eye(4)
    if theta < 1e-12:
        T[:3, 3] = v
        return T
    W = hat3(w / theta)
    T[:3, :3] = np.eye(3) + math.sin(theta) * W + (1 - math.cos(theta)) * W @ W
    G = np.eye(3) * theta + (1 - math.cos(theta)) * W + (theta - math.sin(theta)) * W @ W
    T[:3, 3] = G @ (v / theta)
    return T


def test_doctests():
    result = doctest.testmod(se3, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 0


def test_closed_forms():
    v = np.array([0.1, -0.2, 0.3])
    T = exp6(np.concatenate([v, np.zeros(3)]))
    assert T[:3, :3].tolist() == np.eye(3).tolist() and T[:3, 3].tolist() == v.tolist()  # pure translation
    assert adjoint(np.eye(4)).tolist() == np.eye(6).tolist()
    assert_close(log6(np.eye(4)), np.zeros(6), atol=0.0)
    assert vee6(hat6(np.arange(6.0))).tolist() == list(np.arange(6.0))
    # rotation about an axis through q = (1, 0, 0): v = −ω × q
    w = np.array([0.0, 0.0, math.pi / 2])
    T = exp6(np.concatenate([-np.cross(w, [1.0, 0.0, 0.0]), w]))
    assert_close(T[:3, 3], [1.0, -1.0, 0.0], atol=1e-15)


def test_against_pinocchio(rng):
    # Same formulas in double precision: a few ulps (near π Pinocchio's log6 is ~1e-9 off the
    # true value; exp6 round trip is checked instead there).
    for V in _random_twists(rng):
        T = exp6(V)
        assert_close(T, pin.exp6(V).homogeneous, atol=2e-15, what="exp6")
        assert_close(adjoint(T), pin.SE3(T).action, atol=2e-15, what="adjoint")
        assert_close(coadjoint(T), pin.SE3(T).action.T, atol=2e-15, what="coadjoint")
        assert_close(ad(V), pin.Motion(V).action, atol=0.0, what="ad")
        assert_close(inverse(T), pin.SE3(T).inverse().homogeneous, atol=1e-15, what="inverse")
        W = rng.normal(size=6)
        assert_close(coad(V) @ W, -pin.Motion(V).cross(pin.Force(W)).vector, atol=1e-15, what="coad")
        assert_close(pin.SE3(T).actInv(pin.Force(W)).vector, coadjoint(T) @ W, atol=1e-14)
        if np.linalg.norm(V[3:]) < 3.0:
            assert_close(log6(T), pin.log6(T).vector, atol=1e-13, what="log6")
        assert_close(exp6(log6(T)), T, atol=5e-15, what="exp6(log6)")


def test_against_modern_robotics_permuted(rng):
    # Ad = Π Ad_MR Π, ad = Π ad_MR Π, exp6(V) = MatrixExp6(Π V).
    for V in _random_twists(rng):
        T = exp6(V)
        assert_close(adjoint(T), PERM @ _mr_adjoint(T) @ PERM, atol=0.0)
        assert_close(ad(V), PERM @ _mr_ad(PERM @ V) @ PERM, atol=0.0)
        if np.linalg.norm(V[3:]) > 1e-3:  # MR's 1 − cos θ loses digits for small θ (ours uses series)
            assert_close(T, _mr_matrix_exp6(PERM @ V), atol=5e-15, what="MatrixExp6")


def test_adjoint_conjugates_hat(rng):
    for V in _random_twists(rng, 10):
        T = exp6(rng.normal(size=6))
        assert_close(hat6(adjoint(T) @ V), T @ hat6(V) @ inverse(T), atol=1e-14)
        assert_close(hat6(ad(V) @ V[::-1]), hat6(V) @ hat6(V[::-1]) - hat6(V[::-1]) @ hat6(V), atol=1e-14)


def test_exp6_derivative_is_the_twist(rng):
    # d/dt exp(tV̂) T0 at t = 0 equals V̂ T0 (spatial twist); central differences, h = 1e-6.
    V, T0 = rng.normal(size=6), exp6(rng.normal(size=6))
    h = 1e-6
    dT = (exp6(h * V) @ T0 - exp6(-h * V) @ T0) / (2 * h)
    assert_close(dT, hat6(V) @ T0, atol=1e-9)


def test_errors_name_the_argument():
    bad = np.eye(4)
    bad[0, 1] = 0.1
    with pytest.raises(ParameterError, match="`T`"):
        log6(bad)
    with pytest.raises(ParameterError, match="`T`"):
        adjoint(bad)
    with pytest.raises(ParameterError, match="`T`"):
        inverse(np.eye(3))
    last = np.eye(4)
    last[3, 0] = 1.0
    with pytest.raises(ParameterError, match="`T`"):
        coadjoint(last)
    with pytest.raises(ParameterError, match="`V`"):
        exp6(np.zeros(5))
    with pytest.raises(ParameterError, match="`V`"):
        hat6(np.zeros((6, 1)))
    with pytest.raises(ParameterError, match="`V_hat`"):
        vee6(np.zeros((3, 3)))
    with pytest.raises(ParameterError, match="`V`"):
        ad([0.0] * 6 + [1.0])
    T = np.eye(4)
    T[:3, :3] = exp3([0.1, 0.2, 0.3]) * 1.001
    with pytest.raises(ParameterError, match="`T`"):
        adjoint(T)
