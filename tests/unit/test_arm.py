"""FlexibleJointArm and ArmParams: geometry of the bundled arm, rigid-body quantities against
Pinocchio, the PH structure of PHYSICS.md §2, constructors and every error path."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from tests.helpers import assert_close, finite_difference_gradient, finite_difference_jacobian

from phmassage.components.arm import ArmParams, FlexibleJointArm
from phmassage.errors import ParameterError
from phmassage.ports import FLOW_OUT, PortKind


@pytest.fixture(scope="module")
def arm() -> FlexibleJointArm:
    return FlexibleJointArm.bundled(
        ArmParams(
            stiffness=[400.0, 400.0, 200.0, 200.0],
            rotor_inertia=[0.30, 0.30, 0.10, 0.10],
            joint_damping=[1.0, 1.0, 0.5, 0.5],
            motor_friction=[0.05, 0.02, 0.01, 0.03],  # nonzero so that D_m is exercised
        )
    )


def random_state(arm, rng, scale=1.0):
    n = arm.n_joints
    lo, hi = arm.lower_limits, arm.upper_limits
    q = rng.uniform(0.8 * lo, 0.8 * hi)
    th = q + 0.05 * rng.normal(size=n)
    return arm.state_from(q, th, scale * rng.normal(size=n), scale * rng.normal(size=n))


# ---------------------------------------------------------------- bundled geometry
def test_bundled_arm_geometry_and_gravity_torque():
    """PHYSICS.md §9.1: arm along +x at q = 0, head centre 0.30 + 0.36 m out, 0.08 m up; the
    shoulder gravity torque with the arm horizontal is 9.81 (2.5·0.15 + 1.5·0.44 + 0.5·0.63)."""
    arm = FlexibleJointArm.bundled()
    assert arm.n_joints == 4
    assert arm.joint_names == ("shoulder_yaw", "shoulder_pitch", "upper_arm_roll", "elbow_pitch")
    T = arm.head_pose(np.zeros(4))
    assert_close(T[:3, 3], [0.66, 0.0, 0.08], atol=1e-12, what="head centre at q = 0")
    assert_close(T[:3, :3], np.eye(3), atol=1e-12)
    g = arm.gravity(np.zeros(4))
    assert_close(g, [0.0, -13.2435, 0.0, -3.67875], atol=1e-10, what="g(0)")
    assert abs(abs(g[1]) - 13.2) < 0.1
    assert arm.head_radius == 0.02 and arm.params.head_frame == "massage_head"
    assert sum(i.mass for i in arm.model.inertias) == pytest.approx(6.0)
    lo, hi = arm.joint_limits
    assert np.all(lo < 0) and np.all(hi > 0) and np.all(arm.effort_limits > 0)
    # J3 rolls about the upper arm: at q = 0 it does not move the head centre
    J = arm.head_jacobian(np.zeros(4))
    assert_close(J[:3, 2], np.zeros(3), atol=1e-12)
    assert_close(J[3:, :], [[0, 0, 1, 0], [0, 1, 0, 1], [1, 0, 0, 0]], atol=1e-12, what="ω rows")


def test_ports_signals_layout(arm):
    assert arm.state_layout == (("q", 4), ("theta", 4), ("p", 4), ("p_theta", 4))
    motor, tool = arm.ports
    assert (motor.name, motor.dim, motor.causality, motor.kind) == ("motor", 4, FLOW_OUT, PortKind.JOINT)
    assert (tool.name, tool.dim, tool.causality, tool.kind, tool.frame) == (
        "tool",
        6,
        FLOW_OUT,
        PortKind.SPATIAL,
        "world",
    )
    assert [(s.name, s.size) for s in arm.signal_outputs] == [("joint_state", 16), ("head_pose", 16)]
    assert arm.n_inputs == 10


def test_signals_and_state_helpers(arm, rng):
    q, th, dq, dth = (rng.normal(size=4) for _ in range(4))
    x = arm.state_from(q, th, dq, dth)
    v = arm.velocities(x)
    assert_close(v[0], dq, rtol=1e-12, atol=1e-12)
    assert_close(v[1], dth, rtol=1e-14)
    s = arm.signals(x)
    assert_close(s["joint_state"], np.concatenate([q, th, dq, dth]), rtol=1e-12, atol=1e-12)
    assert_close(s["head_pose"].reshape(4, 4), arm.head_pose(q), atol=1e-15)
    tau_j = arm.params.stiffness * (th - q) + arm.params.joint_damping * (dth - dq)
    assert_close(arm.joint_torque(x), tau_j, rtol=1e-12, atol=1e-12)


def test_rest_state_is_static_equilibrium(arm, rng):
    q = rng.uniform(-1, 1, 4)
    x = arm.rest_state(q)
    assert_close(arm.joint_torque(x), arm.gravity(q), rtol=1e-12, atol=1e-12)
    u = np.concatenate([arm.gravity(q), np.zeros(6)])  # the motor holds τ_m = g(q)
    assert_close(arm.state_derivative(x, u), np.zeros(16), atol=1e-12)


# ---------------------------------------------------------------- rigid-body quantities
def test_mass_matrix_spd_and_pinocchio_energies(arm, rng):
    """M(q) SPD; ½q̇ᵀMq̇ and U_g equal pin.computeKineticEnergy / computePotentialEnergy."""
    m, d = arm.model, arm.model.createData()
    for _ in range(20):
        q, dq = rng.uniform(-2, 2, 4), rng.normal(size=4)
        M = arm.mass_matrix(q)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M)[0] > 0
        assert arm.kinetic_energy(q, dq) == pytest.approx(pin.computeKineticEnergy(m, d, q, dq), rel=1e-12)
        assert arm.potential_energy(q) == pytest.approx(pin.computePotentialEnergy(m, d, q), rel=1e-12)


def test_gravity_is_gradient_of_potential_and_derivative(arm, rng):
    """g = ∂U_g/∂q and ∂g/∂q by central differences (h = 1e-6: error ~h² ≈ 1e-11, round-off ~1e-9)."""
    q = rng.uniform(-2, 2, 4)
    assert_close(arm.gravity(q), finite_difference_gradient(arm.potential_energy, q), atol=1e-7)
    dg = arm.gravity_derivative(q)
    assert_close(dg, finite_difference_jacobian(arm.gravity, q), atol=1e-7)
    assert_close(dg, dg.T, atol=1e-12)


def test_mdot_equals_c_plus_ct(arm, rng):
    """Ṁ = C + Cᵀ: Ṁ by central differences of M along q̇ (h = 1e-6)."""
    q, v = rng.uniform(-2, 2, 4), rng.normal(size=4)
    h = 1e-6
    Mdot = (arm.mass_matrix(q + h * v) - arm.mass_matrix(q - h * v)) / (2 * h)
    C = arm.coriolis_matrix(q, v)
    assert_close(C + C.T, Mdot, atol=1e-8, what="C + Cᵀ vs Ṁ")


def test_head_jacobian_and_pose(arm, rng):
    """J_R: linear rows are d(p_head)/dq; angular rows from dR Rᵀ (LOCAL_WORLD_ALIGNED)."""
    q = rng.uniform(-2, 2, 4)
    J = arm.head_jacobian(q)
    Jv = finite_difference_jacobian(lambda z: arm.head_pose(z)[:3, 3], q)
    assert_close(J[:3], Jv, atol=1e-9)
    h = 1e-6
    R = arm.head_pose(q)[:3, :3]
    for i in range(4):
        e = np.zeros(4)
        e[i] = h
        W = (arm.head_pose(q + e)[:3, :3] - arm.head_pose(q - e)[:3, :3]) / (2 * h) @ R.T
        assert_close([W[2, 1], W[0, 2], W[1, 0]], J[3:, i], atol=1e-9)


# ---------------------------------------------------------------- PH structure
def test_grad_hamiltonian_against_finite_differences(arm, rng):
    """∂H/∂x analytic vs central differences of H (h = 1e-6, |H| ~ 10 J: error ≲ 1e-8)."""
    for _ in range(5):
        x = random_state(arm, rng)
        assert_close(arm.grad_hamiltonian(x), finite_difference_gradient(arm.hamiltonian, x), atol=2e-7)


def test_structure_is_ph_and_state_derivative_matches(arm, rng):
    """J skew, R symmetric PSD (exactly the blocks of §2); ẋ = (J − R)∂H/∂x + g u; y = gᵀ∂H/∂x."""
    n = 4
    for _ in range(10):
        x, u = random_state(arm, rng), rng.normal(size=10)
        J, R, g = arm.structure(x)
        assert np.array_equal(J, -J.T)
        assert np.array_equal(R, R.T)
        assert np.linalg.eigvalsh(R)[0] >= -1e-14
        assert np.all(R[: 2 * n] == 0) and np.all(R[:, : 2 * n] == 0)
        assert_close(g[2 * n : 3 * n, n:], arm.head_jacobian(x[:n]).T, atol=0)
        e = arm.grad_hamiltonian(x)
        xdot = arm.state_derivative(x, u)
        assert_close(xdot, (J - R) @ e + g @ u, rtol=1e-12, atol=1e-11, what="ẋ")
        assert_close(arm.outputs(x, u), g.T @ e, rtol=1e-12, atol=1e-12, what="y")
        assert arm.dissipated_power(x, u) == pytest.approx(float(e @ R @ e), rel=1e-11)


def test_pointwise_power_balance(arm, rng):
    """AbstractPHSystem.power_balance: ∂Hᵀẋ = uᵀy − P_diss to 1e-10 relative."""
    for _ in range(20):
        x, u = random_state(arm, rng), 10 * rng.normal(size=10)
        b = arm.power_balance(x, u)
        scale = abs(b["dH_dt"]) + abs(b["port"]) + abs(b["dissipated"])
        assert abs(b["residual"]) <= 1e-10 * scale, b
        assert b["dissipated"] >= 0


def test_state_derivative_does_not_touch_inputs(arm, rng):
    x, u = random_state(arm, rng), rng.normal(size=10)
    x0, u0 = x.copy(), u.copy()
    a = arm.state_derivative(x, u)
    b = arm.state_derivative(x, u)
    assert np.array_equal(x, x0) and np.array_equal(u, u0) and np.array_equal(a, b)


# ---------------------------------------------------------------- constructors
def test_from_urdf_and_from_model(tmp_path):
    arm = FlexibleJointArm.bundled()
    m = arm.model
    other = FlexibleJointArm.from_model(m, ArmParams.default())
    x = arm.rest_state(np.full(4, 0.3))
    assert other.hamiltonian(x) == pytest.approx(arm.hamiltonian(x), rel=1e-15)
    from importlib import resources

    path = resources.files("phmassage") / "data" / "arm4.urdf"
    a2 = FlexibleJointArm.from_urdf(str(path), ArmParams.default(), head_frame="head_link")
    assert a2.params.head_frame == "head_link"
    assert_close(a2.head_pose(np.zeros(4))[:3, 3], [0.58, 0, 0.08], atol=1e-12)


def test_example_robot_data_ur5_and_panda():
    ur5 = FlexibleJointArm.from_example_robot_data("ur5")
    assert ur5.n_joints == 6 and ur5.params.head_frame == "tool0"
    panda = FlexibleJointArm.from_example_robot_data("panda", stiffness=np.full(7, 800.0))
    assert panda.n_joints == 7 and panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    rng = np.random.default_rng(3)
    for a in (ur5, panda):
        x, u = random_state(a, rng), rng.normal(size=a.n_inputs)
        b = a.power_balance(x, u)
        assert abs(b["residual"]) <= 1e-10 * (abs(b["dH_dt"]) + abs(b["port"]) + abs(b["dissipated"]))


# ---------------------------------------------------------------- errors
@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("stiffness", [400.0, -400.0, 200.0, 200.0], "`stiffness` must be positive"),
        ("stiffness", 400.0, "`stiffness` must be a vector"),
        ("rotor_inertia", [0.3, 0.3, 0.0, 0.1], "`rotor_inertia` must be positive"),
        ("rotor_inertia", [[0.3, 0.1], [0.1, 0.3]], r"`rotor_inertia` must have shape \(4, 4\)"),
        ("rotor_inertia", np.full((4, 4), 0.1) + np.eye(4), "`rotor_inertia` must be diagonal"),
        ("rotor_inertia", [0.3, 0.3, 0.1], r"`rotor_inertia` must have shape \(4,\)"),
        ("joint_damping", [1.0, -1.0, 0.5, 0.5], "`joint_damping` must be non-negative"),
        ("motor_friction", -0.1, "`motor_friction` must be non-negative"),
        ("head_radius", 0.0, "`head_radius` must be positive"),
        ("head_frame", "", "`head_frame`"),
    ],
)
def test_arm_params_errors(field, value, match):
    kw = dict(stiffness=[400.0, 400, 200, 200], rotor_inertia=[0.3, 0.3, 0.1, 0.1], joint_damping=[1.0] * 4)
    kw[field] = value
    with pytest.raises(ParameterError, match=match):
        ArmParams(**kw)


def test_arm_params_diagonal_matrix_accepted_and_equality():
    p = ArmParams(stiffness=np.diag([1.0, 2.0]), rotor_inertia=[0.1, 0.2], joint_damping=[0, 0])
    assert p.n_joints == 2 and list(p.stiffness) == [1.0, 2.0] and list(p.motor_friction) == [0, 0]
    assert p == ArmParams(stiffness=[1.0, 2.0], rotor_inertia=[0.1, 0.2], joint_damping=[0, 0])
    assert hash(p) == hash(ArmParams(stiffness=[1.0, 2.0], rotor_inertia=[0.1, 0.2], joint_damping=[0, 0]))
    with pytest.raises(ValueError):
        p.stiffness[0] = 3.0  # read-only parameters


def test_arm_construction_errors():
    p2 = ArmParams(stiffness=[1.0, 2.0], rotor_inertia=[0.1, 0.2], joint_damping=[0, 0])
    with pytest.raises(ParameterError, match="`params` has 2 joints"):
        FlexibleJointArm.bundled(p2)
    import dataclasses

    with pytest.raises(ParameterError, match="`head_frame` 'masage_head'.*'massage_head'"):
        FlexibleJointArm.bundled(dataclasses.replace(ArmParams.default(), head_frame="masage_head"))
    with pytest.raises(ParameterError, match="`params` must be an ArmParams"):
        FlexibleJointArm.from_model(FlexibleJointArm.bundled().model, {"stiffness": 1})
    with pytest.raises(ParameterError, match="`model` must be a pinocchio.Model"):
        FlexibleJointArm.from_model("arm4.urdf", ArmParams.default())
    with pytest.raises(ParameterError, match="`path`"):
        FlexibleJointArm.from_urdf("/nonexistent/arm.urdf", ArmParams.default())


def test_example_robot_data_errors():
    with pytest.raises(ParameterError, match="`name` 'ur55'.*'ur5'"):
        FlexibleJointArm.from_example_robot_data("ur55")
    with pytest.raises(ParameterError, match="revolute joints only with nq = nv"):
        FlexibleJointArm.from_example_robot_data("double_pendulum_continuous")
    with pytest.raises(ParameterError, match="revolute joints only.*panda_finger_joint1"):
        FlexibleJointArm.from_example_robot_data(
            "panda", joints=[f"panda_joint{i}" for i in range(1, 8)] + ["panda_finger_joint1"]
        )
    with pytest.raises(ParameterError, match="`joints`"):
        FlexibleJointArm.from_example_robot_data("panda", joints=["elbow"])


def test_example_robot_data_missing_says_install_robots_extra(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "example_robot_data", None)  # import now raises ImportError
    with pytest.raises(ModuleNotFoundError, match=r"`robots` extra"):
        FlexibleJointArm.from_example_robot_data("ur5")
