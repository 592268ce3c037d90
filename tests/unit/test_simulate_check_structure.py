"""simulate(..., check_structure=True): the debug check of every component's structure."""

from __future__ import annotations

import re

import numpy as np
import pytest

from phmassage.components.linear import Damper, Mass, Spring
from phmassage.errors import ParameterError
from phmassage.network import NetworkBuilder
from phmassage.ports import EFFORT_OUT, PortKind, PowerPort
from phmassage.simulate import simulate
from phmassage.simulate.toys import PressedMass
from phmassage.system import AbstractPHSystem

_ZERO = np.zeros((1, 1))
_G = np.ones((1, 1))


class LeakySpring(AbstractPHSystem):
    """A spring x with H = ½x² (k = 1 N/m) and internal damping R = 0.1 (1 − x): R < 0 for x > 1 m.

    Five members only; one ``effort_out`` port (velocity of its end in, force out).
    """

    @property
    def state_layout(self):
        return (("x", 1),)

    @property
    def ports(self):
        return (PowerPort("end", 1, EFFORT_OUT, PortKind.TRANSLATIONAL),)

    def hamiltonian(self, x, ctx=None):
        return 0.5 * float(x[0] * x[0])

    def grad_hamiltonian(self, x, ctx=None):
        return np.array(x, dtype=float)

    def structure(self, x, ctx=None):
        return _ZERO, np.array([[0.1 * (1.0 - x[0])]]), _G


def _leaky_network():
    b = NetworkBuilder()
    b.add("mass", Mass(1.0, ports=("left",)))
    b.add("leaky", LeakySpring())
    b.connect("mass.left", "leaky.end")
    return b.build()


def _x0(net, p0=3.0):
    x0 = net.initial_state()
    x0[net.component_slice("mass")] = p0  # 3 m/s stretches the spring to ~3 m
    return x0


def test_network_check_structures_names_the_component():
    """Oracle: R = 0.1 (1 − x) has the eigenvalue −0.1 at x = 2 and 0.05 at x = 0.5."""
    net = _leaky_network()
    net.check_structures(0.0, np.array([0.0, 0.5]), ())
    with pytest.raises(ParameterError, match=r"component `leaky`: `R` must be positive semidefinite.*-0\.1"):
        net.check_structures(0.0, np.array([0.0, 2.0]), ())


def test_indefinite_R_is_caught_at_the_first_accepted_step_past_x_1():
    """Oracle: without the check the run completes; saving every solver step, its samples are the
    accepted steps, so the check must fail at the first sample with x > 1, naming `leaky` and R."""
    net = _leaky_network()
    x0 = _x0(net)
    free = simulate(net, (0.0, 2.0), x0, max_penetration=None)
    assert free.success
    x = free.state("leaky.x")[:, 0]
    first = free.t[np.flatnonzero(x > 1.0)[0]]
    with pytest.raises(ParameterError, match=r"component `leaky`: `R` must be positive semidefinite") as info:
        simulate(net, (0.0, 2.0), x0, max_penetration=None, check_structure=True)
    reported = float(re.search(r": t = (\S+) s, mode 'unswitched'", str(info.value)).group(1))
    assert reported == float(f"{first:.6g}")


def test_check_structure_leaves_a_sound_run_unchanged():
    """Oracle: the check only reads; mass–damper–mass–spring (all R, P ⪰ 0) gives the same bits."""
    b = NetworkBuilder()
    b.add("m1", Mass(2.0, ports=("right",)))
    b.add("d", Damper(3.0))
    b.add("m2", Mass(1.5))
    b.add("k", Spring(40.0, ports=("left",)))
    b.connect("m1.right", "d.left")
    b.connect("d.right", "m2.left")
    b.connect("m2.right", "k.left")
    net = b.build()
    x0 = np.array([1.0, 0.0, 0.1])
    a = simulate(net, (0.0, 1.0), x0, method="Radau")
    c = simulate(net, (0.0, 1.0), x0, method="Radau", check_structure=True)
    np.testing.assert_array_equal(a.t, c.t)
    np.testing.assert_array_equal(a.x, c.x)
    assert a.stats.rhs_calls == c.stats.rhs_calls


def test_check_structure_needs_the_network_method():
    """A network whose `check_structures` is None (the toys) refuses the option up front."""
    net = PressedMass()
    with pytest.raises(ParameterError, match="`check_structure=True`: the network has no"):
        simulate(net, (0.0, 1.0), net.initial_state(), check_structure=True)
