"""Unit tests of phmassage.network: wiring, checks and messages, evaluation, signals, switching."""

from __future__ import annotations

import numpy as np
import pytest
from tests.helpers import assert_overrides_match_defaults, chain_builder, random_samples, signal_integrator

from phmassage.components.linear import Damper, LinearPHSystem, Mass
from phmassage.dirac import explicit, kernel
from phmassage.dirac.switched import ContactJunction
from phmassage.errors import ParameterError, PortError
from phmassage.network import Network, NetworkBuilder
from phmassage.ports import EFFORT_OUT, FLOW_OUT, PortKind, PowerPort, SignalPort
from phmassage.system import AbstractPHSystem, Context


# ---------------------------------------------------------------------------------------------- helpers
def Probe():
    return signal_integrator()


class Tachometer(AbstractPHSystem):
    """A mass (state p, m = 2) that publishes its velocity as a signal."""

    signal_outputs = (SignalPort("v", 1),)
    state_layout = (("p", 1),)
    ports = (PowerPort("left", 1, FLOW_OUT, PortKind.TRANSLATIONAL),)

    def hamiltonian(self, x, ctx=None):
        return 0.25 * float(x[0] ** 2)

    def grad_hamiltonian(self, x, ctx=None):
        return x / 2.0

    def structure(self, x, ctx=None):
        return np.zeros((1, 1)), np.zeros((1, 1)), np.ones((1, 1))

    def signals(self, x, ctx=None):
        return {"v": x / 2.0}


P4 = np.eye(6)[[0, 1, 2, 5]]


class ToyContact(AbstractPHSystem):
    """A switched contact element built on ContactJunction: 4-D linear spring K and damper D in C.

    Ports hum, head (6, effort_out): input the twists, output minus the wrenches the contact
    applies (so that uᵀy is the power into the element); separated while t < 1 (Δ = 1 − t).
    """

    modes = ("separated", "contact")
    state_layout = (("z", 4),)
    ports = (
        PowerPort("hum", 6, EFFORT_OUT, PortKind.SPATIAL),
        PowerPort("head", 6, EFFORT_OUT, PortKind.SPATIAL),
    )

    def __init__(self):
        self.K = np.diag([3.0, 4.0, 50.0, 1.0])
        self.D = np.diag([0.5, 0.5, 2.0, 0.1])
        self.G = P4
        self.junction = ContactJunction()
        # ż = ξ = g u: the junction is linear in the twists, so g is read off column by column
        self._g = [
            np.column_stack(
                [self.junction.apply(m, self.G, e[:6], e[6:], np.zeros(4))[2] for e in np.eye(12)]
            )
            for m in (0, 1)
        ]

    def _split(self, x, u, mode):
        V_hum, V_head = u[:6], u[6:]
        _, _, xi = self.junction.apply(mode, self.G, V_hum, V_head, np.zeros(4))
        w_c = self.K @ x + self.D @ xi
        W_hum, W_head, _ = self.junction.apply(mode, self.G, V_hum, V_head, w_c)
        return xi, W_hum, W_head

    def hamiltonian(self, x, ctx=None):
        return 0.5 * float(x @ self.K @ x)

    def grad_hamiltonian(self, x, ctx=None):
        return self.K @ x

    def structure(self, x, ctx=None):
        return np.zeros((4, 4)), np.zeros((4, 4)), self._g[ctx.mode]

    def feedthrough(self, x, ctx=None):
        g = self._g[ctx.mode]
        return np.zeros((12, 12)), g.T @ self.D @ g  # the damper D on ξ = g u

    def outputs(self, x, u, ctx):
        _, W_hum, W_head = self._split(x, u, ctx.mode)
        return -np.concatenate([W_hum, W_head])

    def state_derivative(self, x, u, ctx):
        return self._split(x, u, ctx.mode)[0]

    def dissipated_power(self, x, u, ctx):
        xi = self._split(x, u, ctx.mode)[0]
        return float(xi @ self.D @ xi)

    def switching_function(self, x, ctx):
        return 1.0 - ctx.t

    def mode_for(self, value):
        return 0 if value > 0 else 1

    def reset(self, x, new_mode, ctx):
        if new_mode == 1:
            return np.zeros(4), self.hamiltonian(x)
        return x.copy(), 0.0


def _body(m):
    return LinearPHSystem(
        np.zeros((6, 6)),
        np.zeros((6, 6)),
        np.eye(6),
        np.eye(6) / m,
        ports=(PowerPort("surface", 6, FLOW_OUT, PortKind.SPATIAL),),
        state_names=(("p", 6),),
    )


def contact_network() -> Network:
    b = NetworkBuilder()
    b.add("human", _body(40.0))
    b.add("head", _body(2.0))
    b.add("contact", ToyContact())
    b.connect("human.surface", "contact.hum")
    b.connect("contact.head", "head.surface")
    return b.build()


