"""SO(3): hat/vee, exp/log, Jacobians (PHYSICS.md §1). Oracle: Pinocchio and closed forms."""

from __future__ import annotations

import doctest
import math

import mpmath as mp
import numpy as np
import pinocchio as pin
import pytest
from tests.helpers import assert_close

from phmassage import ParameterError
from phmassage.lie import (
    exp3,
    hat3,
    left_jacobian3,
    log3,
    right_jacobian3,
    right_jacobian3_inverse,
    so3,
    vee3,
)


def test_doctests():
    result = doctest.testmod(so3, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 0


def test_hat3_is_the_cross_product(rng):
    w, x = rng.normal(size=3), rng.normal(size=3)
    assert_close(hat3(w) @ x, np.cross(w, x), atol=1e-15)
    assert vee3(hat3(w)).tolist() == w.tolist()  # exact


def test_exp3_closed_forms():
    assert_close(exp3([0.0, 0.0, 0.0]), np.eye(3), atol=0.0)
    c, s = math.cos(0.7), math.sin(0.7)
    assert_close(exp3([0.7, 0.0, 0.0]), [[1, 0, 0], [0, c, -s], [0, s, c]], atol=1e-15)


def _random_rotation_vectors(rng, n=40):
    out = [np.zeros(3)]
    for k in range(n):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        theta = [1e-12, 1e-8, 1e-5, 1e-3, 9.99e-3, 1.01e-2, 0.5, 2.0, math.pi - 1e-3, math.pi - 1e-9][k % 10]
        out.append(theta * u)
    return out


def test_exp3_log3_match_pinocchio(rng):
    # Tolerance: a few ulps of O(1) entries (Pinocchio is itself off by ~1e-16 near θ = 1e-3, see
    # test_accuracy_against_mpmath for the absolute reference).
    for w in _random_rotation_vectors(rng):
        R = exp3(w)
        assert_close(R, pin.exp3(w), atol=1e-15, what="exp3")
        assert_close(log3(R), pin.log3(R), atol=2e-15, what="log3")


def test_log3_accurate_near_zero_and_pi(rng):
    # log3(exp3(w)) = w for θ < π; near π the recovered angle is as accurate as R itself allows.
    worst = 0.0
    for w in _random_rotation_vectors(rng, 200):
        err = float(np.max(np.abs(log3(exp3(w)) - w)))
        worst = max(worst, err / max(1.0, np.linalg.norm(w)))
    assert worst < 2e-15, worst
    # exactly π: either sign is a logarithm, and exp3 must give R back
    for R in (np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])):
        w = log3(R)
        assert abs(np.linalg.norm(w) - math.pi) < 1e-15
        assert_close(exp3(w), R, atol=1e-15)
    u = np.array([1.0, 2.0, -2.0]) / 3.0
    R = 2.0 * np.outer(u, u) - np.eye(3)  # half turn about u
    assert_close(exp3(log3(R)), R, atol=1e-15)
    assert_close(np.abs(log3(R)), np.pi * np.abs(u), atol=1e-15)


def _mp_reference(w):
    """exp3, J_l and J_l⁻¹ of w in 40-digit arithmetic (mpmath), rounded to float64."""
    mp.mp.dps = 40
    w = [mp.mpf(float(x)) for x in w]
    th = mp.sqrt(sum(x * x for x in w))
    W = mp.matrix([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    a, b, c = mp.sin(th) / th, (1 - mp.cos(th)) / th**2, (th - mp.sin(th)) / th**3
    d = 1 / th**2 - (1 + mp.cos(th)) / (2 * th * mp.sin(th))
    to = lambda M: np.array(M.tolist(), dtype=float)
    return (
        to(mp.eye(3) + a * W + b * W * W),
        to(mp.eye(3) + b * W + c * W * W),
        to(mp.eye(3) - W / 2 + d * W * W),
    )


@pytest.mark.parametrize("theta", [1e-7, 1e-4, 9.999e-3, 1e-2, 1.0001e-2, 0.3, 1.5, 3.0, math.pi - 1e-7])
def test_accuracy_against_mpmath(theta):
    # Both sides of the series switch (θ = 1e-2) and both ends of [0, π]: within 3 ulps of 1.
    u = np.array([0.48, -0.6, 0.64])
    w = theta * u
    R_ref, Jl_ref, Jl_inv_ref = _mp_reference(w)
    assert_close(exp3(w), R_ref, atol=4e-16, what="exp3")
    assert_close(left_jacobian3(w), Jl_ref, atol=4e-16, what="J_l")
    assert_close(right_jacobian3_inverse(-w), Jl_inv_ref, atol=7e-16, what="J_l^-1")
    assert_close(log3(R_ref), w, atol=7e-16 * max(1.0, theta), what="log3")


def test_jacobians_match_pinocchio(rng):
    # pin.Jexp3 is the right Jacobian: exp(ω + δ) ≈ exp(ω) exp(J_r δ); pin.Jlog3 its inverse.
    # Pinocchio's Jexp3 loses ~5e-15 near θ = 1e-3 (ours is exact there against mpmath): 1e-14.
    for w in _random_rotation_vectors(rng):
        if np.linalg.norm(w) > 3.0:  # Pinocchio's Jlog3 loses digits near π (ours: see mpmath test)
            continue
        assert_close(right_jacobian3(w), pin.Jexp3(w), atol=1e-14, what="J_r")
        # pin.Jlog3 switches to its series late and is off by ~6e-11 at θ = 1e-3; the product check
        # J_r⁻¹ J_r = I below holds to 1e-15 everywhere.
        assert_close(right_jacobian3_inverse(w), pin.Jlog3(exp3(w)), atol=1e-10, what="J_r^-1")
        assert_close(right_jacobian3_inverse(w) @ right_jacobian3(w), np.eye(3), atol=1e-15, what="J J^-1")
        assert_close(left_jacobian3(w), right_jacobian3(-w), atol=0.0)


def test_right_jacobian_by_finite_differences(rng):
    # Central differences, h = 1e-6: truncation ~h² ≈ 1e-12, rounding ~1e-10.
    w = rng.normal(size=3)
    h = 1e-6
    J = np.empty((3, 3))
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        J[:, i] = (log3(exp3(w).T @ exp3(w + e)) - log3(exp3(w).T @ exp3(w - e))) / (2 * h)
    assert_close(right_jacobian3(w), J, atol=1e-9)


def test_errors_name_the_argument():
    with pytest.raises(ParameterError, match="`omega`"):
        exp3([1.0, 2.0])
    with pytest.raises(ParameterError, match="`omega`"):
        hat3(np.eye(3))
    with pytest.raises(ParameterError, match="`omega_hat`"):
        vee3(np.eye(2))
    with pytest.raises(ParameterError, match="`R`"):
        log3(np.diag([1.0, 1.0, 1.1]))
    with pytest.raises(ParameterError, match="`R`"):
        log3(np.diag([1.0, 1.0, -1.0]))  # a reflection
    with pytest.raises(ParameterError, match="`omega`"):
        exp3([np.nan, 0.0, 0.0])
