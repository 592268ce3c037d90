"""The constraint port of a network (network/constraint.py; docs/physics.md, "Rolling head").

Oracles: two masses joined by an ideal rod (a constraint port whose flow is their velocity
difference) on a spring to a wall move as one mass m₁ + m₂: ``x(t) = x₀ cos(√(k/(m₁+m₂)) t)``;
the constraint power stays at solver level and the ledger closes; the projection at a switch
is the perfectly plastic impact (common velocity the momentum-weighted mean, energy lost
``½ μ (v₁ − v₂)²``, μ the reduced mass); Baumgarte's ``ċ = −βc`` at a state off the constraint.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.helpers import assert_close

from phmassage.components.linear import Mass, Spring
from phmassage.errors import ParameterError, PortError
from phmassage.network import NetworkBuilder
from phmassage.network.constraint import ConstrainedNetwork, ConstraintInput
from phmassage.ports import EFFORT_OUT, FLOW_OUT, PortKind, PowerPort
from phmassage.simulate import simulate
from phmassage.system import AbstractPHSystem

M1, M2, K = 1.0, 3.0, 400.0


class _Rod(AbstractPHSystem):
    """A massless rod: ports a, b (velocity in, force out) and the constraint c = v_a − v_b.

    ``y = (−λ, λ, v_a − v_b)``: lossless (``uᵀy = 0``), the feed-through is skew.
    """

    def __init__(self):
        self._ports = (
            PowerPort("a", 1, EFFORT_OUT, PortKind.TRANSLATIONAL),
            PowerPort("b", 1, EFFORT_OUT, PortKind.TRANSLATIONAL),
            PowerPort("constraint", 1, FLOW_OUT, PortKind.GENERIC),
        )

    @property
    def state_layout(self):
        return ()

    @property
    def ports(self):
        return self._ports

    def feedthrough(self, x, ctx=None):
        S = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0], [1.0, -1.0, 0.0]])
        return S, np.zeros((3, 3))

    def constraint_active(self, mode: int) -> bool:
        return True


def _network(rate=50.0):
    b = NetworkBuilder()
    b.add("spring", Spring(K))
    b.add("m1", Mass(M1))
    b.add("rod", _Rod())
    b.add("m2", Mass(M2))
    b.connect("spring.right", "m1.left")
    b.connect("m1.right", "rod.a")
    b.connect("rod.b", "m2.left")
    b.export("spring.left")
    b.export("m2.right")
    src = ConstraintInput(1)
    b.export("rod.constraint", src)
    return ConstrainedNetwork(b.build(), "rod.constraint", src, rate=rate)


def test_rod_moves_as_one_mass():
    """x(t) = x₀ cos ωt with ω² = k/(m₁ + m₂); constraint power and drift at solver level."""
    net = _network()
    x0 = np.array([0.01, 0.0, 0.0])  # spring deflection, p1, p2
    res = simulate(net, (0.0, 0.5), x0, method="LSODA", rtol=1e-10, atol=1e-12, jacobian="solver")
    w = np.sqrt(K / (M1 + M2))
    assert_close(res.state("spring.x")[:, 0], 0.01 * np.cos(w * res.t), atol=1e-8, what="x(t)")
    v1, v2 = res.state("m1.p")[:, 0] / M1, res.state("m2.p")[:, 0] / M2
    assert np.max(np.abs(v1 - v2)) < 1e-9
    led = res.ledger
    assert abs(led.line("supplied.rod.constraint")[-1]) < 1e-10 * 0.5 * K * 0.01**2  # rtol 1e-10
    assert led.residual_max < 1e-9 * 0.5 * K * 0.01**2


def test_baumgarte_rate_off_the_constraint():
    """At a state with c ≠ 0 the multiplier gives ċ = −βc (central differences along ẋ)."""
    net = _network(rate=50.0)
    x = np.array([0.005, 0.2, -0.3])
    F, lam = net.multiplier(0.0, x, ())
    xdot = F[:3]
    h = 1e-7
    c_dot = (net.slip(0.0, x + h * xdot, ())[0] - net.slip(0.0, x - h * xdot, ())[0]) / (2 * h)
    c = net.slip(0.0, x, ())[0]
    assert c == pytest.approx(0.2 / M1 + 0.3 / M2, rel=1e-14)
    assert c_dot == pytest.approx(-50.0 * c, rel=1e-7)
    # the port's supplied power is λc, booked on its own line
    labels = net.power_labels
    assert F[3 + labels.index("supplied.rod.constraint")] == pytest.approx(lam[0] * c, rel=1e-12)


def test_projection_is_a_plastic_impact():
    """reset projects onto v₁ = v₂ = (m₁v₁ + m₂v₂)/(m₁ + m₂), removing ½μ(v₁ − v₂)²."""
    net = _network()
    v1, v2 = 0.4, -0.1
    x = np.array([0.002, M1 * v1, M2 * v2])
    x_new, mode, removed = net.reset(0.0, x, (), ())
    v = (M1 * v1 + M2 * v2) / (M1 + M2)
    assert_close(x_new, [0.002, M1 * v, M2 * v], atol=1e-15, what="projected state")
    mu = M1 * M2 / (M1 + M2)
    assert removed["constraint"] == pytest.approx(0.5 * mu * (v1 - v2) ** 2, rel=1e-12)
    assert mode == ()


def test_delegates_and_refuses():
    """Everything but the constraint is the wrapped network's; bad arguments are refused."""
    net = _network()
    assert net.layout is net.network.layout and net.n_states == 3
    assert net.jacobian_and_powers is None
    for switch in ("caching", "plan"):  # settable through the wrapper: the wrapped network's
        assert getattr(net, switch) is True
        setattr(net, switch, False)
        assert getattr(net, switch) is False and getattr(net.network, switch) is False
        assert "settable" in getattr(ConstrainedNetwork, switch).__doc__
    with pytest.raises(PortError, match="`port`"):
        ConstrainedNetwork(net.network, "m1.left", net.source, rate=1.0)
    with pytest.raises(ParameterError, match="`source`"):
        ConstrainedNetwork(net.network, "rod.constraint", ConstraintInput(2), rate=1.0)
    with pytest.raises(ParameterError, match="`rate`"):
        ConstrainedNetwork(net.network, "rod.constraint", net.source, rate=0.0)
