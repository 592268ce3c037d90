"""Unit tests of ContactInterface (PHYSICS.md §4, §6, §7).

Oracles: the power identity ``Σ_ports uᵀy = dU/dt + Ṗ + P_HC + P_slip`` with dU/dt from finite
differences in time of U(d) along rigid motions of the head and of the human (not from the
element's own ḋ); ``V_head = V_hum`` (one rigid motion) ⇒ ξ = 0 (PHYSICS.md §7); Newton's third
law and the moment arm of the contact point; mode/reset bookkeeping of §6.  Fast paths against
reference paths: the contract's defaults built from the interface's own members, the full
:class:`ContactState`, the uncached evaluation, the law kernels and ``signed_distance``.  The
feed-through against central differences of the outputs and its closed form ``λdⁿwwᵀ``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from tests.helpers import SURFACES, assert_close
from tests.helpers import pose as _pose

from phmassage import kernels
from phmassage.components.interface import ContactEvaluation, ContactInterface
from phmassage.components.springs import TangentialTissueParams, spring_slider
from phmassage.components.tissue import HuntCrossleyParams, KelvinVoigtParams
from phmassage.contact.kinematics import signed_distance
from phmassage.contact.surfaces import Plane, Sphere
from phmassage.errors import ParameterError
from phmassage.lie.so3 import exp3
from phmassage.system import AbstractPHSystem, Context, check_structure


def _random_rotation(rng, scale=1.0):
    return exp3(rng.normal(size=3) * scale)


def _setup(rng, surface, depth):
    """Human pose (random), head pose with its centre at distance r − depth from the surface."""
    T_ws = _pose(_random_rotation(rng, 0.5), rng.normal(size=3) * 0.2)
    # a point on the surface and its outward normal, in the surface frame
    if isinstance(surface, Plane):
        p_loc = np.array([*rng.normal(size=2) * 0.1, 0.0])
        n_loc = np.array([0.0, 0.0, 1.0])
    else:
        direction = rng.normal(size=3)
        direction[2] = abs(direction[2]) + 0.5
        p_loc = surface.support(direction / np.linalg.norm(direction))
        n_loc = surface.normal(p_loc)
    r = 0.02
    c_loc = p_loc + (r - depth) * n_loc
    T_wh = _pose(_random_rotation(rng), T_ws[:3, :3] @ c_loc + T_ws[:3, 3])
    return T_wh, T_ws


def _ctx(T_wh, T_ws, mode=1):
    return Context(mode=mode, signals={"head_pose": T_wh.ravel(), "surface_pose": T_ws.ravel()})


def _moved(T, V, t):
    """T(t): origin moves with v, axes rotate with ω (V = (v, ω) at the origin, world axes)."""
    return _pose(exp3(t * V[3:]) @ T[:3, :3], T[:3, 3] + t * V[:3])


def _dU_dt(ci, T_wh, T_ws, V_head, V_hum, h=2e-5):
    """Fourth-order central difference of U(d(t)) along the rigid motions."""
    U = lambda t: ci.normal_energy(_ctx(_moved(T_wh, V_head, t), _moved(T_ws, V_hum, t)))
    return (-U(2 * h) + 8 * U(h) - 8 * U(-h) + U(-2 * h)) / (12 * h)


@pytest.mark.parametrize("name", list(SURFACES))
def test_port_power_equals_storage_rate_plus_dissipation(name, rng):
    """Oracle: Σ uᵀy = dU/dt (finite differences in time) + Ṗ + P_diss, to 1e-10 relative-ish."""
    surface = SURFACES[name]
    ci = ContactInterface(surface, head_radius=0.02)
    worst = 0.0
    n_clamped = 0
    for _ in range(60):
        depth = rng.uniform(0.001, 0.015)
        T_wh, T_ws = _setup(rng, surface, depth)
        speed = rng.choice([0.05, 0.6])  # 0.6 m/s: often beyond k/λ, the HC clamp is active
        V_head = np.concatenate((rng.normal(size=3) * speed, rng.normal(size=3) * 0.5))
        V_hum = np.concatenate((rng.normal(size=3) * 0.03, rng.normal(size=3) * 0.2))
        u = np.concatenate((V_head, V_hum))
        Y = 0.4 * 20.0 / 1e3
        x = np.array([*rng.uniform(-1, 1, 2) * Y, rng.uniform(-0.5, 0.5)])
        ctx = _ctx(T_wh, T_ws)
        assert ci.switching_function(x, ctx) == pytest.approx(-depth, abs=1e-9)
        y = ci.outputs(x, u, ctx)
        port = float(u @ y)
        st = ci.contact_state(x, u, ctx)
        n_clamped += st.normal_force == 0.0
        dU = _dU_dt(ci, T_wh, T_ws, V_head, V_hum)
        dP = float(ci.grad_hamiltonian(x, ctx) @ ci.state_derivative(x, u, ctx))
        diss = ci.dissipated_power(x, u, ctx)
        assert diss >= 0.0
        scale = max(abs(port), abs(dU), abs(dP), diss, 1e-6)
        # the element's own identity (exact algebra): Σuᵀy = w_cᵀξ = f ḋ + w_tᵀξ_t
        assert abs(port - float(st.w_c @ st.xi)) <= 1e-12 * scale
        # U(d) + P(g): its ḋ against the time derivative of the geometric U
        resid = port - (dU + dP + diss)
        worst = max(worst, abs(resid) / scale)
    # FD of U carries ~1e-11 relative error (h = 2e-5, fourth order); the identity itself is exact.
    assert worst < 1e-9, worst
    assert n_clamped > 3
    print(f"{name}: worst relative residual {worst:.2e}, clamped samples {n_clamped}")


def test_power_identity_tight_on_plane(rng):
    """Oracle: same identity, plane with a translating head (U(t) smooth, FD error ≪ 1e-10)."""
    ci = ContactInterface(Plane(), head_radius=0.02)
    T_ws = np.eye(4)
    for _ in range(30):
        depth = rng.uniform(0.002, 0.012)
        T_wh = _pose(np.eye(3), np.array([0.0, 0.0, 0.02 - depth]))
        V_head = np.concatenate((rng.normal(size=3) * 0.05, rng.normal(size=3) * 0.3))
        V_hum = np.zeros(6)
        u = np.concatenate((V_head, V_hum))
        x = np.array([0.002, -0.001, 0.3])
        ctx = _ctx(T_wh, T_ws)
        port = float(u @ ci.outputs(x, u, ctx))
        # U along the motion in closed form: d(t) = depth − t v_z  (rotation about the centre keeps d)
        p = HuntCrossleyParams()
        dU = p.stiffness * depth**p.exponent * (-V_head[2])
        dP = float(ci.grad_hamiltonian(x) @ ci.state_derivative(x, u, ctx))
        resid = port - (dU + dP + ci.dissipated_power(x, u, ctx))
        assert abs(resid) <= 1e-10 * max(1.0, abs(port)), resid


def test_common_rigid_motion_gives_zero_relative_twist(rng):
    """Oracle: PHYSICS.md §7, V_head = V_hum (one rigid motion) ⇒ ξ = 0 and no port power."""
    ci = ContactInterface(SURFACES["ellipsoid"])
    for _ in range(20):
        T_wh, T_ws = _setup(rng, ci.surface, 0.005)
        v_s, w = rng.normal(size=3) * 0.1, rng.normal(size=3)
        V_hum = np.concatenate((v_s, w))
        V_head = np.concatenate((v_s + np.cross(w, T_wh[:3, 3] - T_ws[:3, 3]), w))  # same body, at head point
        u = np.concatenate((V_head, V_hum))
        x = np.array([0.003, 0.001, 0.2])
        st = ci.contact_state(x, u, _ctx(T_wh, T_ws))
        assert np.max(np.abs(st.xi)) < 1e-14
        assert abs(float(u @ st.y)) < 1e-14


def test_newton_third_law_and_moment_arm(rng):
    """Oracle: wrenches on head and human cancel; the force acts at the contact point, normal +f."""
    ci = ContactInterface(SURFACES["sphere"])
    for _ in range(20):
        T_wh, T_ws = _setup(rng, ci.surface, 0.008)
        u = rng.normal(size=12) * 0.02
        x = np.array([0.002, -0.003, 0.1])
        st = ci.contact_state(x, u, _ctx(T_wh, T_ws))
        W_head, W_hum = -st.y[:6], -st.y[6:]  # wrenches applied on the bodies
        R_wc, p_c = st.frame[:3, :3], st.frame[:3, 3]
        F = R_wc @ np.array([-st.w_c[0], -st.w_c[1], st.normal_force])  # on the head
        assert_close(W_head[:3], F, atol=1e-12, what="force on head")
        assert_close(W_hum[:3], -F, atol=1e-12, what="force on human")
        tz = -st.w_c[3] * R_wc[:, 2]
        assert_close(W_head[3:], np.cross(p_c - T_wh[:3, 3], F) + tz, atol=1e-12, what="moment on head")
        assert_close(W_hum[3:], np.cross(p_c - T_ws[:3, 3], -F) - tz, atol=1e-12, what="moment on human")
        assert st.normal_force > 0


def test_normal_force_value_and_direction():
    """Oracle: §9.2 defaults, f(10 mm, ḋ = 0) = 5 N pushing the head along +normal."""
    ci = ContactInterface(Plane(), head_radius=0.02, tangential=None)
    assert ci.n_states == 0
    T_wh = _pose(np.eye(3), np.array([0.1, 0.2, 0.01]))
    y = ci.outputs(np.zeros(0), np.zeros(12), _ctx(T_wh, np.eye(4)))
    assert_close(-y[:3], [0.0, 0.0, 5.0], atol=1e-12)
    assert_close(-y[6:9], [0.0, 0.0, -5.0], atol=1e-12)
    assert_close(ci.hamiltonian(np.zeros(0), _ctx(T_wh, np.eye(4))), 5e3 * 0.01**2.5 / 2.5, rtol=1e-12)


def test_separated_mode_is_inert_and_reset_books_energy():
    """Oracle: PHYSICS.md §6 contact break option 1: frozen g, E_reset = P(g) at make."""
    ci = ContactInterface(Plane())
    T_wh = _pose(np.eye(3), np.array([0.0, 0.0, 0.05]))
    ctx = _ctx(T_wh, np.eye(4), mode=0)
    x = np.array([0.004, 0.0, 0.2])
    u = np.ones(12)
    assert ci.switching_function(x, ctx) == pytest.approx(0.03)
    assert ci.mode_for(0.03) == 0 and ci.mode_for(0.0) == 1 and ci.mode_for(-1e-9) == 1
    assert np.all(ci.outputs(x, u, ctx) == 0.0)
    assert np.all(ci.state_derivative(x, u, ctx) == 0.0)
    assert ci.dissipated_power(x, u, ctx) == 0.0
    P = ci.tangential.stored_energy(x)
    assert ci.hamiltonian(x, ctx) == P  # H continuous across the break
    x_new, e_reset = ci.reset(x, 1, ctx)
    assert np.all(x_new == 0.0) and e_reset == pytest.approx(P, rel=1e-15)
    x_same, e0 = ci.reset(x, 0, ctx)
    assert np.all(x_same == x) and e0 == 0.0


def test_structure_matches_state_derivative_when_slider_is_elastic(rng):
    """Oracle: q̇ = −R∂P + g u for the tangential part when the HC damping term vanishes (ḋ = 0)."""
    ci = ContactInterface(Plane())
    T_ws = _pose(_random_rotation(rng, 0.3), rng.normal(size=3) * 0.1)
    T_wh, _ = _pose(np.eye(3), T_ws[:3, :3] @ np.array([0.01, 0.02, 0.012]) + T_ws[:3, 3]), None
    ctx = _ctx(T_wh, T_ws)
    n = T_ws[:3, 2]
    for _ in range(10):
        V_head = np.concatenate((rng.normal(size=3) * 0.05, rng.normal(size=3) * 0.3))
        V_head[:3] -= (V_head[:3] @ n) * n  # tangential head motion: ḋ = 0
        u = np.concatenate((V_head, np.zeros(6)))
        x = np.array([0.003, 0.001, 0.1])
        J, R, g = ci.structure(x, ctx)
        assert_close((J - R) @ ci.grad_hamiltonian(x) + g @ u, ci.state_derivative(x, u, ctx), rtol=1e-9,
                     atol=1e-13)  # fmt: skip


def test_kelvin_voigt_normal_law_accepted():
    ci = ContactInterface(Plane(), normal=KelvinVoigtParams(stiffness=1e3, damping=10.0), tangential=None)
    T_wh = _pose(np.eye(3), np.array([0.0, 0.0, 0.01]))
    y = ci.outputs(np.zeros(0), np.zeros(12), _ctx(T_wh, np.eye(4)))
    assert_close(-y[2], 10.0, rtol=1e-12)


def test_errors():
    with pytest.raises(ParameterError, match="`surface`"):
        ContactInterface("plane")
    with pytest.raises(ParameterError, match="`head_radius`"):
        ContactInterface(Plane(), head_radius=-0.02)
    with pytest.raises(ParameterError, match="`normal`"):
        ContactInterface(Plane(), normal=3.0)
    with pytest.raises(ParameterError, match="`tangential`"):
        ContactInterface(Plane(), tangential=3.0)
    with pytest.raises(ParameterError, match="`tangential_stiffness`"):
        ContactInterface(Plane(), tangential=TangentialTissueParams(tangential_stiffness=-1.0))


def test_declaration():
    ci = ContactInterface(Plane())
    assert [p.name for p in ci.ports] == ["head", "hum"]
    assert all(p.dim == 6 and p.causality == "effort_out" and p.frame == "world" for p in ci.ports)
    assert [s.name for s in ci.signal_inputs] == ["head_pose", "surface_pose"]
    assert ci.modes == ("separated", "contact") and ci.has_feedthrough
    assert "has_feedthrough" not in vars(ContactInterface)  # derived from the declared feedthrough
    assert ci.state_layout == (("tangential", 3),)


# ----------------------------------------------------------------------------- fast paths


def _point(rng, surface, gap, mode=1):
    """Poses with the head centre at r + `gap` from the surface (gap < 0: penetration), x, u."""
    T_s = np.eye(4)
    T_s[:3, :3] = exp3(rng.normal(0, 0.5, 3))
    T_s[:3, 3] = rng.normal(0, 0.1, 3)
    g = signed_distance(Sphere(0.02), np.eye(4), surface, T_s)  # a point of the surface
    T_h = np.eye(4)
    T_h[:3, :3] = exp3(rng.normal(size=3))
    T_h[:3, 3] = g.point_2 + g.normal * (0.02 + gap)
    ctx = Context(t=0.3, mode=mode, signals={"head_pose": T_h.ravel(), "surface_pose": T_s.ravel()})
    return ctx, rng.normal(0, 2e-3, 3), rng.normal(0, 0.1, 12)


def _variants(surface):
    return [
        ContactInterface(surface),
        ContactInterface(surface, normal=KelvinVoigtParams()),
        ContactInterface(surface, tangential=None),
    ]


def _same(a, b):
    return np.asarray(a).tobytes() == np.asarray(b).tobytes()


@pytest.mark.parametrize("name", list(SURFACES))
@pytest.mark.parametrize("gap", [-0.006, -0.001, 0.004])
@pytest.mark.parametrize("mode", [0, 1])
def test_fast_paths_equal_the_reference_paths(rng, name, gap, mode):
    """Bitwise: ``state_derivative_and_powers`` = the contract's default built from the
    interface's own ``state_derivative``/``dissipated_power``/...; outputs, ẋ and P = the fields
    of the full ContactState; the cached path (a network's ``ctx.cache``) = the uncached one;
    the state's force, dissipations and rates = the law kernels at its (d, ḋ) and (q, ξ_t, f).
    The frame against ``signed_distance`` (1e-15)."""
    surface = SURFACES[name]
    for ci in _variants(surface):
        for _ in range(3):
            ctx, x, u = _point(rng, surface, gap, mode)
            x = x[: ci.n_states]
            y = ci.outputs(x, u, ctx)
            got = ci.state_derivative_and_powers(x, u, ctx)
            ref = AbstractPHSystem.state_derivative_and_powers(ci, x, u, ctx)
            assert (got[0] is None) == (ref[0] is None) == (ci.n_states == 0)
            assert ci.n_states == 0 or _same(got[0], ref[0])
            assert got[1:] == ref[1:] and got[2:] == (0.0, 0.0)
            st = ci.evaluate(x, u, ctx)
            assert _same(y, st.y) and y.shape == (12,)
            assert _same(ci.state_derivative(x, u, ctx), st.q_dot[: ci.n_states])
            assert got[1] == ci.dissipated_power(x, u, ctx) == st.p_normal + st.p_slip
            # the network's evaluation cache of the point gives the same floats
            net = dataclasses.replace(ctx, cache={})
            assert _same(ci.outputs(x, u, net), y)
            cached = ci.state_derivative_and_powers(x, u, net)
            assert ci.n_states == 0 or _same(cached[0], got[0])
            assert cached[1:] == got[1:] and ci.hamiltonian(x, net) == ci.hamiltonian(x, ctx)
            assert ci.switching_function(x, net) == ci.switching_function(x, ctx) == st.delta
            assert ci.hamiltonian(x, ctx) == ci.normal_energy(ctx) + ci.tangential_energy(x)
            if mode == 1:  # the kernels of the laws
                assert (st.normal_force, st.p_normal) == ci.normal.force_and_power(st.d, st.d_dot)
                if ci.tangential is not None:
                    r = spring_slider(
                        *x, st.xi[0], st.xi[1], st.xi[3], st.normal_force, ci.tangential.coefficients
                    )
                    assert _same(st.q_dot, r[3:6]) and st.p_slip == r.power
                    assert _same(st.w_c, (r.w_x, r.w_y, -st.normal_force, r.tau))
            else:
                assert not y.any() and got[1] == 0.0 and st.q_dot.shape == (3,)
            T_h, T_s = (np.reshape(ctx.signals[k], (4, 4)) for k in ("head_pose", "surface_pose"))
            assert_close(st.frame, signed_distance(ci.head, T_h, surface, T_s).frame, atol=1e-15)


def test_returns_new_arrays(rng):
    """A caller mutating a returned array does not change later results (cached or not)."""
    ci = ContactInterface(Plane())
    ctx, x, u = _point(rng, Plane(), -0.004)
    for c in (ctx, dataclasses.replace(ctx, cache={})):
        y = ci.outputs(x, u, c)
        xd = ci.state_derivative_and_powers(x, u, c)[0]
        st = ci.contact_state(x, u, c)
        y0, xd0 = y.copy(), xd.copy()
        for arr in (y, xd, st.y, st.q_dot, st.xi, st.w_c):
            arr[:] = np.nan
        assert _same(ci.outputs(x, u, c), y0)
        assert _same(ci.state_derivative(x, u, c), xd0)
        assert _same(ci.state_derivative_and_powers(x, u, c)[0], xd0)
        assert ci.outputs(x, u, c) is not ci.outputs(x, u, c)


@pytest.mark.parametrize("name", list(SURFACES))
def test_switching_function_reads_any_pose_format(rng, name):
    """Δ (the Plane's Δ-only path included) equals the geometry's Δ of a fresh evaluation; 4×4
    poses and lists are read like the flat rows."""
    surface = SURFACES[name]
    ci = ContactInterface(surface)
    ctx, x, u = _point(rng, surface, -0.003)
    st = ci.evaluate(x, u, ctx)
    assert ci.switching_function(x, ctx) == st.delta == ci.contact_frame(ctx).delta < 0.0
    ctx44 = Context(ctx.t, 1, {k: np.reshape(v, (4, 4)) for k, v in ctx.signals.items()})
    ctxl = Context(ctx.t, 1, {k: list(v) for k, v in ctx.signals.items()})
    for c in (ctx44, ctxl):
        assert ci.switching_function(x, c) == st.delta
        assert _same(ContactInterface(surface).outputs(list(x), list(u), c), st.y)


# ----------------------------------------------------------------------------- feed-through


@pytest.mark.parametrize("name", list(SURFACES))
@pytest.mark.parametrize("normal", ["hc", "kv"])
def test_feedthrough_is_the_incremental_input_jacobian(rng, name, normal):
    """``S + P`` = ∂y/∂u at u = 0 by central differences of ``outputs`` (1e-7 relative; the law
    is linear in ḋ near ḋ = 0); S = 0 and ``P = κ wwᵀ ⪰ 0`` in closed form, κ = λdⁿ (HC) or c
    (KV), ``w = (z_c, h × z_c, −z_c, −s × z_c)``; zero in the separated mode."""
    surface = SURFACES[name]
    law = HuntCrossleyParams() if normal == "hc" else KelvinVoigtParams()
    ci = ContactInterface(surface, normal=law)
    for _ in range(3):
        ctx, x, _ = _point(rng, surface, -rng.uniform(0.002, 0.01))
        S, P = ci.feedthrough(x, ctx)
        check_structure(ci, x, ctx, name="contact")
        h = 1e-6
        D = np.column_stack(
            [(ci.outputs(x, h * e, ctx) - ci.outputs(x, -h * e, ctx)) / (2 * h) for e in np.eye(12)]
        )
        assert_close(S + P, D, atol=1e-7 * np.max(np.abs(D)), what="S + P")
        assert np.max(np.abs(S)) <= 1e-12 * np.max(np.abs(P))
        geo = ci.contact_frame(ctx)
        n, hh, ss = np.array(geo.z_c), np.array(geo.head_arm), np.array(geo.surface_arm)
        w = np.concatenate((n, np.cross(hh, n), -n, -np.cross(ss, n)))
        d = -geo.delta
        kappa = law.damping * d**law.exponent if normal == "hc" else law.damping
        assert_close(P, kappa * np.outer(w, w), rtol=1e-12, atol=1e-12 * kappa, what="P")
        sep = dataclasses.replace(ctx, mode=0)
        assert not any(M.any() for M in ci.feedthrough(x, sep))


@pytest.mark.slow
def test_feedthrough_is_psd_at_the_states_of_a_run():
    """P ⪰ 0 (and S skew) by :func:`check_structure` at every saved state of a 1.5 s kneading run
    of the lying scenario, with the contexts the network builds (oracle: the eigenvalues)."""
    from phmassage.tasks.run import simulate_scenario
    from phmassage.tasks.scenarios import build_scenario

    sc = build_scenario("lying", "kneading", duration=1.5)
    res = simulate_scenario(sc)
    net = sc.network
    ci = net.components["contact"]
    sources = {inp.split(".")[1]: out for out, inp in net.signal_connections if inp.startswith("contact.")}
    xs = net.component_slice("contact")
    n_contact = 0
    for t, x, mode in zip(res.t[::5], res.x[::5], res.mode[::5], strict=True):
        ev = net.evaluate(t, x, mode)
        ctx = Context(t, int(mode[0]), {k: ev.signals[v] for k, v in sources.items()})
        check_structure(ci, x[xs], ctx, name="contact")
        P = ci.feedthrough(x[xs], ctx)[1]
        assert np.linalg.eigvalsh(P)[0] >= -1e-12 * max(1.0, np.max(np.abs(P)))
        n_contact += bool(P.any())
    assert n_contact > 10


# ----------------------------------------------------------------------------- on a network


def _anchored_head_class():
    """Test double of the arm's head: a 3-DOF point mass on a spring to an anchor (no rotation).

    State (q, p); H = |p|²/(2m) + ½k|q − q_a|²; port ``tool`` (6, flow_out, world, at the head
    centre): W in, V = (p/m, 0) out; signal ``head_pose``.
    """
    from phmassage.ports import FLOW_OUT, PortKind, PowerPort, SignalPort
    from phmassage.system import AbstractPHSystem

    class AnchoredHead(AbstractPHSystem):
        signal_outputs = (SignalPort("head_pose", 16),)

        def __init__(self, mass, stiffness, anchor):
            self.m, self.k, self.a = mass, stiffness, np.asarray(anchor, float)

        state_layout = (("q", 3), ("p", 3))
        ports = (PowerPort("tool", 6, FLOW_OUT, PortKind.SPATIAL, "world"),)

        def hamiltonian(self, x, ctx=None):
            dq = x[:3] - self.a
            return float(x[3:] @ x[3:] / (2 * self.m) + 0.5 * self.k * dq @ dq)

        def grad_hamiltonian(self, x, ctx=None):
            return np.concatenate((self.k * (x[:3] - self.a), x[3:] / self.m))

        def structure(self, x, ctx=None):
            J = np.zeros((6, 6))
            J[:3, 3:] = np.eye(3)
            J[3:, :3] = -np.eye(3)
            g = np.zeros((6, 6))
            g[3:, :3] = np.eye(3)
            return J, np.zeros((6, 6)), g

        def signals(self, x, ctx=None):
            T = np.eye(4)
            T[:3, 3] = x[:3]
            return {"head_pose": T.reshape(16)}

    return AnchoredHead


@pytest.mark.slow
def test_network_ledger_closes_with_make_and_sliding():
    """Oracle: PHYSICS.md §6 ledger identity on a network (head double + interface + lying human).

    The head starts 5 mm above the back, moving down at 0.1 m/s and sideways at 0.05 m/s, pulled
    by a spring towards an anchor below the surface: contact make (with a pre-loaded frozen
    tangential deformation, so E_reset > 0 is booked), pressing and sliding. The books close to
    integrator tolerance.
    """
    from phmassage.components.human import HumanBody, HumanParams
    from phmassage.network import NetworkBuilder
    from phmassage.simulate import simulate

    human = HumanBody(HumanParams.lying())
    T_s = human.surface_pose(human.default_state())
    p_s, n_s = T_s[:3, 3], T_s[:3, 2]
    head = _anchored_head_class()(0.5, 300.0, p_s - 0.05 * n_s)
    ci = ContactInterface(human.surface, head_radius=0.02)
    b = NetworkBuilder()
    b.add("head", head)
    b.add("contact", ci)
    b.add("human", human)
    b.connect("head.tool", "contact.head")
    b.connect("human.surface", "contact.hum")
    b.connect("head.head_pose", "contact.head_pose")
    b.connect("human.surface_pose", "contact.surface_pose")
    net = b.build()
    x0 = net.initial_state()
    lay = net.layout
    x0[lay.slice("head.q")] = p_s + 0.025 * n_s
    t_dir = T_s[:3, 0]
    x0[lay.slice("head.p")] = 0.5 * (-0.1 * n_s + 0.05 * t_dir)
    x0[lay.slice("contact.tangential")] = [0.002, -0.001, 0.05]  # frozen, booked at make
    res = simulate(net, (0.0, 0.6), x0, method="Radau", rtol=1e-9, atol=1e-12)
    modes = np.asarray(res.mode)
    assert np.any(modes == 1), "contact must be made"
    worst = res.ledger.check(rel=1e-6)
    names, arr = res.ledger.to_arrays()
    reset_lines = [i for i, n in enumerate(names) if "reset" in n and "contact" in n]
    assert reset_lines, names
    e_reset = max(float(np.max(np.abs(arr[:, i]))) for i in reset_lines)
    P0 = ci.tangential.stored_energy(np.array([0.002, -0.001, 0.05]))
    assert e_reset == pytest.approx(P0, rel=1e-12)
    print(f"ledger residual {worst:.3e} J, dissipated {res.ledger.energy_dissipated:.4e} J")


def test_network_fast_path_equals_the_named_evaluation_and_the_uncached_network(rng):
    """The lying pressing network in contact and separated: ``rhs_and_powers`` (cached, the
    hot path) against its checked, named ``evaluate`` (bitwise for the contact and the human,
    1e-9 for the controller, whose solve may start elsewhere) and against the same network with
    its evaluation cache off (bitwise but for the controller's warm start)."""
    from phmassage.tasks.scenarios import build_scenario

    net = build_scenario("lying", "pressing", controller="A").network
    x = net.initial_state()
    sl = net.component_slice("human")
    delta0 = float(net.switching_functions(0.0, x, (0,))[0])
    normal = net.components["human"].surface_pose(x[sl])[:3, 2]
    names = list(net.components)
    for depth, mode in ((0.004, (1,)), (-0.01, (0,))):
        xk = x.copy()
        xk[sl.start : sl.start + 3] += (delta0 + depth) * normal
        xk[sl.start + 3 : sl.stop] += rng.normal(0, 0.05, 3)
        xdot, powers = net.rhs_and_powers(0.2, xk, mode)
        ev = net.evaluate(0.2, xk, mode)
        nc = len(names)
        for k, name in enumerate(names):
            if name in ("human", "contact"):
                cs = net.component_slice(name)
                assert _same(xdot[cs], ev.xdot[cs]) and powers[k] == ev.dissipated[name]
                assert powers[nc + k] == powers[2 * nc + k] == 0.0
        assert_close(xdot, ev.xdot, rtol=1e-9, atol=1e-9, what="xdot")
        assert net.storages(0.2, xk, mode)[names.index("contact")] == ev.storage["contact"]
        assert float(net.switching_functions(0.2, xk, mode)[0]) == pytest.approx(-depth, abs=1e-9)
        assert powers.shape == (3 * nc + len(net.exported),)
        cs = net.component_slice("contact")
        net.caching = False
        try:
            xdot_u, powers_u = net.rhs_and_powers(0.2, xk, mode)
        finally:
            net.caching = True
        assert (
            _same(xdot_u[cs], xdot[cs]) and powers_u[names.index("contact")] == powers[names.index("contact")]
        )


def _hot_results(ci, points):
    """outputs, state_derivative_and_powers, the evaluation's floats and the local Jacobian blocks
    at each (x, u, T_wh, T_ws), each with a fresh cache."""
    rows = []
    for x, u, T_wh, T_ws in points:
        ctx = dataclasses.replace(_ctx(T_wh, T_ws), cache={})
        xd, pd, _, _ = ci.state_derivative_and_powers(x, u, ctx)
        ev = ci.evaluation(x, u, ctx)
        L = ci.local_jacobian(x, u, ctx)
        parts = [ci.outputs(x, u, ctx), np.atleast_1d(np.zeros(0) if xd is None else xd), [pd]]
        parts += [np.ravel(np.array(getattr(ev, f), dtype=float)) for f in ContactEvaluation._fields[:-1]]
        parts += [np.ravel(getattr(L, f)) for f in ("fx", "fu", "yx", "yu", "px", "pu")]
        rows.append(np.concatenate(parts))
    return rows


@pytest.mark.skipif(not kernels.numba_available(), reason="numba not installed")
@pytest.mark.parametrize(
    "normal, tangential",
    [(None, "default"), (KelvinVoigtParams(), None), (HuntCrossleyParams(), None)],
)
def test_compiled_pass_equals_the_plain_one(rng, normal, tangential):
    """Oracle: the "python" kind (the plain kernels of interface_pass.py).  Bound "numba", a Plane
    interface gives the same outputs, ẋ, powers, evaluation and Jacobian blocks to 1e-12 relative
    at random contact points (some with the normal law clamped)."""
    ci = ContactInterface(Plane(), head_radius=0.02, normal=normal, tangential=tangential)
    points = []
    for _ in range(12):
        T_wh, T_ws = _setup(rng, Plane(), rng.uniform(0.0, 0.01))
        points.append((rng.normal(scale=1e-3, size=ci.n_states), rng.normal(scale=0.3, size=12), T_wh, T_ws))
    plain = _hot_results(ci, points)
    ci.bind_kernels("numba")
    compiled = _hot_results(ci, points)
    ci.bind_kernels("python")
    for a, b in zip(plain, compiled):
        assert_close(b, a, rtol=1e-12, atol=1e-12 * (1.0 + np.abs(a).max()), what="contact pass")


def test_bind_kernels_checks_the_kind_and_other_surfaces_run_the_plain_pass():
    """An unknown kind is refused naming `kind`; a curved surface keeps the plain pass when
    bound "numba" (no compiled kernel is bound for it)."""
    ci = ContactInterface(Sphere(0.3), head_radius=0.02)
    with pytest.raises(ParameterError, match="`kind`"):
        ci.bind_kernels("fast")
    if kernels.numba_available():
        ci.bind_kernels("numba")
    assert ci._plane_kernel is None


@pytest.mark.parametrize("kind", ["python", "numba"])
def test_a_pickled_interface_is_bound_alike_and_gives_the_same_results(rng, kind):
    """Oracle: the original interface.  Pickled after binding `kind`, the copy is bound to the
    same kind and gives the same outputs, ẋ and powers bitwise."""
    import pickle

    if kind == "numba" and not kernels.numba_available():
        pytest.skip("numba not installed")
    ci = ContactInterface(Plane(), head_radius=0.02)
    ci.bind_kernels(kind)
    copy = pickle.loads(pickle.dumps(ci))
    assert copy._kernel_kinds == ci._kernel_kinds
    T_wh, T_ws = _setup(rng, Plane(), 0.004)
    point = [(rng.normal(scale=1e-3, size=3), rng.normal(scale=0.3, size=12), T_wh, T_ws)]
    assert np.array_equal(_hot_results(ci, point)[0], _hot_results(copy, point)[0])
