"""The per-mode evaluation plans equal the network's reference path, bit for bit.

Oracle: the generic evaluation of the same network (``network.plan = False``, with the cache on
and with it off), which calls the same component methods with the same arguments in the same
order; every hot path (``rhs_and_powers_stacked``, ``rhs_and_powers``, ``rhs``, ``storages``,
``switching_functions``, ``port_values`` of all ports and of each port alone,
``jacobian_and_powers``) must return the same floats,
each called alone at a point and all in a row at the point (where later calls reuse the point's
contexts and caches).  Networks: every scenario (lying and sitting; pressing, kneading, plucking,
tapping, rolling; controllers A, B, C and cartesian; the energy tank; the ideal rolling head, a
:class:`~phmassage.network.ConstrainedNetwork`; nested subnetworks), networks with junctions,
transformers, gyrators and Dirac structures (causal plans, a resistive loop, a switched element)
and a pairwise chain driven through exported ports; a whole run with and without the plans.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from tests.helpers import driven_chain
from tests.physics.test_interconnection import _series, dc_motor
from tests.unit.test_network_elements import Spring, Tach, _kv_series

from phmassage.dirac import SwitchedDirac, transformer_dirac
from phmassage.errors import ParameterError
from phmassage.network import NetworkBuilder


def _same(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _flat(value) -> list:
    """Arrays of a hot path's result, in a fixed order (tuples, dicts of port values)."""
    if isinstance(value, dict):
        return [a for k in sorted(value) for a in _flat(value[k])]
    if isinstance(value, tuple):
        return [a for v in value for a in _flat(v)]
    return [None if value is None else np.asarray(value)]


def _calls(net, t, x, mode):
    calls = {
        "rhs_and_powers_stacked": lambda: net.rhs_and_powers_stacked(t, x, mode),
        "rhs_and_powers": lambda: net.rhs_and_powers(t, x, mode),
        "rhs": lambda: net.rhs(t, x, mode),
        "storages": lambda: net.storages(t, x, mode),
        "switching_functions": lambda: net.switching_functions(t, x, mode),
        "port_values": lambda: net.port_values(t, x, mode),
    }
    for port in _ports(net):  # one port at a time: only what it depends on
        calls[f"port_values {port}"] = lambda port=port: net.port_values(t, x, mode, (port,))
    if net.jacobian_and_powers is not None:
        calls["jacobian_and_powers"] = lambda: net.jacobian_and_powers(t, x, mode)
    return calls


def _ports(net) -> list:
    """Every power port of the network's components, by full name."""
    return [f"{name}.{p.name}" for name, comp in net.components.items() for p in comp.ports]


def _evaluations(net, t, x, mode) -> dict:
    out = {}
    for alone in (True, False):
        for k, (name, call) in enumerate(_calls(net, t, x, mode).items()):
            if alone or k == 0:
                net.caching = net.caching  # forget the last point: the call starts afresh
            out[(alone, name)] = _flat(call())
    return out


def _modes(net):
    comps = net.components
    return list(itertools.product(*(range(len(comps[n].modes)) for n in net.switched_components)))


def assert_plan_equals_reference(net, points):
    """Every hot path with the plans equals the reference path (cache on and off), bit for bit."""
    for mode in _modes(net):
        for t, x in points:
            got = {}
            for setting in ("reference", "uncached", "plan"):
                net.plan = setting == "plan"
                net.caching = setting != "uncached"
                net.reset_workspace()  # each setting from the same warm start (a solve depends on it)
                got[setting] = _evaluations(net, t, x, mode)
            net.plan, net.caching = True, True
            for key, arrays in got["plan"].items():
                for ref in ("reference", "uncached"):
                    assert all(
                        (a is None and b is None) or _same(a, b) for a, b in zip(arrays, got[ref][key])
                    ), (mode, key, ref)
                    assert len(arrays) == len(got[ref][key])


def _points(net, rng, n, scale):
    x0 = net.initial_state() if not hasattr(net, "x0") else net.x0
    return [(float(rng.uniform(0, 0.5)), x0 + scale * rng.standard_normal(x0.size)) for _ in range(n)]


SCENARIO_CASES = [
    (scenario, task, controller)
    for scenario in ("lying", "sitting")
    for task in ("pressing", "kneading", "plucking", "tapping", "rolling")
    for controller in ("A", "B", "C", "cartesian")
]


def _scenario(scenario, task, controller="A", **options):
    from phmassage.tasks.scenarios import build_scenario

    return build_scenario(scenario, task, controller=controller, duration=0.5, **options)


@pytest.mark.parametrize(("scenario", "task", "controller"), SCENARIO_CASES)
def test_scenario_networks(rng, scenario, task, controller):
    sc = _scenario(scenario, task, controller)
    x0 = sc.x0
    points = [(0.1, x0), *((0.3, x0 + 1e-3 * rng.standard_normal(x0.size)) for _ in range(2))]
    assert_plan_equals_reference(sc.network, points)


