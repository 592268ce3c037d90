"""Interconnection elements of NetworkBuilder: power, relations, refusals, fast paths, Jacobians.

Oracles: the element relations of docs/conventions.md (a 1-junction ``f_i = s_i f``, ``Σ s_i e_i =
0``; a 0-junction the dual; a transformer ``f₁ = N f₀``, ``e₀ = −Nᵀe₁``; a gyrator ``e₁ = G f₀``,
``e₀ = −Gᵀf₁``) and zero total power on every member of each structure; the network's own
reference evaluation (``evaluate``) for its fast paths, bit for bit; central differences of
``rhs`` and of the ledger powers for the composed Jacobian.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.physics.test_interconnection import _series, dc_motor

from phmassage.components.linear import Damper, Mass, Spring
from phmassage.dirac import KernelDirac, SwitchedDirac, gyrator_dirac, junction_dirac, transformer_dirac
from phmassage.errors import DiracError, ParameterError, PortError
from phmassage.network import NetworkBuilder
from phmassage.ports import EFFORT_OUT, PortKind, PowerPort, SignalPort
from phmassage.system import AbstractPHSystem
from phmassage.testing import assert_dirac

STRUCTURES = {
    "1-junction": lambda: junction_dirac("flow", 3, signs=(1, -1, 1)),
    "1-junction dim 2": lambda: junction_dirac("flow", 4, dim=2),
    "0-junction": lambda: junction_dirac("effort", 3, signs=(1, -1, -1)),
    "transformer": lambda: transformer_dirac(-2.5),
    "transformer 2x3": lambda: transformer_dirac(np.arange(6.0).reshape(2, 3) - 2.0),
    "gyrator": lambda: gyrator_dirac(0.7),
    "gyrator 3x2": lambda: gyrator_dirac(np.arange(6.0).reshape(3, 2) + 1.0),
}


@pytest.mark.parametrize("make", STRUCTURES.values(), ids=STRUCTURES.keys())
def test_every_element_is_power_conserving(make):
    """Oracle: EFᵀ + FEᵀ = 0, rank n, and Σ eᵀf = 0 on random members (phmassage.testing)."""
    assert_dirac(make(), n_samples=6, seed=3)


def test_element_relations():
    """Oracle: the relations of the module docstring, on chosen members and non-members."""
    j1 = junction_dirac("flow", 3, signs=(1, -1, 1))
    assert j1.contains([1.0, 3.0, 2.0], [2.0, -2.0, 2.0])  # f = (2, −2, 2): f_i = s_i·2; 1 − 3 + 2 = 0
    assert not j1.contains([1.0, 1.0, 1.0], [2.0, -2.0, 2.0])
    j0 = junction_dirac("effort", 3, signs=(1, -1, -1))
    assert j0.contains([4.0, -4.0, -4.0], [3.0, 1.0, 2.0])  # e_i = s_i·4; 3 − 1 − 2 = 0
    N = np.array([[1.0, 2.0], [0.0, -1.0], [3.0, 0.5]])
    tr = transformer_dirac(N)
    f0, e1 = np.array([0.3, -0.2]), np.array([1.0, 2.0, -1.0])
    assert tr.contains(np.concatenate([-N.T @ e1, e1]), np.concatenate([f0, N @ f0]))
    gy = gyrator_dirac(N)
    f1 = np.array([0.5, 0.1, -0.4])
    assert gy.contains(np.concatenate([-N.T @ f1, N @ f0]), np.concatenate([f0, f1]))


# ---------------------------------------------------------------------------------------------- refusals
class KelvinVoigt(AbstractPHSystem):
    """A hardening spring k x + k₃ x³ in parallel with a damper c₀(1 + x²) on one port (state dependent)."""

    state_layout = (("x", 1),)
    ports = (PowerPort("p", 1, EFFORT_OUT, PortKind.TRANSLATIONAL),)

    def __init__(self, k, k3, c0):
        self.k, self.k3, self.c0 = k, k3, c0

    def hamiltonian(self, x, ctx=None):
        return 0.5 * self.k * x[0] ** 2 + 0.25 * self.k3 * x[0] ** 4

    def grad_hamiltonian(self, x, ctx=None):
        return np.array([self.k * x[0] + self.k3 * x[0] ** 3])

    def structure(self, x, ctx=None):
        return np.zeros((1, 1)), np.zeros((1, 1)), np.ones((1, 1))

    def feedthrough(self, x, ctx=None):
        return np.zeros((1, 1)), np.array([[self.c0 * (1.0 + x[0] ** 2)]])


class Saturating(AbstractPHSystem):
    """A stateless damper with the non-affine law y = tanh(u) (declared by its slope at 0)."""

    state_layout = ()
    ports = (PowerPort("p", 1, EFFORT_OUT, PortKind.TRANSLATIONAL),)

    def feedthrough(self, x, ctx=None):
        return np.zeros((1, 1)), np.ones((1, 1))

    def outputs(self, x, u=None, ctx=None):
        return np.tanh(np.zeros(1) if u is None else u)

    def dissipated_power(self, x, u, ctx=None):
        return float(u @ np.tanh(u))


def _kv_series():
    """A mass held by two Kelvin–Voigt elements in series (0-junction: one force, velocities add)."""
    b = NetworkBuilder()
    b.add("mass", Mass(1.5, ports=("p",)))
    b.add("kv1", KelvinVoigt(40.0, 300.0, 0.8))
    b.add("kv2", KelvinVoigt(25.0, 100.0, 1.3))
    b.zero_junction("force", 3, signs=(1, -1, -1))
    b.connect("mass.p", "force.0")
    b.connect("kv1.p", "force.1")
    b.connect("kv2.p", "force.2")
    return b.build()


def _two_masses():
    b = NetworkBuilder()
    b.add("m1", Mass(1.0, ports=("p",)))
    b.add("m2", Mass(2.0, ports=("p",)))
    b.one_junction("v", 2)
    b.connect("m1.p", "v.0")
    b.connect("m2.p", "v.1")
    return b


def _two_springs():
    b = NetworkBuilder()
    b.add("s1", Spring(1.0, ports=("p",)))
    b.add("s2", Spring(2.0, ports=("p",)))
    b.add("m", Mass(1.0, ports=("p",)))
    b.zero_junction("f", 3)
    b.connect("s1.p", "f.0")
    b.connect("s2.p", "f.1")
    b.connect("m.p", "f.2")
    return b


def _masses_through_a_lever():
    b = NetworkBuilder()
    b.add("m1", Mass(1.0, ports=("p",)))
    b.add("m2", Mass(2.0, ports=("p",)))
    b.transformer("lever", 3.0)
    b.connect("m1.p", "lever.0")
    b.connect("lever.1", "m2.p")
    return b


def _refusal_cases():
    def dims():
        b = NetworkBuilder()
        b.add("m", Mass(1.0, ports=("p",)))
        b.one_junction("v", 2, dim=3)
        b.connect("m.p", "v.0")

    def unknown():
        b = NetworkBuilder()
        b.add("m", Mass(1.0, ports=("p",)))
        b.one_junction("v", 2)
        b.connect("m.p", "v.5")

    def not_dirac():
        NetworkBuilder().interconnect("lever", (np.eye(2), np.eye(2)))

    def open_element_port():
        b = NetworkBuilder()
        b.add("m", Mass(1.0, ports=("p",)))
        b.one_junction("v", 2)
        b.connect("m.p", "v.0")
        b.build()

    def export_element_port():
        b = NetworkBuilder()
        b.one_junction("v", 2)
        b.export("v.0")

    def bad_signs():
        NetworkBuilder().one_junction("v", 3, signs=(1, 2, 1))

    def zero_ratio():
        NetworkBuilder().transformer("t", 0.0)

    def zero_matrix_ratio():  # built before, as the scalar 0 was refused
        NetworkBuilder().transformer("t", np.zeros((2, 2)))

    def zero_matrix_modulus():
        NetworkBuilder().gyrator("g", np.zeros((2, 3)))

    def element_port_to_itself():
        b = NetworkBuilder()
        b.transformer("t", 2.0)
        b.connect("t.0", "t.0")

    def switched_without_function():
        sd = SwitchedDirac({"a": transformer_dirac(1.0), "b": transformer_dirac(2.0)})
        NetworkBuilder().interconnect("g", sd)

    def element_port_twice():
        b = NetworkBuilder()
        b.add("m", Mass(1.0))
        b.one_junction("v", 2)
        b.connect("m.left", "v.0")
        b.connect("m.right", "v.0")

    return {
        "two inertias on a 1-junction": (
            lambda: _two_masses().build(),
            PortError,
            r"causal conflict: dependent storages \(inertias forced to one velocity\): `m1`, `m2`; "
            r"the interconnection \(1-junction `v`\) constrains the outputs of `m1.p`, `m2.p`: "
            r"f\(m1.p\) − f\(m2.p\) = 0. Remedy: merge them",
        ),
        "two springs on a 0-junction": (
            lambda: _two_springs().build(),
            PortError,
            r"springs forced to one force\): `s1`, `s2`.*e\(s1.p\) − e\(s2.p\) = 0.*put an inertia",
        ),
        "two inertias through a lever": (
            lambda: _masses_through_a_lever().build(),
            PortError,
            r"inertias forced to one velocity.*transformer `lever`.*3·f\(m1.p\) − f\(m2.p\) = 0|"
            r"inertias forced to one velocity.*transformer `lever`.*f\(m1.p\) − 0.333·f\(m2.p\) = 0",
        ),
        "dimension mismatch": (dims, PortError, r"`m.p` \(dim 1\) to `v.0` \(dim 3\): dimensions differ"),
        "unknown element port": (
            unknown,
            PortError,
            r"unknown port `v.5`; the 1-junction `v` has `v.0`, `v.1`",
        ),
        "non-Dirac matrices": (not_dirac, DiracError, r"element `lever`: E and F do not define a Dirac"),
        "open element port": (open_element_port, PortError, r"port `v.1` \(dim 1\) of the 1-junction `v`"),
        "exported element port": (export_element_port, PortError, r"`v.0` is an element port"),
        "junction signs": (
            bad_signs,
            ParameterError,
            r"element `v`: `signs` must be 3 entries, each \+1 or -1",
        ),
        "zero ratio": (zero_ratio, ParameterError, r"element `t`: `ratio` must be nonzero"),
        "zero matrix ratio": (
            zero_matrix_ratio,
            ParameterError,
            r"element `t`: `ratio` must be a nonzero matrix .*zeros of shape \(2, 2\)",
        ),
        "zero matrix modulus": (
            zero_matrix_modulus,
            ParameterError,
            r"element `g`: `modulus` must be a nonzero matrix",
        ),
        "element port to itself": (element_port_to_itself, PortError, r"cannot connect `t.0` to itself"),
        "switched, no function": (
            switched_without_function,
            ParameterError,
            r"element `g`: .*switching_function",
        ),
        "element port used twice": (
            element_port_twice,
            PortError,
            r"port `v.0` is already connected to `m.left`",
        ),
    }


CASES = _refusal_cases()


@pytest.mark.parametrize("case", CASES.values(), ids=CASES.keys())
def test_refused_interconnections_name_the_element_and_ports(case):
    """Oracle: each refusal's message names the element, the ports (and storages) and the remedy."""
    make, error, match = case
    with pytest.raises(error, match=match):
        make()


