"""SymbolicComponent: derived expressions against hand-written components, closed forms and scipy.

Oracles: the hand-written Mass, Spring, Damper and HuntCrossleyContact (outputs, powers) and the
exact blocks of their linear structure or of the Hunt–Crossley law's derivatives written out here;
the pendulum's hand-written ODE integrated by scipy; the 2-link arm's textbook mass matrix
(point masses at the link ends) in numpy; the contract's default methods for the overrides.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from phmassage.components.linear import Damper, Mass, Spring
from phmassage.components.tissue import HuntCrossleyContact, HuntCrossleyParams
from phmassage.errors import ParameterError
from phmassage.network import NetworkBuilder
from phmassage.ports import EFFORT_OUT, FLOW_OUT, PortKind, PowerPort
from phmassage.simulate import simulate
from phmassage.symbolic import SymbolicComponent
from phmassage.system import AbstractPHSystem, check_structure
from phmassage.testing import assert_ledger_closes, assert_local_jacobian, assert_power_balance

TR = PortKind.TRANSLATIONAL
M_P, L_P, G_P, D_P = 1.2, 0.7, 9.81, 0.15  # pendulum: kg, m, m/s², N·m·s/rad


def sym_mass(m):
    p = sp.Symbol("p")
    ports = [PowerPort(n, 1, FLOW_OUT, TR) for n in ("left", "right")]
    return SymbolicComponent([p], p**2 / (2 * m), g=[[1, 1]], ports=ports)


def sym_spring(k):
    x = sp.Symbol("x")
    ports = [PowerPort(n, 1, EFFORT_OUT, TR) for n in ("left", "right")]
    return SymbolicComponent([x], k * x**2 / 2, g=[[-1, 1]], ports=ports)


def sym_damper(c):
    ports = [PowerPort(n, 1, EFFORT_OUT, TR) for n in ("left", "right")]
    return SymbolicComponent([], 0, ports=ports, feedthrough=(None, [[c, -c], [-c, c]]))


def sym_hunt_crossley(params: HuntCrossleyParams):
    d = sp.Symbol("d", real=True)
    k, n, lam = sp.symbols("k n lambda", positive=True)
    H = sp.Piecewise((k * d ** (n + 1) / (n + 1), d > 0), (0, True))
    P = sp.Piecewise((lam * d**n, d > 0), (0, True))
    return SymbolicComponent(
        [d],
        H,
        g=[[1]],
        ports=[PowerPort("normal", 1, EFFORT_OUT, TR, "normal")],
        parameters={k: params.stiffness, n: params.exponent, lam: params.damping},
        feedthrough=(None, [[P]]),
    )


def sym_pendulum():
    theta, p, m, l, g, d = sp.symbols("theta p m l g d")
    return SymbolicComponent(
        [theta, p],
        p**2 / (2 * m * l**2) + m * g * l * (1 - sp.cos(theta)),
        [[0, 1], [-1, 0]],
        [[0, 0], [0, d]],
        [[0], [1]],
        ports=[PowerPort("pivot", 1, FLOW_OUT, PortKind.ROTATIONAL)],
        parameters={m: M_P, l: L_P, g: G_P, d: D_P},
    )


@pytest.fixture(scope="module")
def arm2():
    """The 2-link planar arm (point masses m1, m2 at the link ends) from its Lagrangian."""
    q1, q2, dq1, dq2 = sp.symbols("q1 q2 dq1 dq2")
    m1, m2, l1, l2, g = sp.symbols("m1 m2 l1 l2 g", positive=True)
    x1, y1 = l1 * sp.cos(q1), l1 * sp.sin(q1)
    x2, y2 = x1 + l2 * sp.cos(q1 + q2), y1 + l2 * sp.sin(q1 + q2)

    def rate(e):
        return sp.diff(e, q1) * dq1 + sp.diff(e, q2) * dq2

    T = m1 * (rate(x1) ** 2 + rate(y1) ** 2) / 2 + m2 * (rate(x2) ** 2 + rate(y2) ** 2) / 2
    V = g * (m1 * y1 + m2 * y2)
    params = {m1: 1.0, m2: 0.8, l1: 0.5, l2: 0.4, g: 9.81}
    return SymbolicComponent.from_lagrangian(
        [q1, q2], [dq1, dq2], T - V, damping=sp.diag(0.1, 0.2), parameters=params
    )


def _hand_blocks(comp):
    """Exact local Jacobian of a hand-written linear element from its own structure/feed-through."""
    n, m = comp.n_states, comp.n_inputs
    x = np.zeros(n)
    J, R, g = (np.asarray(a, float).reshape(s) for a, s in zip(comp.structure(x), [(n, n), (n, n), (n, m)]))
    Q = np.array([[comp.grad_hamiltonian(np.eye(n)[j])[i] for j in range(n)] for i in range(n)]).reshape(n, n)
    S, P = comp.feedthrough(x) if comp.has_feedthrough else (np.zeros((m, m)), np.zeros((m, m)))
    return (J - R) @ Q, g, g.T @ Q, S + P, P


@pytest.mark.parametrize(
    "hand, sym",
    [(Mass(2.0), sym_mass(2.0)), (Spring(100.0), sym_spring(100.0)), (Damper(3.0), sym_damper(3.0))],
    ids=["mass", "spring", "damper"],
)
def test_linear_elements_match_the_hand_written_ones(hand, sym, rng):
    """Outputs, ẋ, powers to 1e-12 relative; local Jacobian equal to the exact linear blocks."""
    assert sym.layout.names == hand.layout.names and sym.ports == hand.ports
    assert sym.has_feedthrough == hand.has_feedthrough
    fx, fu, yx, yu, P = _hand_blocks(hand)
    for _ in range(20):
        x, u = rng.normal(size=hand.n_states), rng.normal(size=hand.n_inputs)
        np.testing.assert_allclose(sym.outputs(x, u), hand.outputs(x, u), rtol=1e-12, atol=1e-300)
        if hand.n_states:
            np.testing.assert_allclose(sym.state_derivative(x, u), hand.state_derivative(x, u), rtol=1e-12)
            assert sym.hamiltonian(x) == pytest.approx(hand.hamiltonian(x), rel=1e-12)
        assert sym.dissipated_power(x, u) == pytest.approx(hand.dissipated_power(x, u), rel=1e-12, abs=1e-300)
        L = sym.local_jacobian(x, u)
        for got, want in zip((L.fx, L.fu, L.yx, L.yu), (fx, fu, yx, yu)):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)
        np.testing.assert_allclose(L.pu, [2 * u @ P, np.zeros(u.size), np.zeros(u.size)], rtol=1e-12)
        np.testing.assert_array_equal(L.px, np.zeros((3, hand.n_states)))


def test_hunt_crossley_matches_the_law_and_its_derivatives(rng):
    """Unclamped branch (d > 0, k + λḋ > 0) and d ≤ 0: f, P, U and the law's derivatives to 1e-12."""
    params = HuntCrossleyParams()
    hand, sym = HuntCrossleyContact(params), sym_hunt_crossley(params)
    k, n, lam = params.stiffness, params.exponent, params.damping
    assert sym.has_feedthrough
    for _ in range(30):
        d = rng.uniform(1e-4, 0.03)
        v = rng.uniform(-0.9 * k / lam, 0.5)
        x, u = np.array([d]), np.array([v])
        np.testing.assert_allclose(sym.outputs(x, u), hand.outputs(x, u), rtol=1e-12)
        assert sym.dissipated_power(x, u) == pytest.approx(hand.dissipated_power(x, u), rel=1e-12)
        assert sym.hamiltonian(x) == pytest.approx(hand.hamiltonian(x), rel=1e-12)
        L = sym.local_jacobian(x, u)
        dn, dn1 = d**n, n * d ** (n - 1)
        expected = {
            "fx": [[0.0]],
            "fu": [[1.0]],
            "yx": [[dn1 * (k + lam * v)]],
            "yu": [[lam * dn]],
        }
        for key, want in expected.items():
            np.testing.assert_allclose(getattr(L, key), want, rtol=1e-12, atol=1e-300)
        np.testing.assert_allclose(L.px[0], [lam * dn1 * v * v], rtol=1e-12)
        np.testing.assert_allclose(L.pu[0], [2 * lam * dn * v], rtol=1e-12)
    for d in (-0.01, 0.0):
        x, u = np.array([d]), np.array([0.3])
        assert sym.outputs(x, u)[0] == hand.outputs(x, u)[0] == 0.0
        assert sym.hamiltonian(x) == hand.hamiltonian(x) == 0.0


