"""``simulate(..., method="CVODE")``: SUNDIALS CVODE through scikit-sundae (simulate/cvode.py).

Oracles: closed forms (a damped mass–spring, a bouncing mass on linear tissue), the ledger
identity, LSODA on the default scenario (the reference path), CVODE's documented flags.
Skipped where scikit-sundae is absent, except the test of the error that case gives.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from phmassage.components.linear import Damper, Mass, Spring
from phmassage.errors import ParameterError, SimulationError
from phmassage.network import NetworkBuilder
from phmassage.simulate import SolverPolicy, simulate
from phmassage.simulate import cvode as cvode_module
from phmassage.simulate.toys import Oscillator, PressedMass

needs_sksundae = pytest.mark.skipif(
    cvode_module.importlib.util.find_spec("sksundae") is None, reason="scikit-sundae not installed"
)

K, M, C = 100.0, 2.0, 3.0  # N/m, kg, N·s/m
Q0 = 0.1  # initial stretch, m


def _damped_oscillator():
    """Wall – spring K – mass M – damper C – wall: ``q̈ + (C/M) q̇ + (K/M) q = 0``."""
    b = NetworkBuilder()
    b.add("s", Spring(K))
    b.add("m", Mass(M))
    b.add("d", Damper(C))
    b.connect("s.right", "m.left")
    b.connect("m.right", "d.left")
    b.export("s.left")  # wall: zero velocity
    b.export("d.right")  # wall
    return b.build()


def _stretch(t):
    """The closed-form stretch q(t) from q(0) = Q0, q̇(0) = 0 (underdamped)."""
    a = C / (2 * M)
    wd = math.sqrt(K / M - a * a)
    return np.exp(-a * t) * (Q0 * np.cos(wd * t) + Q0 * a / wd * np.sin(wd * t))


@needs_sksundae
def test_damped_oscillator_matches_its_closed_form_at_the_save_points():
    """Oracle: the underdamped solution; the samples are exactly the `save_dt` grid."""
    net = _damped_oscillator()
    assert net.layout.names == ("s.x", "m.p")
    res = simulate(net, (0.0, 3.0), np.array([Q0, 0.0]), method="CVODE", rtol=1e-10, atol=1e-12, save_dt=0.1)
    assert np.array_equal(res.t, 0.1 * np.arange(31))
    err = np.max(np.abs(res.x[:, 0] - _stretch(res.t)))
    assert err < 1e-8 * Q0, f"max |q − q_exact| = {err:.3e} m"
    assert res.method == "CVODE" and res.status == 0
    assert res.stats.jac_calls > 0  # the network's Jacobian was used


@needs_sksundae
def test_every_step_saving_and_the_solver_jacobian():
    """Oracle: the closed form again; without save points every accepted step is a sample, and
    ``jacobian="solver"`` (CVODE's own differences) calls no network Jacobian."""
    net = _damped_oscillator()
    x0 = np.array([Q0, 0.0])
    res = simulate(net, (0.0, 1.0), x0, method="CVODE", rtol=1e-10, atol=1e-12, jacobian="solver")
    assert res.t[0] == 0.0 and res.t[-1] == 1.0 and np.all(np.diff(res.t) > 0)
    assert res.t.size > 20  # the steps, not two end points
    assert np.max(np.abs(res.x[:, 0] - _stretch(res.t))) < 1e-8 * Q0
    assert res.stats.jac_calls == 0


@needs_sksundae
def test_t_eval_points_are_interpolated_not_stepped_to(rng):
    """Oracle: the closed form at irregular save points; CVODE's right-hand sides do not grow
    with the number of save points (its own interpolation, no extra steps)."""
    net = _damped_oscillator()
    x0 = np.array([Q0, 0.0])
    grid = np.sort(rng.uniform(0.0, 2.0, 400))
    dense = simulate(net, (0.0, 2.0), x0, method="CVODE", rtol=1e-10, atol=1e-12, t_eval=grid)
    sparse = simulate(net, (0.0, 2.0), x0, method="CVODE", rtol=1e-10, atol=1e-12, n_points=3)
    assert np.array_equal(dense.t[1:-1], grid)  # and the ends, always sampled
    assert np.max(np.abs(dense.x[:, 0] - _stretch(dense.t))) < 1e-8 * Q0
    assert dense.stats.rhs_calls <= 1.1 * sparse.stats.rhs_calls


def _bounce_times(z0, g, m, k, n):
    """Closed form of a mass dropped from z0 onto linear tissue (force k·d, no damping): free
    flight of ``√(2 z0 / g)`` to the surface, a half-swing of the harmonic contact phase
    ``τ = 2(π + ψ)/ω`` (ω = √(k/m), ψ = atan2(v0/ω, mg/k), v0 = −√(2 g z0)), an elastic
    rebound, and so on."""
    tf = math.sqrt(2 * z0 / g)
    w = math.sqrt(k / m)
    tau = 2 * (math.pi + math.atan2(-math.sqrt(2 * g * z0) / w, m * g / k)) / w
    times, t = [], tf
    for _ in range(n):
        times += [t, t + tau]
        t += tau + 2 * tf
    return np.array(times)


@needs_sksundae
def test_bouncing_mass_events_in_both_directions_match_the_closed_form():
    """Oracle: :func:`_bounce_times`; makes (Δ decreasing) and breaks (Δ increasing) alternate."""
    z0, g, m, k = 0.05, 9.81, 0.5, 5e3
    net = PressedMass(
        spring=0.0, damper=0.0, amplitude=0.0, z0=z0, gravity=g, mass=m, stiffness=k, exponent=1.0, alpha=0.0
    )
    res = simulate(net, (0.0, 0.6), method="CVODE", rtol=1e-11, atol=1e-13, min_dwell=0.0)
    assert [e.guard for e in res.events] == ["tissue.make", "tissue.break"] * 2 + ["tissue.make"]
    ref = _bounce_times(z0, g, m, k, 3)[: len(res.events)]
    err = np.max(np.abs(np.array([e.time for e in res.events]) - ref))
    assert err < 1e-8, f"max event-time error {err:.3e} s"


@needs_sksundae
def test_ledger_closes_to_the_tolerance_and_shrinks_with_it():
    """Oracle: the ledger identity (docs/physics.md §6) on the pressed mass with the
    tangential-like store (every line kind, resets at the makes): the residual is within the
    tolerance and falls when ``rtol`` does."""
    net = PressedMass(k_t=200.0)
    loose = simulate(net, (0.0, 3.0), method="CVODE", rtol=1e-7, atol=1e-9, save_dt=0.01)
    tight = simulate(net, (0.0, 3.0), method="CVODE", rtol=1e-10, atol=1e-12, save_dt=0.01)
    assert [e.guard for e in tight.events] == [e.guard for e in loose.events] and tight.events
    assert tight.ledger.residual_rel < 1e-7
    assert tight.ledger.residual_rel < 0.1 * loose.ledger.residual_rel
    tight.ledger.check()


@needs_sksundae
def test_flag_failures_name_the_flag_with_time_state_and_hint():
    """Oracle: CVODE's documented flags: an rtol below float precision is CV_TOO_MUCH_ACC at t0;
    a budget of internal steps per save point (here 5) is CV_TOO_MUCH_WORK."""
    with pytest.raises(SimulationError, match="CV_TOO_MUCH_ACC") as info:
        simulate(Oscillator(), (0.0, 1.0), method="CVODE", rtol=1e-18, atol=1e-30)
    assert info.value.t == 0.0 and "Hint:" in str(info.value) and "SUNDIALS: At t = 0" in str(info.value)
    budget = lambda: simulate(Oscillator(), (0.0, 1.0), method="CVODE", n_points=3, throw=False)
    res = _with_step_budget(5, budget)
    assert res.status == -1 and "CV_TOO_MUCH_WORK" in res.message and "t = " in res.message
    assert 0.0 < res.t[-1] < 1.0


def _with_step_budget(n, run):
    old = cvode_module._MAX_NUM_STEPS
    cvode_module._MAX_NUM_STEPS = n
    try:
        return run()
    finally:
        cvode_module._MAX_NUM_STEPS = old


@needs_sksundae
def test_non_finite_right_hand_side_is_reported_as_for_scipy():
    """Oracle: the plant's NaN check raises through CVODE unchanged: the same message as LSODA's
    but for the solver's name, at a time after ``nan_after``."""
    net = PressedMass(nan_after=0.3)
    with pytest.raises(SimulationError, match=r"CVODE: the right-hand side returned nan in `body\.") as info:
        simulate(net, (0.0, 1.0), method="CVODE")
    assert info.value.t > 0.3


@needs_sksundae
def test_sundials_output_is_captured_and_other_output_passed_on(capsys):
    """Oracle: what a guard prints reaches stdout; SUNDIALS' error line goes into the message."""
    from phmassage.simulate import Guard

    def noisy(t, x, mode):
        if t > 0.5:
            print("guard here")
        return 1.0

    simulate(Oscillator(), (0.0, 1.0), method="CVODE", guards=[Guard("noisy", noisy, 0)], n_points=3)
    assert "guard here" in capsys.readouterr().out
    simulate(Oscillator(), (0.0, 1.0), method="CVODE", rtol=1e-18, atol=1e-30, throw=False)
    assert capsys.readouterr().out == ""


@pytest.fixture(scope="module")
def pressing_pair():
    from phmassage.tasks.run import simulate_scenario
    from phmassage.tasks.scenarios import build_scenario

    sc = build_scenario("lying", "pressing", controller="A", duration=1.5)
    return sc, simulate_scenario(sc, method="LSODA"), simulate_scenario(sc, method="CVODE")


@needs_sksundae
@pytest.mark.slow
def test_default_scenario_cvode_matches_lsoda(pressing_pair):
    """Oracle: LSODA (the default, reference path) on the same 1.5 s of pressing: the same events
    at the same times, the same samples, normal forces within 1e-5 of their peak."""
    from phmassage.tasks.report import analyze

    sc, lsoda, cv = pressing_pair
    assert [e.guard for e in cv.events] == [e.guard for e in lsoda.events] and cv.events
    dt = np.max(np.abs(np.array([e.time for e in cv.events]) - np.array([e.time for e in lsoda.events])))
    assert dt < 1e-6, f"event times differ by {dt:.3e} s"
    assert cv.t.size == lsoda.t.size and np.allclose(cv.t, lsoda.t, rtol=0, atol=1e-6)
    fa, fb = analyze(sc, lsoda).normal_force, analyze(sc, cv).normal_force
    assert np.max(np.abs(fa - fb)) < 1e-5 * np.max(np.abs(fa))
    assert cv.stats.rhs_calls < lsoda.stats.rhs_calls  # BDF after the contact event (issue 16)
    assert cv.ledger.residual_rel < 1e-5


@needs_sksundae
@pytest.mark.slow
def test_cvode_books_close_as_lsoda_s_at_the_same_tolerances():
    """Oracle: the ledger identity (docs/physics.md §6) and the report's "books close" evidence
    (residual ≤ 1e-6 of the energy moved), which LSODA meets here with 1.4e-7.  One second of
    pressing with the damping at 4 N·m·s/rad, at the scenario's rtol 1e-7: with CVODE's RMS
    error test at the raw tolerances one step on the approach put 2.3e-6 J into the residual
    (1.2e-5 of the dissipated energy) and the verdict "coupled stable" failed on the books alone;
    with the tolerances divided by √m (simulate/cvode.py, "Tolerances") they close as LSODA's."""
    from phmassage.tasks.report import analyze
    from phmassage.tasks.run import simulate_scenario
    from phmassage.tasks.scenarios import build_scenario

    sc = build_scenario("lying", "pressing", duration=1.0, overrides=["controller.damping=4"])
    cv = simulate_scenario(sc, method="CVODE")
    assert cv.status == 0 and cv.events
    assert cv.ledger.residual_rel < 1e-6
    assert analyze(sc, cv).coupled_stable


@needs_sksundae
@pytest.mark.slow
def test_cli_runs_with_sim_method_cvode(tmp_path):
    """Oracle: the written result records the method and the override; the run succeeded."""
    from phmassage.cli import main
    from phmassage.simulate import SimulationResult

    out = tmp_path / "cv"
    rc = main(["run", "--duration", "0.5", "--set", "sim.method=CVODE", "--no-plots", "--out", str(out)])
    assert rc == 0
    res = SimulationResult.load(out / "result.npz")
    assert res.method == "CVODE" and res.status == 0


@needs_sksundae
def test_sweep_spec_and_scenario_config_accept_cvode():
    """Oracle: the same validation as the scenario's (SimulationParams); a misspelling is refused."""
    from phmassage.tasks.scenarios import SimulationParams
    from phmassage.tasks.sweep.spec import make_spec

    spec = make_spec(grid={"tissue.stiffness": [4e3, 6e3]}, fixed=["sim.method=CVODE"], duration=1.0)
    assert ("sim.method", "CVODE") in spec.fixed
    grid = make_spec(grid={"sim.method": ["LSODA", "CVODE"]}, duration=1.0)
    assert grid.points == (("LSODA",), ("CVODE",))
    assert SimulationParams(method="CVODE").method == "CVODE"
    with pytest.raises(ParameterError, match="`sim.method`|`method`"):
        make_spec(grid={"tissue.stiffness": [4e3]}, fixed=["sim.method=CVOD"], duration=1.0)


def test_missing_sksundae_names_method_with_the_install_hint(monkeypatch):
    """Oracle: with the import made to fail (``sys.modules["sksundae"] = None``), every boundary
    refuses the method before anything runs: simulate, SolverPolicy, the scenario's settings."""
    from phmassage.tasks.scenarios import SimulationParams

    monkeypatch.setitem(sys.modules, "sksundae", None)
    for make in (
        lambda: SolverPolicy(method="CVODE"),
        lambda: simulate(Oscillator(), (0.0, 1.0), method="CVODE"),
        lambda: SimulationParams(method="CVODE"),
    ):
        with pytest.raises(ParameterError, match=r"`method`.*pip install phmassage\[cvode\]"):
            make()
    assert SolverPolicy(method="LSODA").method == "LSODA"  # the others do not need it


def test_cli_without_sksundae_names_the_extra_and_writes_nothing(monkeypatch, tmp_path, capsys):
    """Oracle: the scenario's settings refuse the method before the build: exit code ≠ 0, the
    hint on stderr, no output folder."""
    from phmassage.cli import main

    monkeypatch.setitem(sys.modules, "sksundae", None)
    rc = main(["run", "--set", "sim.method=CVODE", "--duration", "0.3", "--out", str(tmp_path / "x")])
    assert rc != 0
    assert "pip install phmassage[cvode]" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@needs_sksundae
def test_a_segment_of_one_float_spacing_is_not_a_failure():
    """Oracle: CVODE refuses an output time within ~2 float spacings of t0 (CV_TOO_CLOSE); such a
    segment (an event one spacing before a dwell expiry, say) ends where it starts."""
    from phmassage.simulate.cvode import integrate_cvode

    t0 = 1.0
    t1 = float(np.nextafter(t0, 2.0))
    y0 = np.array([1.0, 2.0])
    seg = integrate_cvode(lambda t, y: -y, (t0, t1), y0, events=None, options=dict(rtol=1e-8, atol=1e-10))
    assert seg.status == 0 and np.array_equal(seg.t, [t0, t1]) and np.array_equal(seg.y[:, -1], y0)


class _AllAtOnce:
    """Events that also give all their values in one call (as the run's segment events may)."""

    def __init__(self, fns):
        self.fns = fns
        self.calls = 0

    def __len__(self):
        return len(self.fns)

    def __iter__(self):
        return iter(self.fns)

    def values(self, t, y):
        self.calls += 1
        return [f(t, y) for f in self.fns]


def _event(fn, direction):
    fn.terminal, fn.direction = True, direction
    return fn


@needs_sksundae
def test_events_with_values_are_evaluated_together_and_fire_at_the_root():
    """Oracle: y' = −1 from y(0) = 1 falls through 0.5 at t = 0.5 exactly; a guard watching
    y − 0.25 rise never fires; with ``values`` offered, that is what is called."""
    from phmassage.simulate.cvode import integrate_cvode

    down = _event(lambda t, y: y[0] - 0.5, -1)
    up = _event(lambda t, y: y[0] - 0.25, 1)
    options = dict(rtol=1e-10, atol=1e-12)
    for events in ([down, up], _AllAtOnce([down, up])):
        seg = integrate_cvode(lambda t, y: -(y**0), (0.0, 2.0), np.ones(1), events=events, options=options)
        assert seg.status == 1 and abs(seg.t_events[0][0] - 0.5) < 1e-12 and seg.t_events[1].size == 0
        assert seg.t[-1] == seg.t_events[0][0] and abs(seg.y_events[0][0, 0] - 0.5) < 1e-12
    assert events.calls > 0
