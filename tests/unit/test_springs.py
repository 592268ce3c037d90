"""Unit tests: spatial spring/damper, kinetic friction, tangential spring–slider (PHYSICS.md §6).

Oracles: the laws of PHYSICS.md §6 (written out here), the Lie-group fields of
:mod:`phmassage.lie.split`, integrated ledgers; for the fast paths the reference paths: the
kernels against the elements' methods (bitwise) and the contract's defaults built from the
elements' five members and feed-through.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from tests.helpers import assert_close, finite_difference_gradient

from phmassage import kernels
from phmassage.components.springs import (
    KineticFriction,
    KineticFrictionParams,
    SliderCoefficients,
    SpatialDamper,
    SpatialSpring,
    TangentialSpringSlider,
    TangentialTissueParams,
    kinetic_friction,
    spring_slider,
    spring_slider_partials,
)
from phmassage.errors import ParameterError
from phmassage.kernels import entry
from phmassage.lie.split import se2r_adjoint, se2r_left_fields, se2r_right_fields, se2r_right_rate
from phmassage.system import AbstractPHSystem, Context, check_structure


def _ctx(fn):
    return Context(signals={"normal_force": np.array([fn])})


def _g4(q):
    return np.array([q[0], q[1], 0.0, q[2]])


# ----------------------------------------------------------------------------- spatial spring / damper


def test_spatial_spring_power_balance_and_gradient(rng):
    """Oracle: H = ½δᵀKδ, dH/dt = Wᵀ V exactly; ∂H/∂δ against finite differences."""
    A = rng.normal(size=(6, 6))
    K = A @ A.T + 6 * np.eye(6)
    s = SpatialSpring(K)
    for _ in range(20):
        x, u = rng.normal(size=6), rng.normal(size=6)
        b = s.power_balance(x, u)
        assert abs(b["residual"]) < 1e-10 * max(1, abs(b["port"]))
        assert_close(
            s.grad_hamiltonian(x), finite_difference_gradient(s.hamiltonian, x), rtol=1e-7, atol=1e-7
        )


def test_spatial_damper_dissipates(rng):
    d = SpatialDamper([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    for _ in range(20):
        u = rng.normal(size=6)
        b = d.power_balance(np.zeros(0), u)
        assert abs(b["residual"]) < 1e-12 and b["dissipated"] >= 0


def test_spatial_errors():
    with pytest.raises(ParameterError, match="`stiffness`"):
        SpatialSpring(-1.0)
    with pytest.raises(ParameterError, match="`stiffness`"):
        SpatialSpring([1.0, 2.0])
    with pytest.raises(ParameterError, match="`damping`"):
        SpatialDamper(np.diag([1.0, 1, 1, 1, 1, -1]))


# ----------------------------------------------------------------------------- kinetic friction


def test_kinetic_friction_law(rng):
    """Oracle: PHYSICS.md §6, |f_t| ≤ μ f_n, |τ| ≤ μ r_c f_n, dissipation = wᵀ slip ≥ 0."""
    p = KineticFrictionParams(friction_coefficient=0.4, contact_radius=0.01)
    fr = KineticFriction(p)
    assert_close(p.angular_regularization, 0.1, rtol=1e-15)
    for _ in range(100):
        slip = rng.normal(size=3) * 0.05
        fn = rng.uniform(0, 30)
        w = fr.wrench(slip, fn)
        assert math.hypot(w[0], w[1]) <= 0.4 * fn * (1 + 1e-15)
        assert abs(w[2]) <= 0.4 * 0.01 * fn * (1 + 1e-15)
        vt2 = slip[0] ** 2 + slip[1] ** 2
        ref = 0.4 * fn * vt2 / math.sqrt(vt2 + 1e-6) + 0.004 * fn * slip[2] ** 2 / math.sqrt(
            slip[2] ** 2 + 0.01
        )
        assert_close(fr.dissipated_power_of(slip, fn), ref, rtol=1e-12)
        b = fr.power_balance(np.zeros(0), slip, _ctx(fn))
        assert abs(b["residual"]) < 1e-12 and b["dissipated"] >= 0
    assert np.all(fr.wrench([1.0, 0.0, 0.0], -5.0) == 0.0)  # tensile f_n treated as 0


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"friction_coefficient": -0.1}, "friction_coefficient"),
        ({"contact_radius": 0.0}, "contact_radius"),
        ({"velocity_regularization": 0.0}, "velocity_regularization"),
        ({"angular_regularization": -1.0}, "angular_regularization"),
    ],
)
def test_kinetic_friction_errors(kwargs, name):
    with pytest.raises(ParameterError, match=f"`{name}`"):
        KineticFrictionParams(**kwargs)


# ----------------------------------------------------------------------------- tangential element


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"tangential_stiffness": -1e3}, "tangential_stiffness"),
        ({"torsional_stiffness": 0.0}, "torsional_stiffness"),
        ({"friction_coefficient": -0.4}, "friction_coefficient"),
        ({"contact_radius": -0.01}, "contact_radius"),
        ({"velocity_regularization": 0.0}, "velocity_regularization"),
        ({"force_regularization": 0.0}, "force_regularization"),
        ({"torque_regularization": -1.0}, "torque_regularization"),
    ],
)
def test_tangential_params_errors(kwargs, name):
    with pytest.raises(ParameterError, match=f"`{name}`"):
        TangentialTissueParams(**kwargs)


def test_tangential_defaults():
    p = TangentialTissueParams()
    assert_close(p.torsional_stiffness, 1e3 * 0.01**2, rtol=1e-15)  # §9.4: k_φ = k_t r_c²
    assert_close(p.angular_regularization, 0.1, rtol=1e-15)
    assert_close(p.torque_regularization, 0.05 * 0.01, rtol=1e-15)


def _random_state(rng, el, fn):
    """States inside and outside the yield surface."""
    Y = el.params.friction_coefficient * max(fn, 0.0)
    scale = rng.choice([0.3, 0.99, 1.5, 5.0]) * max(Y, 1.0) / el.params.tangential_stiffness
    ang = rng.uniform(-np.pi, np.pi)
    r = scale * rng.uniform(0, 1)
    phi = (
        rng.uniform(-1, 1) * rng.choice([0.1, 1.0, 3.0]) * max(Y, 1.0) * 0.01 / el.params.torsional_stiffness
    )
    return np.array([r * math.cos(ang), r * math.sin(ang), phi])


def test_tangential_pointwise_power_balance(rng):
    """Oracle: Ṗ = w_Rᵀξ − P_slip (PHYSICS.md §6) to 1e-10 at random states, inputs, f_n (incl. 0)."""
    el = TangentialSpringSlider()
    for _ in range(300):
        fn = float(rng.choice([0.0, rng.uniform(0, 40)]))
        q = _random_state(rng, el, fn)
        xi = rng.normal(size=3) * np.array([0.05, 0.05, 0.5])
        ctx = _ctx(fn)
        b = el.power_balance(q, xi, ctx)
        scale = max(1e-3, abs(b["port"]), abs(b["dissipated"]))
        assert abs(b["residual"]) <= 1e-10 * scale, b
        assert b["dissipated"] >= 0.0
        # dP/dt by the chain rule on the coordinates, independent of the element's bookkeeping
        dP = finite_difference_gradient(el.stored_energy, q, h=1e-9)
        q_dot = el.state_derivative(q, xi, ctx)
        assert abs(dP @ q_dot - (el.outputs(q) @ xi - el.dissipated_power(q, xi, ctx))) <= 1e-6 * scale


def test_tangential_structure_and_lie_fields(rng):
    """Oracle: PHYSICS.md §6, w_R = R_fᵀ dP, w_L = L_fᵀ dP = Ad_gᵀ w_R; ẋ = (J − R)∂H + g u, R ⪰ 0."""
    el = TangentialSpringSlider()
    idx = [0, 1, 3]
    for _ in range(50):
        fn = rng.uniform(0, 30)
        q = _random_state(rng, el, fn)
        g4 = _g4(q)
        dP4 = np.array([el.params.tangential_stiffness * q[0], el.params.tangential_stiffness * q[1], 0.0,
                        el.params.torsional_stiffness * q[2]])  # fmt: skip
        assert_close(el.wrench_right(q), (se2r_right_fields(g4).T @ dP4)[idx], rtol=1e-14, atol=1e-15)
        wl = (se2r_left_fields(g4).T @ dP4)[idx]
        assert_close(el.wrench_left(q), wl, rtol=1e-12, atol=1e-15)
        wr4 = np.array([*el.wrench_right(q)[:2], 0.0, el.wrench_right(q)[2]])
        assert_close(el.wrench_left(q), (se2r_adjoint(g4).T @ wr4)[idx], rtol=1e-12, atol=1e-15)
        xi = rng.normal(size=3) * 0.05
        ctx = _ctx(fn)
        J, R, g = el.structure(q, ctx)
        assert np.min(np.linalg.eigvalsh(0.5 * (R + R.T))) >= -1e-12 * max(1.0, np.max(np.abs(R)))
        assert_close((J - R) @ el.grad_hamiltonian(q) + g @ xi, el.state_derivative(q, xi, ctx), rtol=1e-9,
                     atol=1e-12)  # fmt: skip
        # kinematics: without the slip the rate is the right-invariant one, ġ = ξ̂ g
        _, q_dot, eta, _ = el.evaluate(q, xi, fn)
        slip_coords = (se2r_left_fields(g4) @ np.array([eta[0], eta[1], 0.0, eta[2]]))[idx]
        xi4 = np.array([xi[0], xi[1], 0.0, xi[2]])
        atol = 1e-14 * (1.0 + np.max(np.abs(slip_coords)))  # cancellation against large slips
        assert_close(q_dot + slip_coords, se2r_right_rate(g4, xi4)[idx], rtol=1e-12, atol=atol)


def _integrate_ledger(el, q0, xi_of_t, fn_of_t, t_end, rtol=1e-10):
    """Integrate q with the element and the two quadratures ∫w_Rᵀξ dt, ∫P_slip dt."""

    def rhs(t, s):
        q = s[:3]
        fn = fn_of_t(t)
        xi = xi_of_t(t)
        w, q_dot, _, p = el.evaluate(q, xi, fn)
        return [*q_dot, float(w @ xi), p]

    def jac(t, s):  # central differences in q; the quadratures do not feed back
        J = np.zeros((5, 5))
        for i in range(3):
            h = 1e-7 * max(1e-4, abs(s[i]))
            sp, sm = s.copy(), s.copy()
            sp[i] += h
            sm[i] -= h
            J[:, i] = (np.asarray(rhs(t, sp)) - np.asarray(rhs(t, sm))) / (2 * h)
        return J

    sol = solve_ivp(
        rhs, (0.0, t_end), [*q0, 0.0, 0.0], method="Radau", rtol=rtol, atol=1e-13, jac=jac, dense_output=True
    )
    assert sol.success
    return sol


def test_tangential_sustained_sliding_bounded():
    """Oracle: PHYSICS.md §6, series slider: k_t|(x, y)| ≤ μ f_n, P bounded, Ṗ = supplied − slip (ledger).

    Kneading-like circular slip at 0.05 m/s for 3 s (≈ 150 mm of sliding) with spin 0.5 rad/s under
    f_n = 20 N: a parallel spring would store ½k_t(0.15)² ≈ 11 J; the series element stays below
    (μf_n)²/(2k_t) + (μr_c f_n)²/(2k_φ) = 0.064 J.
    """
    el = TangentialSpringSlider()
    fn, r, w = 20.0, 0.015, 0.05 / 0.015
    xi_of_t = lambda t: np.array([-r * w * math.sin(w * t), r * w * math.cos(w * t), 0.5])
    sol = _integrate_ledger(el, np.zeros(3), xi_of_t, lambda t: fn, 3.0)
    ts = np.linspace(0, 3, 3001)
    Y = el.params.friction_coefficient * fn
    bound = Y**2 / (2 * el.params.tangential_stiffness) + (Y * 0.01) ** 2 / (
        2 * el.params.torsional_stiffness
    )
    worst_force = worst_torque = worst_P = 0.0
    for t in ts:
        s = sol.sol(t)
        q = s[:3]
        wR = el.wrench_right(q)
        worst_force = max(worst_force, math.hypot(wR[0], wR[1]))
        worst_torque = max(worst_torque, abs(wR[2]))
        worst_P = max(worst_P, el.stored_energy(q))
    assert worst_force <= Y * (1 + 1e-6), worst_force
    assert worst_torque <= Y * 0.01 * (1 + 1e-6), worst_torque
    assert worst_P <= bound
    assert worst_force > 0.99 * Y  # it does slide at the Coulomb force
    s_end = sol.y[:, -1]
    ledger = el.stored_energy(s_end[:3]) + s_end[4] - s_end[3]
    assert abs(ledger) < 1e-8 * s_end[3], (ledger, s_end[3])
    assert s_end[4] > 0.85 * Y * 0.15  # ≈ μ f_n × (sliding distance − pre-sliding) dissipated


def test_tangential_unloads_as_normal_force_vanishes():
    """Oracle: PHYSICS.md §6 contact break option 2: μf_n → 0 unloads the spring, booked as slip.

    A spring loaded at the yield surface (f_n = 20 N), no relative motion, f_n ramped to 0 in
    0.05 s and held at 0: P drops to (almost) zero, nothing is singular, the ledger closes.
    """
    el = TangentialSpringSlider()
    Y = el.params.friction_coefficient * 20.0
    q0 = np.array(
        [0.999 * Y / el.params.tangential_stiffness, 0.0, 0.99 * Y * 0.01 / el.params.torsional_stiffness]
    )
    fn_of_t = lambda t: 20.0 * max(0.0, 1.0 - t / 0.05)
    sol = _integrate_ledger(el, q0, lambda t: np.zeros(3), fn_of_t, 0.3)
    s_end = sol.y[:, -1]
    P0 = el.stored_energy(q0)
    P_end = el.stored_energy(s_end[:3])
    assert np.all(np.isfinite(sol.y))
    assert P_end < 1e-3 * P0, (P_end, P0)
    assert abs(P_end + s_end[4] - P0) < 1e-8 * P0
    assert s_end[3] == 0.0


# ----------------------------------------------------------------------------- kernels and fast paths


def test_no_feedthrough_flags():
    """Feed-through is declared by ``feedthrough`` only (no class attribute); derived correctly."""
    elements = {
        SpatialSpring(1.0): False,
        SpatialDamper(1.0): True,
        KineticFriction(): True,
        TangentialSpringSlider(): False,
    }
    for el, has in elements.items():
        assert "has_feedthrough" not in vars(type(el)) and el.has_feedthrough is has


def test_spatial_damper_is_its_feedthrough(rng):
    """Oracle: W = D V, P = VᵀDV (PHYSICS.md §6); the feed-through (0, D), exact; check_structure."""
    A = rng.normal(size=(6, 6))
    D = A @ A.T
    d = SpatialDamper(D)
    S, P = d.feedthrough(np.zeros(0))
    assert not S.any() and np.array_equal(P, d.damping)
    check_structure(d, np.zeros(0), name="damper")
    for _ in range(10):
        V = rng.normal(size=6)
        assert_close(d.outputs(np.zeros(0), V), D @ V, rtol=1e-13, atol=1e-13)
        assert_close(d.dissipated_power(np.zeros(0), V), V @ D @ V, rtol=1e-13)


def test_kinetic_friction_kernel_and_feedthrough(rng):
    """The kernel is the element's wrench and dissipation (bitwise); the feed-through is
    ``diag(μf_n/ε_v, μf_n/ε_v, μr_c f_n/ε_ω)`` (closed form), equals central differences of the
    outputs at zero slip (1e-6) and passes check_structure; zero for f_n ≤ 0."""
    p = KineticFrictionParams(friction_coefficient=0.4, contact_radius=0.01)
    fr = KineticFriction(p)
    for _ in range(20):
        slip, fn = rng.normal(size=3) * 0.05, float(rng.uniform(-5, 30))
        e = kinetic_friction(*slip.tolist(), fn, *fr.coefficients)
        assert np.array_equal(fr.outputs(np.zeros(0), slip, _ctx(fn)), e[:3])
        assert fr.dissipated_power(np.zeros(0), slip, _ctx(fn)) == e.power
        S, P = fr.feedthrough(np.zeros(0), _ctx(fn))
        check_structure(fr, np.zeros(0), _ctx(fn), name="friction")
        f = max(fn, 0.0)
        ref = np.diag([0.4 * f / 1e-3, 0.4 * f / 1e-3, 0.4 * 0.01 * f / 0.1])
        assert not S.any()
        assert_close(P, ref, rtol=1e-14)
        h = 1e-9
        num = np.column_stack(
            [
                (fr.outputs(None, h * v, _ctx(fn)) - fr.outputs(None, -h * v, _ctx(fn))) / (2 * h)
                for v in np.eye(3)
            ]
        )
        assert_close(P, num, rtol=1e-6, atol=1e-9)


def _slider_reference(p, x, y, phi, vx, vy, wz, fn):
    """PHYSICS.md §6 series slider written out: (w_R, q̇, η, P_slip)."""
    kt, kp, mu, rc = p.tangential_stiffness, p.torsional_stiffness, p.friction_coefficient, p.contact_radius

    def smooth_max(g, eps2):  # ½(g + √(g² + ε⁴)), in the form without cancellation for g < 0
        r = math.sqrt(g * g + eps2**2)
        return 0.5 * (g + r) if g >= 0.0 else 0.5 * eps2**2 / (r - g)

    c, s = math.cos(phi), math.sin(phi)
    wR = np.array([kt * x, kt * y, kp * phi])
    wL = np.array([wR[0] * c + wR[1] * s, -wR[0] * s + wR[1] * c, wR[2]])
    Y = mu * max(fn, 0.0)
    ct = p.velocity_regularization / math.sqrt(
        smooth_max(Y * Y - wL[0] ** 2 - wL[1] ** 2, p.force_regularization**2)
    )
    cp = p.angular_regularization / math.sqrt(
        smooth_max((rc * Y) ** 2 - wL[2] ** 2, p.torque_regularization**2)
    )
    eta = np.array([ct * wL[0], ct * wL[1], cp * wL[2]])
    Lf_eta = np.array([c * eta[0] - s * eta[1], s * eta[0] + c * eta[1], eta[2]])
    q_dot = np.array([vx - wz * y, vy + wz * x, wz]) - Lf_eta
    return wR, q_dot, eta, float(wL @ eta)


def test_slider_kernel_equals_the_series_slider_formulas(rng):
    """:func:`spring_slider` against the PHYSICS.md §6 formulas written out (1e-12 relative, inside
    and outside the yield surface, f_n ≤ 0 included), and the element's methods (bitwise)."""
    for params in (TangentialTissueParams(), TangentialTissueParams(friction_coefficient=0.0)):
        el = TangentialSpringSlider(params)
        for _ in range(300):
            q = (rng.normal(0, 0.02, 3) * 10.0 ** rng.uniform(-3, 0)).tolist()  # inside and outside yield
            xi = rng.normal(0, 0.1, 3).tolist()
            fn = float(rng.choice([0.0, -1.0, *rng.uniform(0, 30, 4)]))
            r = spring_slider(*q, *xi, fn, el.coefficients)
            wR, q_dot, eta, p_slip = _slider_reference(params, *q, *xi, fn)
            assert_close(r[0:3], wR, rtol=1e-14, what="w_R")
            assert_close(r[3:6], q_dot, rtol=1e-12, atol=1e-12 * np.max(np.abs(q_dot)), what="q̇")
            assert_close(r[6:9], eta, rtol=1e-12, atol=1e-300, what="η")
            assert_close(r.power, p_slip, rtol=1e-12, what="P_slip")
            ev = el.evaluate(q, xi, fn)
            assert np.array_equal(ev.wrench, r[0:3]) and np.array_equal(ev.q_dot, r[3:6])
            assert np.array_equal(ev.slip, r[6:9]) and ev.power == r.power
            ctx = _ctx(fn)
            assert np.array_equal(el.state_derivative(np.array(q), np.array(xi), ctx), r[3:6])
            assert el.dissipated_power(np.array(q), np.array(xi), ctx) == r.power
        q = np.array([1e-3, -2e-3, 0.01])
        assert el.stored_energy(q) == el.stored_energy(q.tolist()) == el.hamiltonian(q)