def test_pendulum_matches_scipy_and_closes_its_ledger():
    """Oracle: DOP853 on θ̇ = p/(ml²), ṗ = −mgl sin θ − d p/(ml²); both at rtol 1e-12 over 5 s."""
    b = NetworkBuilder()
    b.add("pendulum", sym_pendulum())
    b.export("pendulum.pivot")
    net = b.build()
    x0 = np.array([2.5, 0.0])
    t = np.linspace(0.0, 5.0, 51)
    res = simulate(net, (0.0, 5.0), x0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t)
    I = M_P * L_P**2

    def hand(_, x):
        return [x[1] / I, -M_P * G_P * L_P * np.sin(x[0]) - D_P * x[1] / I]

    ref = solve_ivp(hand, (0.0, 5.0), x0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t)
    np.testing.assert_allclose(res.x, ref.y.T, rtol=0, atol=1e-9)
    assert res.ledger.energy_dissipated > 1.0  # it swings and loses energy
    assert_ledger_closes(res, rtol=1e-9)


def test_overrides_match_the_contract_defaults(arm2, rng):
    """outputs / ẋ / P_diss / the fused call against AbstractPHSystem's defaults built from H, J, R, g."""
    for comp in (sym_pendulum(), arm2, sym_hunt_crossley(HuntCrossleyParams()), sym_damper(2.0)):
        for _ in range(5):
            x = rng.normal(size=comp.n_states) if comp.n_states != 1 else rng.uniform(0.001, 0.02, 1)
            u = rng.normal(size=comp.n_inputs)
            np.testing.assert_allclose(comp.outputs(x, u), AbstractPHSystem.outputs(comp, x, u), rtol=1e-12)
            d_default = AbstractPHSystem.dissipated_power(comp, x, u)
            assert comp.dissipated_power(x, u) == pytest.approx(d_default, rel=1e-12, abs=1e-300)
            xdot, pd, pt, pn = comp.state_derivative_and_powers(x, u)
            assert (pd, pt, pn) == (comp.dissipated_power(x, u), 0.0, 0.0)
            if comp.n_states:
                want = AbstractPHSystem.state_derivative(comp, x, u)
                np.testing.assert_allclose(comp.state_derivative(x, u), want, rtol=1e-12, atol=1e-13)
                np.testing.assert_allclose(xdot, want, rtol=1e-12, atol=1e-13)
            else:
                assert xdot is None


