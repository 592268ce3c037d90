"""Physics: a wall–spring–mass–damper–mass–spring chain built with NetworkBuilder.

Oracle: the hand-written ODE of the chain (state x₁, p₁, p₂, x₂; the right spring end driven
with velocity v_R(t)),

    ẋ₁ = v₁,   ṗ₁ = −k₁x₁ − c(v₁ − v₂),   ṗ₂ = c(v₁ − v₂) + k₂x₂,   ẋ₂ = v_R − v₂,

and its power balance dH/dt = −c(v₁ − v₂)² + v_R k₂ x₂ (PHYSICS.md §1).
"""

from __future__ import annotations

import timeit

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from phmassage.components.linear import Damper, Mass, Spring
from phmassage.dirac import explicit, kernel
from phmassage.network import NetworkBuilder

K1, M1, C, M2, K2 = 100.0, 2.0, 3.0, 1.0, 50.0


def v_right(t):
    return 0.2 * np.sin(3.0 * t)


def build_chain():
    b = NetworkBuilder()
    b.add("s1", Spring(K1))
    b.add("m1", Mass(M1))
    b.add("d", Damper(C))
    b.add("m2", Mass(M2))
    b.add("s2", Spring(K2))
    b.connect("s1.right", "m1.left")
    b.connect("m1.right", "d.left")
    b.connect("d.right", "m2.left")
    b.connect("m2.right", "s2.left")
    b.export("s1.left")  # wall: zero velocity
    b.export("s2.right", source=lambda t: np.array([v_right(t)]))
    return b.build()


def hand_rhs(t, x):
    x1, p1, p2, x2 = x
    v1, v2 = p1 / M1, p2 / M2
    return np.array([v1, -K1 * x1 - C * (v1 - v2), C * (v1 - v2) + K2 * x2, v_right(t) - v2])


def hand_energy(x):
    x1, p1, p2, x2 = x
    return 0.5 * K1 * x1**2 + p1**2 / (2 * M1) + p2**2 / (2 * M2) + 0.5 * K2 * x2**2


def test_rhs_matches_hand_written_ode(rng):
    net = build_chain()
    assert net.layout.names == ("s1.x", "m1.p", "m2.p", "s2.x")
    worst = 0.0
    for _ in range(200):
        t = rng.uniform(0, 10)
        x = rng.normal(size=4) * np.array([0.05, 1.0, 1.0, 0.05])
        got, want = net.rhs(t, x, ()), hand_rhs(t, x)
        worst = max(worst, np.max(np.abs(got - want)) / (1 + np.max(np.abs(want))))
    assert worst <= 1e-12  # measured: ≤ 2e-16 (same operations up to order)


def test_pointwise_power_balance(rng):
    """dH/dt = −P_diss + P_supplied at random states, to 1e-12 relative."""
    net = build_chain()
    for _ in range(100):
        t = rng.uniform(0, 10)
        x = rng.normal(size=4) * np.array([0.05, 1.0, 1.0, 0.05])
        ev = net.evaluate(t, x, ())
        dH = sum(ev.storage_rate.values())
        v1, v2 = x[1] / M1, x[2] / M2
        scale = 1.0 + abs(dH) + ev.total_dissipated + abs(ev.total_supplied)
        assert ev.total_storage == pytest.approx(hand_energy(x), rel=1e-14)
        assert ev.dissipated["d"] == pytest.approx(C * (v1 - v2) ** 2, rel=1e-13)
        assert ev.supplied["s2.right"] == pytest.approx(v_right(t) * K2 * x[3], rel=1e-13, abs=1e-300)
        assert abs(dH + ev.total_dissipated - ev.total_supplied) <= 1e-12 * scale
        assert abs(ev.power_residual) <= 1e-12 * scale


def test_trajectory_and_ledger_match_hand_written_ode(monkeypatch):
    """solve_ivp on the network and on the hand ODE give the same trajectory; the integrated books
    H(T) − H(0) + ∫P_diss − ∫P_supplied close to solver tolerance; no Dirac work during the run."""
    net = build_chain()
    counts = {"n": 0}
    orig_reduce, orig_check = explicit.reduce_to_explicit, kernel.KernelDirac.check

    def count_reduce(*a, **k):
        counts["n"] += 1
        return orig_reduce(*a, **k)

    def count_check(self):
        counts["n"] += 1
        return orig_check(self)

    monkeypatch.setattr(explicit, "reduce_to_explicit", count_reduce)
    monkeypatch.setattr(kernel.KernelDirac, "check", count_check)

    x0 = np.array([0.02, 0.0, 0.5, -0.01])
    opts = dict(method="DOP853", rtol=1e-11, atol=1e-13, dense_output=False)
    t_eval = np.linspace(0.0, 5.0, 51)
    a = solve_ivp(lambda t, x: net.rhs(t, x, ()), (0.0, 5.0), x0, t_eval=t_eval, **opts)
    b = solve_ivp(hand_rhs, (0.0, 5.0), x0, t_eval=t_eval, **opts)
    assert a.success and b.success
    np.testing.assert_allclose(a.y, b.y, atol=1e-10, rtol=0)

    def augmented(t, z):
        xdot, powers = net.rhs_and_powers(t, z[:4], ())
        n_c = len(net.components)
        return np.concatenate([xdot, [powers[:n_c].sum(), powers[3 * n_c :].sum()]])

    c = solve_ivp(augmented, (0.0, 5.0), np.concatenate([x0, [0.0, 0.0]]), **opts)
    assert c.success
    xT, diss, supplied = c.y[:4, -1], c.y[4, -1], c.y[5, -1]
    residual = hand_energy(xT) - hand_energy(x0) + diss - supplied
    assert diss > 0.01
    assert abs(residual) < 1e-9 * (hand_energy(x0) + diss)  # DOP853 at rtol 1e-11
    assert counts["n"] == 0


def test_rhs_cost_is_reported(capsys):
    """Prints the cost of one rhs call of the chain (no timing assert, STYLE §7)."""
    net = build_chain()
    x = np.array([0.01, 0.3, -0.2, 0.02])
    n = 20000
    t_net = min(timeit.repeat(lambda: net.rhs(0.1, x, ()), number=n, repeat=3)) / n
    t_hand = min(timeit.repeat(lambda: hand_rhs(0.1, x), number=n, repeat=3)) / n
    with capsys.disabled():
        print(f"\nchain rhs: network {t_net * 1e6:.1f} µs/call, hand-written {t_hand * 1e6:.1f} µs/call")
