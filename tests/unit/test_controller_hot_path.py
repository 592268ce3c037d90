"""Fast paths equal their reference paths: references, the chord solver and the controller's terms.

Oracles (the reference paths): scipy's ``CubicSpline`` for the sampled reference; the unmemoized
composition of the massage motion for ``CompensatedMotion``; for the chord solver, the stopping
rule ``‖q̄ + K⁻¹l(q̄) − θ‖₂ ≤ tol`` recomputed from ``arm.gravity`` and the plain Newton solve
:func:`~phmassage.components.controller.static.solve_static`, along sequences of nearby calls
(the predictor path), far jumps (the warm start) and with a time-varying K_q; ``np.linalg.inv``
for the Newton–Schulz refresh; the arm's public ``gravity``/``potential_energy`` for its unchecked
kernels; for the controller's terms, the formulas of PHYSICS.md §3.1–§3.3 written out here (inner
loop, outer loop u of variant A, the quadratic powers and storage).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from tests.helpers import assert_close

from phmassage.components.arm import ArmParams, FlexibleJointArm
from phmassage.components.controller import ImpedanceController, StaticEquivalent
from phmassage.components.controller.solvers import ChordSolver
from phmassage.components.controller.static import (
    arm_kernels,
    combined_load,
    newton_schulz_inverse,
    solve_static,
)
from phmassage.components.references import SampledReference
from phmassage.system import Context
from phmassage.tasks.references import CompensatedMotion, MassageMotion, smoothstep

Q_D = np.array([0.2, 0.5, -0.3, 0.8])
KQ = np.array([150.0, 150.0, 80.0, 80.0])
D_THETA = np.array([8.0, 8.0, 3.0, 3.0])


@pytest.fixture(scope="module")
def arm():
    return FlexibleJointArm.bundled(
        replace(ArmParams.default(), motor_friction=np.array([0.3, 0.3, 0.1, 0.1]))
    )


def _sampled(tt, bc="clamped", extrapolate="hold"):
    vals = Q_D + 0.2 * np.sin(np.outer(tt, [1.0, 2.0, 0.5, 1.5]))
    return vals, SampledReference(tt, vals, bc_type=bc, extrapolate=extrapolate)


@pytest.mark.parametrize("bc", ["not-a-knot", "clamped", "natural"])
@pytest.mark.parametrize("extrapolate", ["hold", "spline"])
def test_sampled_reference_matches_scipy(rng, bc, extrapolate):
    tt = np.sort(np.concatenate([[0.0, 2.0], rng.uniform(0.0, 2.0, 15)]))
    vals, ref = _sampled(tt, bc, extrapolate)
    spline = CubicSpline(tt, vals, axis=0, bc_type=bc)
    ds = spline.derivative()
    inside = np.concatenate([tt, rng.uniform(0.0, 2.0, 50)])
    for t in inside:
        v, d = ref.value_and_derivative(t)
        assert_close(v, spline(t), rtol=1e-14, atol=1e-14, what=f"value at {t}")
        assert_close(d, ds(t), rtol=1e-12, atol=1e-12, what=f"derivative at {t}")
        assert np.array_equal(v, ref.value(t)) and np.array_equal(d, ref.derivative(t))
    for t in (-0.5, -1e-9, 2.0 + 1e-9, 3.0):
        v, d = ref.value_and_derivative(t)
        if extrapolate == "hold":
            end = vals[0] if t < 0 else spline(2.0)
            assert_close(v, end, atol=1e-15, what=f"held value at {t}")
            assert not np.any(d)
        else:
            assert_close(v, spline(t), rtol=1e-12, atol=1e-12, what=f"extrapolated value at {t}")
            assert_close(d, ds(t), rtol=1e-12, atol=1e-12, what=f"extrapolated derivative at {t}")
        assert np.array_equal(v, ref.value(t)) and np.array_equal(d, ref.derivative(t))
    # the returned arrays are the caller's: mutating them changes no later evaluation
    for t in (-1.0, 0.7):
        v0 = ref.value(t).copy()
        v, d = ref.value_and_derivative(t)
        v += 1.0
        d += 1.0
        assert np.array_equal(ref.value(t), v0)


def _motion(task):
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    T[:3, 3] = [0.4, 0.1, -0.1]
    return MassageMotion(task, T_ws=T, head_radius=0.02, start=[0.41, 0.1, 0.0], ramp_time=0.7)


@pytest.mark.parametrize("task", ["pressing", "kneading", "plucking"])
def test_motion_and_compensated_command_follow_their_formulas(task):
    m = _motion(task)

    def elastic(d):
        return 4e3 * d**1.5, 1.5 * 4e3 * d**0.5

    C = np.diag([1e-4, 2e-4, 3e-4])
    cmd = CompensatedMotion(m, elastic, C, 5e-5)
    n = m.T_ws[:3, 2]
    for t in (0.0, 0.3, 0.69, 0.7, 1.1, 2.45, 0.3):  # inside and after the ramp; t repeated (memo)
        pl, vl = m.local(t)
        s, ds, _ = smoothstep(t / m.ramp_time)
        xm = m.T_ws[:3, 3] + m.T_ws[:3, :3] @ pl
        x = (1 - s) * m.start + s * xm
        v = s * (m.T_ws[:3, :3] @ vl) + ds / m.ramp_time * (xm - m.start)
        pos, vel = m(t)
        assert_close(pos, x, atol=1e-15, what=f"x_d({t})")
        assert_close(vel, v, atol=1e-15, what=f"ẋ_d({t})")
        d, dd = m.head_radius - n @ (x - m.T_ws[:3, 3]), -n @ v
        b = 5e-5 * n + C @ n
        if d > 0:
            f, df = elastic(d)
            x, v = x - b * f, v - b * df * dd
        for got in (cmd(t), (cmd.position(t), cmd.velocity(t))):
            assert_close(got[0], x, atol=1e-15, what=f"x_cmd({t})")
            assert_close(got[1], v, atol=1e-15, what=f"ẋ_cmd({t})")
        # the caller owns what it gets: mutating it does not reach the memo
        cmd.position(t)[:] = 9.0
        cmd(t)[1][:] = 9.0
        assert_close(cmd.position(t), x, atol=1e-15)
        assert_close(cmd.velocity(t), v, atol=1e-15)


def _controller(arm, varying=False, tank=None, ds=0.0, method="newton"):
    tt = np.linspace(0.0, 3.0, 31)
    _, ref = _sampled(tt)
    stiffness = KQ
    if varying:
        stiffness = SampledReference(tt, np.outer(1.0 + 0.3 * np.sin(2.0 * tt), KQ), bc_type="clamped")
    return ImpedanceController(
        arm,
        "A",
        stiffness=stiffness,
        damping=D_THETA,
        reference=ref,
        tank=tank,
        torque_derivative_damping=ds,
        method=method,
        n_samples=16,
    )


def _joint_state(arm, rng):
    th = Q_D + arm.gravity(Q_D) / arm.params.stiffness
    return np.concatenate([Q_D + rng.normal(0, 0.01, 4), th, rng.normal(size=4), rng.normal(size=4)])


def _true_residual(ctrl, q, theta, setpoint, kq):
    k = np.asarray(ctrl.arm.params.stiffness, dtype=float)
    return float(np.linalg.norm(q + (ctrl.arm.gravity(q) - kq * (q - setpoint)) / k - theta))


@pytest.mark.parametrize("varying", [False, True])
def test_chord_solves_meet_the_stopping_rule_and_match_plain_newton(arm, rng, varying):
    """The chord solver (fast path) against the stopping rule and a cold Newton solve (reference)."""
    ctrl = _controller(arm, varying)
    solver = ctrl.solver
    assert isinstance(solver, ChordSolver)
    k = np.asarray(arm.params.stiffness, dtype=float)
    js = _joint_state(arm, rng)
    t = 0.1
    for i in range(60):
        far = i % 15 == 14  # a jump the linear predictor must not be trusted with
        js = js + rng.normal(0, 0.3 if far else 1e-3, 16)
        t += 0.3 if far else 1e-3
        ctx = Context(t=t, signals={"joint_state": js.copy()})
        terms = ctrl.terms(np.zeros(0), ctx)
        kq = terms.outer.kq
        assert np.array_equal(kq, ctrl.stiffness.value(t) if varying else KQ)
        res = solver.solve(js[4:8], terms.setpoint, kq if varying else None)  # the problem last solved
        assert res.q_bar is terms.outer.q_bar is solver.state.q_bar
        r = ctrl.reference.value(t)
        true = _true_residual(ctrl, res.q_bar, js[4:8], r, kq)
        assert true <= ctrl.tol * (1 + 1e-9)
        assert abs(true - res.residual) <= 1e-15
        assert res.method == "newton" and res.iterations >= 0
        plain = solve_static(
            combined_load(arm, kq, r), k, js[4:8], js[4:8].copy(), method="newton", tol=ctrl.tol
        )
        # both within the stopping rule: ‖δq̄‖ ≤ 2 tol/(1 − ρ)
        assert np.max(np.abs(plain.q_bar - res.q_bar)) <= 2 * ctrl.tol / (1 - ctrl.contraction.rho)
        se = ctrl.solve_static_equivalent(js[4:8], r)
        assert isinstance(se, StaticEquivalent) and se.residual <= ctrl.tol
    if not varying:  # (with K_q(s) the frozen matrix may be that of an earlier K_q)
        # the workspace matrices are the sensitivities (K + ∂l/∂q)⁻¹K, (K + ∂l/∂q)⁻¹K_q near q̄
        state = solver.state
        A = arm.gravity_derivative(state.q_bar) + np.diag(k - KQ)
        assert_close(state.MK, np.linalg.solve(A, np.diag(k)), rtol=1e-2, atol=1e-6)
        assert_close(state.MKq, np.linalg.solve(A, np.diag(KQ)), rtol=1e-2, atol=1e-6)


def test_solver_returns_its_last_solve_for_the_same_problem(arm, rng):
    """The same problem (θ, q_d, K_q bytes) is not solved again: the sequence of solves is the
    sequence of distinct problems (what keeps runs with and without the network cache identical)."""
    k = np.asarray(arm.params.stiffness, dtype=float)
    solver = ChordSolver(arm, k, KQ)
    th = _joint_state(arm, rng)[4:8]
    first = solver.solve(th, Q_D)
    state = solver.state
    assert solver.solve(th.copy(), Q_D.copy()) is first and solver.state is state
    other = solver.solve(th + 1e-4, Q_D)
    assert other is not first and solver.state is not state
    again = solver.solve(th, Q_D)  # solved anew, from the predictor of `other`
    assert again is not first and np.max(np.abs(again.q_bar - first.q_bar)) <= 1e-12
    assert solver.solve(th, Q_D, KQ * 1.01) is not again  # K_q is part of the problem
    gravity = ChordSolver(arm, k)  # q̄_g: the setpoint is not part of the problem
    g = gravity.solve(th, Q_D)
    assert gravity.solve(th, Q_D + 1.0) is g


def test_newton_schulz_refresh_is_an_inverse(arm, rng):
    """newton_schulz_inverse (fast path) against the identity A·A⁻¹ = I of np.linalg.inv (reference)."""
    k = np.asarray(arm.params.stiffness, dtype=float)
    q = Q_D + rng.normal(0, 0.05, 4)
    A_old = arm.gravity_derivative(q) + np.diag(k - KQ)
    X_old = np.linalg.inv(A_old)
    # near: Newton–Schulz from the old inverse (not exact); far (‖I − A A_old⁻¹‖_F ≥ 0.25): inv
    for dq, scale, refreshed in ((1e-5, 1.0, True), (1e-2, 1.0, True), (0.0, 1.1, True), (0.0, 2.0, False)):
        A = scale * (arm.gravity_derivative(q + dq) + np.diag(k - KQ))
        X, exact = newton_schulz_inverse(A, X_old, np.eye(4), q)
        assert exact is not refreshed
        assert np.max(np.abs(np.eye(4) - A @ X)) <= 1e-12
        assert_close(X, np.linalg.inv(A), rtol=1e-10, atol=1e-14, what="A⁻¹")
    X, exact = newton_schulz_inverse(A, None, np.eye(4), q)
    assert exact and np.max(np.abs(np.eye(4) - A @ X)) <= 1e-12


def test_arm_kernels_equal_the_public_methods(arm, rng):
    """The unchecked gravity and potential (the solver's and the storage's path) equal arm.gravity
    and arm.potential_energy bit for bit; an arm without them gets its public methods."""
    kernels = arm_kernels(arm)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, 4)
        assert np.array_equal(kernels.gravity(q), arm.gravity(q))
        assert kernels.potential(q) == arm.potential_energy(q)

    class PublicOnly:
        gravity = staticmethod(arm.gravity)
        potential_energy = staticmethod(arm.potential_energy)

    plain = arm_kernels(PublicOnly())
    assert plain.gravity is PublicOnly.gravity and plain.potential is PublicOnly.potential_energy


@pytest.mark.parametrize("ds", [0.0, 0.01])
def test_terms_follow_the_inner_and_outer_loop_formulas(arm, rng, ds):
    ctrl = _controller(arm, ds=ds)
    P = arm.params
    params = (P.stiffness, P.rotor_inertia, P.joint_damping, P.motor_friction)
    k, b, dj, dm = (np.asarray(v, dtype=float) for v in params)
    bt = ctrl.shaped_inertia
    ratio = b / bt
    for _ in range(5):
        js = _joint_state(arm, rng)
        q, th, dq, dth = js[:4], js[4:8], js[8:12], js[12:]
        t = rng.uniform(0.0, 3.0)
        ctx = Context(t=t, signals={"joint_state": js})
        r, r_s = ctrl.reference.value_and_derivative(t)
        qb = ctrl.static_equivalent(th, r)
        u = k * (th - qb) - D_THETA * dth
        tau_J = k * (th - q) + dj * (dth - dq)
        tau_dot = k * (dth - dq)
        tau_m = ratio * u + (1 - ratio) * tau_J - ratio * ds * tau_dot
        atol = 1e-9 * np.max(np.abs(tau_m))  # q̄ within the solver tolerance: K·1e-13 rad
        assert_close(ctrl.motor_torque(np.zeros(0), ctx), tau_m, atol=atol, what="τ_m")
        assert_close(ctrl.outputs(np.zeros(0), None, ctx), -tau_m, atol=atol, what="y")
        assert_close(ctrl.control_input(np.zeros(0), ctx), u, atol=atol, what="u")
        P_c = dth @ (D_THETA * dth)
        fc = dth @ ((1 - bt / b) * dm * dth)
        td = -dth @ (ds * tau_dot)
        e = qb - r
        xdot, diss, time_p, nonp = ctrl.state_derivative_and_powers(np.zeros(0), None, ctx)
        assert xdot is None
        assert diss == pytest.approx(P_c, rel=1e-13)
        assert time_p == pytest.approx(-e @ (KQ * r_s), rel=1e-9, abs=1e-12)
        assert nonp == pytest.approx(fc + td, rel=1e-12, abs=1e-14)
        W = arm.potential_energy(qb) + 0.5 * (th - qb) @ (k * (th - qb)) - 0.5 * e @ (KQ * e)
        H = 0.5 * dth @ ((bt - b) * dth) - W
        assert ctrl.hamiltonian(np.zeros(0), ctx) == pytest.approx(H, rel=1e-11, abs=1e-12)
        terms = ctrl.terms(np.zeros(0), ctx)
        assert (
            terms.damping == diss
            and terms.nonpassive == nonp
            and terms.kinetic == pytest.approx(0.5 * dth @ ((bt - b) * dth), rel=1e-13)
        )


@pytest.mark.parametrize("varying", [False, True])
def test_fixed_point_and_chord_run_time_paths_agree(arm, rng, varying):
    """The chord solver (fast path) and the fixed-point solver (reference path) give the same
    controller outputs and storage to the solver tolerance, along a sequence of nearby points."""
    fast, slow = _controller(arm, varying), _controller(arm, varying, method="fixed_point")
    js = _joint_state(arm, rng)
    for i in range(10):
        js = js + rng.normal(0, 1e-3, 16)
        ctx = Context(t=0.1 + 1e-2 * i, signals={"joint_state": js.copy()})
        y_fast, y_slow = fast.outputs(np.zeros(0), None, ctx), slow.outputs(np.zeros(0), None, ctx)
        assert_close(y_fast, y_slow, rtol=1e-9, atol=1e-9, what=f"y at step {i}")
        h_fast, h_slow = fast.hamiltonian(np.zeros(0), ctx), slow.hamiltonian(np.zeros(0), ctx)
        assert h_fast == pytest.approx(h_slow, rel=1e-11, abs=1e-12)