# ---------------------------------------------------------------------------------------------- wiring
def test_chain_layout_describe_and_rhs():
    b = chain_builder()
    b.export("s2.right", source=lambda t: np.array([0.5]))
    net = b.build()
    assert net.layout.names == ("s1.x", "m1.p", "m2.p", "s2.x")
    assert net.n_states == 4 and net.initial_mode() == () and net.switched_components == ()
    text = net.describe()
    for piece in (
        "s1: Spring",
        "d: Damper (feedthrough)",
        "[1:2] m1.p",
        "m1.right <-> d.left",
        "s2.right <-",
    ):
        assert piece in text
    x = np.array([0.01, 0.3, -0.2, 0.02])
    # hand-written: v1 = 0.15, v2 = −0.2; F_s1 = 1, F_d = 3(v1 − v2), F_s2 = 1
    np.testing.assert_allclose(net.rhs(0.0, x), [0.15, -1.0 - 1.05, 1.05 + 1.0, 0.5 + 0.2], atol=1e-15)
    assert repr(net).startswith("Network(s1, m1")


@pytest.mark.parametrize("x", [np.zeros(3), np.zeros(5), np.zeros((4, 1)), [[0.0] * 4]])
def test_rhs_and_jacobian_check_x(x):
    """Oracle: the chain has 4 states; an `x` of another shape is refused naming `x`, the shape
    expected and the components' sizes (before: a 5-vector's extra entry was ignored, a
    3-vector gave a matmul ValueError), as `evaluate` does; a list of 4 numbers is accepted."""
    b = chain_builder()
    b.export("s2.right")
    net = b.build()
    for fn in (net.rhs, net.jacobian):
        with pytest.raises(ParameterError, match=r"`x` must have shape \(4,\) for this network \(s1 1, m1 1"):
            fn(0.0, x)
    np.testing.assert_array_equal(
        net.rhs(0.0, [0.01, 0.3, -0.2, 0.02]), net.rhs(0.0, np.array([0.01, 0.3, -0.2, 0.02]))
    )


def test_dimension_mismatch_message():
    b = NetworkBuilder()
    b.add("arm", _body(1.0))
    b.add(
        "controller",
        LinearPHSystem(
            np.zeros((4, 4)), np.zeros((4, 4)), np.eye(4), np.eye(4), ports=(PowerPort("tau", 4, EFFORT_OUT),)
        ),
    )
    with pytest.raises(PortError) as info:
        b.connect("arm.surface", "controller.tau")
    assert str(info.value) == (
        "cannot connect `arm.surface` (power port, dim 6) to `controller.tau` (dim 4): dimensions differ."
    )


@pytest.mark.parametrize(
    ("a", "b", "match"),
    [
        ("m1.left", "m2.left", "both are flow_out ports"),
        ("nope.left", "m1.left", "unknown component `nope`"),
        ("m1.top", "s1.left", "unknown port `m1.top`"),
        ("m1left", "s1.left", "component.port"),
        ("s1.right", "m2.left", "already connected to `m1.left`"),
        ("tach.v", "m2.left", "signal output, size 1"),
        ("m1.left", "m1.left", "cannot connect `m1.left` to itself"),  # said "both are flow_out" before
    ],
)
def test_connect_errors(a, b, match):
    builder = chain_builder()
    builder.add("tach", Tachometer())
    with pytest.raises(PortError, match=match):
        builder.connect(a, b)


def test_kind_mismatch():
    b = NetworkBuilder()
    b.add("m", Mass(1.0))
    b.add(
        "r",
        LinearPHSystem(
            [[0.0]], [[0.0]], [[1.0]], [[1.0]], ports=(PowerPort("q", 1, EFFORT_OUT, PortKind.ROTATIONAL),)
        ),
    )
    with pytest.raises(PortError, match="kinds differ"):
        b.connect("m.left", "r.q")


def test_build_refuses_unconnected_ports_and_loops():
    b = chain_builder()
    with pytest.raises(
        PortError, match=r"port `s2.right` \(effort_out, dim 1\) is neither connected nor exported"
    ):
        b.build()
    loop = NetworkBuilder()
    loop.add("d1", Damper(1.0))
    loop.add(
        "t",
        LinearPHSystem(
            np.zeros((0, 0)),
            np.zeros((0, 0)),
            np.zeros((0, 1)),
            np.zeros((0, 0)),
            ports=(PowerPort("a", 1, FLOW_OUT),),
        ),
    )
    with pytest.raises(PortError, match="neither connected"):
        loop.build()
    with pytest.raises(PortError, match="no components"):
        NetworkBuilder().build()


