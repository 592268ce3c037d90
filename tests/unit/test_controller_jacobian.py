"""Closed-form local Jacobian of the impedance controller (ImpedanceController.local_jacobian).

Variants A and B have closed forms (PHYSICS.md §3.1–§3.4); each block is checked at seeded random
joint states near the bundled arm's working configuration (q ≈ q_d, θ ≈ q + K⁻¹g(q)), with and
without a tank (gates flat, on the h ramp and on the σ ramp), with a constant and a time-varying
stiffness K_q(s), along identity (16 × 16) and random tangents, against two references:

* central differences (step 1e-6) of the public ``outputs`` / ``state_derivative`` with the
  ``joint_state`` signal of the Context (and the own state) perturbed: relative error ≤ 1e-6;
* :func:`phmassage.linearization.fd_local_jacobian` (the forward-difference default): ≤ 1e-6.

"Relative" is per block: max |closed − reference| ≤ 1e-6 · max |reference| (+ 1e-12 for blocks
that vanish).  Variants C and cartesian fall back to the forward differences; that is checked too.

The ledger-power rows ``px``, ``pu``, ``ps`` of ``P = (dissipated_power, time_power,
nonpassive_power)`` are checked in the same cases against central differences (step 1e-6) of those
three public methods, written here (not :func:`phmassage.linearization.fd_power_jacobian`), and
against the forward differences of ``fd_local_jacobian``; "relative" is per power (row): max
|error| ≤ 1e-6 · max |reference row| over px, pu, ps, and a row that vanishes in the reference
(the time power with a tank or a constant setpoint) must vanish to 1e-6 of the largest row.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from tests.helpers import D_THETA, KQ_AMP, Q_D, moving_joint_reference, varying_stiffness
from tests.helpers import KQ as KQ0

from phmassage.components.arm import ArmParams, FlexibleJointArm
from phmassage.components.controller import ImpedanceController, TankParams
from phmassage.components.references import FunctionReference
from phmassage.linearization import fd_local_jacobian
from phmassage.system import Context

RTOL = 1e-6
H = 1e-6  # central-difference step
T_MIN, T_MAX, RAMP = 0.05, 2.0, 0.01
#: tank energies: gates flat (σ = h = 1), on the h ramp (near empty), on the σ ramp (near full)
TANK_ENERGIES = (1.0, T_MIN + 0.5 * RAMP, T_MAX - 0.5 * RAMP)


@pytest.fixture(scope="module")
def arm(arm_friction):
    """This module's arm: the bundled arm with motor friction (conftest)."""
    return arm_friction


def make(arm, variant, *, varying=False, energy=None, **kw):
    tank = None if energy is None else TankParams(energy, T_MIN, T_MAX, RAMP)
    if varying:
        kw.update(stiffness=varying_stiffness(), stiffness_bounds=(KQ0 - KQ_AMP, KQ0 + KQ_AMP))
    else:
        kw.setdefault("stiffness", KQ0)
    kw.setdefault("reference", moving_joint_reference())
    return ImpedanceController(arm, variant, damping=D_THETA, tank=tank, **kw)


def joint_state(arm, rng):
    """(q, θ, q̇, θ̇) near the working configuration: q ≈ q_d, θ ≈ q + K⁻¹g(q)."""
    q = Q_D + rng.normal(0.0, 0.2, 4)
    theta = q + arm.gravity(q) / arm.params.stiffness + rng.normal(0.0, 0.03, 4)
    return np.concatenate([q, theta, rng.normal(0.0, 1.0, 4), rng.normal(0.0, 1.0, 4)])


