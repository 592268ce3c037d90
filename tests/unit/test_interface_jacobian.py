"""ContactInterface.local_jacobian (structured closed form, power rows included) against differences.

Oracle: fourth-order central differences, written out here, of the interface's public
``state_derivative``, ``outputs`` and ledger powers (``dissipated_power``, ``time_power``,
``nonpassive_power``) with respect to the slider state, the port twists and along the pose
tangents, step 1e-8 (m, rad, m/s, rad/s, pose entries): small enough for the regularized
slider, whose smooth yield surface turns over a few 1e-6 m of deformation and 1e-3 N of normal
force while sliding, large enough for the rounding of the fourth-order formula.  Agreement is
per block, ``max|A − B| ≤ 1e-6 · max|B|``.
Cases: both modes; Hunt–Crossley and Kelvin–Voigt; with and without the tangential slider;
plane, sphere and ellipsoid surfaces; sticking, steadily sliding and overloaded slider
states, the no-adhesion clamp and a zero-penetration contact; identity and random pose
tangents.  Second oracle: the default ``fd_local_jacobian`` (forward differences) at the
sticking states, to its own accuracy.  The inner closed forms (normal-law and slider partials)
(the partials kernels) are checked against central differences of the kernels they differentiate.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from tests.helpers import SURFACES
from tests.helpers import pose as _pose

from phmassage.components.interface import ContactInterface
from phmassage.components.springs import (
    TangentialSpringSlider,
    TangentialTissueParams,
    spring_slider,
    spring_slider_partials,
)
from phmassage.components.tissue import (
    HuntCrossleyContact,
    HuntCrossleyParams,
    KelvinVoigtContact,
    KelvinVoigtParams,
)
from phmassage.contact.surfaces import Plane
from phmassage.lie.so3 import exp3
from phmassage.linearization import fd_local_jacobian
from phmassage.system import Context

NORMALS = {"hc": HuntCrossleyParams(), "kv": KelvinVoigtParams()}
SLIDER = TangentialTissueParams()
STATES = ("sticking", "sliding", "overloaded")
REL = 1e-6
POSES = ("head_pose", "surface_pose")
EPS = float(np.finfo(float).eps)


# ----------------------------------------------------------------------------- the oracle


def _rows(ci, x, u, ctx):
    """``(ẋ, y, P)`` from the public methods only."""
    xd = np.asarray(ci.state_derivative(x, u, ctx), dtype=float)
    y = np.asarray(ci.outputs(x, u, ctx), dtype=float)
    p = [ci.dissipated_power(x, u, ctx), ci.time_power(x, ctx), ci.nonpassive_power(x, u, ctx)]
    return np.concatenate((xd, y, np.asarray(p, dtype=float)))


def _d4(fun, h):
    """Fourth-order central difference of ``fun`` at 0 with step h."""
    return (-fun(2 * h) + 8 * fun(h) - 8 * fun(-h) + fun(-2 * h)) / (12 * h)


def _with(ctx, name, value):
    return dataclasses.replace(ctx, signals={**ctx.signals, name: value})


def _central(ci, x, u, ctx, tangents, hx=1e-8, hu=1e-8, hs=1e-8):
    """Blocks ``O_x``, ``O_u`` and ``O_s[name]`` of ``O = (ẋ, y, P)`` by :func:`_d4`."""
    n = x.size
    O_x = np.zeros((n + 15, n))
    for j in range(n):
        O_x[:, j] = _d4(lambda t, j=j: _rows(ci, x + t * np.eye(n)[j], u, ctx), hx)
    O_u = np.column_stack(
        [_d4(lambda t, j=j: _rows(ci, x, u + t * np.eye(12)[j], ctx), hu) for j in range(12)]
    )
    O_s = {}
    for name, T in tangents.items():
        sig = np.asarray(ctx.signals[name], dtype=float)
        O_s[name] = np.column_stack(
            [
                _d4(lambda t, d=T[:, j], k=name, s=sig: _rows(ci, x, u, _with(ctx, k, s + t * d)), hs)
                for j in range(T.shape[1])
            ]
        )
    return O_x, O_u, O_s


def _stack(L, n):
    """The blocks of a LocalJacobian stacked as rows ``(ẋ, y, P)``."""
    O_x = np.vstack((L.fx, L.yx, L.px)).reshape(n + 15, n)
    O_u = np.vstack((L.fu, L.yu, L.pu))
    O_s = {k: np.vstack((L.fs[k], L.ys[k], L.ps[k])) for k in L.fs}
    return O_x, O_u, O_s


def _block_errors(L, ref, n, floor, rel):
    """Error per block, ``max |A − B| / (max|B| + floor/rel)`` (floor: absolute, per row).

    Blocks are the row groups (ẋ, y, P) against x, u and each signal; `floor` is the rounding
    level of the reference (its values times ε/h), which only matters where a block vanishes.
    """
    got = _stack(L, n)
    out = {}
    rows = {"f": slice(0, n), "y": slice(n, n + 12), "p": slice(n + 12, n + 15)}
    pairs = [("x", got[0], ref[0]), ("u", got[1], ref[1])]
    pairs += [(f"s[{k}]", got[2][k], ref[2][k]) for k in ref[2]]
    for col, A, B in pairs:
        assert A.shape == B.shape, f"{col}: shape {A.shape} != {B.shape}"
        for r, sl in rows.items():
            a, b = A[sl], B[sl]
            if not b.size:
                continue
            bound = float(np.max(np.abs(b))) + floor[sl, None] / rel
            err = np.abs(a - b)
            out[f"{r}{col}"] = float(np.max(np.where(err == 0.0, 0.0, err / np.maximum(bound, 1e-300))))
    return out


def _assert_blocks(L, ref, n, rel, what, floor):
    errors = _block_errors(L, ref, n, floor, rel)
    worst = max(errors, key=errors.get)
    assert errors[worst] <= rel, f"{what}: block {worst} relative error {errors[worst]:.2e} > {rel:g}"
    return errors[worst]


def _check_central(ci, x, u, ctx, tangents, what, rel=REL, h=1e-8):
    """Assert ``ci.local_jacobian`` against :func:`_central`; returns the worst block error."""
    L = ci.local_jacobian(x, u, ctx, tangents)
    ref = _central(ci, x, u, ctx, tangents, h, h, h)
    floor = 10.0 * EPS / h * np.abs(_rows(ci, x, u, ctx))
    return _assert_blocks(L, ref, x.size, rel, what, floor), L


# ----------------------------------------------------------------------------- cases


def _interface(surface, normal, slider):
    return ContactInterface(SURFACES[surface], head_radius=0.02, normal=NORMALS[normal], tangential=slider)


def _case(rng, ci, depth, state, *, d_dot=None):
    """(x, u, ctx) in contact at penetration `depth` with the slider in `state`.

    Random surface pose, a random point of the surface and a head centre ``r − depth`` above it
    along the normal; random twists (the normal rate set to `d_dot` if given); the slider
    deformation at a fraction of the yield force μf_n: 0.3 (sticking), v/√(v² + ε_v²) with
    v = 2 cm/s (steady sliding: the force just inside the smooth yield surface), 1.1 (overloaded).
    """
    surface = ci.surface
    T_ws = _pose(exp3(rng.normal(size=3) * 0.5), rng.normal(size=3) * 0.2)
    if isinstance(surface, Plane):
        p_loc, n_loc = np.array([*rng.normal(size=2) * 0.1, 0.0]), np.array([0.0, 0.0, 1.0])
    else:
        direction = rng.normal(size=3)
        direction[2] = abs(direction[2]) + 0.5
        p_loc = surface.support(direction / np.linalg.norm(direction))
        n_loc = surface.normal(p_loc)
    c_loc = p_loc + (ci.head_radius - depth) * n_loc
    T_wh = _pose(exp3(rng.normal(size=3)), T_ws[:3, :3] @ c_loc + T_ws[:3, 3])
    ctx = Context(t=0.3, mode=1, signals={"head_pose": T_wh.ravel(), "surface_pose": T_ws.ravel()})
    u = np.concatenate((rng.normal(size=3) * 0.05, rng.normal(size=3) * 0.5, rng.normal(size=6) * 0.05))
    n = ci.n_states
    st = ci.evaluate(np.zeros(n), u, ctx)
    if d_dot is not None:  # ḋ = −z_c·v: move the head along the normal
        u[:3] -= (d_dot - st.d_dot) * st.frame[:3, 2]
        st = ci.evaluate(np.zeros(n), u, ctx)
        assert st.d_dot == pytest.approx(d_dot, abs=1e-12)
    if ci.tangential is None:
        return np.zeros(0), u, ctx
    p = ci.tangential.params
    ratio = {"sticking": 0.3, "sliding": 0.02 / np.hypot(0.02, p.velocity_regularization), "overloaded": 1.1}
    Y = p.friction_coefficient * st.normal_force
    angle = rng.uniform(0.0, 2.0 * np.pi)
    q_t = ratio[state] * Y / p.tangential_stiffness
    phi = ratio[state] * Y * p.contact_radius / p.torsional_stiffness * rng.choice([-1.0, 1.0])
    return np.array([q_t * np.cos(angle), q_t * np.sin(angle), phi]), u, ctx


def _tangents(rng, kind):
    if kind == "identity":
        return {name: np.eye(16) for name in POSES}
    return {"head_pose": rng.normal(size=(16, 5)), "surface_pose": rng.normal(size=(16, 4))}


# ----------------------------------------------------------------------------- tests


@pytest.mark.parametrize("surface", list(SURFACES))
@pytest.mark.parametrize("normal", list(NORMALS))
@pytest.mark.parametrize("slider", [True, False], ids=["slider", "frictionless"])
def test_contact_mode_matches_central_differences(surface, normal, slider, rng):
    """Contact mode, every slider state and both tangent kinds, against :func:`_central`."""
    ci = _interface(surface, normal, SLIDER if slider else None)
    worst = 0.0
    for state in STATES if slider else ("sticking",):
        for kind in ("identity", "random"):
            x, u, ctx = _case(rng, ci, rng.uniform(0.004, 0.012), state)
            err, L = _check_central(ci, x, u, ctx, _tangents(rng, kind), f"{surface}/{normal}/{state}/{kind}")
            worst = max(worst, err)
            np.testing.assert_array_equal(L.px[1:], 0.0)
            np.testing.assert_array_equal(L.pu[1:], 0.0)
    print(f"{surface}/{normal}/slider={slider}: worst block relative error {worst:.2e}")


@pytest.mark.parametrize("surface", ["plane", "ellipsoid"])
@pytest.mark.parametrize("normal", list(NORMALS))
def test_clamped_and_zero_penetration_contacts(surface, normal, rng):
    """The no-adhesion clamp (fast retraction: f = 0, P = −k dⁿ ḋ) and d = 0 in the contact mode."""
    ci = _interface(surface, normal, SLIDER)
    x, u, ctx = _case(rng, ci, 0.008, "sticking", d_dot=-1.5)
    x = np.array([1e-4, -2e-4, 0.01])  # the slider unloads (Y = 0)
    st = ci.evaluate(x, u, ctx)
    assert st.normal_force == 0.0 and st.p_normal > 0.0 and st.p_slip > 0.0
    tangents = _tangents(rng, "random")
    _check_central(ci, x, u, ctx, tangents, "clamp")
    # Δ > 0 while the mode is still "contact" (between a crossing and its event): d = 0, f = 0
    _, u, ctx = _case(rng, ci, -0.002, "sticking")
    assert ci.evaluate(x, u, ctx).d == 0.0
    _check_central(ci, x, u, ctx, tangents, "d = 0")


@pytest.mark.parametrize("surface", list(SURFACES))
@pytest.mark.parametrize("slider", [True, False], ids=["slider", "frictionless"])
def test_separated_mode_is_exactly_zero(surface, slider, rng):
    """Separated: every block is an exact zero of the right shape (the differences vanish too)."""
    ci = _interface(surface, "hc", SLIDER if slider else None)
    x, u, ctx = _case(rng, ci, 0.006, "sticking")
    ctx = dataclasses.replace(ctx, mode=0)
    tangents = _tangents(rng, "random")
    L = ci.local_jacobian(x, u, ctx, tangents)
    n = x.size
    ref = _central(ci, x, u, ctx, tangents)
    for A, B in ((_stack(L, n)[0], ref[0]), (_stack(L, n)[1], ref[1])):
        assert A.shape == B.shape
        np.testing.assert_array_equal(A, 0.0)
        np.testing.assert_array_equal(B, 0.0)
    for name, T in tangents.items():
        assert L.fs[name].shape == (n, T.shape[1]) and L.ys[name].shape == (12, T.shape[1])
        assert L.ps[name].shape == (3, T.shape[1])
        assert not (L.fs[name].any() or L.ys[name].any() or L.ps[name].any() or ref[2][name].any())


@pytest.mark.parametrize("surface", list(SURFACES))
@pytest.mark.parametrize("normal", list(NORMALS))
def test_agrees_with_fd_local_jacobian(surface, normal, rng):
    """Against the forward-difference default, at sticking states (its error is O(√ε) there)."""
    for slider in (SLIDER, None):
        ci = _interface(surface, normal, slider)
        for kind in ("identity", "random"):
            x, u, ctx = _case(rng, ci, rng.uniform(0.004, 0.012), "sticking")
            tangents = _tangents(rng, kind)
            L = ci.local_jacobian(x, u, ctx, tangents)
            F = fd_local_jacobian(ci, x, u, ctx, tangents)
            floor = 10.0 * np.sqrt(EPS) * np.abs(_rows(ci, x, u, ctx))
            # forward differences: O(√ε · curvature) truncation, up to ~5e-5 at these points
            _assert_blocks(L, _stack(F, x.size), x.size, 2e-4, f"{surface}/{normal}/{kind} vs fd", floor)
        x, u, ctx = _case(rng, ci, 0.006, "sticking")
        sep = dataclasses.replace(ctx, mode=0)
        tangents = _tangents(rng, "random")
        for A, B in zip(
            _stack(ci.local_jacobian(x, u, sep, tangents), x.size),
            _stack(fd_local_jacobian(ci, x, u, sep, tangents), x.size),
            strict=True,
        ):
            if isinstance(A, dict):
                for k in B:
                    np.testing.assert_array_equal(A[k], B[k])
            else:
                np.testing.assert_array_equal(A, B)


def test_no_tangents_and_foreign_signal_names(rng):
    """Without tangents: empty signal blocks; a tangent for a signal the interface ignores: zeros."""
    ci = _interface("plane", "hc", SLIDER)
    x, u, ctx = _case(rng, ci, 0.006, "sticking")
    L = ci.local_jacobian(x, u, ctx)
    assert L.fs == {} and L.ys == {} and L.ps == {}
    ctx = dataclasses.replace(ctx, signals={**ctx.signals, "other": np.ones(2)})
    L = ci.local_jacobian(x, u, ctx, {"other": np.ones((2, 3)), "head_pose": np.eye(16)[:, :2]})
    assert L.fs["other"].shape == (3, 3) and not L.ys["other"].any() and not L.ps["other"].any()
    assert L.ys["head_pose"].shape == (12, 2)


@pytest.mark.parametrize("surface", ["plane", "ellipsoid"])
def test_cached_point_gives_the_uncached_jacobian(surface, rng):
    """With the network's evaluation cache of the point (filled by the outputs) the blocks are
    bitwise those computed without a cache; the outputs after the Jacobian are unchanged."""
    ci = _interface(surface, "hc", SLIDER)
    x, u, ctx = _case(rng, ci, 0.006, "sliding")
    tangents = _tangents(rng, "identity")
    cached = dataclasses.replace(ctx, cache={})
    y = ci.outputs(x, u, cached)
    L_cached = ci.local_jacobian(x, u, cached, tangents)
    L_plain = ci.local_jacobian(x, u, ctx, tangents)
    for A, B in zip(_stack(L_cached, x.size), _stack(L_plain, x.size), strict=True):
        if isinstance(A, dict):
            assert A.keys() == B.keys()
            for k in A:
                np.testing.assert_array_equal(A[k], B[k])
        else:
            np.testing.assert_array_equal(A, B)
    assert set(cached.cache) >= {"frame", "evaluation"}
    np.testing.assert_array_equal(ci.outputs(x, u, cached), y)
    np.testing.assert_array_equal(ci.outputs(x, u, ctx), y)


# ----------------------------------------------------------------------------- inner closed forms


@pytest.mark.parametrize("law", [HuntCrossleyContact(), KelvinVoigtContact()], ids=["hc", "kv"])
def test_normal_law_partials(law, rng):
    """The partials kernel of the law: the values of its kernel (bitwise) and central differences."""
    k = law.params.stiffness
    n_clamped = 0
    for _ in range(200):
        d = rng.uniform(-0.002, 0.02)
        d_dot = rng.uniform(-2.0, 1.0)
        f, p, f_d, f_v, p_d, p_v = law.force_and_power_partials(d, d_dot)
        assert (f, p) == law.force_and_power(d, d_dot)
        if d <= 0.0:
            assert (f_d, f_v, p_d, p_v) == (0.0, 0.0, 0.0, 0.0)
            continue
        if isinstance(law, HuntCrossleyContact):
            switch = (k + law.params.damping * d_dot) / k  # the clamp is at k + λḋ = 0
        else:
            switch = (k * d + law.params.damping * d_dot) / k
        if d < 1e-6 or abs(switch) < 1e-5:
            continue  # too close to a kink for the differences
        n_clamped += switch < 0.0
        h = 1e-9
        fun = lambda a, b: np.array(law.force_and_power(a, b))
        atol = 1e-8 * max(1.0, abs(f))
        num = (fun(d + h, d_dot) - fun(d - h, d_dot)) / (2 * h)
        np.testing.assert_allclose(num, (f_d, p_d), rtol=1e-5, atol=atol)
        num = (fun(d, d_dot + h) - fun(d, d_dot - h)) / (2 * h)
        np.testing.assert_allclose(num, (f_v, p_v), rtol=1e-5, atol=atol)
    assert n_clamped > 5


def test_slider_partials(rng):
    """:func:`spring_slider_partials` against central differences of :func:`spring_slider`."""
    el = TangentialSpringSlider(SLIDER)
    p = SLIDER
    for _ in range(100):
        fn = rng.choice([0.0, rng.uniform(0.5, 30.0)])
        Y = p.friction_coefficient * fn
        ratio = rng.choice([0.3, 0.99875, 1.1, rng.uniform(0.0, 1.5)])
        q = np.array([*rng.normal(size=2), rng.normal()]) * ratio * max(Y, 1e-3) / p.tangential_stiffness
        q[2] *= p.contact_radius * p.tangential_stiffness / p.torsional_stiffness
        xi = rng.normal(size=3) * 0.05

        def out(z):  # (q̇, P_slip) of (x, y, φ, v_x, v_y, ω_z, f_n)
            r = spring_slider(*z, el.coefficients)
            return np.array([r.qd_x, r.qd_y, r.qd_phi, r.power])

        z = np.array([*q, *xi, fn])
        w_q, qd_q, qd_xi, qd_f, p_q, p_f = spring_slider_partials(
            q[0], q[1], q[2], xi[2], fn, el.coefficients
        )
        A = np.zeros((4, 7))
        A[:3, :3], A[:3, 3:6], A[:3, 6] = qd_q, qd_xi, qd_f
        A[3, :3], A[3, 6] = p_q, p_f
        assert w_q == (p.tangential_stiffness, p.tangential_stiffness, p.torsional_stiffness)
        steps = np.array([1e-11, 1e-11, 1e-11 / p.contact_radius, 1e-8, 1e-8, 1e-8, 1e-8])
        num = np.zeros((4, 7))
        for j in range(7):
            e = np.zeros(7)
            e[j] = steps[j]
            if j == 6 and fn == 0.0:  # one-sided at the clamp f_n ≥ 0, as the closed form
                num[:, j] = (out(z + e) - out(z)) / steps[j]
                continue
            num[:, j] = (-out(z + 2 * e) + 8 * out(z + e) - 8 * out(z - e) + out(z - 2 * e)) / (12 * steps[j])
        scale = np.maximum(np.abs(num).max(axis=1, keepdims=True), 1e-12)
        assert np.max(np.abs(A - num) / scale) < 1e-5, (A, num)
