"""Unit tests of ContactInterface (PHYSICS.md §4, §6, §7).

Oracles: the power identity ``Σ_ports uᵀy = dU/dt + Ṗ + P_HC + P_slip`` with dU/dt from finite
differences in time of U(d) along rigid motions of the head and of the human (not from the
element's own ḋ); ``V_head = V_hum`` (one rigid motion) ⇒ ξ = 0 (PHYSICS.md §7); Newton's third
law and the moment arm of the contact point; mode/reset bookkeeping of §6.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.helpers import SURFACES, assert_close
from tests.helpers import pose as _pose

from phmassage.components.interface import ContactInterface
from phmassage.components.springs import TangentialTissueParams
from phmassage.components.tissue import HuntCrossleyParams, KelvinVoigtParams
from phmassage.contact.surfaces import Plane
from phmassage.errors import ParameterError
from phmassage.lie.so3 import exp3
from phmassage.system import Context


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
    assert ci.state_layout == (("tangential", 3),)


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
