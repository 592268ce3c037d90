"""Two runs of one built network give the same floats: simulate forgets the warm starts first.

The controller's static equivalent is solved iteratively, warm-started at the last solve, so its
q̄ depends on the call history to within the solver's tolerance, and LSODA carries that on
(before ``Network.reset_workspace`` a second 10-s default run differed from the first by 5.5e-7
of the states and took 2100 right-hand sides against 2089).  Oracle everywhere: the run of a
freshly built scenario, compared bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from phmassage.tasks.run import simulate_scenario
from phmassage.tasks.scenarios import build_scenario


def _build():
    return build_scenario("lying", "pressing", controller="A", duration=1.0)


def _same(a, b):
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.events == b.events and a.stats.rhs_calls == b.stats.rhs_calls
    for name in a.ledger.line_names:
        np.testing.assert_array_equal(a.ledger.line(name), b.ledger.line(name))


@pytest.fixture(scope="module")
def fresh_run():
    return simulate_scenario(_build())


def test_a_second_run_of_one_network_equals_the_first(fresh_run):
    built = _build()
    first = simulate_scenario(built)
    _same(first, fresh_run)
    _same(simulate_scenario(built), fresh_run)


def test_evaluations_before_a_run_do_not_change_it(fresh_run):
    """A warm-up in every mode, and evaluations at an unrelated state, leave the run as it is."""
    built = _build()
    net = built.network
    net.warm_up(built.t_span[0], built.x0)
    x = built.x0.copy()
    x[: net.n_states // 2] += 0.05
    net.rhs_and_powers(0.3, x, net.initial_mode(built.x0, 0.0))
    _same(simulate_scenario(built), fresh_run)


def test_reset_workspace_forgets_the_controller_warm_start():
    built = _build()
    net = built.network
    controller = net.components["controller"]
    net.rhs_and_powers(0.0, built.x0, net.initial_mode(built.x0, 0.0))
    assert controller.solver.warm_start is not None or controller.solver.state is not None
    net.reset_workspace()
    assert controller.solver.warm_start is None and controller.solver.state is None
