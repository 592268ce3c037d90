"""The per-evaluation memos of the hot path return what a fresh evaluation returns.

Oracles: a second, never-used instance of the same component evaluated at the same inputs
(deterministic code: bitwise equal for the arm and the contact interface); for the controller,
which keeps no memo (the network's ``ctx.cache`` holds its terms), the same calls without a cache
(see its test); and, for the
contact interface's closed-form junction, the matrix path of PHYSICS.md §7
(:class:`~phmassage.dirac.switched.ContactJunction` with ``G = P Ad_{T_CA}``).  Each memo must
notice a change of any input, including an input array mutated in place after the call.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.helpers import assert_close

from phmassage.components.arm import FlexibleJointArm
from phmassage.components.controller import ImpedanceController, TankParams
from phmassage.components.interface import ContactInterface
from phmassage.components.references import SampledReference
from phmassage.contact.kinematics import signed_distance
from phmassage.contact.surfaces import Ellipsoid, Plane, Sphere
from phmassage.dirac.switched import ContactJunction
from phmassage.lie.se3 import adjoint, inverse
from phmassage.lie.split import CONTACT_PROJECTION
from phmassage.system import Context

Q_D = np.array([0.0, 0.3, 0.0, 0.6])


def _arm_outputs(arm, x, u):
    return (
        arm.state_derivative(x, u),
        arm.outputs(x),
        arm.dissipated_power(x),
        arm.hamiltonian(x),
        arm.grad_hamiltonian(x),
        *arm.velocities(x),
        *arm.signals(x).values(),
    )


def _assert_same(a, b, what, rtol=0.0):
    assert len(a) == len(b)
    for i, (p, q) in enumerate(zip(a, b)):
        assert_close(p, q, rtol=rtol, atol=0.0, what=f"{what}[{i}]")


def test_arm_memo_equals_fresh_evaluation_after_inputs_change(rng):
    arm = FlexibleJointArm.bundled()
    fresh = FlexibleJointArm.bundled
    x = arm.state_from(rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 4), rng.normal(size=4), rng.normal(size=4))
    u = rng.normal(size=10)
    first = _arm_outputs(arm, x, u)
    _assert_same(first, _arm_outputs(fresh(), x, u), "same x")
    # a different x, then the first again (the memo holds one entry)
    x2 = x + 1e-3 * rng.normal(size=16)
    _assert_same(_arm_outputs(arm, x2, u), _arm_outputs(fresh(), x2, u), "new x")
    _assert_same(_arm_outputs(arm, x, u), first, "back to x")
    # the same array object mutated in place after the call
    for i, dv in ((8, 0.5), (13, -0.2), (0, -0.1), (5, 0.05)):  # p, p_θ, q, θ, one at a time
        arm.state_derivative(x, u)
        x[i] += dv
        _assert_same(_arm_outputs(arm, x, u), _arm_outputs(fresh(), x, u), f"x[{i}] mutated in place")
    # the input enters the state derivative only, and is never memoized
    u2 = u.copy()
    u2[5] += 3.0
    assert_close(arm.state_derivative(x, u2), fresh().state_derivative(x, u2), what="new u")
    # other calls on the shared Pinocchio Data between two evaluations do not leak in
    arm.gravity(np.ones(4))
    arm.head_pose(-np.ones(4))
    _assert_same(_arm_outputs(arm, x, u), _arm_outputs(fresh(), x, u), "Data reused in between")
    # a list is accepted like an array
    _assert_same(_arm_outputs(arm, list(x), u), _arm_outputs(fresh(), x, u), "list input")


def _controller(arm, variant="A", tank=None):
    if variant == "cartesian":
        head = arm.head_pose(Q_D)[:3, 3]
        moves = np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.0], [0.0, 0.02, 0.0]])
        ref = SampledReference([0.0, 1.0, 2.0], head + moves)
        return ImpedanceController(
            arm,
            variant,
            stiffness=200.0,
            damping=20.0,
            reference=ref,
            posture=Q_D,
            posture_stiffness=3.0,
            n_samples=16,
        )
    t = np.linspace(0.0, 2.0, 9)
    ref = SampledReference(t, Q_D + 0.2 * np.sin(np.outer(t, [1.0, 2.0, 0.5, 1.5])), bc_type="clamped")
    return ImpedanceController(
        arm,
        variant,
        stiffness=[150, 150, 80, 80],
        damping=[8, 8, 3, 3],
        reference=ref,
        tank=tank,
        n_samples=16,
    )


def _ctrl_outputs(ctrl, x, ctx, storage_first):
    calls = [
        lambda: ctrl.outputs(x, None, ctx),
        lambda: np.array([ctrl.dissipated_power(x, None, ctx)]),
        lambda: np.array([ctrl.time_power(x, ctx)]),
        lambda: np.array([ctrl.nonpassive_power(x, None, ctx)]),
        lambda: ctrl.state_derivative(x, None, ctx),
        lambda: ctrl.grad_hamiltonian(x, ctx),
        lambda: np.array([ctrl.hamiltonian(x, ctx)]),
    ]
    if storage_first:  # the storages' path (save points) asks for H alone, first
        calls = calls[-1:] + calls[:-1]
    out = [c() for c in calls]
    return out[1:] + out[:1] if storage_first else out


CONTROLLER_CASES = [("A", None), ("A", TankParams(initial_energy=0.5)), ("C", None), ("cartesian", None)]


@pytest.mark.parametrize(("variant", "tank"), CONTROLLER_CASES, ids=["A", "A-tank", "C", "cartesian"])
def test_controller_cached_evaluation_equals_uncached_evaluation(rng, variant, tank):
    """The terms cached in ``ctx.cache`` give what a context without cache recomputes.

    Oracles: a twin controller called with contexts without cache (every call recomputes the
    terms) along the same sequence of points: bit for bit, in either order of the calls (the
    solver solves each distinct problem once, so both warm starts follow the same sequence);
    and a never-used controller, to 1e-9 relative (q̄ depends on the warm start within the
    1e-13 rad stopping rule: K·1e-13 ≈ 1e-10 N·m in the torques; a stale cache is off by O(1)).
    """
    arm = FlexibleJointArm.bundled()
    ctrl, twin = _controller(arm, variant, tank), _controller(arm, variant, tank)
    th = Q_D + arm.gravity(Q_D) / arm.params.stiffness
    js = np.concatenate([Q_D + 0.01, th, rng.normal(size=4), rng.normal(size=4)])
    x = ctrl.default_state(0.7)
    for k in range(12):
        js_k = js + 1e-4 * k * rng.normal(size=16)
        t = 0.7 + (0.3 if k == 6 else 1e-3 * k)  # a far jump once
        if tank is not None:
            x = x + np.array([1e-3, 1e-3])
        signals = {"joint_state": js_k}
        ctx = Context(t=t, signals=signals, cache={})
        plain = Context(t=t, signals=signals)
        got = _ctrl_outputs(ctrl, x, ctx, storage_first=k % 2 == 0)
        _assert_same(got, _ctrl_outputs(twin, x, plain, storage_first=k % 3 == 0), f"step {k}")
        assert ctrl.terms(x, ctx) is ctx.cache["terms"] is ctrl.terms(x, ctx)  # one evaluation per point
        assert ctrl.terms(x, plain) is not twin.terms(x, plain)
        if k in (0, 6, 11):
            _assert_same(
                got, _ctrl_outputs(_controller(arm, variant, tank), x, plain, False), f"fresh {k}", 1e-9
            )
    if tank is None:  # the time enters (the reference time is the tank's state otherwise)
        assert not np.allclose(ctrl.outputs(x, None, Context(t=1.3, signals=signals)), got[0])


@pytest.mark.parametrize("variant", ["A", "C"])
def test_controller_runs_are_identical_with_and_without_the_network_cache(variant):
    """A short scenario run with ``network.caching`` off reproduces the cached run bit for bit.

    Oracle: the same run with the cache disabled (every component evaluated at every call); the
    controller's solver solves each distinct problem once, so even the warm-started q̄ (and
    LSODA, which amplifies its round-off) follows the same sequence.  C: differenced Jacobians
    (0.6 s: a contact event and Jacobian calls).
    """
    from phmassage.tasks.run import simulate_scenario
    from phmassage.tasks.scenarios import build_scenario

    runs = []
    for caching in (True, False):
        sc = build_scenario("lying", "pressing", controller=variant, duration=0.6)
        sc.network.caching = caching
        runs.append(simulate_scenario(sc))
    a, b = runs
    assert a.stats.rhs_calls == b.stats.rhs_calls and a.stats.jac_calls == b.stats.jac_calls
    assert np.array_equal(a.t, b.t) and np.array_equal(a.x, b.x)
    if variant == "C":
        assert a.stats.jac_calls > 0


SURFACES = {"plane": Plane(), "sphere": Sphere(0.15), "ellipsoid": Ellipsoid((0.25, 0.18, 0.12))}


def _interface_case(rng, surface):
    T_s = np.eye(4)
    T_s[:3, 3] = rng.normal(0, 0.1, 3)
    g = signed_distance(Sphere(0.02), np.eye(4), surface, T_s)  # a point of the surface
    T_h = np.eye(4)
    T_h[:3, 3] = g.point_2 + g.normal * (0.02 - 0.004)  # 4 mm penetration
    ctx = Context(t=0.1, mode=1, signals={"head_pose": T_h.ravel(), "surface_pose": T_s.ravel()})
    return ctx, np.array([1e-4, -2e-4, 3e-5]), rng.normal(0, 0.05, 12)


def _ci_outputs(ci, x, u, ctx):
    st = ci.evaluate(x, u, ctx)
    return (
        ci.outputs(x, u, ctx),
        ci.state_derivative(x, u, ctx),
        np.array([ci.dissipated_power(x, u, ctx), ci.hamiltonian(x, ctx), ci.switching_function(x, ctx)]),
        st.xi,
        st.w_c,
        st.frame,
    )


@pytest.mark.parametrize("name", list(SURFACES))
def test_interface_memo_equals_fresh_evaluation_after_inputs_change(rng, name):
    surface = SURFACES[name]
    ci = ContactInterface(surface)
    ctx, x, u = _interface_case(rng, surface)
    first = _ci_outputs(ci, x, u, ctx)
    _assert_same(first, _ci_outputs(ContactInterface(surface), x, u, ctx), "same inputs")
    assert first[0][2] != 0.0  # in contact: a normal force
    # every input mutated in place after a call: u, x, both poses
    for what, arr, idx, dv in (
        ("u", u, 4, 0.3),
        ("x", x, 0, 1e-4),
        ("head_pose", ctx.signals["head_pose"], 11, -1e-3),
        ("surface_pose", ctx.signals["surface_pose"], 3, 2e-3),
    ):
        ci.outputs(x, u, ctx)
        arr[idx] += dv
        _assert_same(_ci_outputs(ci, x, u, ctx), _ci_outputs(ContactInterface(surface), x, u, ctx), what)
    # the mode
    sep = Context(t=ctx.t, mode=0, signals=ctx.signals)
    _assert_same(_ci_outputs(ci, x, u, sep), _ci_outputs(ContactInterface(surface), x, u, sep), "mode")
    assert not np.any(ci.outputs(x, u, sep))


@pytest.mark.parametrize("name", list(SURFACES))
def test_interface_closed_form_junction_matches_matrix_path(rng, name):
    """ξ, y and the frame against ContactJunction.apply with G = P Ad_{T_CA} (PHYSICS.md §7)."""
    surface = SURFACES[name]
    ci = ContactInterface(surface)
    ctx, x, u = _interface_case(rng, surface)
    T_h = ctx.signals["head_pose"].reshape(4, 4)
    T_s = ctx.signals["surface_pose"].reshape(4, 4)
    st = ci.evaluate(x, u, ctx)
    geom = signed_distance(ci.head, T_h, surface, T_s)
    assert_close(st.frame, geom.frame, atol=1e-15, what="T_wc")
    assert st.delta == pytest.approx(geom.delta, abs=1e-16)
    G = CONTACT_PROJECTION @ adjoint(inverse(geom.frame))

    def at_origin(V, p):  # twist given at p (world axes) -> at the world origin
        return np.concatenate([V[:3] + np.cross(p, V[3:]), V[3:]])

    Vh, Vu = at_origin(u[:6], T_h[:3, 3]), at_origin(u[6:], T_s[:3, 3])
    junction = ContactJunction()
    _, _, xi = junction.apply(1, G, Vu, Vh, np.zeros(4))
    assert_close(st.xi, xi, atol=1e-15, what="xi")
    W_hum, W_head, _ = junction.apply(1, G, Vu, Vh, st.w_c)

    def at_point(W, p):  # wrench at the world origin -> at p
        return np.concatenate([W[:3], W[3:] - np.cross(p, W[:3])])

    y = -np.concatenate([at_point(W_head, T_h[:3, 3]), at_point(W_hum, T_s[:3, 3])])
    assert_close(st.y, y, atol=1e-13 * np.max(np.abs(y)), what="y")


def test_sampled_reference_value_and_derivative_match_the_separate_calls():
    t = np.linspace(0.0, 2.0, 9)
    ref = SampledReference(t, np.sin(np.outer(t, [1.0, 2.0, 3.0, 4.0])), bc_type="clamped")
    for tt in (-1.0, 0.0, 0.1, 0.25, 1.0, 1.99, 2.0, 3.0):  # held, the breaks, inside
        v, d = ref.value_and_derivative(tt)
        assert np.array_equal(v, ref.value(tt)) and np.array_equal(d, ref.derivative(tt))


def test_human_scalar_hot_path_matches_the_matrix_formulas(rng):
    from phmassage.components.human import HumanBody, HumanParams

    for params in (HumanParams.lying(), HumanParams.sitting()):
        body = HumanBody(params)
        K, D = body.stiffness_matrix, body.damping_matrix
        x = body.default_state() + rng.normal(0, 0.01, 6)
        u = rng.normal(0, 5, 6)
        dq = x[3:] / params.mass
        xdot = np.concatenate([dq, u[:3] - K @ (x[:3] - params.rest_position) - D @ dq])
        assert_close(body.state_derivative(x, u), xdot, rtol=1e-14, atol=1e-14, what="xdot")
        assert body.dissipated_power(x, u) == pytest.approx(float(dq @ D @ dq), rel=1e-14)
