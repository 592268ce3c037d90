"""Identities of SO(3), SE(3) and the contact splitting that hold for any input (PHYSICS.md §1, §6).

Hypothesis examples are bounded and derandomized by the profile in tests/conftest.py.
Tolerances: entries are O(1) (translations and twists bounded by 1–2), so a few ulps × the
number of chained products; near θ = π the log is as accurate as R allows.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from tests.helpers import assert_close
from tests.strategies import (
    poses,
    psd_matrices,
    rotation_vectors,
    rotations,
    skew_matrices,
    twists,
    vectors,
    wrenches,
)

from phmassage.lie import (
    ad,
    adjoint,
    coadjoint,
    exp3,
    exp6,
    hat3,
    hat6,
    inverse,
    lift,
    log3,
    log6,
    se2r_adjoint,
    se2r_body_velocity,
    se2r_coordinates,
    se2r_hat,
    se2r_matrix,
    split,
    vee3,
    vee6,
)


@given(poses())
def test_exp6_log6_round_trip(T):
    assert_close(exp6(log6(T)), T, atol=5e-15)


@given(rotations())
def test_exp3_log3_round_trip(R):
    assert_close(exp3(log3(R)), R, atol=5e-15)


@given(rotation_vectors())
def test_log3_exp3_recovers_the_vector_below_pi(w):
    theta = float(np.linalg.norm(w))
    if theta < math.pi - 1e-6:  # at π the sign of the axis is a convention
        assert_close(log3(exp3(w)), w, atol=2e-15)
    else:
        assert abs(np.linalg.norm(log3(exp3(w))) - theta) < 2e-15


@given(twists(2.0))
def test_vee6_hat6_is_exact(V):
    assert vee6(hat6(V)).tolist() == V.tolist()


@given(vectors(3, 2.0))
def test_vee3_hat3_is_exact(w):
    assert vee3(hat3(w)).tolist() == w.tolist()


@given(skew_matrices(3))
def test_hat3_vee3_on_skew_matrices(W):
    assert_close(hat3(vee3(W)), W, atol=0.0)


@given(poses(), poses())
def test_adjoint_is_a_homomorphism(T1, T2):
    assert_close(adjoint(T1 @ T2), adjoint(T1) @ adjoint(T2), atol=2e-14)
    assert_close(adjoint(inverse(T1)), np.linalg.inv(adjoint(T1)), atol=2e-14)


@given(poses(), twists(), wrenches())
def test_pairing_is_frame_invariant(T_ab, V_b, W_a):
    # W_b = Ad_{T_ab}ᵀ W_a, V_a = Ad_{T_ab} V_b  ⇒  W_bᵀV_b = W_aᵀV_a
    V_a = adjoint(T_ab) @ V_b
    W_b = coadjoint(T_ab) @ W_a
    assert abs(W_b @ V_b - W_a @ V_a) < 1e-13


@given(poses(), twists())
def test_adjoint_conjugates_the_hat(T, V):
    assert_close(hat6(adjoint(T) @ V), T @ hat6(V) @ inverse(T), atol=1e-14)


@given(twists(), twists())
def test_ad_is_the_bracket(V1, V2):
    X1, X2 = hat6(V1), hat6(V2)
    assert_close(hat6(ad(V1) @ V2), X1 @ X2 - X2 @ X1, atol=1e-14)
    assert_close(ad(V1) @ V2, -(ad(V2) @ V1), atol=1e-15)  # sums in a different order


@given(twists())
def test_split_then_lift_is_the_identity(V):
    xi, r = split(V)
    assert lift(xi, r).tolist() == V.tolist()


@given(vectors(4, 2.0), vectors(4, 2.0))
def test_se2r_adjoint_and_body_velocity(g, xi):
    G = se2r_matrix(g)
    assert_close(se2r_coordinates(G)[:3], g[:3], atol=0.0)
    assert_close(se2r_hat(se2r_adjoint(g) @ xi), G @ se2r_hat(xi) @ inverse(G), atol=1e-14)
    assert_close(G @ se2r_hat(se2r_body_velocity(g, xi)), se2r_hat(xi) @ G, atol=1e-14)


@given(psd_matrices(6), poses())
def test_congruence_by_the_adjoint_keeps_psd(D, T):
    # A damper D ⪰ 0 expressed in another frame, Ad⁻ᵀ D Ad⁻¹, stays ⪰ 0 (power ≥ 0 in every frame).
    A = adjoint(inverse(T))
    D2 = A.T @ D @ A
    assert np.linalg.eigvalsh(0.5 * (D2 + D2.T))[0] >= -1e-12 * max(1.0, np.max(np.abs(D2)))
