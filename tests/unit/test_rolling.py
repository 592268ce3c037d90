"""The rolling stroke and the rolling scenario's wiring (tasks/rolling.py, tasks/scenarios.py).

Oracles: the stroke's closed form (rest before t₀, ``x = (S/2)(1 − cos 2πfτ)`` at depth d₀), the
configuration sections the two new tasks add or change (their documented defaults), and the
network the ``head.rolling`` option builds (the ideal model exports the constraint port and is
wrapped; the compliant one is the plain network with the ball's two states).
"""

from __future__ import annotations

import math

import pytest

from phmassage.components.ball import BallContactInterface, BallParams
from phmassage.errors import ParameterError
from phmassage.network.constraint import ConstrainedNetwork
from phmassage.tasks.rolling import RollingParams, rolling_local
from phmassage.tasks.scenarios import build_scenario, scenario_config


def test_stroke_closed_form():
    p = RollingParams(preload=0.01, stroke=0.05, frequency=0.5)
    assert rolling_local(p, -0.2, 0.03) == ((0.0, 0.0, 0.03 - 0.01), (0.0, 0.0, 0.0))
    tau = 0.7
    w = 2.0 * math.pi * 0.5
    x, v = rolling_local(p, tau, 0.03)
    assert x == pytest.approx((0.025 * (1.0 - math.cos(w * tau)), 0.0, 0.03 - 0.01), abs=1e-15)
    assert v == pytest.approx((0.025 * w * math.sin(w * tau), 0.0, 0.0), abs=1e-15)
    with pytest.raises(ParameterError, match="`frequency`"):
        RollingParams(frequency=0.0)


def test_task_sections():
    """Tapping tightens the tolerances; rolling adds the ball and presses with 10 N; others unchanged."""
    tap, roll, press = (scenario_config("lying", t) for t in ("tapping", "rolling", "pressing"))
    assert (tap["sim"].rtol, tap["sim"].atol, tap["sim"].save_dt) == (1e-10, 1e-12, 1e-3)
    assert "head" not in tap and "head" not in press
    assert roll["head"] == BallParams() and roll["site"].target_force == 10.0
    assert (press["sim"].rtol, press["site"].target_force) == (1e-7, 20.0)


@pytest.mark.parametrize("rolling", ["compliant", "ideal"])
def test_rolling_network(rolling):
    """The ball replaces the contact interface; the ideal model is a ConstrainedNetwork (fd Jacobian)."""
    sc = build_scenario("lying", "rolling", overrides=[("head.rolling", rolling)], duration=1.0)
    contact = sc.network.components["contact"]
    assert isinstance(contact, BallContactInterface) and contact.ball.rolling == rolling
    assert sc.motion.head_radius == contact.ball.radius == 0.03
    if rolling == "ideal":
        assert isinstance(sc.network, ConstrainedNetwork)
        assert sc.network.exported == ("contact.constraint",)
        assert sc.sim.jacobian == "fd"
        assert sc.network.layout.names[-1] == "contact.ball"
    else:
        assert not isinstance(sc.network, ConstrainedNetwork)
        assert sc.sim.jacobian == "network"
        assert sc.network.layout.names[-2:] == ("contact.ball", "contact.tangential")


def test_head_section_only_for_rolling():
    with pytest.raises(ParameterError, match="`head.rolling`"):
        build_scenario("lying", "pressing", overrides=[("head.rolling", "ideal")])
    with pytest.raises(ParameterError, match="`rolling`"):
        build_scenario("lying", "rolling", overrides=[("head.rolling", "sliding")])
