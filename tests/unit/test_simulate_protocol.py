"""SimulableNetwork: what simulate reads from a network, and the right-hand side built on it."""

from __future__ import annotations

import numpy as np
import pytest
from tests.helpers import driven_chain

from phmassage.errors import ParameterError
from phmassage.simulate import SimulableNetwork, SolverPolicy, simulate
from phmassage.simulate.plant import Plant, make_jacobian
from phmassage.simulate.protocol import MEMBERS, missing_members
from phmassage.simulate.result import SimulationStats
from phmassage.simulate.toys import Oscillator, PressedMass


def _chain():
    return driven_chain()


class OnlyProtocol:
    """A network that has the members of SimulableNetwork and nothing else (copied from `inner`)."""

    def __init__(self, inner, **replace):
        for name in MEMBERS:
            setattr(self, name, replace.get(name, getattr(inner, name)))


def _same_run(a, b):
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.mode, b.mode)
    assert a.events == b.events and a.ledger.line_names == b.ledger.line_names
    for name in a.ledger.line_names:
        np.testing.assert_array_equal(a.ledger.line(name), b.ledger.line(name))


def test_network_and_toys_implement_the_protocol():
    for net in (_chain(), PressedMass(), Oscillator()):
        assert isinstance(net, SimulableNetwork) and missing_members(net) == ()
    assert not isinstance(object(), SimulableNetwork)


@pytest.mark.parametrize(
    ("make", "kwargs"),
    [
        (lambda: PressedMass(k_t=200.0), {}),
        (lambda: PressedMass(k_t=200.0), {"method": "Radau", "jacobian": "network"}),
        (_chain, {"method": "BDF"}),
        (_chain, {"method": "RK45", "n_points": 21}),
    ],
)
def test_simulate_reads_nothing_but_the_protocol(make, kwargs):
    """Oracle: the same run, bit for bit, through an object that has only the protocol's members."""
    net = make()
    x0 = net.initial_state() + 0.01
    a = simulate(net, (0.0, 1.5), x0, **kwargs)
    b = simulate(OnlyProtocol(net), (0.0, 1.5), x0, **kwargs)
    _same_run(a, b)
    assert a.stats.rhs_calls == b.stats.rhs_calls and a.stats.jac_calls == b.stats.jac_calls


def test_a_network_lacking_members_is_refused_by_name():
    class Partial:
        n_states = 1

    with pytest.raises(ParameterError, match=r"Partial lacks `layout`, `components`.*`evaluate`\.$"):
        simulate(Partial(), (0.0, 1.0), [0.0])


def test_a_network_without_jacobian_says_so_through_the_protocol():
    """`jacobian_and_powers = None`: "network" is refused, the default lets the solver difference."""
    net = OnlyProtocol(PressedMass(), jacobian_and_powers=None)
    with pytest.raises(ParameterError, match="`jacobian='network'`: the network has no `jacobian_and_"):
        simulate(net, (0.0, 1.0), None, method="Radau", jacobian="network")
    res = simulate(net, (0.0, 1.0), None, method="Radau")
    assert res.success and res.stats.jac_calls == 0 and res.stats.njev > 0


def test_plant_f_is_the_stacked_call(rng):
    """Oracle: Network.rhs_and_powers, concatenated; one evaluation counted per call."""
    net = _chain()
    x = rng.normal(size=net.n_states)
    plant = Plant(net, ())
    assert plant.labels == net.power_labels and plant.nq == len(net.power_labels)
    y = np.concatenate([x, np.zeros(plant.nq)])
    out = plant.f(0.3, y)
    xdot, p = net.rhs_and_powers(0.3, x, ())
    np.testing.assert_array_equal(out, np.concatenate([xdot, p]))
    assert plant.calls == 1
    xd2, p2 = plant.powers(0.3, x, ())
    np.testing.assert_array_equal(xd2, xdot)
    np.testing.assert_array_equal(p2, p)
    assert plant.calls == 2


def test_the_power_rows_fill_the_quadrature_rows(rng):
    """Oracle: the network's (J, JP) in the blocks of ẏ = (ẋ, P); a toy's (J, None) leaves zeros."""
    net = _chain()
    x = rng.normal(size=net.n_states)
    plant, stats = Plant(net, ()), SimulationStats()
    jac = make_jacobian(SolverPolicy(method="Radau"), net, plant, stats)
    J = jac(0.2, np.concatenate([x, np.zeros(plant.nq)]))
    Jx, JP = net.jacobian_and_powers(0.2, x, ())
    n = net.n_states
    np.testing.assert_array_equal(J[:n, :n], Jx)
    np.testing.assert_array_equal(J[n:, :n], JP)
    assert np.all(J[:, n:] == 0) and stats.jac_calls == 1

    toy = PressedMass()
    plant = Plant(toy, (1,))
    jac = make_jacobian(SolverPolicy(method="BDF"), toy, plant, stats)
    x = np.array([-0.01, -0.02, 0.0])
    J = jac(0.2, np.concatenate([x, np.zeros(plant.nq)]))
    np.testing.assert_array_equal(J[:3, :3], toy.jacobian(0.2, x, (1,)))
    assert np.all(J[3:] == 0)
    assert make_jacobian(SolverPolicy(method="RK45"), toy, plant, stats) is None
    assert make_jacobian(SolverPolicy(method="BDF", jacobian="solver"), toy, plant, stats) is None
