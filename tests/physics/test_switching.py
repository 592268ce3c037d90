"""Contact make/break: event times, restarts, the dwell rule and the failure paths of simulate.

Network: :class:`phmassage.simulate.toys.PressedMass` — a 0.5 kg head pulled by a spring towards a
setpoint that dips 4 cm, ten times in 10 s, into Hunt–Crossley tissue at z = 0 (Δ = z).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from tests.helpers import blowup_mass

from phmassage.errors import SimulationError
from phmassage.simulate import simulate
from phmassage.simulate.toys import PressedMass


def _reference_events(net, t_end, *, rtol=1e-13, atol=1e-15):
    """Independent hybrid loop: single-mode DOP853 solves, first root of z(t) by brentq on the
    dense output, reset by hand.  Returns the event times."""
    t, x, mode = 0.0, net.initial_state(), net.initial_mode()
    times = []
    while t < t_end:
        t_win = min(t + 1.0, t_end)  # every phase is shorter than 1 s
        sol = solve_ivp(
            lambda tt, xx, _m=mode: net.rhs(tt, xx, _m),
            (t, t_win),
            x,
            method="DOP853",
            rtol=rtol,
            atol=atol,
            dense_output=True,
        )
        sign = 1.0 if mode[0] == 0 else -1.0  # z > 0 separated, z < 0 contact
        grid = np.linspace(t, t_win, int((t_win - t) / 1e-3) + 2)[1:]
        z = sol.sol(grid)[0]
        bad = np.flatnonzero(sign * z < 0)
        if bad.size == 0:
            t, x = t_win, sol.y[:, -1]
            continue
        k = bad[0]
        lo = grid[k - 1] if k > 0 else t + 1e-12
        t_root = brentq(
            lambda tt, _s=sol: _s.sol(tt)[0], lo, grid[k], xtol=1e-15, rtol=4 * np.finfo(float).eps
        )
        x_root = sol.sol(t_root)
        new_mode = (1 - mode[0],)
        x, _, _ = net.reset(t_root, x_root, mode, new_mode)
        t, mode = t_root, new_mode
        times.append(t_root)
    return np.array(times)


@pytest.fixture(scope="module")
def pressing():
    return PressedMass(k_t=200.0)


@pytest.fixture(scope="module")
def pressing_run(pressing):
    return simulate(pressing, (0.0, 10.0), pressing.initial_state(), rtol=1e-10, atol=1e-12)


def test_ten_make_break_cycles(pressing_run):
    """Oracle: the setpoint dips ten times below the surface, so ten makes and ten breaks."""
    names = [e.guard for e in pressing_run.events]
    assert names == ["tissue.make", "tissue.break"] * 10
    assert len(pressing_run.contact_intervals()) == 10
    assert pressing_run.success and pressing_run.status == 0


def test_event_times_match_independent_root_finding(pressing, pressing_run):
    """Oracle: brentq on the dense output of separate single-mode DOP853 solves (rtol 1e-13)."""
    ref = _reference_events(pressing, 10.0)
    got = np.array([e.time for e in pressing_run.events])
    assert ref.shape == got.shape
    err = np.max(np.abs(got - ref))
    assert err < 1e-9, f"max event-time error {err:.3e} s"


def test_first_make_of_a_free_fall_is_analytic():
    """Oracle: a body dropped from z0 without spring meets z = 0 at t = sqrt(2 z0 / g)."""
    z0, g = 0.05, 9.81
    net = PressedMass(spring=0.0, damper=0.0, amplitude=0.0, z0=z0, gravity=g)
    res = simulate(net, (0.0, 0.2), net.initial_state(), rtol=1e-10, atol=1e-12)
    assert res.events[0].guard == "tissue.make"
    assert abs(res.events[0].time - math.sqrt(2 * z0 / g)) < 1e-9


def test_energy_is_continuous_across_switches(pressing_run):
    """Oracle: PHYSICS.md §6 — at a switch on the true crossing ΣH jumps by exactly −E_removed."""
    for e in pressing_run.events:
        assert abs(e.mismatch) < 1e-12, e
    assert sum(sum(e.E_removed.values()) for e in pressing_run.events) > 0  # store reset at makes


class _SnapToZero(PressedMass):
    """Reset puts the head exactly on the surface (Δ = 0.0), the worst case for a restart."""

    def reset(self, t, x, mode, new_mode):
        x, m, removed = super().reset(t, x, mode, new_mode)
        x = x.copy()
        x[0] = 0.0
        return x, m, removed


def test_guard_does_not_refire_at_restart():
    """Oracle: the guard is exactly zero at every restart; only the crossing out of the new mode counts."""
    net = _SnapToZero()
    res = simulate(net, (0.0, 4.0), net.initial_state(), rtol=1e-9, atol=1e-12, min_dwell=0.0)
    times = np.array([e.time for e in res.events])
    assert [e.guard for e in res.events] == ["tissue.make", "tissue.break"] * 4
    assert np.all(np.diff(times) > 0.1)  # contact and flight phases last ~0.3–0.7 s
    for e in res.events:
        i = np.flatnonzero(res.t == e.time)
        assert res.x[i[-1], 0] == 0.0


def test_start_exactly_on_the_surface_moving_in():
    """Oracle: x0 on Δ = 0 in contact mode, moving in: no event at t0."""
    net = PressedMass(z0=0.0, v0=-0.1, amplitude=0.0, z_top=-0.01)
    res = simulate(net, (0.0, 0.5), net.initial_state(), rtol=1e-9)
    assert res.mode[0, 0] == 1
    assert all(e.time > 0.01 for e in res.events)


def test_dwell_rule_suppresses_chattering_and_is_booked():
    """Oracle: a Hunt–Crossley ball bouncing to rest (flights shrink geometrically); with a dwell of
    50 ms a late make happens after the ball has sunk into the tissue in 'separated' mode, and the
    jump of U(d) at the late switch is booked on `dwell.tissue` so the ledger still closes."""
    net = PressedMass(spring=0.0, damper=0.0, amplitude=0.0, z0=0.02, alpha=0.1)
    res = simulate(net, (0.0, 1.6), net.initial_state(), rtol=1e-10, atol=1e-12, min_dwell=0.05)
    delayed = [e for e in res.events if e.delayed]
    assert delayed, "the dwell rule never acted"
    dwell = res.ledger.line("dwell.tissue")[-1]
    assert abs(dwell) > 1e-6
    assert abs(dwell - sum(e.mismatch for e in delayed)) < 1e-15
    assert res.ledger.residual_rel < 1e-7
    # without the dwell line the books would not close
    unbooked = np.max(np.abs(res.ledger.residual - res.ledger.contribution("dwell.tissue")))
    assert unbooked > 100 * res.ledger.residual_max
    # no two switches of the component closer than the dwell time
    times = np.array([e.time for e in res.events])
    assert np.all(np.diff(times) >= 0.05 - 1e-12)


def test_penetration_limit_is_an_error_event():
    """Oracle: a setpoint 20 cm deep into soft tissue exceeds max_penetration = 5 cm."""
    net = PressedMass(stiffness=500.0, amplitude=0.2)
    with pytest.raises(SimulationError, match="`max_penetration` = 0.05 m") as info:
        simulate(net, (0.0, 2.0), net.initial_state(), max_penetration=0.05)
    assert info.value.mode == (1,)
    assert abs(info.value.x[0] + 0.05) < 1e-9  # stopped at the limit, not integrated through
    res = simulate(net, (0.0, 2.0), net.initial_state(), max_penetration=0.05, throw=False)
    assert res.status == -1 and "max_penetration" in res.message
    assert res.t[-1] < 2.0


def test_nan_in_rhs_is_caught_at_once():
    """Oracle: the toy returns NaN for t > 0.3 s; the error names the time, mode and entry."""
    net = PressedMass(nan_after=0.3)
    with pytest.raises(
        SimulationError, match=r"integration failed at t = 0\.3\d* s in mode 'contact'"
    ) as info:
        simulate(net, (0.0, 1.0), net.initial_state())
    assert "`body.p`" in str(info.value) and "Hint:" in str(info.value)
    assert 0.3 < info.value.t < 0.31
    res = simulate(net, (0.0, 1.0), net.initial_state(), throw=False)
    assert res.status == -1 and not res.success and "nan" in res.message


def test_solver_failure_message():
    """Oracle: STYLE.md §5 message shape for a step-size failure."""
    net = blowup_mass()
    with pytest.raises(SimulationError) as info:
        simulate(net, (0.0, 2.0), net.initial_state(), method="Radau", max_penetration=None)
    msg = str(info.value)
    assert msg.startswith("integration failed at t = ")
    assert "in mode 'separated' (Radau: step size below float spacing)" in msg
    assert "largest state entry `body.z`" in msg and "Hint: lower `max_step`" in msg
    assert info.value.hint.startswith("lower `max_step`")


@pytest.mark.slow
def test_on_a_real_built_network():
    """Oracle: PHYSICS.md §6 ledger identity on the network of the default pressing scenario (bundled
    arm, lying human, Hunt–Crossley contact with friction, controller A), 2 s: the first make and the
    ledger; the fast path's power vector matches network.evaluate line by line."""
    from phmassage.simulate.plant import Plant
    from phmassage.tasks.scenarios import build_scenario

    sc = build_scenario("lying", "pressing", duration=2.0)
    net = sc.network
    mode0 = net.initial_mode(sc.x0, 0.0)
    res = simulate(net, sc.t_span, sc.x0, mode0=mode0, rtol=1e-8, atol=1e-10, max_step=0.01, n_points=201)
    assert res.success, res.message
    assert res.events and res.events[0].guard == "contact.make"
    assert res.state("arm.q").shape == (res.t.size, 4)
    assert res.ledger.residual_rel < 1e-6, res.ledger.report()
    for e in res.events:
        assert abs(e.mismatch) < 1e-9 * max(1.0, abs(e.storage_before))
    # label order of Network.rhs_and_powers == evaluate()'s dictionaries
    k = res.t.size // 2
    x, mode = res.x[k], tuple(res.mode[k])
    plant = Plant(net, mode)
    xdot, p = plant.powers(res.t[k], x, mode)
    ev = net.evaluate(res.t[k], x, mode)
    fields = {"dissipated": ev.dissipated, "time": ev.time_power, "nonpassive": ev.nonpassive}
    fields["supplied"] = ev.supplied
    for label, value in zip(plant.labels, p):
        kind, name = label.split(".", 1)
        assert value == pytest.approx(fields[kind][name], rel=1e-12, abs=1e-12), label
    np.testing.assert_allclose(xdot, ev.xdot, rtol=1e-12, atol=1e-12)