def test_a_loop_through_a_non_affine_feedthrough_is_refused():
    """Oracle: y = tanh(u) is not y(0) + (S + P)u, so the loop it closes cannot be solved linearly."""
    b = NetworkBuilder()
    b.add("d", Damper(2.0, ports=("p",)))
    b.add("s", Saturating())
    b.add("m", Mass(1.0, ports=("p",)))
    b.zero_junction("force", 3, signs=(1, -1, -1))
    b.connect("m.p", "force.0")
    b.connect("d.p", "force.1")
    b.connect("s.p", "force.2")
    with pytest.raises(PortError, match=r"component `s` is in an algebraic loop .* not affine .* Remedy"):
        b.build()


# ---------------------------------------------------------------------------------------------- evaluation
NETWORKS = {
    "dc motor": dc_motor,
    "series dampers and lever": lambda: _series(3.0, 5.0, n=2.0),
    "kelvin-voigt loop (state dependent)": _kv_series,
}


def _same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("make", NETWORKS.values(), ids=NETWORKS.keys())
def test_fast_paths_equal_the_reference_with_elements(make, rng):
    """Oracle: ``evaluate`` (component by component) equals ``rhs_and_powers(_stacked)``, ``rhs`` and
    ``port_values`` bit for bit, with the cache on and off; the power residual vanishes; every port
    pair (f, e) lies in ``interconnection_dirac()``."""
    net = make()
    for _ in range(3):
        x = net.initial_state() + rng.standard_normal(net.n_states)
        t = float(rng.uniform(0, 1))
        for caching in (False, True):
            net.caching = caching
            ev = net.evaluate(t, x)
            xdot, powers = net.rhs_and_powers(t, x)
            assert _same(xdot, ev.xdot) and _same(net.rhs(t, x), ev.xdot)
            assert _same(net.rhs_and_powers_stacked(t, x), np.concatenate([xdot, powers]))
            assert all(
                _same(u, ev.inputs[p]) and _same(y, ev.outputs[p])
                for p, (u, y) in net.port_values(t, x).items()
            )
        assert abs(ev.power_residual) <= 1e-12 * (1.0 + sum(abs(v) for v in ev.port_power.values()))
        d = net.interconnection_dirac()
        e, f = np.zeros(d.n), np.zeros(d.n)
        for full in ev.inputs:
            port = net.components[full.rpartition(".")[0]].port(full.rpartition(".")[2])
            u, y = ev.inputs[full], ev.outputs[full]
            e[d.slice(full)], f[d.slice(full)] = (u, y) if port.causality == "flow_out" else (y, u)
        for p in net.exported:
            e[d.slice(f"env:{p}")], f[d.slice(f"env:{p}")] = -e[d.slice(p)], f[d.slice(p)]
        assert d.contains(e, f)


