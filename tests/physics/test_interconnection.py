"""Networks joined by junctions, transformers, gyrators and Dirac structures, against closed forms.

Each test's oracle is the closed-form solution of the linear system the bond graph describes
(named in its docstring); every run's energy ledger must close to 1e-8 of the energy that moved
(``residual_max`` over the larger of the energy dissipated and the largest ledger line), and
every dissipating element keeps its own ledger line.
"""

from __future__ import annotations

import numpy as np
import pytest

from phmassage.components.linear import Damper, Mass, Spring
from phmassage.dirac import transformer_dirac
from phmassage.dirac.switched import SwitchedDirac
from phmassage.network import NetworkBuilder
from phmassage.simulate import simulate

TOL = {"rtol": 1e-11, "atol": 1e-13, "max_step": 0.01}


def run(net, t_end, x0, n=400, **kw):
    t_eval = np.linspace(0.0, t_end, n)
    res = simulate(net, (0.0, t_end), np.asarray(x0, float), t_eval=t_eval, **{**TOL, **kw})
    led = res.ledger
    rel = led.residual_max / max(led.energy_dissipated, led.energy_moved)
    assert rel <= 1e-8, rel
    return res


# ---------------------------------------------------------------------------------------------- 1-junction
def test_damped_oscillator_on_a_one_junction():
    """Oracle: m v̈ + c v̇ + k v = 0 with v(0) = p₀/m, v̇(0) = −c v(0)/m (mass, spring and damper at
    one velocity), v(t) = e^{−ζω₀t}(v₀ cos ω_d t + (v̇₀ + ζω₀v₀)/ω_d sin ω_d t); to 1e-6 of v₀."""
    m, k, c = 2.0, 50.0, 0.8
    b = NetworkBuilder()
    b.add("mass", Mass(m, ports=("p",)))
    b.add("spring", Spring(k, ports=("p",)))
    b.add("damper", Damper(c, ports=("p",)))
    b.one_junction("v", 3)
    b.connect("mass.p", "v.0")
    b.connect("spring.p", "v.1")
    b.connect("damper.p", "v.2")
    res = run(b.build(), 6.0, [1.0, 0.0])
    w0, z = np.sqrt(k / m), c / (2.0 * np.sqrt(k * m))
    wd = w0 * np.sqrt(1.0 - z * z)
    v0, dv0 = 1.0 / m, -c / m / m
    v = np.exp(-z * w0 * res.t) * (v0 * np.cos(wd * res.t) + (dv0 + z * w0 * v0) / wd * np.sin(wd * res.t))
    assert np.max(np.abs(res.state("mass.p")[:, 0] / m - v)) <= 1e-6 * v0
    assert res.ledger.line("dissipated.damper")[-1] > 0.0


# ---------------------------------------------------------------------------------------------- 0-junction
def test_two_masses_and_a_spring_on_a_zero_junction():
    """Oracle: the spring's elongation x = x₂ − x₁ oscillates at ω = √(k(1/m₁ + 1/m₂)) (common force
    on a 0-junction, signs (+1, −1, +1): f_spring = v₂ − v₁), x(t) = x₀ cos ωt + ẋ₀/ω sin ωt; the
    total momentum is conserved (to 1e-8 of its value)."""
    m1, m2, k = 1.5, 0.5, 30.0
    b = NetworkBuilder()
    b.add("m1", Mass(m1, ports=("p",)))
    b.add("m2", Mass(m2, ports=("p",)))
    b.add("spring", Spring(k, ports=("p",)))
    b.zero_junction("force", 3, signs=(1, -1, 1))
    b.connect("m1.p", "force.0")
    b.connect("m2.p", "force.1")
    b.connect("spring.p", "force.2")
    p1, p2, x0 = 1.0, 0.25, 0.05
    res = run(b.build(), 4.0, [p1, p2, x0])
    w = np.sqrt(k * (1.0 / m1 + 1.0 / m2))
    xdot0 = p2 / m2 - p1 / m1
    x = x0 * np.cos(w * res.t) + xdot0 / w * np.sin(w * res.t)
    assert np.max(np.abs(res.state("spring.x")[:, 0] - x)) <= 1e-6 * np.hypot(x0, xdot0 / w)
    total = res.state("m1.p")[:, 0] + res.state("m2.p")[:, 0]
    assert np.max(np.abs(total - (p1 + p2))) <= 1e-8 * (p1 + p2)


# ---------------------------------------------------------------------------------------------- lever
def _lever(n, *, as_dirac: bool):
    b = NetworkBuilder()
    b.add("mass", Mass(2.0, ports=("p",)))
    b.add("spring", Spring(80.0, ports=("p",)))
    if as_dirac:
        b.interconnect("lever", transformer_dirac(n))
    else:
        b.transformer("lever", n)
    b.connect("mass.p", "lever.0")
    b.connect("lever.1", "spring.p")
    return b.build()


