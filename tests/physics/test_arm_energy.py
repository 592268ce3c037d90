"""Conservation of H for the flexible-joint arm without damping and without inputs (PHYSICS.md §2).

Oracle: with D_j = D_m = 0 and u = 0, Ḣ = 0 exactly, so H(t) may drift only by the integration
error. DOP853 at rtol 1e-11 (atol 1e-12 on a state of order 1) keeps the relative drift of H far
below the 1e-9 asserted here over 5 s.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from phmassage.components.arm import ArmParams, FlexibleJointArm


def _drift(arm, x0, t_end=5.0):
    """max_t |H(t) − H(0)| / |H(0)| over every accepted step of DOP853 (rtol 1e-11)."""
    u = np.zeros(arm.n_inputs)
    sol = solve_ivp(
        lambda t, x: arm.state_derivative(x, u), (0.0, t_end), x0, method="DOP853", rtol=1e-11, atol=1e-12
    )
    assert sol.success, sol.message
    H = np.array([arm.hamiltonian(x) for x in sol.y.T])
    return float(np.max(np.abs(H - H[0])) / abs(H[0]))


def test_bundled_arm_conserves_energy():
    """Bundled 4-DOF arm, released from a sagging, spinning state: |ΔH|/|H| ≤ 1e-9 over 5 s."""
    arm = FlexibleJointArm.bundled(ArmParams.default().without_damping())
    q0 = np.array([0.3, -0.4, 0.8, 0.9])
    x0 = arm.state_from(q0, q0 + 0.05, [1.0, -0.5, 2.0, 0.5], [0.0, 0.3, -1.0, 0.2])
    drift = _drift(arm, x0)
    assert drift <= 1e-9, drift


def test_ur5_conserves_energy():
    """UR5 of example-robot-data with K = 300 N·m/rad, B = 0.3 kg·m²: same bound (about 1 s)."""
    arm = FlexibleJointArm.from_example_robot_data(
        "ur5", stiffness=300.0, rotor_inertia=0.3, joint_damping=0.0
    )
    q0 = np.array([0.2, -1.0, 1.2, -0.5, 0.7, 0.1])
    x0 = arm.state_from(q0, q0 + 0.02, 0.5 * np.ones(6), np.zeros(6))
    drift = _drift(arm, x0)
    assert drift <= 1e-9, drift
