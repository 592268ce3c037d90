"""Unit tests of the components.controller package and components/references.py (PHYSICS.md §3)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from tests.helpers import D_THETA, KQ, Q_D, assert_close, finite_difference_jacobian

from phmassage.components.arm import ArmParams, FlexibleJointArm
from phmassage.components.controller import (
    STATIC_TOLERANCE,
    ImpedanceController,
    TankEpisode,
    TankParams,
    gravity_hessian_bound,
)
from phmassage.components.references import (
    ConstantReference,
    FunctionReference,
    SampledReference,
    as_reference,
)
from phmassage.errors import ParameterError, SimulationError
from phmassage.ports import EFFORT_OUT, PortKind
from phmassage.system import Context


@pytest.fixture(scope="module")
def ctrl_a(arm):
    return ImpedanceController(arm, "A", stiffness=KQ, damping=D_THETA, reference=Q_D)


def double_pendulum(k=(60.0, 40.0)):
    """A planar double pendulum (two revolute y joints, 1 kg at 0.5 m each) as a flexible-joint arm."""
    m = pin.Model()
    m.gravity = pin.Motion(np.array([0, 0, -9.81, 0, 0, 0]))
    j1 = m.addJoint(0, pin.JointModelRY(), pin.SE3.Identity(), "j1")
    m.appendBodyToJoint(j1, pin.Inertia(1.0, np.array([0.5, 0, 0]), np.eye(3) * 1e-3), pin.SE3.Identity())
    j2 = m.addJoint(j1, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0.5, 0, 0])), "j2")
    m.appendBodyToJoint(j2, pin.Inertia(1.0, np.array([0.5, 0, 0]), np.eye(3) * 1e-3), pin.SE3.Identity())
    m.addFrame(pin.Frame("tip", j2, 0, pin.SE3(np.eye(3), np.array([0.5, 0, 0])), pin.FrameType.OP_FRAME))
    params = ArmParams(
        stiffness=np.array(k),
        rotor_inertia=np.array([0.2, 0.2]),
        joint_damping=np.array([0.5, 0.5]),
        head_frame="tip",
    )
    return FlexibleJointArm.from_model(m, params)


def js_ctx(q, theta, dq, dtheta, t=0.0):
    return Context(t=t, signals={"joint_state": np.concatenate([q, theta, dq, dtheta])})


# ---------------------------------------------------------------------------------- references
def test_constant_reference():
    r = ConstantReference([0.1, 0.2])
    assert r.size == 2 and r.is_constant
    assert_close(r(4.0), [0.1, 0.2])
    assert_close(r.derivative(4.0), [0.0, 0.0])
    v = r(0.0)
    v[0] = 9.0  # a copy: the reference is a parameter
    assert r(0.0)[0] == 0.1


def test_function_reference_and_errors():
    r = FunctionReference(lambda t: [np.sin(t), t**2], lambda t: [np.cos(t), 2 * t])
    assert r.size == 2 and not r.is_constant
    assert_close(r.derivative(0.3), [np.cos(0.3), 0.6], rtol=1e-15)
    with pytest.raises(ParameterError, match="`derivative`"):
        FunctionReference(lambda t: [t], None)
    with pytest.raises(ParameterError, match=r"`derivative\(0.0\)` must have shape \(1,\)"):
        FunctionReference(lambda t: [t], lambda t: [1.0, 2.0])


def test_sampled_reference_derivative_and_hold():
    t = np.linspace(0, 2, 21)
    vals = np.stack([np.sin(t), np.cos(2 * t)], axis=1)
    r = SampledReference(t, vals, bc_type="clamped")
    assert r.size == 2 and r.t_span == (0.0, 2.0)
    assert_close(r(t[7]), vals[7], atol=1e-15)  # interpolates
    tm = 1.234
    fd = (r(tm + 1e-6) - r(tm - 1e-6)) / 2e-6
    assert_close(r.derivative(tm), fd, atol=1e-8, what="spline derivative")
    assert_close(r(5.0), vals[-1], atol=1e-15)
    assert_close(r.derivative(-1.0), [0.0, 0.0])
    with pytest.raises(ParameterError, match="strictly increasing"):
        SampledReference([0.0, 0.0, 1.0], [1.0, 2.0, 3.0])
    with pytest.raises(ParameterError, match="time-first"):
        SampledReference([0.0, 1.0], np.zeros((3, 2)))
    with pytest.raises(ParameterError, match="`bc_type`"):
        SampledReference([0.0, 1.0], [0.0, 1.0], bc_type="clampd")


def test_as_reference():
    assert isinstance(as_reference("reference", [1.0, 2.0], 2), ConstantReference)
    f = as_reference("reference", (lambda t: [t, t], lambda t: [1.0, 1.0]), 2)
    assert isinstance(f, FunctionReference)
    with pytest.raises(ParameterError, match="must have 3 entries; got 2"):
        as_reference("reference", [1.0, 2.0], 3)
    with pytest.raises(ParameterError, match="bare callable"):
        as_reference("reference", lambda t: [t], 1)


def test_scalar_parameters_refuse_arrays(arm):
    """Oracle: the docstrings (`size` an int; T(0), T_min, T_max and the transition floats, J;
    `tol` a float): an array, even of one entry, is refused naming the parameter (before: each
    passed the positivity check as an array)."""
    with pytest.raises(ParameterError, match="`size` must be a number; got"):
        as_reference("reference", [1.0, 2.0], [2])
    for name in ("initial_energy", "min_energy", "max_energy", "transition"):
        with pytest.raises(ParameterError, match=f"`{name}` must be a number; got"):
            TankParams(**{name: [getattr(TankParams(), name)]})
    with pytest.raises(ParameterError, match="`tol` must be a number; got"):
        ImpedanceController(arm, stiffness=KQ, damping=D_THETA, reference=Q_D, tol=[1e-10])


# ---------------------------------------------------------------------------------- construction
def test_declaration(arm, ctrl_a):
    assert ctrl_a.state_layout == ()
    (port,) = ctrl_a.ports
    assert (port.name, port.dim, port.causality, port.kind) == ("motor", 4, EFFORT_OUT, PortKind.JOINT)
    assert [(s.name, s.size) for s in ctrl_a.signal_inputs] == [("joint_state", 16)]
    assert not ctrl_a.has_feedthrough
    assert_close(ctrl_a.shaped_inertia, arm.params.rotor_inertia / 5)  # PHYSICS.md §9.1 default
    tank = ImpedanceController(arm, stiffness=KQ, damping=D_THETA, reference=Q_D, tank=TankParams())
    assert tank.state_layout == (("tank", 1), ("reference_time", 1))
    assert_close(tank.default_state(), [np.sqrt(2.0), 0.0])


@pytest.mark.parametrize("bad", [[0.3, 0.3, 0.1, 0.1], [0.1, 0.1, 0.0, 0.05], [0.1, 0.1, 0.12, 0.05]])
def test_shaped_inertia_must_lie_below_rotor_inertia(arm, bad):
    with pytest.raises(ParameterError, match=r"`shaped_inertia` B_θ must satisfy 0 < B_θ < B"):
        ImpedanceController(arm, stiffness=KQ, damping=D_THETA, reference=Q_D, shaped_inertia=bad)


def test_contraction_bound(arm, ctrl_a):
    cb = ctrl_a.contraction
    # sampled sup ≈ 14.5 N·m/rad (PHYSICS.md §9.1); the closed-form bound is an upper bound
    assert 13.0 < cb.alpha_sampled <= cb.alpha_bound == cb.alpha < 30.0
    assert_close(cb.rho, 0.4 + cb.alpha / 200.0, rtol=1e-12)
    assert cb.convexity_margin > 100.0
    sampled, bound = gravity_hessian_bound(arm, n_samples=2000, seed=3)
    assert sampled <= bound


def test_contraction_bound_refuses_stiff_gains(arm):
    with pytest.raises(ParameterError, match=r"`stiffness` K_q .* ρ = .* ≥ 1") as info:
        ImpedanceController(arm, stiffness=[300.0, 300.0, 150.0, 190.0], damping=D_THETA, reference=Q_D)
    assert "α/λ_min(K)" in str(info.value)
    soft = FlexibleJointArm.bundled(ArmParams(**{**vars(ArmParams.default()), "stiffness": np.full(4, 20.0)}))
    with pytest.raises(ParameterError, match=r"too soft for gravity-only .* ≥ 1"):
        ImpedanceController(soft, "B", stiffness=np.full(4, 5.0), damping=D_THETA, reference=Q_D)


def test_variant_b_motor_stiffness(arm):
    b = ImpedanceController(arm, "B", stiffness=KQ, damping=D_THETA, reference=Q_D)
    # PHYSICS.md §9.1
    assert_close(b.outer_loop.motor_stiffness, [240.0, 240.0, 400.0 / 3.0, 400.0 / 3.0], rtol=1e-14)
    with pytest.raises(ParameterError, match="`stiffness` K_q must be below the joint stiffness"):
        ImpedanceController(arm, "B", stiffness=[150, 150, 250, 80], damping=D_THETA, reference=Q_D)
    ImpedanceController(
        arm, "B", stiffness=[150, 150, 250, 80], damping=D_THETA, reference=Q_D, motor_stiffness=300
    )


def test_cartesian_refuses_non_convex_gains(arm):
    with pytest.raises(ParameterError, match="`stiffness` K_x .* too stiff"):
        ImpedanceController(arm, "cartesian", stiffness=2000.0, damping=50.0, reference=[0.4, 0.0, 0.1])


def test_other_parameter_errors(arm):
    with pytest.raises(ParameterError, match="`variant` must be one of"):
        ImpedanceController(arm, "D", stiffness=KQ, damping=D_THETA, reference=Q_D)
    with pytest.raises(ParameterError, match="`tank` requires an exactly passive variant"):
        ImpedanceController(arm, "C", stiffness=KQ, damping=D_THETA, reference=Q_D, tank=TankParams())
    with pytest.raises(ParameterError, match="`reference` must have 4 entries"):
        ImpedanceController(arm, stiffness=KQ, damping=D_THETA, reference=[0.0, 1.0])
    with pytest.raises(ParameterError, match="`damping`"):
        ImpedanceController(arm, stiffness=KQ, damping=-D_THETA, reference=Q_D)
    with pytest.raises(ParameterError, match="`initial_energy` must lie in"):
        TankParams(initial_energy=3.0, min_energy=0.1, max_energy=2.0)
    with pytest.raises(ParameterError, match="`transition`"):
        TankParams(initial_energy=0.5, min_energy=0.1, max_energy=1.0, transition=0.5)


def test_missing_joint_state_signal(ctrl_a):
    with pytest.raises(ParameterError, match="`joint_state`"):
        ctrl_a.outputs(np.zeros(0), None, Context())


# ---------------------------------------------------------------------------------- static equivalent
def test_static_equivalent_newton_and_fixed_point_agree(ctrl_a, rng):
    for _ in range(5):
        theta = rng.uniform(-1.5, 1.5, 4)
        a = ctrl_a.solve_static_equivalent(theta, Q_D, method="newton", initial_guess=theta)
        b = ctrl_a.solve_static_equivalent(theta, Q_D, method="fixed_point", initial_guess=np.zeros(4))
        assert a.residual <= STATIC_TOLERANCE and b.residual <= STATIC_TOLERANCE
        assert a.iterations <= 6 and b.iterations < 60
        assert_close(a.q_bar, b.q_bar, atol=STATIC_TOLERANCE / (1 - ctrl_a.contraction.rho))
        k = ctrl_a.arm.params.stiffness
        r = a.q_bar + (ctrl_a.arm.gravity(a.q_bar) - KQ * (a.q_bar - Q_D)) / k - theta
        assert np.linalg.norm(r) <= STATIC_TOLERANCE


def test_static_equivalent_warm_start_does_not_change_results(ctrl_a, rng):
    theta = np.array([0.3, 0.9, -0.4, 1.1])
    cold = ctrl_a.solve_static_equivalent(theta, Q_D, initial_guess=theta).q_bar
    for _ in range(3):
        ctrl_a.static_equivalent(rng.uniform(-2, 2, 4), Q_D)  # moves the warm start
        assert_close(ctrl_a.static_equivalent(theta, Q_D), cold, atol=2 * STATIC_TOLERANCE)


def test_static_equivalent_double_pendulum_fixed_point():
    arm = double_pendulum()
    ctrl = ImpedanceController(arm, "B", stiffness=[30.0, 20.0], damping=1.0, reference=[0.3, 0.2])
    assert ctrl.contraction.rho < 1
    theta = np.array([0.7, -0.4])
    a = ctrl.solve_static_equivalent(theta, method="fixed_point", initial_guess=theta)
    b = ctrl.solve_static_equivalent(theta, method="newton", initial_guess=theta)
    assert_close(a.q_bar, b.q_bar, atol=1e-12)
    assert_close(a.q_bar + arm.gravity(a.q_bar) / arm.params.stiffness, theta, atol=1e-13)
    assert a.iterations > b.iterations


@pytest.mark.parametrize("variant", ["A", "C", "cartesian"])
def test_static_equivalent_jacobian(arm, variant):
    kw = dict(reference=Q_D, stiffness=KQ, damping=D_THETA)
    if variant == "cartesian":
        kw = dict(reference=[0.45, 0.1, 0.05], stiffness=200.0, damping=20.0, posture_stiffness=2.0)
    ctrl = ImpedanceController(arm, variant, **kw)
    theta = np.array([0.2, 0.6, -0.2, 0.9])
    fd = finite_difference_jacobian(lambda th: ctrl.static_equivalent(th), theta, h=1e-6)
    assert_close(ctrl.static_equivalent_jacobian(theta), fd, atol=1e-7, what="∂q̄/∂θ")


def test_static_equivalent_reports_non_convergence(ctrl_a, monkeypatch):
    import phmassage.components.controller.static as module

    monkeypatch.setitem(module._MAX_ITER, "fixed_point", 3)
    with pytest.raises(SimulationError, match="did not converge: residual .* after 3 fixed_point"):
        ctrl_a.solve_static_equivalent(np.ones(4), Q_D, method="fixed_point", initial_guess=np.zeros(4))


# ---------------------------------------------------------------------------------- inner loop and powers
def test_inner_loop_shapes_motor_inertia(rng):
    """B_θθ̈ + τ_J + B_θB⁻¹D_mθ̇ = u along the closed loop (PHYSICS.md §3.1)."""
    params = ArmParams(**{**vars(ArmParams.default()), "motor_friction": np.full(4, 0.2)})
    arm = FlexibleJointArm.bundled(params)
    ctrl = ImpedanceController(
        arm, stiffness=KQ, damping=D_THETA, reference=Q_D, shaped_inertia=[0.1, 0.05, 0.02, 0.03]
    )
    bt = ctrl.shaped_inertia
    x = arm.state_from(rng.normal(size=4), rng.normal(size=4), rng.normal(size=4), rng.normal(size=4))
    ctx = Context(signals={"joint_state": ctrl.joint_state_of(x)})
    tau_m = ctrl.motor_torque(np.zeros(0), ctx)
    assert_close(-ctrl.outputs(np.zeros(0), None, ctx), tau_m)  # effort_out returns −τ_m
    xdot = arm.state_derivative(x, np.concatenate([tau_m, np.zeros(6)]))
    ddth = xdot[12:] / arm.params.rotor_inertia
    _, dth = arm.velocities(x)
    lhs = bt * ddth + arm.joint_torque(x) + bt / arm.params.rotor_inertia * 0.2 * dth
    assert_close(lhs, ctrl.control_input(np.zeros(0), ctx), atol=1e-11, what="shaped motor dynamics")


def test_time_power_matches_explicit_time_derivative(arm):
    ref = FunctionReference(lambda t: Q_D + 0.1 * np.sin(t), lambda t: 0.1 * np.cos(t) * np.ones(4))
    ctrl = ImpedanceController(arm, "A", stiffness=KQ, damping=D_THETA, reference=ref)
    js = np.concatenate([Q_D, Q_D + 0.05, np.zeros(4), 0.3 * np.ones(4)])
    H = lambda t: ctrl.hamiltonian(np.zeros(0), Context(t=t, signals={"joint_state": js}))
    fd = (H(1.0 + 1e-5) - H(1.0 - 1e-5)) / 2e-5
    ctx = Context(t=1.0, signals={"joint_state": js})
    assert_close(ctrl.time_power(np.zeros(0), ctx), fd, atol=1e-8, what="∂H_c/∂t")
    qb = ctrl.static_equivalent(js[4:8], ref(1.0))
    assert_close(ctrl.time_power(np.zeros(0), ctx), -(qb - ref(1.0)) @ (KQ * ref.derivative(1.0)), rtol=1e-12)
    assert (
        ImpedanceController(arm, stiffness=KQ, damping=D_THETA, reference=Q_D).time_power(np.zeros(0), ctx)
        == 0.0
    )


def test_storage_and_dissipation_variant_a(arm, ctrl_a):
    q = np.array([0.1, 0.4, -0.2, 0.7])
    theta = q + 0.02
    dth = np.array([0.5, -0.3, 0.2, 0.1])
    ctx = js_ctx(q, theta, np.zeros(4), dth)
    H = ctrl_a.hamiltonian(np.zeros(0), ctx)
    expected = 0.5 * dth @ (
        (ctrl_a.shaped_inertia - arm.params.rotor_inertia) * dth
    ) - ctrl_a.shaped_potential(theta, Q_D)
    assert_close(H, expected, rtol=1e-14)
    assert_close(ctrl_a.dissipated_power(np.zeros(0), dth, ctx), dth @ (D_THETA * dth), rtol=1e-14)
    assert ctrl_a.nonpassive_power(np.zeros(0), dth, ctx) == 0.0
    terms = ctrl_a.power_terms(np.zeros(0), ctx)
    assert terms["tank_transfer"] == 0.0 and terms["time"] == 0.0
    # at the desired equilibrium the shaped potential is stationary and θ_d = q_d + K⁻¹g(q_d)
    theta_d = Q_D + arm.gravity(Q_D) / arm.params.stiffness
    assert_close(ctrl_a.static_equivalent(theta_d, Q_D), Q_D, atol=1e-13)
    assert_close(
        ctrl_a.control_input(np.zeros(0), js_ctx(Q_D, theta_d, np.zeros(4), np.zeros(4))),
        arm.gravity(Q_D),
        atol=1e-11,
    )


def test_tank_gates_and_episodes(arm):
    tank = TankParams(initial_energy=1.0, min_energy=0.1, max_energy=2.0, transition=0.1)
    assert tank.storage_gate(1.0) == 1.0 and tank.storage_gate(2.0) == 0.0
    assert_close(tank.storage_gate(1.95), 0.5, rtol=1e-12)
    assert tank.motion_gate(0.1) == 0.0 and tank.motion_gate(0.5) == 1.0
    hard = TankParams(initial_energy=1.0, min_energy=0.1, max_energy=2.0, transition=0.0)
    assert hard.motion_gate(0.1) == 0.0 and hard.motion_gate(0.1000001) == 1.0
    ctrl = ImpedanceController(arm, stiffness=KQ, damping=D_THETA, reference=Q_D, tank=tank)
    t = np.linspace(0, 1, 11)
    T = np.array([1.0, 1.5, 1.95, 2.0, 1.5, 1.0, 0.5, 0.15, 0.1, 0.1, 0.5])
    x = np.stack([np.sqrt(2 * T), t], axis=1)
    assert ctrl.tank_episodes(t, x) == (TankEpisode("full", t[2], t[3]), TankEpisode("empty", t[7], t[9]))
    with pytest.raises(ParameterError, match="time-first"):
        ctrl.tank_episodes(t, x.T)


def test_tank_holds_reference_time(arm):
    ref = FunctionReference(lambda t: Q_D + 0.1 * np.sin(t), lambda t: 0.1 * np.cos(t) * np.ones(4))
    tank = TankParams(initial_energy=0.2, min_energy=0.1, max_energy=2.0, transition=0.05)
    ctrl = ImpedanceController(arm, stiffness=KQ, damping=D_THETA, reference=ref, tank=tank)
    ctx = js_ctx(Q_D, Q_D + 0.05, np.zeros(4), 0.2 * np.ones(4), t=3.0)
    running = ctrl.state_derivative(np.array([np.sqrt(2 * 0.2), 1.0]), None, ctx)
    held = ctrl.state_derivative(np.array([np.sqrt(2 * 0.1), 1.0]), None, ctx)
    assert running[1] == 1.0 and held[1] == 0.0
    # held: the tank only receives the damping power, ẋ_t = σP_c/x_t
    P_c = 0.2**2 * np.sum(D_THETA)
    assert_close(held[0], P_c / np.sqrt(0.2), rtol=1e-12)
    assert ctrl.time_power(np.zeros(2), ctx) == 0.0


@pytest.mark.parametrize("variant", ["A", "B", "C", "cartesian"])
def test_gains_are_read_only(arm, variant):
    """``stiffness`` and ``damping`` are read-only properties whose arrays cannot be written."""
    kw = dict(reference=Q_D, stiffness=KQ, damping=D_THETA)
    if variant == "cartesian":
        kw = dict(reference=[0.45, 0.1, 0.05], stiffness=200.0, damping=20.0, posture_stiffness=2.0)
    ctrl = ImpedanceController(arm, variant, **kw, n_samples=16)
    expected_k = np.eye(3) * 200.0 if variant == "cartesian" else KQ
    expected_d = np.eye(3) * 20.0 if variant == "cartesian" else D_THETA
    assert np.array_equal(ctrl.stiffness, expected_k) and np.array_equal(ctrl.damping, expected_d)
    for name in ("stiffness", "damping"):
        with pytest.raises(AttributeError):
            setattr(ctrl, name, 1.0)
        with pytest.raises(ValueError, match="read-only"):
            getattr(ctrl, name)[0] = 1.0
    assert np.array_equal(ctrl.stiffness, expected_k) and np.array_equal(ctrl.damping, expected_d)


def test_time_varying_stiffness_is_exposed_as_its_reference(arm):
    t = np.linspace(0.0, 2.0, 5)
    ref = SampledReference(t, np.outer(1.0 + 0.1 * np.sin(t), KQ), bc_type="clamped")
    ctrl = ImpedanceController(arm, "A", stiffness=ref, damping=D_THETA, reference=Q_D, n_samples=16)
    assert ctrl.stiffness is ref
    lo, hi = ctrl.stiffness_bounds
    assert np.all(lo <= ref.value(1.0)) and np.all(ref.value(1.0) <= hi)
    assert (
        ImpedanceController(arm, "A", stiffness=KQ, damping=D_THETA, reference=Q_D).stiffness_bounds is None
    )


@pytest.mark.parametrize("variant", ["A", "B", "C", "cartesian"])
@pytest.mark.parametrize("method", ["newton", "fixed_point"])
def test_controller_pickles_with_its_solver(arm, rng, variant, method):
    """A pickled controller (process pools, copies) gives the same outputs as the original.

    Oracle: the original controller at the same joint state (both start from the same workspace).
    """
    import pickle

    kw = dict(reference=Q_D, stiffness=KQ, damping=D_THETA)
    if variant == "cartesian":
        kw = dict(reference=[0.45, 0.1, 0.05], stiffness=200.0, damping=20.0, posture_stiffness=2.0)
    ctrl = ImpedanceController(arm, variant, method=method, n_samples=16, **kw)
    copy = pickle.loads(pickle.dumps(ctrl))
    th = Q_D + arm.gravity(Q_D) / arm.params.stiffness
    js = np.concatenate([Q_D, th, rng.normal(size=4), rng.normal(size=4)])
    ctx = Context(t=0.2, signals={"joint_state": js})
    assert np.array_equal(copy.outputs(np.zeros(0), None, ctx), ctrl.outputs(np.zeros(0), None, ctx))
    assert type(copy.solver) is type(ctrl.solver)
