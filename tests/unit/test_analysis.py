"""linearize, find_equilibrium, modes (phmassage.analysis).

Oracles: the closed forms of a mass–spring–damper (eigenvalues ``−c/2m ± i√(k/m − c²/4m²)``,
``ω_n = √(k/m)``, ``ζ = c/(2√(km))``, ``Q = diag(k, 1/m)``, ``R = diag(0, c)``); the hand-written
ODE of the driven chain of tests/physics/test_chain.py for B, C, D; central differences of ``rhs``
for the pressing scenario's A.
"""

from __future__ import annotations

import numpy as np
import pytest

import phmassage
from phmassage.analysis import find_equilibrium, linearize, modes, storage_hessian
from phmassage.components.linear import Damper, Mass, Spring
from phmassage.errors import ParameterError, SimulationError
from phmassage.network import NetworkBuilder
from phmassage.tasks.run import simulate_scenario
from phmassage.tasks.scenarios import build_scenario
from phmassage.testing import assert_local_jacobian, central_difference

M, K, C = 2.0, 200.0, 4.0


def msd(force=None):
    b = NetworkBuilder()
    b.add("spring", Spring(K, ports=("end",)))
    b.add("damper", Damper(C, ports=("end",)))
    b.add("mass", Mass(M, ports=("a", "b", "push")))
    b.connect("mass.a", "spring.end")
    b.connect("mass.b", "damper.end")
    b.export("mass.push", source=None if force is None else (lambda t: np.array([force])))
    return b.build()


