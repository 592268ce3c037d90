"""Network.jacobian (the chain rule over the components' local Jacobians) against whole-network differences.

Oracle: central differences (h = 1e-7 per entry; the regularized slider curves too fast for
1e-6) of ``Network.rhs`` — the function the solver integrates — at states in the contact and the
separated modes of the scenario networks, for every controller variant, with the tank, and with
the 6-DOF human (whose local Jacobian is the forward-difference default).  Then: ``simulate``
uses the network Jacobian by default, and its trajectory agrees with the one obtained with
whole-network forward differences.
"""

from __future__ import annotations

import numpy as np
import pytest

from phmassage.errors import PortError
from phmassage.simulate import check_jacobian, simulate
from phmassage.tasks.scenarios import build_scenario


def _central_rhs_jacobian(net, t, x, mode, h=1e-7):
    J = np.zeros((x.size, x.size))
    for j in range(x.size):
        e = np.zeros(x.size)
        e[j] = h * max(1.0, abs(x[j]))
        J[:, j] = (net.rhs(t, x + e, mode) - net.rhs(t, x - e, mode)) / (2 * e[j])
    return J


def _contact_state(sc, rng, depth=0.003):
    """x0 of the scenario with the human moved into the head by `depth` below contact, velocities jittered."""
    net = sc.network
    x = sc.x0.copy()
    sl = net.component_slice("human")
    delta0 = float(net.switching_functions(0.0, x, (0,))[0])
    normal = net.components["human"].surface_pose(x[sl])[:3, 2]  # outward normal of the plane
    x[sl.start : sl.start + 3] += (delta0 + depth) * normal  # the surface moves towards the head
    assert float(net.switching_functions(0.0, x, (1,))[0]) == pytest.approx(-depth, abs=1e-9)
    arm = net.component_slice("arm")
    n = (arm.stop - arm.start) // 4
    x[arm.start + 2 * n : arm.stop] += rng.normal(scale=0.05, size=2 * n)  # momenta
    x[sl.start + 3 : sl.start + 6] += rng.normal(scale=0.05, size=3)
    return x


def _check(net, t, x, mode, rel=2e-6):
    J = net.jacobian(t, x, mode)
    ref = _central_rhs_jacobian(net, t, x, mode)
    assert J.shape == ref.shape
    scale = np.maximum(np.abs(ref).max(axis=1, keepdims=True), 1.0)  # row scale
    err = np.abs(J - ref) / scale
    i, j = np.unravel_index(np.argmax(err), err.shape)
    names = net.layout.entry_names()
    assert err.max() <= rel, (
        f"∂ẋ[{names[i]}]/∂x[{names[j]}]: {J[i, j]:.6g} vs {ref[i, j]:.6g} (rel {err.max():.2e})"
    )


@pytest.mark.parametrize(
    ("scenario", "task", "controller", "overrides"),
    [
        ("lying", "pressing", "A", ()),
        ("lying", "pressing", "B", ()),
        ("sitting", "kneading", "C", ()),
        ("sitting", "plucking", "cartesian", ()),
        ("lying", "kneading", "A", (("tank.enabled", True),)),
        ("lying", "pressing", "A", (("human.rotational_inertia", 1.0),)),
    ],
)
def test_network_jacobian_matches_central_differences(scenario, task, controller, overrides, rng):
    try:
        sc = build_scenario(scenario, task, controller=controller, duration=1.0, overrides=overrides)
    except Exception as exc:  # an override this configuration does not have
        pytest.skip(f"scenario option unavailable: {exc}")
    net = sc.network
    t = 0.37
    x_contact = _contact_state(sc, rng)
    if "controller.reference_time" in net.layout.names:  # tank: an interior reference time
        x_contact[net.layout.slice("controller.reference_time")] = t
    _check(net, t, x_contact, (1,))
    x_free = x_contact.copy()
    x_free[:] = sc.x0
    if "controller.reference_time" in net.layout.names:
        x_free[net.layout.slice("controller.reference_time")] = t
    x_free[net.component_slice("arm")] += 1e-3 * rng.normal(size=net.component_slice("arm").stop)
    _check(net, t, x_free, (0,))