def central_differences(ctrl, x, ctx, dS, h=H):
    """(fx, yx, fs, ys) of the controller by central differences of its public evaluations."""
    js = np.asarray(ctx.signals["joint_state"], dtype=float)
    nx, m = x.size, ctrl.n

    def f(xx, signal):
        c = Context(t=ctx.t, signals={"joint_state": signal})
        xd = ctrl.state_derivative(xx, None, c) if nx else np.zeros(0)
        return np.asarray(xd, dtype=float), np.asarray(ctrl.outputs(xx, None, c), dtype=float)

    fx, yx = np.zeros((nx, nx)), np.zeros((m, nx))
    for j in range(nx):
        d = np.zeros(nx)
        d[j] = h
        (fp, yp), (fm, ym) = f(x + d, js), f(x - d, js)
        fx[:, j], yx[:, j] = (fp - fm) / (2 * h), (yp - ym) / (2 * h)
    fs, ys = np.zeros((nx, dS.shape[1])), np.zeros((m, dS.shape[1]))
    for j in range(dS.shape[1]):
        (fp, yp), (fm, ym) = f(x, js + h * dS[:, j]), f(x, js - h * dS[:, j])
        fs[:, j], ys[:, j] = (fp - fm) / (2 * h), (yp - ym) / (2 * h)
    return fx, yx, fs, ys


def powers_of(ctrl, x, u, ctx):
    """(dissipated_power, time_power, nonpassive_power) of the public methods, W."""
    return np.array(
        [ctrl.dissipated_power(x, u, ctx), ctrl.time_power(x, ctx), ctrl.nonpassive_power(x, u, ctx)]
    )


def central_power_differences(ctrl, x, u, ctx, dS, h=H):
    """(px, pu, ps) of the three ledger powers by central differences of the public power methods.

    The own state `x`, the port input `u` (θ̇ of the port) and the ``joint_state`` signal along the
    columns of `dS` are perturbed by ±h.
    """
    js = np.asarray(ctx.signals["joint_state"], dtype=float)

    def P(xx, uu, signal):
        return powers_of(ctrl, xx, uu, Context(t=ctx.t, signals={"joint_state": signal}))

    px, pu, ps = np.zeros((3, x.size)), np.zeros((3, u.size)), np.zeros((3, dS.shape[1]))
    for j in range(x.size):
        d = np.zeros(x.size)
        d[j] = h
        px[:, j] = (P(x + d, u, js) - P(x - d, u, js)) / (2 * h)
    for j in range(u.size):
        d = np.zeros(u.size)
        d[j] = h
        pu[:, j] = (P(x, u + d, js) - P(x, u - d, js)) / (2 * h)
    for j in range(dS.shape[1]):
        ps[:, j] = (P(x, u, js + h * dS[:, j]) - P(x, u, js - h * dS[:, j])) / (2 * h)
    return px, pu, ps


def check_power_rows(closed, reference, what, *, exact_pu=True):
    """px, pu, ps of `closed` against `reference` (a LocalJacobian or a (px, pu, ps) tuple).

    Relative per power (row): max |error| over the row's px, pu and ps entries divided by the
    row's largest reference entry, or by the largest entry of all rows where the reference row
    vanishes.  With `exact_pu`, ``pu`` must be exactly 0 (θ̇ is read from the signal, not the port).
    """
    if isinstance(reference, tuple):
        rpx, rpu, rps = reference
    else:
        rpx, rpu, rps = reference.px, reference.pu, reference.ps["joint_state"]
    assert closed.px is not None and closed.pu is not None and closed.ps is not None, what
    if exact_pu:
        assert not np.any(closed.pu), what
    got = np.hstack([closed.px, closed.pu, closed.ps["joint_state"]])
    ref = np.hstack([rpx, rpu, rps])
    assert got.shape == ref.shape == (3, got.shape[1]), (got.shape, ref.shape)
    overall = max(float(np.max(np.abs(ref))), 1e-300)
    errors = {}
    for r, name in enumerate(("dissipated", "time", "nonpassive")):
        scale = float(np.max(np.abs(ref[r]))) or overall
        errors[name] = float(np.max(np.abs(got[r] - ref[r]))) / scale
    worst = max(errors.values())
    assert worst <= RTOL, f"{what}: relative errors of the power rows {errors}"
    return worst