@pytest.mark.parametrize(
    ("task", "overrides", "nested"),
    [
        ("pressing", {"tank.enabled": True}, False),
        ("kneading", {"tank.enabled": True}, False),
        ("rolling", {"head.rolling": "ideal"}, False),
        ("pressing", {}, True),
    ],
    ids=["tank pressing", "tank kneading", "ideal rolling", "nested"],
)
def test_scenario_variants(rng, task, overrides, nested):
    sc = _scenario("lying", task, overrides=overrides, nested=nested)
    if task == "rolling":
        assert type(sc.network).__name__ == "ConstrainedNetwork"
    points = [(0.1, sc.x0), (0.2, sc.x0 + 1e-3 * rng.standard_normal(sc.x0.size))]
    assert_plan_equals_reference(sc.network, points)


def _gear():
    """A mass, a switched gear (its switching function the mass's velocity signal), a spring."""
    gear = SwitchedDirac({"forward": transformer_dirac(2.0), "back": transformer_dirac(0.5)})
    b = NetworkBuilder()
    b.add("mass", Tach())
    b.add("spring", Spring(10.0, ports=("p",)))
    b.interconnect("gear", gear, switching_function=lambda t, s: float(s["v"][0]), signal_inputs=[("v", 1)])
    b.connect("mass.p", "gear.0")
    b.connect("gear.1", "spring.p")
    b.connect("mass.v", "gear.v")
    return b.build()


NETWORKS = {
    "driven chain (exported ports)": driven_chain,
    "dc motor (gyrator, junctions)": dc_motor,
    "series dampers and lever (transformer)": lambda: _series(3.0, 5.0, n=2.0),
    "kelvin-voigt loop (resistive loop)": _kv_series,
    "switched gear (switched Dirac element)": _gear,
}


@pytest.mark.parametrize("make", NETWORKS.values(), ids=NETWORKS.keys())
def test_networks_with_elements(make, rng):
    net = make()
    assert_plan_equals_reference(net, _points(net, rng, 3, 1.0))


def test_a_whole_run_is_the_same_with_and_without_the_plans():
    """Oracle: two fresh builds of the default pressing scenario (contact made within the run),
    simulated with the plans and with the reference path: the same states, modes, events and
    ledger, bit for bit (the controller's warm-started solves see the same sequence of points)."""
    from phmassage.tasks.run import simulate_scenario

    results = []
    for plan in (True, False):
        sc = _scenario("lying", "pressing")
        sc.network.plan = plan
        results.append(simulate_scenario(sc))
    a, b = results
    assert _same(a.t, b.t) and _same(a.x, b.x) and _same(a.mode, b.mode)
    assert a.stats.rhs_calls == b.stats.rhs_calls and a.stats.n_events == b.stats.n_events > 0
    assert a.events == b.events
    assert a.ledger.line_names == b.ledger.line_names
    for name in a.ledger.line_names:
        assert _same(a.ledger.line(name), b.ledger.line(name)), name


def test_plans_are_built_once_per_mode_and_checked():
    """Oracle: the plan of a mode is built at its first use and kept (the same object after);
    a mode that is not one of the network's is refused naming `mode`; ``plan = False`` runs
    the reference path (no plan is built for a new mode)."""
    net = driven_chain()
    assert net.plan and net.caching
    plan = net.mode_plan(())
    assert net.mode_plan([]) is plan and plan.mode == ()
    assert "def rhs_and_powers_stacked(t, x):" in plan.source
    with pytest.raises(ParameterError, match="`mode`"):
        net.mode_plan((0,))
    with pytest.raises(ParameterError, match="`mode`"):
        net.rhs_and_powers_stacked(0.0, net.initial_state(), (0,))
    net.plan = False  # the reference path does not check the mode (inputs assumed valid)
    assert not net.plan and net.caching
    net.rhs_and_powers_stacked(0.0, net.initial_state(), (0,))


def test_returned_arrays_are_new(rng):
    """Oracle: a later call at another point leaves earlier results unchanged (copies out)."""
    net = driven_chain()
    x = rng.normal(size=net.n_states)
    first = [
        net.rhs_and_powers_stacked(0.1, x, ()),
        *net.rhs_and_powers(0.1, x, ()),
        net.storages(0.1, x, ()),
    ]
    keep = [a.copy() for a in first]
    net.rhs_and_powers_stacked(0.7, -x, ())
    net.rhs_and_powers(0.7, -x, ())
    net.storages(0.7, -x, ())
    assert all(_same(a, b) for a, b in zip(first, keep))
    assert not np.shares_memory(first[1], first[2])


def test_plans_and_reference_path_share_the_point_caches(rng):
    """Oracle: ``Workspace.caches_at``, the reference path's lookup: after a plan's call at a
    point it returns the caches that call made (the same list; a list of the same floats is the
    same point), and at another point or time fresh ones; with caching off the plans are off."""
    net = driven_chain()
    ws = net._workspace
    x = rng.normal(size=net.n_states)
    net.rhs_and_powers_stacked(0.2, x, ())
    caches = ws.caches
    assert ws.caches_at(0.2, x.copy(), ()) is caches
    assert ws.caches_at(0.2, list(x), ()) is caches  # the key is the float64 bytes
    net.storages(0.2, x, ())
    assert ws.caches is caches and ws.contexts is not None
    net.storages(0.3, x, ())
    assert ws.caches is not caches and ws.key[0] == 0.3
    assert ws.caches_at(0.3, x, ()) is ws.caches
    net.caching = False
    assert ws.caches_at(0.3, x, ()) == [None] * len(net.components)