def test_slider_element_against_the_contract_defaults(rng):
    """The element's outputs, ẋ and P against the defaults built from H, ∂H and (J, R, g) =
    (0, L_f C L_fᵀ, R_f): ``y = gᵀ∂H``, ``ẋ = (J − R)∂H + g ξ``, ``P = ∂HᵀR∂H`` (1e-9 relative)."""
    el = TangentialSpringSlider()
    base = AbstractPHSystem
    for _ in range(50):
        fn = float(rng.choice([0.0, rng.uniform(0, 40)]))
        q = _random_state(rng, el, fn)
        xi = rng.normal(size=3) * 0.05
        ctx = _ctx(fn)
        assert_close(el.outputs(q, xi, ctx), base.outputs(el, q, xi, ctx), rtol=1e-12, atol=1e-15)
        xd = el.state_derivative(q, xi, ctx)
        assert_close(xd, base.state_derivative(el, q, xi, ctx), rtol=1e-9, atol=1e-12 * np.max(np.abs(xd)))
        P = el.dissipated_power(q, xi, ctx)
        assert_close(P, base.dissipated_power(el, q, xi, ctx), rtol=1e-9, atol=1e-300)
        check_structure(el, q, ctx, name="slider")


@entry
def _slider_and_friction(q, xi, fn, c, out):
    """spring_slider, spring_slider_partials and kinetic_friction at one point, flattened."""
    r = spring_slider(q[0], q[1], q[2], xi[0], xi[1], xi[2], fn, c)
    w_q, qd_q, qd_xi, qd_f, p_q, p_f = spring_slider_partials(q[0], q[1], q[2], xi[2], fn, c)
    k = kinetic_friction(xi[0], xi[1], xi[2], fn, 0.5, 0.01, 1e-6, 0.01)
    for i in range(12):
        out[i] = r[i]
    for i in range(3):
        out[12 + i], out[15 + i], out[18 + i] = w_q[i], qd_f[i], p_q[i]
        for j in range(3):
            out[21 + 3 * i + j], out[30 + 3 * i + j] = qd_q[i][j], qd_xi[i][j]
    out[39] = p_f
    for i in range(6):
        out[40 + i] = k[i]