def relative_error(actual, expected, scale):
    """max |actual − expected| / scale (0 for empty blocks)."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.shape == expected.shape, (actual.shape, expected.shape)
    if not expected.size:
        return 0.0
    return float(np.max(np.abs(actual - expected))) / scale


def check_blocks(closed, reference, what):
    """Every block of `closed` against `reference` (a LocalJacobian or a (fx, yx, fs, ys) tuple).

    Relative per block (max |error| / max |reference block|).  fu and yu are exactly 0 in closed
    form (θ̇ is read from the signal, not the port): the reference's are round-off noise of the
    q̄ solves, compared relative to the largest entry of the same rows (ẋ or y).
    """
    if isinstance(reference, tuple):
        fx, yx, fs, ys = reference
        n = closed.yu.shape[0]
        ref = {"fx": fx, "yx": yx, "fu": np.zeros((fx.shape[0], n)), "yu": np.zeros((n, n))}
        ref.update(fs=fs, ys=ys)
    else:
        ref = {b: getattr(reference, b) for b in ("fx", "fu", "yx", "yu")}
        ref.update(fs=reference.fs["joint_state"], ys=reference.ys["joint_state"])
    got = {b: getattr(closed, b) for b in ("fx", "fu", "yx", "yu")}
    got.update(fs=closed.fs["joint_state"], ys=closed.ys["joint_state"])
    assert not np.any(got["fu"]) and not np.any(got["yu"])

    def peak(*blocks):
        return max([float(np.max(np.abs(ref[b]))) for b in blocks if ref[b].size] + [1e-300])

    rows = {"f": peak("fx", "fu", "fs"), "y": peak("yx", "yu", "ys")}
    errors = {}
    for b in ref:
        scale = rows[b[0]] if b in ("fu", "yu") or peak(b) == 1e-300 else peak(b)
        errors[b] = relative_error(got[b], ref[b], scale)
    worst = max(errors.values())
    assert worst <= RTOL, f"{what}: relative errors {errors}"
    return worst


CASES = [
    pytest.param(variant, varying, energy, id=f"{variant}-{'Kq(s)' if varying else 'Kq'}-tank{energy}")
    for variant in ("A", "B")
    for varying in (False, True)
    for energy in (None, *TANK_ENERGIES)
]


@pytest.mark.parametrize(("variant", "varying", "energy"), CASES)
def test_closed_form_matches_central_and_forward_differences(arm, rng, variant, varying, energy):
    """Every block, the power rows included, against central differences and fd_local_jacobian."""
    ds = [0.0, 0.0, 0.002, 0.004]  # the optional D_s term of §3.1 (the arm has motor friction)
    ctrl = make(arm, variant, varying=varying, energy=energy, torque_derivative_damping=ds)
    for i in range(4):
        t = rng.uniform(0.0, 5.0)
        x = ctrl.default_state(rng.uniform(0.0, 5.0)) if energy is not None else np.zeros(0)
        js = joint_state(arm, rng)
        ctx = Context(t=t, signals={"joint_state": js})
        for dS in (np.eye(16), rng.normal(size=(16, 5))):
            L = ctrl.local_jacobian(x, js[12:], ctx, {"joint_state": dS})
            check_blocks(L, central_differences(ctrl, x, ctx, dS), f"point {i}, central differences")
            cp = central_power_differences(ctrl, x, js[12:], ctx, dS)
            check_power_rows(L, cp, f"point {i}, central differences")
            fd = fd_local_jacobian(ctrl, x, js[12:], ctx, {"joint_state": dS})
            check_blocks(L, fd, f"point {i}, fd_local_jacobian")
            check_power_rows(L, fd, f"point {i}, fd_local_jacobian")
        if energy is not None:  # with a tank the time power is 0 (drawn from the tank)
            assert not np.any(L.px[1]) and not np.any(L.ps["joint_state"][1])


@pytest.mark.parametrize("variant", ["A", "B"])
def test_tank_gate_slopes_are_seen(arm, rng, variant):
    """On the ramps the x_t column carries the gate slopes (not only the 1/x_t terms).

    The dissipated power (1 − σ(T))P_c has ∂/∂x_t = −σ'(T)x_tP_c = x_tP_c/transition on the σ ramp
    and 0 elsewhere; oracle: central differences of the public power methods.
    """
    js = joint_state(arm, rng)
    ctx = Context(t=0.3, signals={"joint_state": js})
    dS = np.eye(16)
    for energy in (T_MIN + 0.5 * RAMP, T_MAX - 0.5 * RAMP):
        ctrl = make(arm, variant, energy=energy)
        x = ctrl.default_state(1.1)
        L = ctrl.local_jacobian(x, js[12:], ctx, {"joint_state": dS})
        P_c = ctrl.power_terms(x, ctx)["damping"]
        if energy < 1.0:  # ṡ = h(T) on its ramp: ∂ṡ/∂x_t = h'(T) x_t = x_t/transition
            assert L.fx[1, 0] == pytest.approx(x[0] / RAMP, rel=1e-12)
            assert L.px[0, 0] == 0.0  # σ = 1 flat: nothing dissipated
        else:  # σ(T) on its ramp: ∂ṡ/∂x_t = 0 and σ'(T)P_c = −P_c/transition dominates ∂ẋ_t/∂x_t
            assert L.fx[1, 0] == 0.0
            assert abs(L.fx[0, 0]) > 0.5 * P_c / RAMP
            assert L.px[0, 0] == pytest.approx(x[0] * P_c / RAMP, rel=1e-12)
        assert not np.any(L.px[1:]) and not np.any(L.px[:, 1])  # nothing else depends on (x_t, s)
        check_blocks(L, central_differences(ctrl, x, ctx, dS), f"T = {energy}")
        check_power_rows(L, central_power_differences(ctrl, x, js[12:], ctx, dS), f"T = {energy}")


@pytest.mark.parametrize("energy", [None, 1.0])
@pytest.mark.parametrize("variant", ["A", "B"])
def test_shapes_and_empty_signal_blocks(arm, rng, variant, energy):
    """Shapes are those of fd_local_jacobian (zero-size without a tank); fu = yu = pu = 0.

    ps has an entry per tangent passed in (zero for a signal the controller does not read), none
    without tangents.
    """
    ctrl = make(arm, variant, energy=energy)
    x = ctrl.default_state(0.0) if energy is not None else np.zeros(0)
    js = joint_state(arm, rng)
    ctx = Context(t=0.4, signals={"joint_state": js})
    for tangents in (None, {}, {"joint_state": rng.normal(size=(16, 3))}):
        L = ctrl.local_jacobian(x, js[12:], ctx, tangents)
        F = fd_local_jacobian(ctrl, x, js[12:], ctx, tangents)
        for b in ("fx", "fu", "yx", "yu", "px", "pu"):
            assert getattr(L, b).shape == getattr(F, b).shape, b
        assert not np.any(L.fu) and not np.any(L.yu) and not np.any(L.pu)
        assert L.fs.keys() == F.fs.keys() == L.ps.keys() == F.ps.keys() and L.ys.keys() == F.ys.keys()
        for name in L.fs:
            assert L.fs[name].shape == F.fs[name].shape and L.ys[name].shape == F.ys[name].shape
            assert L.ps[name].shape == F.ps[name].shape
    L = ctrl.local_jacobian(x, js[12:], ctx)
    assert L.fs == {} and L.ps == {}
    # a signal the controller does not read gets zero blocks of the tangents' width
    other = Context(t=0.4, signals={"joint_state": js, "other": np.ones(3)})
    L = ctrl.local_jacobian(x, js[12:], other, {"joint_state": np.eye(16), "other": np.ones((3, 2))})
    assert L.ps["other"].shape == (3, 2) and not np.any(L.ps["other"])
    assert L.fs["other"].shape == (x.size, 2) and L.ys["other"].shape == (4, 2)


@pytest.mark.parametrize("variant", ["A", "B"])
def test_reused_and_refactorized_sensitivities_agree(arm, rng, variant):
    """∂q̄/∂θ taken from the solver's workspace (factorized at q̄) and factorized anew agree.

    A cold solve (empty workspace) factorizes at q̄ (the workspace holds the exact sensitivity);
    far and tiny steps keep a matrix of an earlier point or of the last Newton iterate
    (local_jacobian factorizes, and leaves the result in the workspace for the next call).
    Solves after a Jacobian call keep the stopping rule.
    """
    dS = {"joint_state": np.eye(16)}
    js = joint_state(arm, rng)
    warm = make(arm, variant, varying=True)
    solver = warm.solver
    seen = set()
    t = 0.2
    js_prev, t_prev = js, t
    for i in range(8):
        js = js.copy()
        far = i % 2 == 0
        js[4:8] += (0.3 * rng.normal(size=4)) if far else 1e-7
        t += 0.3 if far else 1e-9
        if i == 4:  # a solve that starts at its solution with an empty workspace factorizes at q̄
            q_bar = solver.state.q_bar.copy()
            solver.reset()
            solver.warm_start = q_bar
            js = js_prev
            t = t_prev
        js_prev, t_prev = js, t
        ctx = Context(t=t, signals={"joint_state": js})
        warm.outputs(np.zeros(0), None, ctx)
        seen.add(bool(solver.state.exact))  # factorized at this q̄ by the solve?
        a = warm.local_jacobian(np.zeros(0), js[12:], ctx, dS)
        assert solver.state.exact
        b = warm.local_jacobian(np.zeros(0), js[12:], ctx, dS)  # from the workspace now
        c = make(arm, variant, varying=True).local_jacobian(np.zeros(0), js[12:], ctx, dS)  # cold
        assert np.array_equal(a.ys["joint_state"], b.ys["joint_state"])
        # warm and cold q̄ differ within the 1e-13 rad stopping rule only
        np.testing.assert_allclose(a.ys["joint_state"], c.ys["joint_state"], rtol=1e-10, atol=1e-9)
    assert seen == {True, False}, seen
    for i in range(4):  # nearby run-time solves from the workspace local_jacobian left
        ctx = Context(t=t + 1e-3 * i, signals={"joint_state": js + 1e-3 * i})
        warm.outputs(np.zeros(0), None, ctx)
        terms = warm.terms(np.zeros(0), ctx)
        kq = terms.outer.kq if variant == "A" else None
        last = solver.solve(ctx.signals["joint_state"][4:8], terms.setpoint, kq)  # the problem last solved
        assert last.q_bar is terms.outer.q_bar is solver.state.q_bar
        assert last.residual <= warm.tol


def test_fixed_point_method_has_the_closed_form_too(arm, rng):
    ctrl = make(arm, "A", method="fixed_point")
    js = joint_state(arm, rng)
    ctx = Context(t=0.9, signals={"joint_state": js})
    L = ctrl.local_jacobian(np.zeros(0), js[12:], ctx, {"joint_state": np.eye(16)})
    check_blocks(L, central_differences(ctrl, np.zeros(0), ctx, np.eye(16)), "fixed point")
    check_power_rows(L, central_power_differences(ctrl, np.zeros(0), js[12:], ctx, np.eye(16)), "fixed point")


def test_variants_c_and_cartesian_fall_back_to_forward_differences(arm, rng):
    """C and cartesian: the forward differences of the base class, power rows included.

    Oracles: fd_local_jacobian, and central differences of the public evaluations and powers.
    """
    js = joint_state(arm, rng)
    ctx = Context(t=0.5, signals={"joint_state": js})
    c = make(arm, "C")
    head = c.arm.head_pose(Q_D)[:3, 3]
    cart = ImpedanceController(
        arm, "cartesian", stiffness=200.0, damping=20.0, reference=head, posture=Q_D, posture_stiffness=3.0
    )
    dS = {"joint_state": np.eye(16)}
    for ctrl in (c, cart):
        L = ctrl.local_jacobian(np.zeros(0), js[12:], ctx, dS)
        F = fd_local_jacobian(ctrl, np.zeros(0), js[12:], ctx, dS)
        check_blocks(L, F, f"{ctrl.variant} vs fd_local_jacobian")
        check_blocks(L, central_differences(ctrl, np.zeros(0), ctx, np.eye(16)), ctrl.variant)
        check_power_rows(L, F, f"{ctrl.variant} vs fd_local_jacobian", exact_pu=False)
        cp = central_power_differences(ctrl, np.zeros(0), js[12:], ctx, np.eye(16))
        check_power_rows(L, cp, f"{ctrl.variant} power rows", exact_pu=False)


OPTION_CASES = [
    pytest.param(variant, varying, id=f"{variant}-{'Kq(s)' if varying else 'Kq'}")
    for variant in ("A", "B")
    for varying in (False, True)
]


@pytest.mark.parametrize(("variant", "varying"), OPTION_CASES)
def test_power_rows_with_a_constant_setpoint_and_no_nonpassive_terms(arm, rng, variant, varying):
    """A constant setpoint has no time power unless K_q(s) varies; no D_m, D_s: no non-passive power.

    Oracle: central differences of the public power methods; the vanishing rows exactly 0.
    """
    plain = FlexibleJointArm.bundled(replace(ArmParams.default(), motor_friction=np.zeros(4)))
    for a, ds in ((plain, 0.0), (arm, [0.0, 0.003, 0.0, 0.001])):
        ctrl = make(a, variant, varying=varying, reference=Q_D, torque_derivative_damping=ds)
        for _ in range(3):
            js = joint_state(a, rng)
            ctx = Context(t=rng.uniform(0.0, 5.0), signals={"joint_state": js})
            dS = rng.normal(size=(16, 6))
            L = ctrl.local_jacobian(np.zeros(0), js[12:], ctx, {"joint_state": dS})
            cp = central_power_differences(ctrl, np.zeros(0), js[12:], ctx, dS)
            check_power_rows(L, cp, f"constant setpoint, D_s = {ds}")
            assert np.any(L.ps["joint_state"][1]) == varying
            assert np.any(L.ps["joint_state"][2]) == (a is arm)


def test_differenced_variants_compute_their_terms_once_per_perturbed_point(arm, rng):
    """C and cartesian: the controller's forward differences (terms once per perturbed point)
    equal fd_local_jacobian on the controller itself (every call recomputed) bit for bit.

    Oracle: :func:`fd_local_jacobian` of a twin controller that saw the same points (both solvers
    follow the same sequence of problems).  A counting reference counts the term evaluations:
    one for the point and one per perturbed signal direction (the input directions are the point).
    """
    calls = []

    def counting(ref):
        return FunctionReference(lambda t: calls.append(t) or ref.value(t), ref.derivative)

    js = joint_state(arm, rng)
    ctx = Context(t=0.5, signals={"joint_state": js})
    dS = {"joint_state": np.eye(16)[:, [0, 1, 4, 5, 6, 12, 15]]}
    head = arm.head_pose(Q_D)[:3, 3]
    for variant in ("C", "cartesian"):
        if variant == "C":
            pair = [make(arm, "C", reference=counting(moving_joint_reference())) for _ in range(2)]
        else:
            line = FunctionReference(lambda t: head + 0.01 * t, lambda t: np.full(3, 0.01))
            kw = dict(stiffness=200.0, damping=20.0, posture=Q_D, posture_stiffness=3.0)
            pair = [ImpedanceController(arm, variant, reference=counting(line), **kw) for _ in range(2)]
        ctrl, twin = pair
        calls.clear()
        L = ctrl.local_jacobian(np.zeros(0), js[12:], ctx, dS)
        assert len(calls) == 1 + 7
        F = fd_local_jacobian(twin, np.zeros(0), js[12:], ctx, dS)
        for b in ("fx", "fu", "yx", "yu", "px", "pu"):
            assert np.array_equal(getattr(L, b), getattr(F, b)), (variant, b)
        for b in ("fs", "ys", "ps"):
            assert np.array_equal(getattr(L, b)["joint_state"], getattr(F, b)["joint_state"]), (variant, b)