def test_feedthrough_to_feedthrough_is_a_solved_loop():
    """Oracle: a damper (velocity in, force out) joined to a feed-through element that returns
    the velocity 2·F of the force F it receives closes the loop v = 2F, F = −c v, whose only
    solution is v = F = 0 (formerly refused as an algebraic loop; now solved, issue 14)."""

    class Gyrator(AbstractPHSystem):
        state_layout = ()
        ports = (PowerPort("a", 1, FLOW_OUT),)

        def feedthrough(self, x, ctx=None):
            return np.zeros((1, 1)), np.full((1, 1), 2.0)

        def hamiltonian(self, x, ctx=None):
            return 0.0

        def grad_hamiltonian(self, x, ctx=None):
            return np.zeros(0)

        def structure(self, x, ctx=None):
            return np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((0, 1))

    b = NetworkBuilder()
    b.add("d", Damper(1.0, ports=("a",)))
    b.add("g", Gyrator())
    b.connect("d.a", "g.a")
    net = b.build()
    ev = net.evaluate(0.0, np.zeros(0))
    assert ev.inputs["d.a"] == pytest.approx([0.0]) and ev.inputs["g.a"] == pytest.approx([0.0])
    assert "loop through `d`, `g` (solved)" in net.describe()


def test_add_and_export_errors():
    b = NetworkBuilder()
    b.add("m", Mass(1.0))
    with pytest.raises(ParameterError, match="already added"):
        b.add("m", Mass(1.0))
    with pytest.raises(ParameterError, match="without '.'"):
        b.add("a.b", Mass(1.0))
    with pytest.raises(ParameterError, match="AbstractPHSystem"):
        b.add("x", object())
    b.export("m.left")
    with pytest.raises(PortError, match="already exported"):
        b.export("m.left")
    with pytest.raises(ParameterError, match="`source`"):
        b.export("m.right", source=3.0)
    b.add("tach", Tachometer())
    b.export("tach.v")  # a signal output: visible when the network is added to another
    b.add("probe", Probe())
    with pytest.raises(PortError, match="only power ports and signal outputs"):
        b.export("probe.v")


# ---------------------------------------------------------------------------------------------- signals
def test_signals_wire_and_unwired_input_is_refused():
    b = NetworkBuilder()
    b.add("tach", Tachometer())
    b.add("probe", Probe())
    b.export("tach.left", source=lambda t: np.array([1.0]))
    with pytest.raises(PortError, match="signal input `probe.v` .* is not wired"):
        b.build()
    b.connect("probe.v", "tach.v")  # either order
    with pytest.raises(PortError, match="already wired"):
        b.connect("tach.v", "probe.v")
    net = b.build()
    np.testing.assert_allclose(net.rhs(0.0, np.array([4.0, 0.0])), [1.0, 2.0])
    ev = net.evaluate(0.0, np.array([4.0, 0.0]))
    np.testing.assert_allclose(ev.signals["tach.v"], [2.0])
    assert ev.supplied == {"tach.left": 2.0}
    assert "tach.v -> probe.v" in net.describe()


# ---------------------------------------------------------------------------------------------- evaluation
def test_evaluate_reports_by_name_and_matches_rhs(rng):
    b = chain_builder()
    b.export("s2.right", source=lambda t: np.array([np.sin(t)]))
    net = b.build()
    x = rng.normal(size=4)
    ev = net.evaluate(0.3, x)
    np.testing.assert_array_equal(ev.xdot, net.rhs(0.3, x))
    assert set(ev.inputs) == set(ev.outputs) == set(ev.port_power)
    assert ev.inputs["s2.right"][0] == pytest.approx(np.sin(0.3))
    np.testing.assert_allclose(ev.inputs["m1.left"], -ev.outputs["s1.right"])
    np.testing.assert_allclose(ev.inputs["s1.right"], ev.outputs["m1.left"])
    assert ev.dissipated["d"] == pytest.approx(3.0 * (x[1] / 2 - x[2]) ** 2, rel=1e-14)
    assert set(ev.supplied) == {"s1.left", "s2.right"}
    assert abs(ev.power_residual) < 1e-13
    # junctions conserve power: the port powers of each connection cancel
    for fo, eo in net.connections:
        assert ev.port_power[fo] + ev.port_power[eo] == pytest.approx(0.0, abs=1e-15)
    xdot, powers = net.rhs_and_powers(0.3, x)
    np.testing.assert_array_equal(xdot, ev.xdot)
    assert powers[2] == pytest.approx(ev.dissipated["d"])
    assert powers[-1] == pytest.approx(ev.supplied["s2.right"])
    with pytest.raises(ParameterError, match=r"`x` must have shape \(4,\) for this network"):
        net.evaluate(0.0, np.zeros(3))
    with pytest.raises(ParameterError, match="unknown component"):
        net.component_slice("zz")
    assert net.component_slice("m2") == slice(2, 3)
    assert net.port_slice("m1.right") == slice(3, 4)