def _central(fun, x, h=1e-7):
    cols = []
    for j in range(x.size):
        dx = np.zeros(x.size)
        dx[j] = h * max(1.0, abs(x[j]))
        cols.append((fun(x + dx) - fun(x - dx)) / (2 * dx[j]))
    return np.stack(cols, axis=1)


@pytest.mark.parametrize("make", NETWORKS.values(), ids=NETWORKS.keys())
def test_composed_jacobian_against_differences(make, rng):
    """Oracle: central differences of ``rhs`` and of the ledger powers (``rhs_and_powers``)."""
    net = make()
    for _ in range(3):
        x = net.initial_state() + 0.5 * rng.standard_normal(net.n_states)
        J, JP = net.jacobian_and_powers(0.3, x)
        ref = _central(lambda z: net.rhs(0.3, z), x)
        refP = _central(lambda z: net.rhs_and_powers(0.3, z)[1], x)
        np.testing.assert_allclose(J, ref, rtol=1e-6, atol=1e-6 * max(1.0, np.abs(ref).max()))
        np.testing.assert_allclose(JP, refP, rtol=1e-6, atol=1e-6 * max(1.0, np.abs(refP).max()))
        np.testing.assert_array_equal(net.jacobian(0.3, x), J)


def test_describe_lists_elements_and_causality():
    """Oracle: the causal steps of a damped oscillator on a 1-junction, as the analysis takes them."""
    b = NetworkBuilder()
    b.add("mass", Mass(2.0, ports=("p",)))
    b.add("spring", Spring(50.0, ports=("p",)))
    b.add("damper", Damper(0.8, ports=("p",)))
    b.one_junction("v", 3)
    b.connect("mass.p", "v.0")
    b.connect("spring.p", "v.1")
    b.connect("damper.p", "v.2")
    text = b.build().describe()
    assert "elements:\n  v: 1-junction (0 dim 1, 1 dim 1, 2 dim 1)" in text
    assert "  mass.p <-> v.0" in text
    assert (
        "causality:\n  1. inputs of `spring.p`, `damper.p` from `mass.p`\n  2. outputs of `damper` "
        "(feed-through)\n  3. inputs of `mass.p` from `spring.p`, `damper.p`"
    ) in text