def test_local_jacobians_and_balances_against_differences(arm2, rng):
    """The exact blocks against central differences, the pointwise balance by differences of H;
    the contract's structure check accepts them."""
    for comp in (sym_pendulum(), arm2, sym_damper(2.0)):
        x, u = rng.normal(size=comp.n_states), rng.normal(size=comp.n_inputs)
        assert_local_jacobian(comp, x, u, rtol=1e-7)
        assert_power_balance(comp)
        check_structure(comp, x, name="symbolic")
    hc = sym_hunt_crossley(HuntCrossleyParams())
    assert_local_jacobian(hc, np.array([0.01]), np.array([0.05]), rtol=1e-7)
    assert_power_balance(hc, x=rng.uniform(0.002, 0.03, (6, 1)), u=rng.uniform(-1.0, 1.0, (6, 1)))


def test_two_link_arm_matches_the_textbook_model(arm2, rng):
    """M(q) = [[(m1 + m2)l1² + m2l2² + 2m2l1l2 c2, m2l2² + m2l1l2 c2], [·, m2l2²]], V = g(m1 y1 + m2 y2)."""
    m1, m2, l1, l2, g = 1.0, 0.8, 0.5, 0.4, 9.81
    assert arm2.layout.entries == (("q", 2), ("p", 2)) and arm2.ports[0].name == "tau"
    for _ in range(5):
        q, qd, tau = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
        c2 = np.cos(q[1])
        M = np.array(
            [[(m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2, m2 * l2**2 + m2 * l1 * l2 * c2], [0, 0]]
        )
        M[1] = [M[0, 1], m2 * l2**2]
        y1, y2 = l1 * np.sin(q[0]), l1 * np.sin(q[0]) + l2 * np.sin(q[0] + q[1])
        x = np.concatenate([q, M @ qd])
        assert arm2.hamiltonian(x) == pytest.approx(0.5 * qd @ M @ qd + g * (m1 * y1 + m2 * y2), rel=1e-12)
        xdot = arm2.state_derivative(x, tau)
        np.testing.assert_allclose(xdot[:2], qd, rtol=1e-10)
        np.testing.assert_allclose(arm2.outputs(x), qd, rtol=1e-10)  # port tau: joint velocities out


def test_a_symbolic_component_in_a_network_with_hand_written_ones():
    """A Duffing spring (H = ½kx² + ¼βx⁴) between a wall and a hand-written Mass: ẍ = −(kx + βx³)/m."""
    x = sp.Symbol("x")
    duffing = SymbolicComponent(
        [x], 100.0 * x**2 / 2 + 4e4 * x**4 / 4, g=[[1]], ports=[PowerPort("end", 1, EFFORT_OUT, TR)]
    )
    b = NetworkBuilder()
    b.add("spring", duffing)
    b.add("mass", Mass(0.5, ports=("left",)))
    b.connect("mass.left", "spring.end")
    net = b.build()
    for state in ([0.02, 0.1], [-0.05, -0.3]):
        xs, p = state
        want = [p / 0.5, -(100.0 * xs + 4e4 * xs**3)]
        np.testing.assert_allclose(net.rhs(0.0, np.array(state), ()), want, rtol=1e-13)
    assert_local_jacobian(net, np.array([0.02, 0.1]))
    assert_power_balance(net, np.array([0.02, 0.1]))


# ------------------------------------------------------------------------------------------ refusals
def test_structure_errors_name_the_entry():
    """J not skew, R not symmetric or indefinite (constant and at a sampled state), P indefinite."""
    th, p = sp.symbols("theta p")
    H = p**2 / 2 + th**2 / 2
    with pytest.raises(ParameterError, match=r"`J` must be skew-symmetric: J\[0, 0\] \+ J\[0, 0\] = 2"):
        SymbolicComponent([th, p], H, J=[[1, 1], [-1, 0]])
    # skew only after simplification: proven, accepted
    SymbolicComponent([th, p], H, J=[[0, sp.sin(th) ** 2 + sp.cos(th) ** 2], [-1, 0]])
    with pytest.raises(ParameterError, match=r"`R` must be symmetric: R\[0, 1\] − R\[1, 0\] = 1"):
        SymbolicComponent([th, p], H, R=[[0, 1], [0, 0]])
    with pytest.raises(ParameterError, match=r"`R` must be positive semidefinite.*-0\.5.*R\[1, 1\] = -0\.5"):
        SymbolicComponent([th, p], H, R=[[0, 0], [0, -0.5]])
    with pytest.raises(ParameterError, match=r"`R` .*at the sampled state \(theta = -"):
        SymbolicComponent([th, p], H, R=[[0, 0], [0, th]])
    with pytest.raises(ParameterError, match=r"`P` must be positive semidefinite.*eigenvalue -1"):
        SymbolicComponent([], 0, ports=[("a", 1), ("b", 1)], feedthrough=(None, [[0, 1], [1, 0]]))
    with pytest.raises(ParameterError, match=r"`S` must be skew-symmetric"):
        SymbolicComponent([], 0, ports=[("a", 1)], feedthrough=([[1]], None))


def test_declaration_errors():
    th, p, k = sp.symbols("theta p k")
    with pytest.raises(ParameterError, match="`hamiltonian` depends on `k`"):
        SymbolicComponent([th, p], k * th**2)
    with pytest.raises(ParameterError, match=r"`J` must have shape \(2, 2\)"):
        SymbolicComponent([th, p], th**2, J=sp.zeros(3, 3))
    with pytest.raises(ParameterError, match=r"`g` must have shape \(2, 3\)"):
        SymbolicComponent([th, p], th**2, g=[[1], [0]], ports=[("u", 3)])
    with pytest.raises(ParameterError, match="`states` must be distinct"):
        SymbolicComponent([th, th], th**2)
    with pytest.raises(ParameterError, match=r"`parameters\[k\]` must be finite"):
        SymbolicComponent([th], k * th**2, parameters={k: float("inf")})
    with pytest.raises(ParameterError, match="math module does not provide"):
        SymbolicComponent([th], sp.besselj(0, th))
    comp = SymbolicComponent([("q", [th, p])], k * th**2 + p**2, parameters={"k": 3.0})  # by name
    assert comp.layout.entries == (("q", 2),) and comp.hamiltonian(np.array([1.0, 2.0])) == 7.0


def test_from_lagrangian_refuses_non_quadratic_and_gyroscopic_terms():
    q, v = sp.symbols("q v")
    with pytest.raises(ParameterError, match="quadratic in the velocities"):
        SymbolicComponent.from_lagrangian([q], [v], v**4)
    with pytest.raises(ParameterError, match="linear in the velocity `v`"):
        SymbolicComponent.from_lagrangian([q], [v], v**2 / 2 + q * v)


def test_a_state_given_in_parameters_is_refused():
    """Oracle: a state is not a parameter; substituting it would freeze H at its value silently.

    Before the check, ``parameters={theta: 2.0}`` gave H(0) = 2 and ∂H/∂θ = 2 at θ = 0.
    """
    th, p, m = sp.symbols("theta p m")
    H = p**2 / (2 * m) + th**2 / 2
    for params in ({m: 1.0, th: 2.0}, {"m": 1.0, "theta": 2.0}):
        with pytest.raises(ParameterError, match="`theta` is a state; it cannot be a parameter"):
            SymbolicComponent([th, p], H, J=[[0, 1], [-1, 0]], parameters=params)
    q, v = sp.symbols("q v")
    with pytest.raises(ParameterError, match="`q` is a state"):
        SymbolicComponent.from_lagrangian([q], [v], v**2 / 2, parameters={q: 1.0})
    with pytest.raises(ParameterError, match="`v` is a velocity"):
        SymbolicComponent.from_lagrangian([q], [v], v**2 / 2, parameters={v: 1.0})


def test_the_hamiltonian_must_be_one_scalar_expression():
    """Oracle: H is a scalar; a list or a matrix is refused naming `hamiltonian` (was AttributeError)."""
    x = sp.Symbol("x")
    for bad in ([x**2], sp.Matrix([x**2]), sp.true):
        with pytest.raises(ParameterError, match="`hamiltonian` must be a scalar sympy expression"):
            SymbolicComponent([x], bad)
    q, v = sp.symbols("q v")
    with pytest.raises(ParameterError, match="`lagrangian` must be a scalar sympy expression"):
        SymbolicComponent.from_lagrangian([q], [v], [v**2 / 2])


@pytest.mark.parametrize(
    "lagrangian, parameters, where",
    [
        ("-q**2/2", None, r"it is \[\[0\.0\]\]"),  # no kinetic energy: M = 0
        ("-v**2/2 - q**2/2", None, "smallest eigenvalue -1"),  # negative kinetic energy
        ("m*v**2/2", {"m": -2.0}, "smallest eigenvalue -2"),  # through a parameter's value
        ("sin(q)*v**2/2", None, r"at the sampled configuration \(q = 0\)"),  # M(q) singular at 0
    ],
)
def test_from_lagrangian_refuses_a_mass_matrix_not_positive_definite(lagrangian, parameters, where):
    """Oracle: the Legendre transform needs M = ∂²L/∂q̇² ≻ 0; else H holds zoo (M singular) or a
    negative kinetic energy. Before the check each of these built with H = nan or zoo."""
    q, v = sp.symbols("q v")
    L = sp.sympify(lagrangian, locals={"q": q, "v": v})
    with pytest.raises(ParameterError, match=f"`lagrangian`: the mass matrix .*positive definite.*{where}"):
        SymbolicComponent.from_lagrangian([q], [v], L, parameters=parameters)
    q1, q2, v1, v2 = sp.symbols("q1 q2 v1 v2")
    with pytest.raises(ParameterError, match="smallest eigenvalue 0"):  # one coordinate without inertia
        SymbolicComponent.from_lagrangian([q1, q2], [v1, v2], v1**2 / 2 - q1**2 / 2 - q2**2 / 2)
    # a configuration-dependent M that is positive definite everywhere is accepted
    comp = SymbolicComponent.from_lagrangian([q], [v], (2 + sp.sin(q)) * v**2 / 2)
    assert comp.hamiltonian(np.array([0.0, 2.0])) == pytest.approx(1.0)