def test_interconnection_dirac_contains_the_port_variables(rng):
    b = chain_builder()
    b.export("s2.right", source=lambda t: np.array([0.7]))
    net = b.build()
    d = net.interconnection_dirac()
    assert d.n == net.n_inputs + len(net.exported)
    ev = net.evaluate(0.0, rng.normal(size=4))
    e = np.zeros(d.n)
    f = np.zeros(d.n)
    for full, port in ((f"{c}.{p.name}", p) for c, comp in net.components.items() for p in comp.ports):
        sl = d.slice(full)
        u, y = ev.inputs[full], ev.outputs[full]
        e[sl], f[sl] = (u, y) if port.causality == FLOW_OUT else (y, u)
    for p in net.exported:
        e[d.slice(f"env:{p}")] = -e[d.slice(p)]
        f[d.slice(f"env:{p}")] = f[d.slice(p)]
    assert d.contains(e, f)
    assert abs(d.power_residual(e, f)) < 1e-14 * np.linalg.norm(e) * np.linalg.norm(f)  # rounding only


# ---------------------------------------------------------------------------------------------- switching
def test_switched_network_modes_reset_and_power():
    net = contact_network()
    assert net.switched_components == ("contact",)
    assert isinstance(net.mode_data["contact"], ContactJunction)
    x = np.concatenate([np.zeros(6), 0.1 * np.ones(6), 0.01 * np.ones(4)])
    assert net.initial_mode(x, t=0.0) == (0,)
    assert net.initial_mode(x, t=2.0) == (1,)
    assert net.mode_names((1,)) == ("contact",)
    np.testing.assert_allclose(net.switching_functions(0.25, x, (0,)), [0.75])
    sep = net.rhs(0.0, x, (0,))
    np.testing.assert_array_equal(sep[:12], 0.0)  # separated: no wrench on either body
    ev = net.evaluate(2.0, x, (1,))
    assert ev.outputs["contact.head"][2] != 0.0
    assert abs(ev.power_residual) < 1e-13 * (1 + ev.total_storage)
    x2, mode2, removed = net.reset(2.0, x, (0,), (1,))
    np.testing.assert_array_equal(x2[12:], 0.0)
    assert mode2 == (1,) and removed["contact"] == pytest.approx(0.5 * 0.01**2 * (3 + 4 + 50 + 1))
    with pytest.raises(ParameterError, match="`mode` must have 1 entries"):
        net.evaluate(0.0, x, ())
    with pytest.raises(ParameterError, match="out of range"):
        net.evaluate(0.0, x, (2,))


def test_toy_contact_overrides_equal_its_declared_structure(rng):
    """The toy's hand-written outputs, ẋ and dissipation are the contract's defaults of its
    (J, R, g) and feed-through P = gᵀDg, in both modes."""
    toy = ToyContact()
    for mode in (0, 1):
        samples = random_samples(toy, rng, 4, ctx=Context(0.0, mode))
        checked = assert_overrides_match_defaults(toy, samples)
        assert checked == ("outputs", "state_derivative", "dissipated_power")


def test_rhs_performs_no_dirac_reduction(monkeypatch, rng):
    """All Dirac data are reduced at construction; rhs must not reduce or re-check anything."""
    net = contact_network()
    counts = {"reduce": 0, "check": 0}
    orig_reduce, orig_check = explicit.reduce_to_explicit, kernel.KernelDirac.check

    def counting_reduce(*a, **k):
        counts["reduce"] += 1
        return orig_reduce(*a, **k)

    def counting_check(self):
        counts["check"] += 1
        return orig_check(self)

    monkeypatch.setattr(explicit, "reduce_to_explicit", counting_reduce)
    monkeypatch.setattr(kernel.KernelDirac, "check", counting_check)
    ContactJunction()  # the counters see a construction ...
    assert counts == {"reduce": 2, "check": 4}
    counts.update(reduce=0, check=0)
    for mode in ((0,), (1,)):
        for _ in range(500):
            net.rhs(1.5, rng.normal(size=16), mode)
    assert counts == {"reduce": 0, "check": 0}  # ... but 1000 rhs calls none


def test_storages_equal_evaluate():
    """The storage-only path gives the same H per component as the full evaluation."""
    from phmassage.tasks.scenarios import build_scenario

    sc = build_scenario("lying", "pressing", duration=1.0)
    net = sc.network
    rng = np.random.default_rng(3)
    for mode in [(0,), (1,)]:
        x = sc.x0 + 1e-3 * rng.standard_normal(net.n_states)
        ev = net.evaluate(0.3, x, mode)
        np.testing.assert_allclose(
            net.storages(0.3, x, mode), list(ev.storage.values()), rtol=1e-13, atol=1e-15
        )