def test_a_kernel_dirac_element_keeps_its_port_names():
    """Oracle: ``interconnect`` names the ports ``name.<port>``; the junction f_a = f_b, e_a = −e_b
    written as a KernelDirac joins a mass and a spring as a direct connection would."""
    pair = KernelDirac([[0.0, 0.0], [1.0, 1.0]], [[1.0, -1.0], [0.0, 0.0]], port_dims={"a": 1, "b": 1})
    b = NetworkBuilder()
    b.add("mass", Mass(2.0, ports=("p",)))
    b.add("spring", Spring(50.0, ports=("p",)))
    b.interconnect("link", pair)
    b.connect("mass.p", "link.a")
    b.connect("link.b", "spring.p")
    net = b.build()
    direct = NetworkBuilder()
    direct.add("mass", Mass(2.0, ports=("p",)))
    direct.add("spring", Spring(50.0, ports=("p",)))
    direct.connect("mass.p", "spring.p")
    x = np.array([0.4, -0.02])
    np.testing.assert_allclose(net.rhs(0.0, x), direct.build().rhs(0.0, x), rtol=1e-14)


def test_linearize_a_network_with_elements():
    """Oracle: the DC motor's linear state equations, λ̇ = V − (R/L)λ − (K/J)p, ṗ = (K/L)λ − (b/J)p,
    with its voltage port as the one input (B = (1, 0)ᵀ, C = (1/L, 0): the port's output is the
    current); the probe of ``linearize`` closes the network through ``include(network, sources=False)``."""
    from phmassage.analysis import linearize

    R, L, K, J, b = 2.0, 0.05, 0.1, 0.01, 0.02
    lin = linearize(dc_motor(12.0, R, L, K, J, b), np.array([0.01, 0.002]))
    np.testing.assert_allclose(lin.A, [[-R / L, -K / J], [K / L, -b / J]], rtol=1e-9)
    np.testing.assert_allclose(lin.B, [[1.0], [0.0]], atol=1e-9)
    np.testing.assert_allclose(lin.C, [[1.0 / L, 0.0]], rtol=1e-9, atol=1e-9)
    assert lin.input_names == ("winding.source",)


