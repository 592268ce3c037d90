"""Damped-least-squares IK of the head position on the bundled arm (oracle: forward kinematics)."""

from __future__ import annotations

import numpy as np
import pytest

from phmassage.errors import ParameterError
from phmassage.tasks.ik import solve_head_position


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
