"""Unit tests of phmassage.simulate.guards and of guard handling in simulate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from phmassage.errors import ParameterError
from phmassage.simulate import Guard, network_guards, simulate
from phmassage.simulate.guards import mode_label, mode_region_sign
from phmassage.simulate.toys import Oscillator, PressedMass


def test_guard_kinds_and_call():
    stop = Guard("stop", lambda t, x, mode: x[0] - 1.0, -1)
    assert stop.kind == "stop" and stop(0.0, [3.0], ()) == 2.0
    switch = Guard("sw", lambda t, x, mode: x[0], 1, reset=lambda t, x, mode: (1,))
    assert switch.kind == "switch"


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"name": "", "fn": lambda t, x, m: 0.0}, "`name`"),
        ({"name": "g", "fn": 3.0}, "`fn`"),
        ({"name": "g", "fn": lambda t, x, m: 0.0, "direction": 2}, "`direction`"),
        ({"name": "g", "fn": lambda t, x, m: 0.0, "reset": 1}, "`reset`"),
        ({"name": "g", "fn": lambda t, x, m: 0.0, "kind": "explode"}, "`kind`"),
    ],
)
def test_guard_validation(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        Guard(**kwargs)


def test_network_guards_direction_follows_the_mode():
    """Separated (Δ > 0): fire on Δ decreasing; contact (Δ ≤ 0): fire on Δ increasing."""
    net = PressedMass()
    sep = network_guards(net, (0,), max_penetration=0.05)
    assert [(g.name, g.direction, g.kind) for g in sep] == [
        ("tissue.make", -1, "switch"),
        ("tissue.penetration", -1, "limit"),
    ]
    con = network_guards(net, (1,))
    assert [(g.name, g.direction) for g in con] == [("tissue.break", 1)]
    x = np.array([-0.01, 0.0, 0.0])
    assert con[0](0.0, x, (1,)) == -0.01
    assert sep[1](0.0, x, (0,)) == pytest.approx(0.04)
    assert con[0].reset(0.0, np.array([1e-9, 0, 0]), (1,)) == (0,)
    # a root located on the old side by round-off still switches to the other mode
    assert con[0].reset(0.0, np.array([-1e-18, 0, 0]), (1,)) == (0,)


def test_mode_helpers():
    net = PressedMass()
    assert mode_label(net, (0,)) == "separated" and mode_label(net, (1,)) == "contact"
    assert mode_label(Oscillator(), ()) == "unswitched"
    assert mode_region_sign(net, "tissue", 0) == 1 and mode_region_sign(net, "tissue", 1) == -1


def test_stop_guard_ends_the_run_at_the_root():
    """Oracle: q = cos(ωt) reaches 0 first at t = π/(2ω), ω = 2 rad/s."""
    net = Oscillator(mass=1.0, stiffness=4.0)
    g = Guard("zero", lambda t, x, mode: x[0], -1)
    res = simulate(net, (0.0, 5.0), net.initial_state(), method="DOP853", rtol=1e-12, atol=1e-14, guards=[g])
    assert res.status == 1 and "zero" in res.message
    assert abs(res.t[-1] - math.pi / 4) < 1e-10


def test_user_switch_guard_resets_the_mode():
    """A user guard with a reset switches the network mode like a contact guard."""
    net = PressedMass(amplitude=0.0, z_top=0.05)
    flip = Guard("flip", lambda t, x, mode: t - 0.1, 1, reset=lambda t, x, mode: mode, component=None)
    res = simulate(net, (0.0, 0.2), net.initial_state(), guards=[flip])
    assert [e.guard for e in res.events] == ["flip"]
    assert res.events[0].time == pytest.approx(0.1, abs=1e-9)


def test_guards_must_be_guard_objects():
    net = Oscillator()
    with pytest.raises(ParameterError, match="`guards`"):
        simulate(net, (0.0, 1.0), net.initial_state(), guards=[lambda t, y: y[0]])


def test_penetration_limit_only_on_contacts():
    """Oracle: the limit is on −Δ of a contact (``is_contact``); a clutch whose switching function
    ``0.5 − t`` reaches −0.5 is no penetration, so the default ``max_penetration`` = 0.1 m does not
    stop its run (before, it stopped at t = 0.6 s); the toy tissue still gets its limit guard."""
    from tests.helpers import clutch_network

    from phmassage.simulate.guards import is_contact

    net = clutch_network()
    assert not is_contact(net, "clutch")
    assert [g.kind for g in network_guards(net, (1,), max_penetration=0.1)] == ["switch"]
    res = simulate(net, (0.0, 1.0), np.array([0.0, 0.1]))
    assert res.success and res.t[-1] == 1.0
    assert [e.guard for e in res.events] == ["clutch.leave_on"]
    assert is_contact(PressedMass(), "tissue")
    assert [g.kind for g in network_guards(PressedMass(), (1,), max_penetration=0.1)] == ["switch", "limit"]