class Tach(AbstractPHSystem):
    """A mass (m = 2) on one port, publishing its velocity."""

    signal_outputs = (SignalPort("v", 1),)
    state_layout = (("p", 1),)
    ports = (PowerPort("p", 1, "flow_out", PortKind.TRANSLATIONAL),)

    def hamiltonian(self, x, ctx=None):
        return 0.25 * float(x[0] ** 2)

    def grad_hamiltonian(self, x, ctx=None):
        return x / 2.0

    def structure(self, x, ctx=None):
        return np.zeros((1, 1)), np.zeros((1, 1)), np.ones((1, 1))

    def signals(self, x, ctx=None):
        return {"v": x / 2.0}


def test_a_switched_element_reads_its_signals():
    """Oracle: a gear whose switching function is the mass's velocity signal (published by the
    mass) switches where v changes sign: the network's switching function is v, the ratio is that
    of the mode (ẋ_spring = n·v), and an unwired signal input of the element is refused."""
    gear = SwitchedDirac({"forward": transformer_dirac(2.0), "back": transformer_dirac(0.5)})

    def builder(wire=True):
        b = NetworkBuilder()
        b.add("mass", Tach())
        b.add("spring", Spring(10.0, ports=("p",)))
        b.interconnect(
            "gear", gear, switching_function=lambda t, s: float(s["v"][0]), signal_inputs=[("v", 1)]
        )
        b.connect("mass.p", "gear.0")
        b.connect("gear.1", "spring.p")
        if wire:
            b.connect("mass.v", "gear.v")
        return b

    with pytest.raises(PortError, match="signal input `gear.v` .* is not wired"):
        builder(wire=False).build()
    net = builder().build()
    x = np.array([0.6, 0.01])  # v = 0.3
    assert net.switched_components == ("gear",) and net.initial_mode(x) == (0,)
    np.testing.assert_allclose(net.switching_functions(0.0, x, (0,)), [0.3])
    assert net.rhs(0.0, x, (0,))[1] == pytest.approx(2.0 * 0.3)
    assert net.rhs(0.0, x, (1,))[1] == pytest.approx(0.5 * 0.3)
    assert net.power_labels[:2] == ("dissipated.mass", "dissipated.spring")  # the carrier comes last
    assert "gear: switched Dirac structure, modes forward/back" in net.describe()


