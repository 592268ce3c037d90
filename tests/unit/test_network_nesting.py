"""Networks as components: ``NetworkBuilder.add(name, network)`` and ``include(network)``.

Oracle: the same parts added one by one (the flat network).  A nested network is flattened at
build, so its right-hand side, Jacobian (composed, not differenced), events, resets and ledger
must equal the flat network's bit for bit (the acceptance asks 1e-9), under nested names.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.helpers import signal_integrator
from tests.unit.test_network import ToyContact, _body, contact_network

from phmassage.components.linear import Damper, Mass, Spring
from phmassage.errors import ParameterError, PortError
from phmassage.network import NetworkBuilder
from phmassage.ports import SignalPort
from phmassage.simulate import simulate
from phmassage.system import AbstractPHSystem


def _oscillator():
    """spring – mass; the spring's left end and the mass's right end exported without a source."""
    b = NetworkBuilder()
    b.add("spring", Spring(100.0))
    b.add("mass", Mass(2.0))
    b.connect("spring.right", "mass.left")
    b.export("spring.left")
    b.export("mass.right")
    return b.build()


def _outer(inner):
    b = NetworkBuilder()
    b.add("osc", inner)
    b.add("d", Damper(3.0))
    b.add("m2", Mass(1.0))
    b.connect("osc.mass.right", "d.left")
    b.connect("d.right", "m2.left")
    b.export("m2.right", source=lambda t: np.array([np.sin(t)]))
    return b.build()


def _flat():
    b = NetworkBuilder()
    b.add("spring", Spring(100.0))
    b.add("mass", Mass(2.0))
    b.connect("spring.right", "mass.left")
    b.export("spring.left")
    b.add("d", Damper(3.0))
    b.add("m2", Mass(1.0))
    b.connect("mass.right", "d.left")
    b.connect("d.right", "m2.left")
    b.export("m2.right", source=lambda t: np.array([np.sin(t)]))
    return b.build()


def test_nested_network_equals_the_flat_one_under_nested_names():
    """Oracle: the flat network of the same parts: layout, exports, ledger lines, rhs, Jacobian and
    a whole run, bit for bit; the open port left unconnected keeps its zero input."""
    net, flat = _outer(_oscillator()), _flat()
    assert net.layout.names == ("osc.spring.x", "osc.mass.p", "m2.p")
    assert net.exported == ("osc.spring.left", "m2.right")  # the inner export keeps its place
    assert net.power_labels == tuple(
        label.replace("spring", "osc.spring").replace("mass", "osc.mass") for label in flat.power_labels
    )
    x = np.array([0.01, 0.3, -0.2])
    np.testing.assert_array_equal(net.rhs_and_powers_stacked(0.4, x), flat.rhs_and_powers_stacked(0.4, x))
    for a, b in zip(net.jacobian_and_powers(0.4, x), flat.jacobian_and_powers(0.4, x)):
        np.testing.assert_array_equal(a, b)
    r1, r2 = simulate(net, (0.0, 2.0), x), simulate(flat, (0.0, 2.0), x)
    np.testing.assert_array_equal(r1.x, r2.x)
    assert r1.stats.rhs_calls == r2.stats.rhs_calls
    np.testing.assert_array_equal(r1.state("osc.mass.p"), r2.state("mass.p"))
    assert r1.ledger.line_names[:2] == ("storage.osc.spring", "storage.osc.mass")
    assert "  osc.mass.right <-> d.left" in net.describe()


def test_switched_components_inside_keep_their_events_and_resets():
    """Oracle: the flat contact network (a toy contact switching at t = 1 with a reset): the same
    events (guard names prefixed), energy removed, and trajectory."""
    inner = NetworkBuilder()
    inner.add("human", _body(40.0))
    inner.add("contact", ToyContact())
    inner.connect("human.surface", "contact.hum")
    inner.export("contact.head")
    b = NetworkBuilder()
    b.add("touch", inner.build())
    b.add("head", _body(2.0))
    b.connect("touch.contact.head", "head.surface")
    net, flat = b.build(), contact_network()
    assert net.switched_components == ("touch.contact",)
    x0 = np.concatenate([np.zeros(6), 0.1 * np.ones(6), 0.01 * np.ones(4)])
    r1 = simulate(net, (0.0, 2.0), x0_nested(x0), max_penetration=None)
    r2 = simulate(flat, (0.0, 2.0), x0, max_penetration=None)
    assert [e.guard for e in r1.events] == ["touch.contact.make"]
    assert [e.guard for e in r2.events] == ["contact.make"]
    assert r1.events[0].E_removed == {"touch.contact": r2.events[0].E_removed["contact"]}
    for a, b_ in (("touch.human.p", "human.p"), ("head.p", "head.p"), ("touch.contact.z", "contact.z")):
        np.testing.assert_allclose(r1.state(a), r2.state(b_), rtol=0, atol=1e-12)


def x0_nested(x0):
    """The flat contact network's state (human, head, contact) in the nested order (human, contact, head)."""
    return np.concatenate([x0[:6], x0[12:16], x0[6:12]])


