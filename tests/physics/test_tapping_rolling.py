"""Acceptance of tapping and rolling (issue 18; docs/physics.md, "Tapping", "Rolling head").

Oracles: the closed-form free impact of PHYSICS.md §12 for the first tap (peak force and
restitution within 20 %), the ledger identity (residual ≤ 1e-7 of the energy dissipated), the
rolling kinematics (slip ratio ≤ 0.05, spin = |v_t|/(r_b − δ)), the ideal constraint's zero work
(constraint energy ≤ 1e-9 of the rolling dissipation), and the compliant model's convergence to
the ideal one as k_t grows (differences shrinking at least tenfold from 1e3 to 1e5 N/m).
Shortened runs (the first tap; one second of rolling after the ramp) to keep the suite's budget.
"""

from __future__ import annotations

import numpy as np
import pytest

from phmassage.tasks.report import analyze
from phmassage.tasks.run import simulate_scenario
from phmassage.tasks.scenarios import build_scenario

ROLL = 2.0  # s: the 1 s ramp and 1 s of rolling (half a stroke)


def _run(task, duration, overrides=()):
    sc = build_scenario("lying", task, duration=duration, overrides=list(overrides))
    res = simulate_scenario(sc)
    return sc, res, analyze(sc, res)


@pytest.mark.slow
def test_tapping_first_tap_matches_the_free_impact():
    sc, res, a = _run("tapping", 1.6)
    taps = a.sections["taps"].data
    assert res.status == 0 and len(taps) >= 1
    first = taps[0]
    assert first["make_time_s"] > 1.0 and first["break_time_s"] > first["make_time_s"]
    assert abs(first["departure_peak_force"]) <= 0.2
    assert abs(first["departure_restitution"]) <= 0.2
    assert res.ledger.residual_max <= 1e-7 * res.ledger.energy_dissipated
    assert a.coupled_stable, a.summary_text()
    report = a.report_dict()
    assert report["taps"][0]["predicted_peak_force_N"] == pytest.approx(first["predicted_peak_force_N"])


@pytest.fixture(scope="module")
def ideal():
    return _run("rolling", ROLL, [("head.rolling", "ideal")])


@pytest.mark.slow
def test_rolling_compliant_rolls():
    sc, res, a = _run("rolling", ROLL)
    fig = a.sections["rolling"].data
    assert fig["distance_rolled_m"] > 0.02
    assert fig["slip_ratio"] <= 0.05
    assert fig["spin_ratio"] == pytest.approx(1.0, abs=0.01)
    assert res.ledger.residual_max <= 1e-7 * res.ledger.energy_dissipated
    assert a.coupled_stable, a.summary_text()


@pytest.mark.slow
def test_rolling_ideal_constraint_does_no_work(ideal):
    sc, res, a = ideal
    fig = a.sections["rolling"].data
    assert fig["model"] == "ideal"
    assert fig["slip_ratio"] <= 1e-8
    assert fig["constraint_energy_rel"] <= 1e-9
    assert res.ledger.residual_max <= 1e-7 * res.ledger.energy_dissipated
    assert a.coupled_stable, a.summary_text()


def _on_grid(res, name, scale=1.0):
    t = res.t
    keep = np.r_[np.diff(t) > 0, True]  # an event time appears twice: keep the later sample
    grid = np.linspace(1.0, ROLL, 101)
    a = res.state(name) * scale
    return np.array([np.interp(grid, t[keep], a[keep][:, j]) for j in range(a.shape[1])]).T


@pytest.mark.slow
def test_compliant_converges_to_ideal(ideal):
    sc_i, res_i, _ = ideal
    inv_i = 1.0 / sc_i.network.components["contact"].ball.inertia
    spin_i, q_i = _on_grid(res_i, "contact.ball", inv_i), _on_grid(res_i, "arm.q")
    diffs = []
    for kt in (1e3, 1e5):
        _, res, _ = _run(
            "rolling",
            ROLL,
            [("friction.tangential_stiffness", kt), ("friction.torsional_stiffness", kt * 1e-4)],
        )
        spin, q = _on_grid(res, "contact.ball", inv_i), _on_grid(res, "arm.q")
        diffs.append((np.max(np.abs(spin - spin_i)), np.max(np.abs(q - q_i))))
    (spin_lo, q_lo), (spin_hi, q_hi) = diffs
    assert spin_hi <= 0.1 * spin_lo and q_hi <= 0.1 * q_lo, diffs