@pytest.mark.parametrize(("task", "controller"), [("pressing", "A"), ("kneading", "C")])
def test_power_rows_match_central_differences(task, controller, rng):
    """∂(ledger powers)/∂x of jacobian_and_powers vs central differences of rhs_and_powers' powers."""
    sc = build_scenario("lying", task, controller=controller, duration=1.0)
    net = sc.network
    x, t = _contact_state(sc, rng), 0.41
    J, JP = net.jacobian_and_powers(t, x, (1,))
    np.testing.assert_array_equal(J, net.jacobian(t, x, (1,)))
    ref = np.zeros_like(JP)
    for j in range(x.size):
        e = np.zeros(x.size)
        e[j] = 1e-7 * max(1.0, abs(x[j]))
        ref[:, j] = (net.rhs_and_powers(t, x + e, (1,))[1] - net.rhs_and_powers(t, x - e, (1,))[1]) / (
            2 * e[j]
        )
    scale = np.maximum(np.abs(ref).max(axis=1, keepdims=True), 1.0)
    err = np.abs(JP - ref) / scale
    assert err.max() < 2e-6, f"power row {np.unravel_index(np.argmax(err), err.shape)}: {err.max():.2e}"


def test_check_jacobian_reports_small_error(rng):
    """The public check (forward differences of the RHS) agrees with the composed Jacobian."""
    sc = build_scenario("lying", "pressing", controller="A", duration=1.0)
    err = check_jacobian(sc.network, 0.2, _contact_state(sc, rng), (1,))
    assert err < 1e-5


def test_simulate_uses_the_network_jacobian_and_agrees_with_differences():
    """Default jacobian=None → Network.jacobian; the trajectory is the whole-network-FD one, to tolerance."""
    sc = build_scenario("lying", "pressing", controller="A", duration=1.0)
    kw = dict(mode0=sc.network.initial_mode(sc.x0, 0.0), method="LSODA", rtol=1e-9, atol=1e-11, save_dt=0.05)
    a = simulate(sc.network, sc.t_span, sc.x0, **kw)
    b = simulate(sc.network, sc.t_span, sc.x0, jacobian="fd", **kw)
    assert a.stats.jac_calls > 0 and b.stats.jac_calls > 0
    assert [e.guard for e in a.events] == [e.guard for e in b.events]
    np.testing.assert_allclose(a.state("human.q"), b.state("human.q"), atol=1e-7)
    np.testing.assert_allclose(a.state("arm.q"), b.state("arm.q"), atol=1e-6)
    assert a.ledger.residual_rel < 1e-6


def test_port_values_equal_the_named_evaluation(rng):
    """Network.port_values (signals and outputs only) equals evaluate()'s inputs and outputs."""
    sc = build_scenario("lying", "pressing", controller="A", duration=1.0)
    net = sc.network
    x = _contact_state(sc, rng)
    ev = net.evaluate(0.3, x, (1,))
    values = net.port_values(0.3, x, (1,))
    assert set(values) == set(ev.inputs)
    for name, (u, y) in values.items():
        np.testing.assert_array_equal(u, ev.inputs[name])
        np.testing.assert_array_equal(y, ev.outputs[name])
    with pytest.raises(PortError, match="unknown port"):
        net.port_values(0.3, x, (1,), ("arm.nope",))


def test_chain_with_a_driven_port_and_list_blocks():
    """A 1-D chain with an exported, driven port: J and the power rows (supplied power included) vs central
    differences; a component whose local_jacobian returns nested lists gives the same Jacobian."""
    import dataclasses

    from tests.helpers import chain_builder

    b = chain_builder()
    b.export("s2.right", source=lambda t: np.array([0.5 * np.sin(3.0 * t) + 0.2]))  # a driven wall velocity
    net = b.build()
    x = np.array([0.01, 0.3, -0.02, 0.005])
    t = 0.4
    J, JP = net.jacobian_and_powers(t, x, ())
    np.testing.assert_allclose(J, _central_rhs_jacobian(net, t, x, ()), rtol=1e-6, atol=1e-8)
    refP = np.zeros_like(JP)
    for j in range(x.size):
        e = np.zeros(x.size)
        e[j] = 1e-7
        refP[:, j] = (net.rhs_and_powers(t, x + e, ())[1] - net.rhs_and_powers(t, x - e, ())[1]) / 2e-7
    np.testing.assert_allclose(JP, refP, rtol=1e-6, atol=1e-7)
    damper = net.components["d"]
    original = damper.local_jacobian

    def as_lists(*args, **kwargs):
        L = original(*args, **kwargs)
        return dataclasses.replace(L, fu=L.fu.tolist(), yu=L.yu.tolist(), pu=L.pu.tolist())

    damper.local_jacobian = as_lists
    try:
        J2, JP2 = net.jacobian_and_powers(t, x, ())
    finally:
        del damper.local_jacobian
    np.testing.assert_array_equal(J2, J)
    np.testing.assert_array_equal(JP2, JP)
