"""The lean hot paths of the contact interface, the tissue laws and the 3-DOF human body.

Oracles: the separate public methods of the same component (``state_derivative_and_powers`` is
bitwise their tuple; ``outputs``/``state_derivative``/``dissipated_power`` are bitwise the fields
of the full :class:`ContactState`); a fresh instance (no memo); the written-out slider and
Hunt–Crossley formulas against :func:`~phmassage.components.springs._smooth_gap` and the public
laws (bitwise: the same expressions); the 3-DOF body against its matrix formulas; the
whole network's ``rhs_and_powers`` against its checked, named ``evaluate``.  Returned arrays
are new: a caller mutating them does not change later results.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from tests.helpers import assert_close

from phmassage.components.human import HumanBody, HumanBody6, HumanParams
from phmassage.components.interface import ContactInterface
from phmassage.components.springs import TangentialSpringSlider, TangentialTissueParams, _smooth_gap
from phmassage.components.tissue import HuntCrossleyContact, KelvinVoigtContact, KelvinVoigtParams
from phmassage.contact.kinematics import signed_distance
from phmassage.contact.surfaces import Ellipsoid, Plane, Sphere
from phmassage.lie.so3 import exp3
from phmassage.system import Context

SURFACES = {"plane": Plane(), "sphere": Sphere(0.15), "ellipsoid": Ellipsoid((0.25, 0.18, 0.12))}


def _case(rng, surface, gap, mode=1):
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


def _interfaces(surface):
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
def test_interface_hot_path_equals_the_full_state_and_the_separate_methods(rng, name, gap, mode):
    surface = SURFACES[name]
    for ci in _interfaces(surface):
        for _ in range(3):
            ctx, x, u = _case(rng, surface, gap, mode)
            x = x[: ci.n_states]
            y = ci.outputs(x, u, ctx)
            xd, p_d, p_t, p_np = ci.state_derivative_and_powers(x, u.copy(), ctx)
            st = ContactInterface(surface, normal=ci.normal, tangential=ci.tangential).evaluate(x, u, ctx)
            assert _same(y, st.y) and y.shape == (12,)
            assert _same(ci.state_derivative(x, u, ctx), st.q_dot[: ci.n_states])
            if ci.n_states:
                assert _same(xd, st.q_dot)
            else:
                assert xd is None
            assert p_d == ci.dissipated_power(x, u, ctx) == st.p_normal + st.p_slip
            assert (p_t, p_np) == (0.0, 0.0)
            assert ci.switching_function(x, ctx) == st.delta
            assert ci.hamiltonian(x, ctx) == ci.normal_energy(ctx) + ci.tangential_energy(x)
            # the full state of the instance whose hot path ran: the same floats, frame included
            mine = ci.evaluate(x, u, ctx)
            for a, b in zip(mine, st):
                assert _same(a, b)
            assert ci.evaluate(x, u, ctx) is mine
            if mode == 0:
                assert not y.any() and p_d == 0.0 and st.q_dot.shape == (3,)
            T_h, T_s = ci._poses(ctx)
            assert_close(st.frame, signed_distance(ci.head, T_h, surface, T_s).frame, atol=1e-15)


def test_interface_returns_new_arrays(rng):
    ci = ContactInterface(Plane())
    ctx, x, u = _case(rng, Plane(), -0.004)
    y = ci.outputs(x, u, ctx)
    xd = ci.state_derivative_and_powers(x, u, ctx)[0]
    st = ci.contact_state(x, u, ctx)
    y0, xd0 = y.copy(), xd.copy()
    for arr in (y, xd, st.y, st.q_dot, st.xi, st.w_c):
        arr[:] = np.nan
    assert _same(ci.outputs(x, u, ctx), y0)
    assert _same(ci.state_derivative(x, u, ctx), xd0)
    assert _same(ci.state_derivative_and_powers(x, u, ctx)[0], xd0)
    assert ci.outputs(x, u, ctx) is not ci.outputs(x, u, ctx)


def test_interface_sees_inputs_mutated_between_outputs_and_state_derivative_and_powers(rng):
    """The network's two calls per RHS: a change in between is a new evaluation."""
    ci = ContactInterface(Plane())
    ctx, x, u = _case(rng, Plane(), -0.004)
    for arr, i, dv in ((u, 2, 0.1), (x, 1, 1e-4), (ctx.signals["surface_pose"], 11, 1e-3)):
        ci.outputs(x, u, ctx)
        arr[i] += dv
        got = ci.state_derivative_and_powers(x, u, ctx)
        ref = ContactInterface(Plane()).state_derivative_and_powers(x, u, ctx)
        assert _same(got[0], ref[0]) and got[1:] == ref[1:]


