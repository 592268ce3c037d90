"""Damped-least-squares IK of the head position on the bundled arm (oracle: forward kinematics)."""

from __future__ import annotations

import numpy as np
import pytest

from phmassage.errors import ParameterError
from phmassage.tasks.ik import solve_head_path, solve_head_position


@pytest.mark.parametrize("target", [[0.45, 0.05, -0.03], [0.5, -0.1, 0.1], [0.35, 0.2, -0.1]])
def test_reaches_target(arm, target):
    r = solve_head_position(arm, target, q_init=[0.0, 0.3, 0.0, 0.6])
    assert r.converged and r.error < 1e-10
    np.testing.assert_allclose(arm.head_pose(r.q)[:3, 3], target, atol=1e-10)


def test_posture_only_moves_the_null_space(arm):
    """Two postures give the same head position (posture pull lies in the null space of J_v)."""
    a = solve_head_position(arm, [0.45, 0.0, -0.02], q_init=[0, 0.3, 0, 0.6], posture=[0, 0, 0.4, 0])
    b = solve_head_position(arm, [0.45, 0.0, -0.02], q_init=[0, 0.3, 0, 0.6], posture=[0, 0, -0.4, 0])
    assert a.error < 1e-10 and b.error < 1e-10
    assert np.linalg.norm(a.q - b.q) > 1e-3


def test_unreachable_target_raises(arm):
    with pytest.raises(ParameterError, match="`target`"):
        solve_head_position(arm, [2.0, 0.0, 0.0], max_iterations=50)
    r = solve_head_position(arm, [2.0, 0.0, 0.0], max_iterations=50, raise_on_failure=False)
    assert not r.converged


def test_path_equals_chained_single_solves(arm):
    """`solve_head_path` is `solve_head_position` chained through the samples (oracle: the loop of
    single solves, each started at the previous solution, bit for bit), and every sample reaches
    its target (oracle: forward kinematics)."""
    t = np.linspace(0.0, 1.0, 21)[:, None]
    targets = np.array([0.45, 0.05, -0.03]) + 0.02 * np.hstack([np.sin(3 * t), np.cos(2 * t), t])
    q0 = np.array([0.0, -0.6, 0.0, 1.6])
    path = solve_head_path(arm, targets, q0, tol=1e-11)
    assert path.converged and path.failed_at is None
    q, expected = q0, []
    for target in targets:
        r = solve_head_position(arm, target, q_init=q, posture=q0, tol=1e-11)
        q = r.q
        expected.append((r.q, r.error, r.iterations))
    np.testing.assert_array_equal(path.q, np.array([e[0] for e in expected]))
    np.testing.assert_array_equal(path.errors, [e[1] for e in expected])
    np.testing.assert_array_equal(path.iterations, [e[2] for e in expected])
    for qi, target in zip(path.q, targets):
        np.testing.assert_allclose(arm.head_pose(qi)[:3, 3], target, atol=1e-10)


def test_path_stops_at_the_first_unreachable_target(arm):
    """A target out of reach ends the path there (oracle: the third target lies 2 m away)."""
    targets = [[0.45, 0.05, -0.03], [0.46, 0.05, -0.03], [2.0, 0.0, 0.0], [0.45, 0.0, 0.0]]
    path = solve_head_path(arm, targets, [0.0, 0.3, 0.0, 0.6], max_iterations=50)
    assert not path.converged and path.failed_at == 2
    assert np.all(np.isfinite(path.q[:2])) and np.all(np.isnan(path.q[2:]))
    assert path.errors[2] > 0.1 and path.iterations[3] == -1


def test_path_refuses_bad_targets(arm):
    with pytest.raises(ParameterError, match="`targets`"):
        solve_head_path(arm, [[0.45, 0.05]], [0.0, 0.3, 0.0, 0.6])
    with pytest.raises(ParameterError, match="`damping`"):
        solve_head_path(arm, [[0.45, 0.05, 0.0]], [0.0, 0.3, 0.0, 0.6], damping=0.0)
