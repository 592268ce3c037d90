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
    # the value the check reads: the margin's minimum over t, 0 at t0 for a robot that dissipates
    assert _check(a, "robot_passivity_margin_J")["value"] == pytest.approx(0.0, abs=1e-9)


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


def test_the_report_says_which_samples_its_force_statistics_cover(run):
    """Oracle: the samples at or after the ramp (t ≥ ramp_time) of the 1.5-s run's 0.01-s grid,
    counted here; fewer than plausibility.MIN_SAMPLES of them leave the force targets unassessed,
    a run that ends before the ramp falls back to the whole run and says so."""
    from phmassage.tasks.plausibility import MIN_SAMPLES

    sc, res = run
    t = np.asarray(res.t)
    full = analyze(sc, res)
    w = full.report_dict()["metrics_window"]
    assert w["after_ramp"] and w["assessed"] and w["n_samples"] == int(np.sum(t >= 1.0)) >= MIN_SAMPLES
    assert "(after the 1.00 s ramp)" in full.summary_text()
    assert "not assessed" not in full.summary_text() + full.markdown()

    before = analyze(sc, res, ramp_time=2.0)  # the run ends before this ramp
    w = before.report_dict()["metrics_window"]
    assert not w["after_ramp"] and not w["assessed"] and w["n_samples"] == t.size
    assert before.metrics["peak_normal_force_N"] == pytest.approx(float(np.max(before.normal_force)))
    assert "(whole run: it ends before the 2.00 s ramp)" in before.summary_text()
    assert "## Contact force (whole run: it ends before the 2.00 s ramp)" in before.markdown()

    few = analyze(sc, res, ramp_time=1.45)
    n = few.metrics["metrics_window"]["n_samples"]
    assert n == int(np.sum(t >= 1.45)) and 1 < n < MIN_SAMPLES
    assert f"after the 1.45 s ramp: only {n} samples" in few.summary_text()
    for a in (before, few):
        for name in ("peak_normal_force_N", "positive_force_fraction"):
            e = _check(a, name)
            assert e["assessed"] is False and e["passed"] is False
            assert f"[not assessed] {name}" in a.summary_text()
            assert f"| {name} | {e['value']:.3e} | {e['criterion']} | not assessed |" in a.markdown()
    assert "assessed" not in _check(full, "peak_normal_force_N")  # assessed rows keep their keys
