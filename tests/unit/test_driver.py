"""The lean driver (phmassage.simulate.driver) against scipy's solve_ivp, bit for bit.

Oracle: the reference path ``driver="solve_ivp"`` (``scipy.integrate.solve_ivp(...,
dense_output=True)`` with one event function per guard); every comparison is ``np.array_equal``
on the result's times, states, modes and ledger lines, and equality of events, status and message.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from tests.helpers import blowup_mass

from phmassage.errors import ParameterError
from phmassage.simulate import Guard, simulate
from phmassage.simulate.driver import find_active_events
from phmassage.simulate.guards import SegmentEvents, SwitchingEntry, network_guards
from phmassage.simulate.policies import METHODS, SolverPolicy
from phmassage.simulate.toys import Oscillator, PressedMass


def assert_identical(a, b, *, same_nfev: bool = True):
    """Two results of one run by the two drivers: the same numbers, bit for bit."""
    assert np.array_equal(a.t, b.t)
    assert np.array_equal(a.x, b.x)
    assert np.array_equal(a.mode, b.mode)
    assert a.ledger.line_names == b.ledger.line_names
    for name in a.ledger.line_names:
        assert np.array_equal(a.ledger.line(name), b.ledger.line(name)), name
    assert [e.to_dict() for e in a.events] == [e.to_dict() for e in b.events]
    assert (a.status, a.message) == (b.status, b.message)
    assert (a.stats.segments, a.stats.njev, a.stats.nlu) == (b.stats.segments, b.stats.njev, b.stats.nlu)
    if same_nfev:
        assert a.stats.nfev == b.stats.nfev


def both(net, t_span, **kwargs):
    """The run by ``solve_ivp`` and by the lean driver (the toys keep no state between runs)."""
    ref = simulate(net, t_span, net.initial_state(), driver="solve_ivp", **kwargs)
    lean = simulate(net, t_span, net.initial_state(), driver="lean", **kwargs)
    return ref, lean


# CVODE runs its own loop: a driver is refused with it (policies.check_method_options)
@pytest.mark.parametrize("method", [m for m in METHODS if m != "CVODE"])
@pytest.mark.parametrize("save", [{}, {"save_dt": 0.01}, {"t_eval": np.linspace(0.0, 1.5, 37)}])
def test_every_method_and_save_policy_matches_solve_ivp(method, save):
    """Contact make and break events, every-step saving, save_dt and t_eval, each scipy method."""
    net = PressedMass()
    ref, lean = both(net, (0.0, 1.5), method=method, rtol=1e-6, atol=1e-9, **save)
    assert len(ref.events) >= 2  # make and break both happen
    # DOP853 evaluates the right-hand side to build a dense output: the lean driver builds fewer
    assert_identical(ref, lean, same_nfev=method != "DOP853")


def test_save_points_on_step_boundaries_match_solve_ivp():
    """Save points placed exactly on accepted step times: OdeSolution's choice of interpolant."""
    net = PressedMass()
    for method in ("LSODA", "RK45"):
        steps = simulate(net, (0.0, 1.0), net.initial_state(), method=method, driver="solve_ivp").t
        grid = np.unique(np.concatenate([steps[1:-1:3], np.linspace(0.0, 1.0, 11)]))
        ref, lean = both(net, (0.0, 1.0), method=method, t_eval=grid)
        assert_identical(ref, lean)


def test_dwell_rule_and_tangential_reset_match_solve_ivp():
    """A long dwell suppresses crossings (delayed switches at the expiry) and a store is reset."""
    net = PressedMass(frequency=3.0, k_t=200.0)
    ref, lean = both(net, (0.0, 2.0), min_dwell=0.15, save_dt=0.005)
    assert any(e.delayed for e in ref.events)
    assert_identical(ref, lean)


def test_user_guards_and_stop_match_solve_ivp():
    """A user switch guard and a user stop guard beside the network's own."""
    net = PressedMass()
    flip = Guard("flip", lambda t, x, mode: t - 0.1, 1, reset=lambda t, x, mode: mode)
    stop = Guard("low", lambda t, x, mode: x[0] + 0.004, -1)
    ref, lean = both(net, (0.0, 3.0), guards=[flip, stop], save_dt=0.01)
    assert ref.status == 1 and "low" in ref.message and "flip" in [e.guard for e in ref.events]
    assert_identical(ref, lean)


def test_no_guards_and_penetration_limit_match_solve_ivp():
    """An unswitched network (no events) and a run stopped by the penetration limit."""
    osc = Oscillator(mass=1.0, stiffness=4.0)
    assert_identical(*both(osc, (0.0, 2.0), n_points=50))
    net = PressedMass()
    ref, lean = both(net, (0.0, 1.0), max_penetration=1e-3, throw=False)
    assert ref.status == -1 and "penetration" in ref.message
    assert_identical(ref, lean)


def test_solver_failure_matches_solve_ivp():
    """A solver that cannot step on (blow-up: step size below float spacing) fails alike."""
    net = blowup_mass()
    ref, lean = both(net, (0.0, 2.0), method="Radau", max_penetration=None, save_dt=0.05, throw=False)
    assert ref.status == -1 and "float spacing" in ref.message
    assert_identical(ref, lean)


@pytest.mark.parametrize("method", ["LSODA", "RK45"])
def test_non_finite_rhs_matches_solve_ivp(method):
    """A NaN right-hand side stops both drivers at the same point."""
    net = PressedMass(nan_after=0.2)
    ref, lean = both(net, (0.0, 1.0), method=method, throw=False)
    assert ref.status == -1
    assert_identical(ref, lean)