@pytest.mark.parametrize("name", list(SURFACES))
def test_switching_function_and_hamiltonian_through_the_geometry_memo(rng, name):
    """Δ without the frame (Plane) equals the memoized frame's Δ; an evaluation's memo survives."""
    surface = SURFACES[name]
    ci = ContactInterface(surface)
    ctx, x, u = _case(rng, surface, -0.003)
    other, _, _ = _case(rng, surface, 0.002)
    st = ci.evaluate(x, u, ctx)
    geo = ci._frame_floats(*ci._flat_poses(ctx))
    for c in (other, ctx):
        fresh = ContactInterface(surface)
        delta = fresh._frame_floats(*fresh._flat_poses(c))[0]
        assert ci.switching_function(x, c) == delta
        U = float(ci.normal.stored_energy(-delta)) if delta < 0.0 else 0.0
        assert ci.hamiltonian(x, c) == U + ci.tangential.stored_energy(x)
    assert ci.switching_function(x, other) > 0.0 > ci.switching_function(x, ctx)
    if name == "plane":  # Δ alone: the memo still holds the evaluation's poses
        assert ci._frame_floats(*ci._flat_poses(ctx)) is geo
    assert ci.evaluate(x, u, ctx) is st
    # a 4×4 pose and a list are read like the flat rows
    ctx44 = Context(ctx.t, 1, {k: np.reshape(v, (4, 4)) for k, v in ctx.signals.items()})
    ctxl = Context(ctx.t, 1, {k: list(v) for k, v in ctx.signals.items()})
    for c in (ctx44, ctxl):
        assert ci.switching_function(x, c) == st.delta
        assert _same(ContactInterface(surface).outputs(list(x), list(u), c), st.y)


# ----------------------------------------------------------------------------- tissue laws


def _slider_reference(el, x, y, p, vx, vy, wz, fn):
    """The slider's one-pass formulas with _smooth_gap (the expressions before it was written out)."""
    kt, kp = el._kt, el._kp
    c, s = math.cos(p), math.sin(p)
    wx, wy = kt * x, kt * y
    lx, ly = wx * c + wy * s, -wx * s + wy * c
    tau = kp * p
    fn = fn if fn > 0.0 else 0.0
    Y = el._mu * fn
    Yp = Y * el._rc
    a2 = lx * lx + ly * ly
    ct = el._ev / math.sqrt(_smooth_gap(Y * Y - a2, el._ef2))
    cp = el._ew / math.sqrt(_smooth_gap(Yp * Yp - tau * tau, el._et2))
    ex, ey, ep = ct * lx, ct * ly, cp * tau
    return (
        wx,
        wy,
        tau,
        vx - wz * y - (c * ex - s * ey),
        vy + wz * x - (s * ex + c * ey),
        wz - ep,
        ex,
        ey,
        ep,
        ct * a2 + cp * tau * tau,
    )


def test_slider_floats_equal_the_smooth_gap_formulas(rng):
    for params in (TangentialTissueParams(), TangentialTissueParams(friction_coefficient=0.0)):
        el = TangentialSpringSlider(params)
        for _ in range(400):
            q = (rng.normal(0, 0.02, 3) * 10.0 ** rng.uniform(-3, 0)).tolist()  # inside and outside yield
            xi = rng.normal(0, 0.1, 3).tolist()
            fn = float(rng.choice([0.0, -1.0, *rng.uniform(0, 30, 4)]))
            assert el._evaluate_floats(*q, *xi, fn) == _slider_reference(el, *q, *xi, fn)
        q = np.array([1e-3, -2e-3, 0.01])
        assert el.stored_energy(q) == el.stored_energy(q.tolist()) == el.hamiltonian(q)


@pytest.mark.parametrize("law", [HuntCrossleyContact(), KelvinVoigtContact()], ids=["hc", "kv"])
def test_force_and_power_equal_the_laws_on_every_branch(law, rng):
    k = law.params.stiffness
    lam = law._lam if isinstance(law, HuntCrossleyContact) else law._c
    for d in (-1e-3, 0.0, 1e-9, 2e-3, 8e-3):
        for d_dot in (*rng.normal(0, 0.1, 6), -k / lam, -2.0 * k / lam, 0.0):  # clamped at ḋ ≤ −k/λ (HC)
            f, p = law._force_and_power(d, float(d_dot))
            assert f == law.force(d, float(d_dot)) and p == law.dissipated_power(d, float(d_dot))
            assert f >= 0.0 and p >= 0.0