@pytest.mark.skipif(not kernels.numba_available(), reason="numba not installed")
def test_slider_and_friction_kernels_compile_and_equal_the_plain_ones(rng):
    """Oracle: the plain kernels.  Compiled into one numba kernel, spring_slider, its partials
    and kinetic_friction give the same floats to 1e-12 (sticking, slipping, no normal force)."""
    c = np.array(SliderCoefficients.of(TangentialTissueParams()))
    for _ in range(20):
        q = rng.normal(scale=2e-3, size=3)
        xi = rng.normal(scale=0.05, size=3)
        fn = float(rng.uniform(-5.0, 30.0))
        a, b = np.empty(46), np.empty(46)
        _slider_and_friction.py(q, xi, fn, tuple(c.tolist()), a)
        _slider_and_friction.jit(q, xi, fn, c, b)
        assert_close(b, a, rtol=1e-12, atol=1e-15, what="slider and friction kernels")


def steady_sliding_force(Y: float, v: float, eps_v: float, eps_f: float) -> float:
    """|w| at which the slider slips at speed v under yield force Y: the exact root of
    v = ε_v|w|/√D, D = smoothmax(Y² − |w|², 0; ε_f²), i.e. with r = v²/(v² + ε_v²)
    |w|² = ½ r (Y² + √(Y⁴ + ε_f⁴ (v² + ε_v²)/ε_v²))."""
    r = v * v / (v * v + eps_v * eps_v)
    return math.sqrt(0.5 * r * (Y * Y + math.sqrt(Y**4 + eps_f**4 * (v * v + eps_v * eps_v) / eps_v**2)))