@pytest.mark.slow
def test_default_scenario_matches_solve_ivp():
    """1.5 s of lying pressing (a contact make): the default scenario with both drivers."""
    from phmassage.tasks.run import simulate_scenario
    from phmassage.tasks.scenarios import build_scenario

    scenario = build_scenario("lying", "pressing", duration=1.5)
    simulate_scenario(scenario, driver="lean")  # the scenario's first run differs from later ones by 1 ulp
    ref = simulate_scenario(scenario, driver="solve_ivp")
    lean = simulate_scenario(scenario, driver="lean")
    assert ref.events
    assert_identical(ref, lean)


def test_segment_events_vector_matches_each_guard():
    """One vector (one switching_functions call) equals the guards' own values; restart rule kept."""
    net = PressedMass()
    calls = []
    switching = net.switching_functions

    def counted(t, x, mode):
        calls.append(t)
        return switching(t, x, mode)

    net.switching_functions = counted
    user = Guard("user", lambda t, x, mode: x[1] - 0.5, 0)
    guards = network_guards(net, (0,), max_penetration=0.05) + [user]
    assert all(isinstance(g.fn, SwitchingEntry) for g in guards[:2])
    y = np.array([0.01, 0.2, 0.0, 7.0])  # x and one quadrature
    events = SegmentEvents(guards, net, (0,), 3, 0.0, [None, None, None])
    calls.clear()
    values = events.values(0.5, y)
    assert len(calls) == 1
    assert values == [g.fn(0.5, y[:3], (0,)) for g in guards] == [events[k](0.5, y) for k in range(3)]
    armed = SegmentEvents(guards, net, (0,), 3, 0.5, [-1.0, None, 1.0])
    assert armed.values(0.5, y) == [-1e-300, values[1], 1e-300]
    assert [e.direction for e in armed] == [-1, -1, 0] and all(e.terminal for e in armed)
    calls.clear()
    SegmentEvents(guards[:1], net, (0,), 3, 0.5, [1.0]).values(0.5, y)
    assert calls == []  # every network guard armed at the start: no call


def test_segment_events_of_network_guards_only():
    """Every guard the network's own (the one-call path): the values equal each guard's own value
    (floats equal to the switching functions' float64 entries); armed guards keep the restart
    rule at t0 and are read from the network after it."""
    net = PressedMass()
    guards = network_guards(net, (0,), max_penetration=0.05)
    y = np.array([0.01, 0.2, 0.0, 7.0])
    events = SegmentEvents(guards, net, (0,), 3, 0.0, [None, None])
    values = events.values(0.5, y)
    assert values == [g.fn(0.5, y[:3], (0,)) for g in guards] == [events[k](0.5, y) for k in range(2)]
    assert all(type(v) is float for v in values)
    armed = SegmentEvents(guards, net, (0,), 3, 0.5, [-1.0, None])
    assert armed.values(0.5, y) == [-1e-300, values[1]]
    assert armed.values(0.7, y) == [g.fn(0.7, y[:3], (0,)) for g in guards]


def test_find_active_events_follows_direction():
    """scipy's rule: a zero at either end counts; the direction restricts the crossing."""
    g, g_new = [1.0, -1.0, 0.0, 1.0], [-1.0, 1.0, 1.0, 2.0]
    assert list(find_active_events(g, g_new, np.array([-1.0, -1.0, 1.0, 0.0]))) == [0, 2]
    assert list(find_active_events(g, g_new, np.zeros(4))) == [0, 1, 2]


def test_find_active_events_is_scipys_rule(rng):
    """Oracle: scipy's own find_active_events (solve_ivp's), on values with zeros, NaN and ±0."""
    ivp = pytest.importorskip("scipy.integrate._ivp.ivp")
    choices = np.array([-1.0, -0.0, 0.0, 1.0, np.nan, 1e-300, -1e-300])
    for _ in range(300):
        k = int(rng.integers(1, 5))
        g, g_new = rng.choice(choices, k), rng.choice(choices, k)
        direction = rng.choice([-1.0, 0.0, 1.0], k)
        expected = ivp.find_active_events(g, g_new, direction)
        assert np.array_equal(find_active_events(list(g), list(g_new), list(direction)), expected)


def test_driver_is_validated():
    with pytest.raises(ParameterError, match="`driver`"):
        SolverPolicy(driver="fast")
    net = Oscillator()
    with pytest.raises(ParameterError, match="`driver`"):
        simulate(net, (0.0, 1.0), net.initial_state(), driver="odeint")


def test_scenario_driver_setting():
    """``sim.driver`` is a scenario setting, checked like the others."""
    from phmassage.tasks.scenarios import SimulationParams

    assert SimulationParams().driver == "lean"
    assert SimulationParams(driver="solve_ivp").driver == "solve_ivp"
    with pytest.raises(ParameterError, match="`driver`"):
        SimulationParams(driver="fast")


def test_sim_driver_reaches_simulate(monkeypatch):
    """``--set sim.driver=solve_ivp`` runs solve_ivp: with the lean driver disabled, it still runs."""
    import phmassage.simulate.integrate as integrate
    from phmassage.tasks.config import parse_assignment
    from phmassage.tasks.run import simulate_scenario
    from phmassage.tasks.scenarios import SimulationParams, build_scenario

    def refuse(*args, **kwargs):
        raise AssertionError("the lean driver was called")

    monkeypatch.setattr(integrate, "integrate_lean", refuse)
    overrides = [parse_assignment("sim.driver=solve_ivp")]
    scenario = build_scenario("lying", "pressing", duration=0.2, overrides=overrides)
    assert simulate_scenario(scenario).status == 0
    lean = dataclasses.replace(scenario, config={**scenario.config, "sim": SimulationParams(duration=0.2)})
    with pytest.raises(AssertionError, match="lean driver"):
        simulate_scenario(lean)
