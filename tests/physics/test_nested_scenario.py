"""The default massage scenario assembled from its two subnetworks, nested or under today's names.

Oracle: today's flat scenario (``nested=False``, which the report figures compare with the
recorded baseline).  ``build_scenario(..., nested=True)`` joins the subnetworks ``robot`` (arm +
controller) and ``body`` (the human on its support) by the contact interface under nested names;
flattened at build, it must give the same trajectory (the acceptance asks 1e-9; the same
operations in the same order give the same bits) with the same work: the same number of
right-hand sides and Jacobians (the per-call work is the same call table).
"""

from __future__ import annotations

import numpy as np

from phmassage.tasks.report import analyze
from phmassage.tasks.run import simulate_scenario
from phmassage.tasks.scenarios import body_network, build_scenario


def test_nested_default_scenario_equals_the_flat_one():
    flat = build_scenario("lying", "pressing", controller="A", duration=2.0)
    nested = build_scenario("lying", "pressing", controller="A", duration=2.0, nested=True)
    net = nested.network
    assert net.layout.names[:2] == ("robot.arm.q", "robot.arm.theta")
    assert list(net.components) == ["robot.arm", "robot.controller", "body.human", "contact"]
    assert flat.network.layout.names[:2] == ("arm.q", "arm.theta")  # today's names by default
    assert list(flat.network.components) == ["arm", "controller", "human", "contact"]
    a, b = simulate_scenario(flat), simulate_scenario(nested)
    assert len(a.events) >= 1 and [e.guard for e in b.events] == [e.guard for e in a.events]
    assert np.max(np.abs(b.x - a.x)) <= 1e-9 * np.max(np.abs(a.x))
    assert (b.stats.rhs_calls, b.stats.jac_calls) == (a.stats.rhs_calls, a.stats.jac_calls)
    np.testing.assert_array_equal(b.state("robot.arm.q"), a.state("arm.q"))
    assert b.ledger.line_names == tuple(
        n.replace("arm", "robot.arm").replace("controller", "robot.controller").replace("human", "body.human")
        for n in a.ledger.line_names
    )
    ma, mb = analyze(flat, a), analyze(nested, b)
    for key in ("peak_normal_force_N", "mean_normal_force_N", "energy_dissipated_J", "contact_fraction"):
        assert mb.metrics[key] == ma.metrics[key]
    assert mb.evidence == ma.evidence  # the robot (arm + controller) found under nested names too


def test_the_body_subnetwork_runs_alone():
    """Oracle: the human on its support, left alone at rest at its support pose, stays there
    (zero wrench on its open surface port)."""
    sc = build_scenario("lying", "pressing")
    body = body_network(sc.network.components["human"])
    assert body.exported == ("human.surface",) and body.exported_signals == ("human.surface_pose",)
    x0 = body.initial_state()
    np.testing.assert_allclose(body.rhs(0.0, x0), 0.0, atol=1e-12)