def test_lever_by_transformer_and_by_interconnect():
    """Oracle: a mass m on port 0 of a lever f₁ = n f₀ whose port 1 drives a spring k oscillates at
    ω = n√(k/m) (x = n q): x(t) = x₀ cos ωt; the element and the same KernelDirac through
    ``interconnect`` give the same run (to 1e-9)."""
    n, m, k = 2.5, 2.0, 80.0
    a = run(_lever(n, as_dirac=False), 2.0, [0.0, 0.01])
    d = run(_lever(n, as_dirac=True), 2.0, [0.0, 0.01])
    w = n * np.sqrt(k / m)
    assert np.max(np.abs(a.state("spring.x")[:, 0] - 0.01 * np.cos(w * a.t))) <= 1e-6 * 0.01
    np.testing.assert_allclose(d.x, a.x, rtol=0.0, atol=1e-9 * np.max(np.abs(a.x)))


# ---------------------------------------------------------------------------------------------- gyrator
def test_gyrator_between_two_masses():
    """Oracle: e₁ = r f₀, e₀ = −r f₁ between two masses gives m₀v̇₀ = r v₁, m₁v̇₁ = −r v₀, an
    oscillation at ω = r/√(m₀m₁): v₀(t) = v₀(0) cos ωt; the gyrator stores and dissipates nothing."""
    m0, m1, r = 2.0, 0.5, 3.0
    b = NetworkBuilder()
    b.add("a", Mass(m0, ports=("p",)))
    b.add("b", Mass(m1, ports=("p",)))
    b.gyrator("gy", r)
    b.connect("a.p", "gy.0")
    b.connect("gy.1", "b.p")
    res = run(b.build(), 3.0, [m0 * 0.4, 0.0])
    w = r / np.sqrt(m0 * m1)
    assert np.max(np.abs(res.state("a.p")[:, 0] / m0 - 0.4 * np.cos(w * res.t))) <= 1e-6 * 0.4
    assert res.ledger.energy_dissipated == pytest.approx(0.0, abs=1e-12)


# ---------------------------------------------------------------------------------------------- loops
class VaryingDamper(Damper):
    """A damper whose P is not declared constant (the loop is solved at every call)."""

    has_constant_feedthrough = False


def _series(c1, c2, m=2.0, n=None, damper=Damper):
    """Wall – damper c1 – massless node (1-junction) [– lever n] – damper c2 – mass."""
    b = NetworkBuilder()
    b.add("d1", damper(c1))
    b.add("d2", damper(c2))
    b.add("mass", Mass(m))
    b.export("d1.left")
    b.export("mass.right")
    b.one_junction("node", 2)
    b.connect("d1.right", "node.0")
    if n is None:
        b.connect("node.1", "d2.left")
    else:
        b.transformer("lever", n)
        b.connect("node.1", "lever.0")
        b.connect("lever.1", "d2.left")
    b.connect("d2.right", "mass.left")
    return b.build()


@pytest.mark.parametrize("n", [None, 2.0], ids=["series", "through_a_lever"])
def test_two_dampers_in_series_at_a_massless_node(n):
    """Oracle: the node's force balance c₁v_n = n c₂(n v_n − v) leaves the mass with the damping
    c = c₁c₂/(c₁ + n²c₂) (n = 1 without the lever): p(t) = p₀ e^{−ct/m}; each damper books its
    own dissipation, c₁v_n² and c₂(n v_n − v)², summing to c v²."""
    c1, c2, m = 3.0, 5.0, 2.0
    net = _series(c1, c2, m, n)
    assert "loop through `d1`, `d2` (solved)" in net.describe()
    res = run(net, 3.0, [2.0])
    nn = 1.0 if n is None else n
    c = c1 * c2 / (c1 + nn * nn * c2)
    assert np.max(np.abs(res.state("mass.p")[:, 0] - 2.0 * np.exp(-c * res.t / m))) <= 1e-8 * 2.0
    ev = net.evaluate(0.0, np.array([2.0]))
    v = 1.0
    vn = nn * c2 * v / (c1 + nn * nn * c2)
    assert ev.dissipated["d1"] == pytest.approx(c1 * vn**2, rel=1e-12)
    assert ev.dissipated["d2"] == pytest.approx(c2 * (nn * vn - v) ** 2, rel=1e-12)
    assert ev.dissipated["d1"] + ev.dissipated["d2"] == pytest.approx(c * v * v, rel=1e-12)


def test_loop_solved_per_call_equals_loop_solved_at_build():
    """Oracle: the same loop of dampers solved once at build (constant feed-through) and by a small
    linear solve per call (not declared constant) gives the same right-hand side and Jacobian (to
    round-off), the same ledger lines, and the same run."""
    fixed, varying = _series(3.0, 5.0, n=2.0), _series(3.0, 5.0, n=2.0, damper=VaryingDamper)
    x = np.array([1.7])
    np.testing.assert_allclose(varying.rhs(0.2, x), fixed.rhs(0.2, x), rtol=1e-14)
    np.testing.assert_allclose(varying.jacobian(0.2, x), fixed.jacobian(0.2, x), rtol=1e-12)
    a, b = run(fixed, 1.0, x), run(varying, 1.0, x)
    np.testing.assert_allclose(b.x, a.x, rtol=0.0, atol=1e-12)