def test_mass_spring_damper_closed_forms():
    """Eigenvalues to 1e-9, modes, the PH form and the input/output matrices of the force port."""
    lin = linearize(msd(), np.array([0.01, -0.3]))
    wd = np.sqrt(K / M - (C / (2 * M)) ** 2)
    lam = np.sort_complex(lin.eigenvalues)
    np.testing.assert_allclose(lam, [-C / (2 * M) - 1j * wd, -C / (2 * M) + 1j * wd], rtol=0, atol=1e-9)
    md = modes(lin)
    np.testing.assert_allclose(md.frequencies, np.sqrt(K / M), rtol=1e-12)
    np.testing.assert_allclose(md.damping_ratios, C / (2 * np.sqrt(K * M)), rtol=1e-12)
    np.testing.assert_allclose(md.frequencies_hz, np.sqrt(K / M) / (2 * np.pi), rtol=1e-12)
    np.testing.assert_allclose(lin.Q, np.diag([K, 1 / M]), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(lin.R, np.diag([0.0, C]), atol=1e-6)
    np.testing.assert_allclose(lin.J, [[0.0, 1.0], [-1.0, 0.0]], atol=1e-6)
    assert lin.is_passive and lin.is_stable
    np.testing.assert_array_equal(lin.B, [[0.0], [1.0]])  # the force enters ṗ
    np.testing.assert_array_equal(lin.C, [[0.0, 1 / M]])  # the velocity comes out
    np.testing.assert_array_equal(lin.D, [[0.0]])
    assert lin.input_names == lin.output_names == ("mass.push",)
    assert lin.state_names == ("spring.x", "mass.p")
    assert lin.residual == pytest.approx(abs(-K * 0.01 - C * (-0.3) / M), rel=1e-12)  # max |ẋ|: |ṗ| = 1.4


def test_driven_chain_input_output_matrices():
    """Chain wall–s1–m1–d–m2–s2–v_R: B = ∂ẋ/∂(v_L, v_R), C = ∂(−k₁x₁... outputs), D = 0 (hand ODE)."""
    k1, m1, c, m2, k2 = 100.0, 2.0, 3.0, 1.0, 50.0
    b = NetworkBuilder()
    b.add("s1", Spring(k1))
    b.add("m1", Mass(m1))
    b.add("d", Damper(c))
    b.add("m2", Mass(m2))
    b.add("s2", Spring(k2))
    b.connect("s1.right", "m1.left")
    b.connect("m1.right", "d.left")
    b.connect("d.right", "m2.left")
    b.connect("m2.right", "s2.left")
    b.export("s1.left")
    b.export("s2.right", source=lambda t: np.array([0.2 * np.sin(3.0 * t)]))
    net = b.build()
    lin = linearize(net, np.array([0.01, 0.2, -0.1, 0.02]), t=0.4)
    # ẋ₁ = v₁ − v_L, ẋ₂ = v_R − v₂; outputs: s1.left force −k₁x₁, s2.right force k₂x₂
    np.testing.assert_array_equal(lin.B, [[-1.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    np.testing.assert_array_equal(lin.C, [[-k1, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, k2]])
    np.testing.assert_array_equal(lin.D, np.zeros((2, 2)))
    A = [
        [0.0, 1 / m1, 0.0, 0.0],
        [-k1, -c / m1, c / m2, 0.0],
        [0.0, c / m1, -c / m2, k2],
        [0.0, 0.0, -1 / m2, 0.0],
    ]
    np.testing.assert_allclose(lin.A, A, rtol=1e-14)
    held = linearize(net, lin.x, t=0.4, inputs={"s2.right": [0.5]})  # other inputs, same Jacobian
    np.testing.assert_allclose(held.A, A, rtol=1e-14)
    with pytest.raises(ParameterError, match="`inputs` names `m1.left`"):
        linearize(net, lin.x, inputs={"m1.left": [0.0]})


def test_find_equilibrium_with_a_held_force_and_errors():
    """Static deflection x = F/k under a held force; no root without a spring; bad arguments."""
    net = msd()
    eq = find_equilibrium(net, np.zeros(2), inputs={"mass.push": [3.0]})
    np.testing.assert_allclose(eq.x, [3.0 / K, 0.0], atol=1e-14)
    assert eq.residual <= 1e-12 and eq.inputs["mass.push"].tolist() == [3.0]
    eq = find_equilibrium(msd(force=3.0), np.array([0.1, 1.0]))
    np.testing.assert_allclose(eq.x, [3.0 / K, 0.0], atol=1e-14)
    b = NetworkBuilder()
    b.add("mass", Mass(M, ports=("push",)))
    b.export("mass.push", source=lambda t: np.array([1.0]))  # a constant force on a free mass
    with pytest.raises(SimulationError, match=r"no equilibrium found.*largest at `mass.p`"):
        find_equilibrium(b.build(), np.zeros(1))
    with pytest.raises(ParameterError, match=r"`x_guess` must have shape \(2,\)"):
        find_equilibrium(net, np.zeros(3))


def test_non_finite_points_are_refused():
    """Oracle: a NaN state or input has no linearization or equilibrium; refused naming the
    argument and the state entry (before: numpy's LinAlgError 'SVD did not converge')."""
    net = msd()
    with pytest.raises(ParameterError, match=r"`x` must be finite; entry `spring.x` is nan"):
        linearize(net, [np.nan, 0.0])
    with pytest.raises(ParameterError, match=r"`x_guess` must be finite; entry `mass.p` is inf"):
        find_equilibrium(net, [0.0, np.inf])
    with pytest.raises(ParameterError, match=r"`inputs\['mass.push'\]` must be finite"):
        linearize(net, np.zeros(2), inputs={"mass.push": [np.nan]})


def test_modes_of_a_matrix():
    """A real pole gives ζ = 1, a zero pole ζ = nan; sorted by frequency."""
    md = modes(np.diag([-3.0, 0.0, -1.0]))
    np.testing.assert_array_equal(md.frequencies, [0.0, 1.0, 3.0])
    assert np.isnan(md.damping_ratios[0]) and md.damping_ratios[1:].tolist() == [1.0, 1.0]
    with pytest.raises(ParameterError, match="square matrix"):
        modes(np.zeros((2, 3)))


def test_exported_lazily_from_the_package():
    assert phmassage.linearize is linearize and phmassage.find_equilibrium is find_equilibrium


@pytest.fixture(scope="module")
def pressed():
    """The default pressing scenario after 10 s (t = 10 s: top of a cycle, the reference at rest)."""
    sc = build_scenario("lying", "pressing")
    res = simulate_scenario(sc)
    mode = tuple(int(m) for m in res.mode[-1])
    return sc.network, float(res.t[-1]), res.x[-1].copy(), mode


def test_pressing_equilibrium_linearization_and_stability(pressed):
    """find_equilibrium brings |rhs| below 1e-10; A matches central differences of rhs to 1e-6;
    every eigenvalue at the settled state has a negative real part."""
    net, t, x, mode = pressed
    assert mode == (1,)  # in contact
    eq = find_equilibrium(net, x, t, mode)
    r = net.rhs(t, eq.x, mode)
    assert np.max(np.abs(r)) < 1e-10
    assert eq.mode == mode and np.max(np.abs(eq.x - x)) < 0.05  # near the settled state
    lin = linearize(net, eq.x, t, mode)
    fd = central_difference(lambda xx: net.rhs(t, xx, mode), eq.x, h=np.finfo(float).eps ** (1 / 3))
    err = np.max(np.abs(lin.A - fd)) / np.max(np.abs(fd))
    assert err < 1e-6  # measured 2e-11
    assert np.all(lin.eigenvalues.real < 0) and lin.is_stable
    assert lin.B.shape == (net.n_states, 0)  # no exported ports in the scenario
    assert_local_jacobian(net, eq.x, t=t, mode=mode, rtol=1e-6)
    np.testing.assert_array_equal(lin.Q, lin.Q.T)
    # H_c = H_0 − W(θ) (docs/physics.md §3.3): the joint springs couple q and θ by exactly −K
    q, th = net.layout.slice("arm.q"), net.layout.slice("arm.theta")
    K = net.components["arm"].params.stiffness
    np.testing.assert_allclose(lin.Q[q, th], -np.diag(K), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(storage_hessian(net, eq.x, t, mode), lin.Q, rtol=1e-6, atol=1e-6)


def test_pressing_equilibrium_in_the_wrong_mode_is_refused(pressed):
    """The separated-mode root of the pressing network lies inside the tissue: refused."""
    net, t, x, _ = pressed
    with pytest.raises(SimulationError, match="switching functions give mode"):
        find_equilibrium(net, x, t, (0,))