# ----------------------------------------------------------------------------- human


@pytest.mark.parametrize("posture", ["lying", "sitting"])
def test_human_hot_path_equals_the_matrix_formulas(rng, posture):
    params = getattr(HumanParams, posture)()
    body = HumanBody(params)
    K, D, m = body.stiffness_matrix, body.damping_matrix, params.mass
    for _ in range(20):
        x = body.default_state() + rng.normal(0, 0.01, 6)
        u = rng.normal(0, 5, 6)
        T = body.surface_pose(x)
        sig = body.signals(x)["surface_pose"]
        assert sig.shape == (16,) and _same(sig, T.reshape(16))
        sig[:] = 0.0  # a new array each call
        assert _same(body.signals(x)["surface_pose"], T.reshape(16))
        y = body.outputs(x)
        assert _same(y, np.concatenate([body._minv * x[3:], np.zeros(3)]))
        xd, p_d, p_t, p_np = body.state_derivative_and_powers(x, u)
        assert _same(xd, body.state_derivative(x, u)) and p_d == body.dissipated_power(x, u)
        assert (p_t, p_np) == (0.0, 0.0)
        e, dq = x[:3] - params.rest_position, x[3:] / m
        assert body.hamiltonian(x) == pytest.approx(0.5 * m * dq @ dq + 0.5 * e @ K @ e, rel=1e-14, abs=0.0)
        assert p_d == pytest.approx(float(dq @ D @ dq), rel=1e-14)
        # lists read like arrays
        assert body.hamiltonian(list(x)) == body.hamiltonian(x)
        assert _same(body.outputs(list(x)), y) and _same(body.signals(list(x))["surface_pose"], T.reshape(16))
        xd_l, p_l, _, _ = body.state_derivative_and_powers(list(x), list(u))
        assert _same(xd_l, xd) and p_l == p_d


def test_human6_keeps_its_own_signals_and_hot_path(rng):
    body = HumanBody6(HumanParams.lying(rotational_inertia=[0.8, 1.2, 1.0]))
    x = body.default_state() + rng.normal(0, 0.05, 12)
    u = rng.normal(0, 5, 6)
    assert _same(body.signals(x)["surface_pose"], body.surface_pose(x).reshape(16))
    assert not np.allclose(body.surface_pose(x)[:3, :3], np.eye(3))  # it rotates
    xd, p_d, p_t, p_np = body.state_derivative_and_powers(x, u)
    assert xd.shape == (12,) and _same(xd, body.state_derivative(x, u))
    assert p_d == body.dissipated_power(x, u) and (p_t, p_np) == (0.0, 0.0)


# ----------------------------------------------------------------------------- network


def test_network_hot_path_equals_the_named_evaluation(rng):
    from phmassage.tasks.scenarios import build_scenario

    net = build_scenario("lying", "pressing", controller="A").network
    x = net.initial_state()
    sl = net.component_slice("human")
    delta0 = float(net.switching_functions(0.0, x, (0,))[0])
    normal = net.components["human"].surface_pose(x[sl])[:3, 2]
    for depth, mode in ((0.004, (1,)), (-0.01, (0,))):
        xk = x.copy()
        xk[sl.start : sl.start + 3] += (delta0 + depth) * normal
        xk[sl.start + 3 : sl.stop] += rng.normal(0, 0.05, 3)
        xdot, powers = net.rhs_and_powers(0.2, xk, mode)
        ev = net.evaluate(0.2, xk, mode)
        nc = len(net.components)
        for k, name in enumerate(net.components):
            if name in ("human", "contact"):  # (the controller's solve may start elsewhere)
                cs = net.component_slice(name)
                assert _same(xdot[cs], ev.xdot[cs]) and powers[k] == ev.dissipated[name]
                assert powers[nc + k] == powers[2 * nc + k] == 0.0
        assert_close(xdot, ev.xdot, rtol=1e-9, atol=1e-9, what="xdot")
        assert net.storages(0.2, xk, mode)[list(net.components).index("contact")] == ev.storage["contact"]
        assert float(net.switching_functions(0.2, xk, mode)[0]) == pytest.approx(-depth, abs=1e-9)
        assert powers.shape == (3 * nc + len(net.exported),)
