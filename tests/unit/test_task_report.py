"""The coupled-stability evidence can fail: tampered books flip the verdict."""

from __future__ import annotations

import numpy as np
import pytest
from tests.helpers import REPORT_KEYS

from phmassage.tasks.report import analyze
from phmassage.tasks.run import simulate_scenario
from phmassage.tasks.scenarios import build_scenario


@pytest.fixture(scope="module")
def run():
    sc = build_scenario("lying", "pressing", duration=1.5)
    return sc, simulate_scenario(sc)


def _check(analysis, name):
    return next(e for e in analysis.evidence if e["check"] == name)


def test_untouched_run_is_coupled_stable(run):
    sc, res = run
    a = analyze(sc, res)
    assert a.coupled_stable
    assert _check(a, "robot_passivity_margin_J")["value"] > 0.0  # the robot dissipated energy


def test_negative_dissipation_and_robot_generation_are_caught(run):
    sc, res = run
    line = res.ledger._lines["dissipated.controller"]
    saved = line.copy()
    try:
        # pretend the controller generated energy: its cumulative "dissipation" decreases
        line[:] = -np.linspace(0.0, 1.0, line.size)
        a = analyze(sc, res)
        assert not _check(a, "min_dissipation_step_J")["passed"]
        assert not _check(a, "robot_passivity_margin_J")["passed"]
        assert not _check(a, "ledger_residual_vs_energy_moved")["passed"]  # the books no longer close
        assert not a.coupled_stable
    finally:
        line[:] = saved


def test_report_json_has_the_required_keys(run):
    sc, res = run
    d = analyze(sc, res).report_dict()
    for key in REPORT_KEYS:
        assert key in d