@pytest.mark.parametrize("mu", [0.0, 0.01, 0.4])
@pytest.mark.parametrize("v", [0.01, 0.05, 0.11])
def test_steady_sliding_force_is_the_closed_form_of_the_regularized_law(mu, v):
    """Oracle: the closed form above (solved by hand from the law in the class docstring). It is
    the bound the docstrings state: the Coulomb value Y v/√(v² + ε_v²) when Y ≫ ε_f, and
    ε_f √(v/(2ε_v)) (not ~ε_f) when Y → 0: μ = 0 still leaves 0.25 N at 0.05 m/s."""
    params = TangentialTissueParams(friction_coefficient=mu)
    el = TangentialSpringSlider(params)
    fn = 20.0
    Y = mu * fn
    w = steady_sliding_force(Y, v, params.velocity_regularization, params.force_regularization)
    eta = el.slip_rate(np.array([w / params.tangential_stiffness, 0.0, 0.0]), fn)
    assert eta[0] == pytest.approx(v, rel=1e-9) and abs(eta[1]) < 1e-15
    coulomb = Y * v / math.hypot(v, params.velocity_regularization)
    if mu == 0.4:
        assert w == pytest.approx(coulomb, rel=1e-5)  # at Y = 8 N ≫ ε_f the excess is ≤ 2e-5 N
    if mu == 0.0:
        eps_f, eps_v = params.force_regularization, params.velocity_regularization
        assert w == pytest.approx(eps_f * math.sqrt(v / (2 * eps_v)), rel=1e-2)  # its asymptote
        assert w > 2 * eps_f  # the old docstring's "up to ~ε_f" was wrong
