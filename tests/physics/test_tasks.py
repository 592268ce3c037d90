"""Acceptance of the massage tasks: all six task × scenario runs with default parameters.

Oracles: the ledger identity of PHYSICS.md §6 (residual ≤ 1e-6 of the energy dissipated), the
force window of PHYSICS.md §9.5 (target 20 N, range 10–40 N), and positivity of the normal
force after the ramp-in (all three motions keep a downward command, paper §VII).
"""

from __future__ import annotations

import pytest

from phmassage.tasks.report import analyze
from phmassage.tasks.run import simulate_scenario
from phmassage.tasks.scenarios import SCENARIOS, build_scenario

TASKS = ("pressing", "kneading", "plucking")


@pytest.mark.slow
@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("task", TASKS)
def test_default_run(task, scenario):
    sc = build_scenario(scenario, task)  # default parameters, default duration (10 s)
    result = simulate_scenario(sc)
    a = analyze(sc, result)
    m = a.metrics
    assert result.status == 0, result.message
    assert m["duration_s"] == pytest.approx(sc.config["sim"].duration)
    assert m["positive_force_fraction"] >= 0.95
    assert 10.0 <= m["peak_normal_force_N"] <= 40.0
    assert m["ledger_residual_rel"] <= 1e-6
    assert a.coupled_stable, a.summary_text()
    result.ledger.check(rel=1e-6)
