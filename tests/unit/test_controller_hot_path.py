"""The controller's hot path keeps its formulas: references, the chord solver and the per-call terms.

Oracles: scipy's ``CubicSpline`` for the sampled reference; the unmemoized composition of the
massage motion for ``CompensatedMotion``; for the controller, the formulas of PHYSICS.md §3.1–§3.3
written out here (inner loop, outer loop u of variant A, the quadratic powers and storage) and
the stopping rule ``‖q̄ + K⁻¹l(q̄) − θ‖₂ ≤ tol`` recomputed from ``arm.gravity``, along sequences of
nearby calls (the predictor path), far jumps (the warm start) and with a time-varying K_q.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from tests.helpers import assert_close

from phmassage.components.arm import ArmParams, FlexibleJointArm
from phmassage.components.controller import ImpedanceController, StaticEquivalent, TankParams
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


def _controller(arm, varying=False, tank=None, ds=0.0):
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
        n_samples=16,
    )


def _joint_state(arm, rng):
    th = Q_D + arm.gravity(Q_D) / arm.params.stiffness
    return np.concatenate([Q_D + rng.normal(0, 0.01, 4), th, rng.normal(size=4), rng.normal(size=4)])


def _true_residual(ctrl, q, theta, setpoint, kq):
    k = np.asarray(ctrl.arm.params.stiffness, dtype=float)
    return float(np.linalg.norm(q + (ctrl.arm.gravity(q) - kq * (q - setpoint)) / k - theta))


@pytest.mark.parametrize("varying", [False, True])
def test_run_time_solves_meet_the_stopping_rule_and_report_it(arm, rng, varying):
    ctrl = _controller(arm, varying)
    js = _joint_state(arm, rng)
    t = 0.1
    for i in range(60):
        far = i % 15 == 14  # a jump the linear predictor must not be trusted with
        js = js + rng.normal(0, 0.3 if far else 1e-3, 16)
        t += 0.3 if far else 1e-3
        ctx = Context(t=t, signals={"joint_state": js.copy()})
        terms = ctrl._terms(np.zeros(0), ctx)
        res = ctrl._last["combined"][1]
        assert res.q_bar is terms["q_bar"]
        kq = ctrl._stiffness(t)[0] if varying else KQ
        r = ctrl.reference.value(t)
        true = _true_residual(ctrl, res.q_bar, js[4:8], r, kq)
        assert true <= ctrl.tol * (1 + 1e-9)
        assert abs(true - res.residual) <= 1e-15
        assert res.method == "newton" and res.iterations >= 0
        se = ctrl.solve_static_equivalent(js[4:8], r)
        assert isinstance(se, StaticEquivalent) and se.residual <= ctrl.tol
    if not varying:  # (with K_q(s) the frozen matrix may be that of an earlier K_q)
        # the workspace matrices are the sensitivities (K + ∂l/∂q)⁻¹K, (K + ∂l/∂q)⁻¹K_q near q̄
        q_bar, _, _, MK, MKq, _, _ = ctrl._chord["combined"]
        A = arm.gravity_derivative(q_bar) + np.diag(arm.params.stiffness - kq)
        assert_close(MK, np.linalg.solve(A, np.diag(arm.params.stiffness)), rtol=1e-2, atol=1e-6)
        assert_close(MKq, np.linalg.solve(A, np.diag(kq)), rtol=1e-2, atol=1e-6)


def test_newton_schulz_refresh_is_an_inverse(arm, rng):
    ctrl = _controller(arm)
    k = np.asarray(arm.params.stiffness, dtype=float)
    q = Q_D + rng.normal(0, 0.05, 4)
    A_old = arm.gravity_derivative(q) + np.diag(k - KQ)
    MK = np.linalg.inv(A_old) * k
    # near: Newton–Schulz from the old inverse (not exact); far (‖I − A A_old⁻¹‖_F ≥ 0.25): inv
    for dq, scale, refreshed in ((1e-5, 1.0, True), (1e-2, 1.0, True), (0.0, 1.1, True), (0.0, 2.0, False)):
        A = scale * (arm.gravity_derivative(q + dq) + np.diag(k - KQ))
        X, exact = ctrl._inverse(A, MK, q)
        assert exact is not refreshed
        assert np.max(np.abs(np.eye(4) - A @ X)) <= 1e-12
    X, exact = ctrl._inverse(A, None, q)
    assert exact and np.max(np.abs(np.eye(4) - A @ X)) <= 1e-12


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
        terms = ctrl._terms(np.zeros(0), ctx)
        assert terms["damping"] == terms.damping and terms.get("head_error") is None
        with pytest.raises(KeyError):
            terms["head_error"]


def test_memo_ignores_the_empty_state_but_keys_the_tank_state(arm, rng):
    ctrl = _controller(arm)
    js = _joint_state(arm, rng)
    ctx = Context(t=0.4, signals={"joint_state": js})
    assert ctrl._terms(np.zeros(0), ctx) is ctrl._terms([], ctx)
    tanked = _controller(arm, tank=TankParams(initial_energy=1.0))
    x = tanked.default_state(0.4)
    a = tanked._terms(x, ctx)
    assert tanked._terms(x.copy(), ctx) is a
    b = tanked._terms(x + np.array([0.1, 0.0]), ctx)
    assert b is not a and b["T"] != a["T"]


def test_chord_solver_uses_the_arms_unchecked_gravity(arm, rng):
    """The chord solver evaluates g(q) through the arm's lean path, with the same solutions."""
    ctrl = _controller(arm)
    assert ctrl._gravity_fast == arm._gravity_unchecked
    calls = []
    real = arm._gravity_unchecked

    def counting(q):
        calls.append(q)
        return real(q)

    ctrl._gravity_fast = counting
    js = _joint_state(arm, rng)
    for i in range(10):
        js = js + rng.normal(0, 1e-3, 16)
        ctx = Context(t=0.1 + 1e-3 * i, signals={"joint_state": js.copy()})
        q_bar = ctrl._terms(np.zeros(0), ctx)["q_bar"]
        r = ctrl.reference.value(ctx.t)
        assert _true_residual(ctrl, q_bar, js[4:8], r, KQ) <= ctrl.tol * (1 + 1e-9)
    assert calls and all(type(q) is np.ndarray and q.dtype == np.float64 and q.shape == (4,) for q in calls)


@pytest.mark.parametrize("varying", [False, True])
def test_hamiltonian_only_path_equals_the_terms_path(arm, rng, varying):
    """Variant A's H (the storages' path, no full terms) is bit-identical to the terms' H and
    leaves the terms' memo alone; from the memo when it holds the point."""
    lean, full = _controller(arm, varying), _controller(arm, varying)
    js = _joint_state(arm, rng)
    for i in range(12):
        js = js + rng.normal(0, 1e-3 if i % 4 else 0.1, 16)
        ctx = Context(t=0.05 + 0.2 * i, signals={"joint_state": js.copy()})
        memo = lean._memo
        h = lean.hamiltonian(np.zeros(0), ctx)
        assert lean._memo is memo  # the terms were not computed
        t = full._terms(np.zeros(0), ctx)
        assert h == t.kinetic + full._potential_term(t) + t.T
        assert np.array_equal(lean._solve_runtime("combined", js[4:8], t.setpoint, t.kq).q_bar, t.q_bar)
        lean._terms(np.zeros(0), ctx)
        assert lean.hamiltonian(np.zeros(0), ctx) == h  # through the memo