# ---------------------------------------------------------------------------------------------- DC motor
def dc_motor(V=12.0, R=2.0, L=0.05, K=0.1, J=0.01, b=0.02):
    """Source V – winding (L, R) on a common-current (1-) junction – gyrator K – rotor J – friction b."""
    net = NetworkBuilder()
    net.add("winding", Mass(L, ports=("source", "circuit")))  # flux λ = L i: an inductor
    net.add("resistor", Damper(R, ports=("p",)))
    net.add("rotor", Mass(J, ports=("shaft", "load")))
    net.add("friction", Damper(b, ports=("p",)))
    net.export("winding.source", source=lambda t: np.array([V]))
    net.one_junction("loop", 3, signs=(1, 1, -1))
    net.gyrator("motor", K)
    net.connect("winding.circuit", "loop.0")
    net.connect("resistor.p", "loop.1")
    net.connect("loop.2", "motor.0")
    net.connect("motor.1", "rotor.shaft")
    net.connect("rotor.load", "friction.p")
    return net.build()


def test_dc_motor_step_response():
    """Oracle: L di/dt = V − R i − K ω, J dω/dt = K i − b ω from rest: ω/V = K/((Ls + R)(Js + b) + K²)
    has no zeros, so ω(t) = ω_ss(1 + (λ₂e^{λ₁t} − λ₁e^{λ₂t})/(λ₁ − λ₂)), ω_ss = KV/(Rb + K²), λ the
    roots of LJ s² + (Lb + RJ)s + Rb + K²; i = (J ω̇ + b ω)/K.  The ledger books R i² (copper) and
    b ω² (friction) on their own lines."""
    V, R, L, K, J, b = 12.0, 2.0, 0.05, 0.1, 0.01, 0.02
    res = run(dc_motor(V, R, L, K, J, b), 1.0, [0.0, 0.0], n=500)
    lam = np.roots([L * J, L * b + R * J, R * b + K * K]).astype(complex)
    l1, l2 = lam
    t = res.t
    w_ss = K * V / (R * b + K * K)
    w = (w_ss * (1.0 + (l2 * np.exp(l1 * t) - l1 * np.exp(l2 * t)) / (l1 - l2))).real
    dw = (w_ss * l1 * l2 * (np.exp(l1 * t) - np.exp(l2 * t)) / (l1 - l2)).real
    i = (J * dw + b * w) / K
    assert np.max(np.abs(res.state("rotor.p")[:, 0] / J - w)) <= 1e-6 * w_ss
    assert np.max(np.abs(res.state("winding.p")[:, 0] / L - i)) <= 1e-6 * np.max(np.abs(i))
    copper = np.trapezoid(R * i * i, t)
    assert res.ledger.line("dissipated.resistor")[-1] == pytest.approx(copper, rel=1e-4)


# ---------------------------------------------------------------------------------------------- switched
def test_switched_dirac_shifts_a_gear():
    """Oracle: a mass on a lever of ratio n₁ to a spring until t_s = 0.7 s, then n₂ (a SwitchedDirac
    whose switching function is t_s − t): x(t) = A cos(n₁ω t) before, and after the shift the
    oscillator at n₂ω from the state at t_s (x and p continuous, ω = √(k/m)); energy is conserved
    through the event (no reset).  The switching function is not a distance: no penetration limit."""
    m, k, n1, n2, ts = 2.0, 80.0, 1.5, 3.0, 0.7
    shift = SwitchedDirac({"low": transformer_dirac(n1), "high": transformer_dirac(n2)})
    b = NetworkBuilder()
    b.add("mass", Mass(m, ports=("p",)))
    b.add("spring", Spring(k, ports=("p",)))
    b.interconnect("gear", shift, switching_function=lambda t, signals: ts - t)
    b.connect("mass.p", "gear.0")
    b.connect("gear.1", "spring.p")
    net = b.build()
    assert net.switched_components == ("gear",) and net.initial_mode() == (0,)
    res = run(net, 2.0, [0.0, 0.01], n=401, max_penetration=None)
    assert [(e.guard, e.mode_after) for e in res.events] == [("gear.leave_low", (1,))]
    assert res.events[0].time == pytest.approx(ts, abs=1e-9)
    w = np.sqrt(k / m)
    t = res.t
    x = res.state("spring.x")[:, 0]
    before = t <= ts
    assert np.max(np.abs(x[before] - 0.01 * np.cos(n1 * w * t[before]))) <= 1e-8
    # after: x' = n2 v, p' = −n2 k x from (x_s, p_s)
    xs, ps = 0.01 * np.cos(n1 * w * ts), -0.01 * k * n1 / (n1 * w) * np.sin(n1 * w * ts)
    w2 = n2 * w
    ta = t[~before] - ts
    xa = xs * np.cos(w2 * ta) + n2 * ps / m / w2 * np.sin(w2 * ta)
    assert np.max(np.abs(x[~before] - xa)) <= 1e-8
    H = 0.5 * res.state("mass.p")[:, 0] ** 2 / m + 0.5 * k * x**2
    assert np.max(np.abs(H - H[0])) <= 1e-9 * H[0]
