"""Variable impedance: a time-varying joint stiffness K_q(t) in variants A and B (PHYSICS.md §3.3, §3.4).

Pointwise at random closed-loop states (the closed loop of ``tests.helpers.balance``
on the bundled arm), with K_q(t) and q_d(t) both moving:

    dH_c/dt = −dissipation + interaction-port power + ∂H_c/∂t (+ non-passive power),
    ∂H_c/∂t = −(q̄ − q_d)ᵀK_q q̇_d + ½(q̄ − q_d)ᵀK̇_q(q̄ − q_d)        (variant A)

dH_c/dt is a 4th-order central difference of H_ctrl along the flow (θ, θ̇, controller state and
time advanced) plus the arm's analytic gradient: independent of the controller's time-power formula.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.helpers import (
    D_THETA,
    KQ_AMP,
    KQ_W,
    Q_D,
    balance,
    ctx_of,
    moving_joint_reference,
    random_arm_state,
    varying_stiffness,
)
from tests.helpers import KQ as KQ0

from phmassage.components.controller import ImpedanceController, TankParams
from phmassage.components.references import ConstantReference, FunctionReference, SampledReference
from phmassage.errors import ParameterError, SimulationError

BOUNDS = (KQ0 - KQ_AMP, KQ0 + KQ_AMP)


def make(arm, variant="A", **kw):
    kw.setdefault("stiffness", varying_stiffness())
    if isinstance(kw["stiffness"], FunctionReference):
        kw.setdefault("stiffness_bounds", BOUNDS)
    kw.setdefault("reference", moving_joint_reference())
    return ImpedanceController(arm, variant, damping=D_THETA, **kw)


def wrench_of(rng):
    return np.concatenate([rng.normal(0, 10, 3), rng.normal(0, 1, 3)])


@pytest.mark.parametrize("variant", ["A", "B"])
def test_closed_loop_power_balance_with_varying_stiffness(arm, rng, variant):
    ctrl = make(arm, variant)
    worst = 0.0
    for _ in range(8):
        x_arm = random_arm_state(arm, rng)
        t = rng.uniform(0, 5)
        b = balance(arm, ctrl, x_arm, np.zeros(0), t, wrench_of(rng))
        assert abs(b["motor"]) < 1e-12 * b["scale"]
        assert b["nonpassive"] == 0.0
        worst = max(worst, abs(b["residual"]) / b["scale"])
    assert worst < 1e-9, f"relative residual {worst:.2e}"


def test_stiffness_power_term_is_needed(arm, rng):
    """With q_d fixed, the whole time power is ½(q̄ − q_d)ᵀK̇_q(q̄ − q_d), and the balance closes."""
    ctrl = make(arm, "A", reference=Q_D)
    for _ in range(6):
        x_arm = random_arm_state(arm, rng)
        t = rng.uniform(0, 5)
        b = balance(arm, ctrl, x_arm, np.zeros(0), t, wrench_of(rng))
        ctx = ctx_of(ctrl, x_arm, t)
        qb = ctrl.terms(np.zeros(0), ctx).outer.q_bar
        kq_dot = KQ_AMP * KQ_W * np.cos(KQ_W * t)
        expected = 0.5 * (qb - Q_D) @ (kq_dot * (qb - Q_D))
        assert abs(b["time"] - expected) <= 1e-12 * abs(expected)
        assert abs(b["time"]) > 1e-4
        assert abs(b["residual"]) < 1e-9 * b["scale"]


@pytest.mark.parametrize("variant", ["A", "B"])
def test_time_power_is_the_time_derivative_of_the_storage(arm, rng, variant):
    """∂H_c/∂t at fixed state against a 4th-order central difference of H_c in t."""
    ctrl = make(arm, variant)
    h = 1e-4
    for _ in range(6):
        x_arm = random_arm_state(arm, rng)
        t = rng.uniform(0, 5)

        def H(tt, x_arm=x_arm):
            return ctrl.closed_loop_storage(x_arm, t=tt)

        fd = (-H(t + 2 * h) + 8 * H(t + h) - 8 * H(t - h) + H(t - 2 * h)) / (12 * h)
        p = ctrl.time_power(np.zeros(0), ctx_of(ctrl, x_arm, t))
        assert abs(fd - p) < 1e-8 * (1.0 + abs(p)), f"{fd} vs {p}"


@pytest.mark.parametrize("energy", [1.0, 0.053])
def test_tank_draws_the_stiffness_power(arm, rng, energy):
    """With a tank: time power 0, ∂H_c/∂s includes K̇_q, the balance closes; the stiffness follows s."""
    tank = TankParams(initial_energy=energy, min_energy=0.05, max_energy=2.0, transition=0.01)
    ctrl = make(arm, "A", tank=tank)
    h = 1e-4
    for _ in range(4):
        x_arm = random_arm_state(arm, rng)
        s = rng.uniform(0, 5)
        xc = np.array([np.sqrt(2 * energy), s])
        b = balance(arm, ctrl, x_arm, xc, 0.0, wrench_of(rng))
        assert b["time"] == 0.0
        assert abs(b["residual"]) < 1e-9 * b["scale"]
        ctx = ctx_of(ctrl, x_arm, 0.0)
        # ∂H_c/∂s (the tank's draw) against a finite difference in the reference time s
        Hs = [ctrl.hamiltonian(np.array([xc[0], s + d]), ctx) for d in (2 * h, h, -h, -2 * h)]
        fd = (-Hs[0] + 8 * Hs[1] - 8 * Hs[2] + Hs[3]) / (12 * h)
        dH_ds = ctrl.grad_hamiltonian(xc, ctx)[1]
        assert abs(fd - dH_ds) < 1e-8 * (1.0 + abs(dH_ds))
        # the stiffness is evaluated at s, not t: the storage does not depend on t
        H_t = ctrl.hamiltonian(xc, ctx_of(ctrl, x_arm, 3.7))
        assert H_t == pytest.approx(ctrl.hamiltonian(xc, ctx), rel=1e-13, abs=1e-13)
        xcdot = ctrl.state_derivative(xc, None, ctx)
        assert xcdot[1] == pytest.approx(tank.motion_gate(energy), rel=1e-12)
        if energy < 0.06:
            assert xcdot[1] < 0.5  # near-empty tank: the reference time, hence K_q, is slowed


def test_sampled_stiffness_range_is_exact_and_checked(arm, rng):
    t = np.linspace(0.0, 4.0, 9)
    vals = KQ0 + np.outer(np.sin(1.3 * t), [30.0, 20.0, 10.0, 10.0])
    ref = SampledReference(t, vals, bc_type="clamped")
    ctrl = make(arm, "A", stiffness=ref)
    lo, hi = ctrl.stiffness_bounds
    dense = np.array([ref.value(tt) for tt in np.linspace(0.0, 4.0, 4001)])
    assert np.all(dense.min(axis=0) >= lo - 1e-9) and np.all(dense.max(axis=0) <= hi + 1e-9)
    assert np.allclose(dense.min(axis=0), lo, atol=1e-3) and np.allclose(dense.max(axis=0), hi, atol=1e-3)
    for _ in range(4):
        x_arm = random_arm_state(arm, rng)
        b = balance(arm, ctrl, x_arm, np.zeros(0), rng.uniform(0, 4), wrench_of(rng))
        assert abs(b["residual"]) < 1e-9 * b["scale"]


def test_constant_stiffness_paths_agree(arm, rng):
    """A ConstantReference stiffness is the constant path; a varying one at a frozen value matches it."""
    ref = moving_joint_reference()
    plain = ImpedanceController(arm, "A", stiffness=KQ0, damping=D_THETA, reference=ref)
    as_ref = ImpedanceController(arm, "A", stiffness=ConstantReference(KQ0), damping=D_THETA, reference=ref)
    frozen = make(arm, "A", stiffness=(lambda t: KQ0, lambda t: np.zeros(4)), stiffness_bounds=(KQ0, KQ0))
    assert isinstance(as_ref.stiffness, np.ndarray) and not isinstance(frozen.stiffness, np.ndarray)
    for _ in range(4):
        x_arm = random_arm_state(arm, rng)
        t = rng.uniform(0, 5)
        ctx = ctx_of(plain, x_arm, t)
        for other in (as_ref, frozen):
            np.testing.assert_allclose(
                other.motor_torque(np.zeros(0), ctx),
                plain.motor_torque(np.zeros(0), ctx),
                rtol=1e-11,
                atol=1e-11,
            )
            assert other.hamiltonian(np.zeros(0), ctx) == pytest.approx(
                plain.hamiltonian(np.zeros(0), ctx), rel=1e-11
            )
            assert other.time_power(np.zeros(0), ctx) == pytest.approx(
                plain.time_power(np.zeros(0), ctx), rel=1e-9
            )


def test_bad_stiffness_reference_raises(arm):
    k = np.asarray(arm.params.stiffness, dtype=float).reshape(-1)
    # non-positive
    t = np.linspace(0.0, 1.0, 5)
    neg = SampledReference(t, np.outer(np.cos(3 * t), KQ0))
    with pytest.raises(ParameterError, match="stiffness"):
        make(arm, "A", stiffness=neg)
    with pytest.raises(ParameterError, match="stiffness"):
        make(arm, "A", stiffness_bounds=(0.0, KQ0 + KQ_AMP))
    # wrong size
    with pytest.raises(ParameterError, match="stiffness"):
        make(arm, "A", stiffness=(lambda t: [1.0, 2.0], lambda t: [0.0, 0.0]), stiffness_bounds=BOUNDS)
    # violates the contraction bound max k_q,i/k_i + α/λ_min(K) < 1
    with pytest.raises(ParameterError, match="stiffness"):
        make(arm, "A", stiffness_bounds=(KQ0 - KQ_AMP, 0.95 * k))
    big = SampledReference(t, np.outer(1.0 + 0 * t, KQ0) + np.outer(np.sin(3 * t), 0.9 * k))
    with pytest.raises(ParameterError, match="stiffness"):
        make(arm, "A", stiffness=big)
    # range unknown, bounds not honoured, unsupported variant, bare callable
    with pytest.raises(ParameterError, match="stiffness"):
        ImpedanceController(arm, "A", stiffness=varying_stiffness(), damping=D_THETA, reference=Q_D)
    with pytest.raises(ParameterError, match="stiffness"):
        make(arm, "A", stiffness_bounds=(KQ0 + 100.0, KQ0 + 200.0))
    with pytest.raises(ParameterError, match="stiffness"):
        make(arm, "C")
    with pytest.raises(ParameterError, match="stiffness"):
        make(arm, "B", motor_stiffness=[300.0, 300.0, 150.0, 150.0])
    with pytest.raises(ParameterError, match="stiffness"):
        make(arm, "A", stiffness=lambda t: KQ0, stiffness_bounds=BOUNDS)


def test_stiffness_leaving_its_bounds_at_run_time_raises(arm, rng):
    ctrl = make(arm, "A", stiffness_bounds=(KQ0 - KQ_AMP, KQ0 + 0.5 * KQ_AMP))  # K_q(0) inside, max outside
    x_arm = random_arm_state(arm, rng)
    t_peak = float(np.pi / (2 * KQ_W[0]))
    with pytest.raises(SimulationError, match="stiffness"):
        ctrl.motor_torque(np.zeros(0), ctx_of(ctrl, x_arm, t_peak))