def test_a_switching_function_that_raises_at_the_initial_state_is_named():
    """Oracle: a gear whose switching function divides by zero at t = 0 fails the build with a
    ParameterError naming the element, its switching function and the initial state, the
    ZeroDivisionError chained (before: the bare ZeroDivisionError from `initial_mode`); a
    library error raised there (a ParameterError of the user's) passes as it is."""

    def builder(switching_function):
        b = NetworkBuilder()
        b.add("mass", Mass(1.0, ports=("p",)))
        b.add("spring", Spring(10.0, ports=("p",)))
        gear = SwitchedDirac({"forward": transformer_dirac(2.0), "back": transformer_dirac(0.5)})
        b.interconnect("gear", gear, switching_function=switching_function)
        b.connect("mass.p", "gear.0")
        b.connect("gear.1", "spring.p")
        return b

    with pytest.raises(
        ParameterError,
        match=r"the switching function of `gear` \(<lambda>, test_network_elements\.py:\d+\) raised "
        r"ZeroDivisionError \(.*\) at the network's initial state .*computing the initial mode",
    ) as info:
        builder(lambda t, s: 1.0 / t).build()
    assert isinstance(info.value.__cause__, ZeroDivisionError)

    def refuses(t, s):
        raise ParameterError("`gear` refuses")

    with pytest.raises(ParameterError, match="^`gear` refuses$"):
        builder(refuses).build()


def test_a_feedthrough_chain_through_two_transformers_is_accepted():
    """Oracle: a damper c behind a lever of 2 and a gear of 1.5 acts on the mass as c·3² (the
    chain is a transformer of +3, docs/conventions.md): ṗ = −9c·p/m; no loop, the damper is
    evaluated once its input is known (formerly refused as an algebraic loop)."""
    b = NetworkBuilder()
    b.add("mass", Mass(2.0, ports=("p",)))
    b.add("damper", Damper(0.5, ports=("p",)))
    b.transformer("lever", 2.0)
    b.transformer("gear", 1.5)
    b.connect("mass.p", "lever.0")
    b.connect("lever.1", "gear.0")
    b.connect("gear.1", "damper.p")
    net = b.build()
    assert "loop" not in net.describe()
    assert net.rhs(0.0, np.array([1.0]))[0] == pytest.approx(-9.0 * 0.5 * 1.0 / 2.0, rel=1e-14)
