"""Passivity and statics of the impedance controller on the bundled arm (PHYSICS.md §3).

Pointwise at random states of the closed loop (arm ``state_derivative`` driven by the controller's
τ_m and a random wrench on the tool port):

    dH_c/dt = −dissipation + interaction-port power + setpoint power (+ non-passive power)

with ``dH_c/dt = ∂H_arm/∂x · ẋ + d/dε H_ctrl(flow)``: the arm part from the arm's analytic
gradient, the controller part as a 4th-order central difference along the closed-loop flow
(θ, θ̇, controller state and time all advanced), independent of the controller's formulas.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import root
from tests.helpers import (
    D_THETA,
    KQ,
    Q_D,
    assert_close,
    balance,
    closed_loop_flow,
    ctx_of,
    finite_difference_gradient,
    moving_joint_reference,
    random_arm_state,
)

from phmassage.components.controller import ImpedanceController, TankParams
from phmassage.components.references import FunctionReference


def moving_head_reference():
    c = np.array([0.45, 0.1, 0.05])
    return FunctionReference(
        lambda t: c + 0.03 * np.array([np.cos(2 * t), np.sin(2 * t), 0.5 * np.sin(t)]),
        lambda t: 0.03 * np.array([-2 * np.sin(2 * t), 2 * np.cos(2 * t), 0.5 * np.cos(t)]),
    )


def make_controller(arm, variant, **kw):
    if variant == "cartesian":
        kw.setdefault("reference", moving_head_reference())
        return ImpedanceController(
            arm,
            "cartesian",
            stiffness=np.diag([200.0, 150.0, 250.0]),
            damping=np.diag([20.0, 20.0, 30.0]),
            posture=Q_D,
            posture_stiffness=[3.0, 3.0, 1.0, 1.0],
            **kw,
        )
    kw.setdefault("reference", moving_joint_reference())
    return ImpedanceController(arm, variant, stiffness=KQ, damping=D_THETA, **kw)


@pytest.mark.parametrize(
    "variant, friction, ds",
    [("A", False, 0.0), ("A", True, 0.0), ("B", False, 0.0), ("B", True, 0.002), ("cartesian", True, 0.0)],
)
def test_closed_loop_power_balance(arm, arm_friction, rng, variant, friction, ds):
    a = arm_friction if friction else arm
    ctrl = make_controller(a, variant, torque_derivative_damping=ds)
    worst = 0.0
    for _ in range(6):
        x_arm = random_arm_state(a, rng)
        wrench = np.concatenate([rng.normal(0, 10, 3), rng.normal(0, 1, 3)])
        t = rng.uniform(0, 5)
        b = balance(a, ctrl, x_arm, np.zeros(0), t, wrench)
        assert abs(b["motor"]) < 1e-12 * b["scale"]  # the motor junction is power conserving
        assert abs(b["time"]) > 1e-3  # the setpoint really moves
        if not friction and ds == 0.0:
            assert b["nonpassive"] == 0.0
        worst = max(worst, abs(b["residual"]) / b["scale"])
    assert worst < 1e-9, f"relative residual {worst:.2e}"


def test_variant_c_residual_is_its_nonpassive_power(arm, rng):
    ctrl = make_controller(arm, "C")
    for _ in range(6):
        x_arm = random_arm_state(arm, rng)
        wrench = np.concatenate([rng.normal(0, 10, 3), rng.normal(0, 1, 3)])
        b = balance(arm, ctrl, x_arm, np.zeros(0), rng.uniform(0, 5), wrench)
        assert ctrl.dissipated_power(np.zeros(0), None, ctx_of(ctrl, x_arm, 0.0)) == 0.0
        passive_residual = b["residual"] + b["nonpassive"]  # what is left if P_C were not booked
        assert_close(passive_residual, b["nonpassive"], atol=1e-9 * b["scale"], what="P_C")
        assert abs(b["nonpassive"]) > 1e-4
        assert abs(b["residual"]) < 1e-9 * b["scale"]


@pytest.mark.parametrize("energy", [1.0, 1.995, 0.053])
def test_tank_power_balance(arm, rng, energy):
    """d(H_c + T)/dt = P_tool − P_arm − (1 − σ)P_c; no time power (PHYSICS.md §3.4)."""
    tank = TankParams(initial_energy=energy, min_energy=0.05, max_energy=2.0, transition=0.01)
    ctrl = make_controller(arm, "A", tank=tank)
    for _ in range(4):
        x_arm = random_arm_state(arm, rng)
        wrench = np.concatenate([rng.normal(0, 10, 3), rng.normal(0, 1, 3)])
        xc = np.array([np.sqrt(2 * energy), rng.uniform(0, 5)])
        b = balance(arm, ctrl, x_arm, xc, 0.0, wrench)
        ctx = ctx_of(ctrl, x_arm, 0.0)
        terms = ctrl.power_terms(xc, ctx)
        assert b["time"] == 0.0
        assert_close(terms["dissipated"] + terms["tank_transfer"], terms["damping"], rtol=1e-14)
        if energy == 1.995:
            assert 0.0 < terms["tank_transfer"] < terms["damping"]  # σ inside the ramp
        assert abs(b["residual"]) < 1e-9 * b["scale"]


def test_statics_variant_a_exact_link_stiffness(arm, rng):
    """Every equilibrium under a constant external torque has τ_ext = K_q(q − q_d) (PHYSICS.md §3.3)."""
    ctrl = ImpedanceController(arm, "A", stiffness=KQ, damping=D_THETA, reference=Q_D)
    n = 4
    for _ in range(3):
        tau_ext = rng.normal(0, 8.0, n)

        def residual(z, tau_ext=tau_ext):
            q, theta = z[:n], z[n:]
            x = arm.state_from(q, theta, np.zeros(n), np.zeros(n))
            ctx = ctx_of(ctrl, x, 0.0)
            tau_m = ctrl.motor_torque(np.zeros(0), ctx)
            xdot = arm.state_derivative(x, np.concatenate([tau_m, np.zeros(6)]))
            return np.concatenate([xdot[2 * n : 3 * n] + tau_ext, xdot[3 * n :]])

        z0 = np.concatenate([Q_D, Q_D + arm.gravity(Q_D) / arm.params.stiffness])
        sol = root(residual, z0, method="hybr", options={"xtol": 1e-13})
        q = sol.x[:n]
        assert np.max(np.abs(residual(sol.x))) < 1e-10, sol.message
        assert_close(tau_ext, np.asarray(KQ) * (q - Q_D), atol=1e-9, what="τ_ext vs K_q(q − q_d)")
        assert_close(ctrl.static_equivalent(sol.x[n:], Q_D), q, atol=1e-11, what="q = q̄(θ)")


@pytest.mark.parametrize("variant", ["A", "B", "cartesian"])
def test_shaped_potential_gradient(arm, rng, variant):
    """∂W/∂θ = K(θ − q̄(θ)) (A, cartesian) and ∂V_ḡ/∂θ = K(θ − q̄_g) = g(q̄_g) (B), to 1e-7."""
    ctrl = make_controller(arm, variant)
    k = arm.params.stiffness
    sp = ctrl.reference.value(0.7)
    for _ in range(4):
        q = rng.uniform(-1.2, 1.2, 4)
        theta = q + arm.gravity(q) / k + rng.normal(0, 0.05, 4)
        fd = finite_difference_gradient(lambda th: ctrl.shaped_potential(th, sp), theta, h=1e-5)
        qb = ctrl.static_equivalent(theta, sp)
        assert_close(fd, k * (theta - qb), atol=1e-7, what="∂W/∂θ")
        if variant == "B":
            assert_close(arm.gravity(qb), k * (theta - qb), atol=1e-10, what="g(q̄_g)")


def test_tank_holds_setpoint_and_stays_above_minimum(arm):
    """Closed-loop run: a fast setpoint drains the tank, the reference time is frozen, T ≥ T_min."""
    n = 4
    w = 6.0
    ref = FunctionReference(
        lambda t: Q_D + 0.3 * np.sin(w * t) * np.array([1, 1, 0, 1]),
        lambda t: 0.3 * w * np.cos(w * t) * np.array([1, 1, 0, 1]),
    )
    tank = TankParams(initial_energy=0.3, min_energy=0.05, max_energy=0.5, transition=0.01)
    ctrl = ImpedanceController(arm, "A", stiffness=KQ, damping=D_THETA, reference=ref, tank=tank)
    x0 = np.concatenate([arm.rest_state(Q_D), ctrl.default_state()])

    def rhs(t, z):
        x_arm, xc = z[: 4 * n], z[4 * n :]
        _, _, xdot, xcdot = closed_loop_flow(arm, ctrl, x_arm, xc, t, np.zeros(6))
        return np.concatenate([xdot, xcdot])

    sol = solve_ivp(rhs, (0.0, 2.0), x0, method="RK45", rtol=1e-7, atol=1e-9, max_step=0.01)
    assert sol.status == 0
    xc = sol.y[4 * n :].T
    T = ctrl.tank_energy(xc)
    assert np.min(T) > tank.min_energy - 1e-6
    episodes = ctrl.tank_episodes(sol.t, xc)
    assert any(e.kind == "empty" for e in episodes)
    assert xc[-1, 1] < sol.t[-1]  # the reference time lagged behind t: the setpoint was held


def test_network_run_books_closed_loop_storage(arm_friction):
    """Arm + controller in a network: H_c(t) − H_c(0) = ∫(supplied − dissipated + time + nonpassive).

    A moving setpoint, a time-varying wrench on the exported tool port and motor friction; the
    powers are integrated as quadrature states beside the network state (DOP853, rtol 1e-10).
    """
    from phmassage.network import NetworkBuilder

    arm = arm_friction
    ctrl = make_controller(arm, "A")
    builder = NetworkBuilder()
    builder.add("arm", arm)
    builder.add("controller", ctrl)
    builder.connect("arm.motor", "controller.motor")
    builder.connect("arm.joint_state", "controller.joint_state")
    builder.export("arm.tool", lambda t: np.array([5.0 * np.sin(3 * t), 0.0, -8.0, 0.0, 0.3, 0.0]))
    net = builder.build()
    n_x = net.n_states
    x0 = arm.rest_state(Q_D)
    x0[4:8] += 0.05  # start away from equilibrium

    # the wiring reproduces the closed loop of the pointwise tests (sign of the motor junction)
    _, _, xdot, _ = closed_loop_flow(
        arm, ctrl, x0, np.zeros(0), 0.3, np.array([5 * np.sin(0.9), 0, -8, 0, 0.3, 0])
    )
    assert_close(net.rhs(0.3, x0), xdot, rtol=1e-13, atol=1e-13, what="network rhs")

    def rhs(t, z):
        xd, p = net.rhs_and_powers(t, z[:n_x])
        nc = len(net.components)
        net_power = p[3 * nc :].sum() - p[:nc].sum() + p[nc : 2 * nc].sum() + p[2 * nc : 3 * nc].sum()
        return np.concatenate([xd, [net_power]])

    sol = solve_ivp(rhs, (0.0, 1.0), np.concatenate([x0, [0.0]]), method="DOP853", rtol=1e-10, atol=1e-12)
    assert sol.status == 0
    H = [ctrl.closed_loop_storage(z[:n_x], t=t) for t, z in zip(sol.t[[0, -1]], sol.y.T[[0, -1]])]
    booked = sol.y[-1, -1]
    assert abs(H[1] - H[0]) > 0.1
    assert abs((H[1] - H[0]) - booked) < 1e-7, f"ledger residual {(H[1] - H[0]) - booked:.2e} J"