def test_elements_inside_a_nested_network():
    """Oracle: a damped oscillator on a 1-junction, nested, equals it built flat (bit for bit)."""

    def junction(b):
        b.add("mass", Mass(2.0, ports=("p", "out")))
        b.add("spring", Spring(50.0, ports=("p",)))
        b.add("damper", Damper(0.8, ports=("p",)))
        b.one_junction("v", 3)
        b.connect("mass.p", "v.0")
        b.connect("spring.p", "v.1")
        b.connect("damper.p", "v.2")

    inner = NetworkBuilder()
    junction(inner)
    inner.export("mass.out")
    outer = NetworkBuilder()
    outer.add("osc", inner.build())
    outer.add("k", Spring(10.0, ports=("p",)))
    outer.connect("osc.mass.out", "k.p")
    flat = NetworkBuilder()
    junction(flat)
    flat.add("k", Spring(10.0, ports=("p",)))
    flat.connect("mass.out", "k.p")
    net, ref = outer.build(), flat.build()
    assert list(net.elements) == ["osc.v"]
    x = np.array([0.5, 0.01, -0.02])
    np.testing.assert_array_equal(net.rhs_and_powers_stacked(0.0, x), ref.rhs_and_powers_stacked(0.0, x))
    np.testing.assert_array_equal(net.jacobian(0.0, x), ref.jacobian(0.0, x))


def test_networks_nest_all_the_way_down():
    """Oracle: a network of a network of the oscillator has the names ``outer.osc.mass.p`` and the
    flat right-hand side."""
    mid = NetworkBuilder()
    mid.add("osc", _oscillator())
    mid.add("wall", Spring(5.0, ports=("p",)))
    mid.connect("osc.mass.right", "wall.p")
    top = NetworkBuilder()
    top.add("outer", mid.build())
    net = top.build()
    assert net.layout.names == ("outer.osc.spring.x", "outer.osc.mass.p", "outer.wall.x")
    assert net.exported == ("outer.osc.spring.left",)
    b = NetworkBuilder()
    b.add("spring", Spring(100.0))
    b.add("mass", Mass(2.0))
    b.add("wall", Spring(5.0, ports=("p",)))
    b.connect("spring.right", "mass.left")
    b.connect("mass.right", "wall.p")
    b.export("spring.left")
    x = np.array([0.01, 0.2, -0.03])
    np.testing.assert_array_equal(net.rhs(0.0, x), b.build().rhs(0.0, x))


class Tach(AbstractPHSystem):
    """A mass (m = 2) publishing its velocity."""

    signal_outputs = (SignalPort("v", 1),)
    state_layout = (("p", 1),)

    def __init__(self):
        self._mass = Mass(2.0, ports=("p",))

    @property
    def ports(self):
        return self._mass.ports

    def hamiltonian(self, x, ctx=None):
        return self._mass.hamiltonian(x)

    def grad_hamiltonian(self, x, ctx=None):
        return self._mass.grad_hamiltonian(x)

    def structure(self, x, ctx=None):
        return self._mass.structure(x)

    def signals(self, x, ctx=None):
        return {"v": x / 2.0}


def Meter():
    return signal_integrator()


def test_exported_signals_and_open_ports():
    """Oracle: an exported signal is readable outside, a hidden one is refused; an open port can be
    connected or driven by the outer builder; a wrong name lists the network's open ports."""
    inner = NetworkBuilder()
    inner.add("tach", Tach())
    inner.export("tach.p")
    inner.export("tach.v")
    net = inner.build()
    b = NetworkBuilder()
    b.add("unit", net)
    b.add("meter", Meter())
    b.connect("unit.tach.v", "meter.v")
    b.export("unit.tach.p", source=lambda t: np.array([1.0]))
    outer = b.build()
    np.testing.assert_allclose(outer.rhs(0.0, np.array([4.0, 0.0])), [1.0, 2.0])
    assert outer.evaluate(0.0, np.array([4.0, 0.0])).supplied == {"unit.tach.p": 2.0}
    hidden = NetworkBuilder()
    hidden.add("tach", Tach())
    hidden.export("tach.p")
    c = NetworkBuilder()
    c.add("unit", hidden.build())
    c.add("meter", Meter())
    with pytest.raises(PortError, match=r"signal `unit.tach.v` is not exported by network `unit`"):
        c.connect("unit.tach.v", "meter.v")
    with pytest.raises(PortError, match=r"`unit` is a network, its open ports are `unit.tach.p`"):
        c.connect("unit.p", "meter.v")


def test_include_keeps_the_names_and_refuses_a_clash():
    """Oracle: ``include`` of the oscillator is the oscillator (same layout, same rhs)."""
    b = NetworkBuilder()
    b.include(_oscillator())
    b.add("d", Damper(3.0))
    b.connect("mass.right", "d.left")
    b.export("d.right")
    net = b.build()
    assert net.layout.names == ("spring.x", "mass.p")
    assert net.exported == ("spring.left", "d.right")
    with pytest.raises(ParameterError, match="`spring` is already in this builder"):
        b.include(_oscillator())
    with pytest.raises(PortError, match="already connected to `spring.right` inside the included"):
        b.connect("mass.left", "d.left")
    with pytest.raises(ParameterError, match="already added"):
        b.add("d", _oscillator())
