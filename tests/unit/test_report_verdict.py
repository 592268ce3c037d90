"""The report's verdict follows from the lines it prints.

Oracle: the verdict is "yes" exactly when no deciding check shows FAIL; the task targets (which
do not decide it) are printed apart as met / not met / not assessed, never as FAIL beside a "yes".
"""

from __future__ import annotations

import copy

import pytest

from phmassage.tasks.report import analyze
from phmassage.tasks.run import simulate_scenario
from phmassage.tasks.scenarios import build_scenario


@pytest.fixture(scope="module")
def analysis():
    """0.3 s of pressing: before the first touch and the end of the ramp, so the force targets are
    not assessed (no sample after the ramp)."""
    built = build_scenario("lying", "pressing", duration=0.3)
    a = analyze(built, simulate_scenario(built))
    a.metrics["wall_time_s"], a.metrics["wall_over_sim"] = 0.0, 0.0
    return a


def _consistent(a):
    text, md = a.summary_text(), a.markdown()
    verdict_yes = "coupled stable: yes" in text
    assert verdict_yes == a.coupled_stable
    assert ("[FAIL]" in text) == (not verdict_yes)
    assert ("**fail**" in md) == (not verdict_yes)
    return text, md


def test_unmet_targets_are_informative_beside_yes(analysis):
    assert analysis.coupled_stable
    assert any(not e["passed"] for e in analysis.evidence)  # targets not assessed in 0.3 s
    text, md = _consistent(analysis)
    assert "[not assessed] peak_normal_force_N" in text and "task targets (informative" in text
    assert "| peak_normal_force_N |" in md.split("## Task targets")[1]


def test_a_failed_deciding_check_says_no_and_fail(analysis):
    a = copy.copy(analysis)
    a.evidence = [dict(e) for e in analysis.evidence]
    next(e for e in a.evidence if e["check"] == "storage_excess_J")["passed"] = False
    assert not a.coupled_stable
    text, _ = _consistent(a)
    assert "coupled stable: NO" in text and "[FAIL] storage_excess_J" in text


def test_books_that_do_not_close_say_not_certified_rather_than_unstable():
    """Oracle: the ledger identity (docs/physics.md §6). At rtol 1e-4 the residual is ~6e-5 of the
    dissipated energy, far above the books' 1e-6, so the verdict is NO and it says why (the
    integration, not the coupled system); at the scenario's rtol the books close."""
    loose = build_scenario("lying", "pressing", duration=0.6, overrides=["sim.rtol=1e-4", "sim.atol=1e-6"])
    a = analyze(loose, simulate_scenario(loose))
    assert a.ledger.residual_rel > 1e-5
    assert not a.books_close and not a.coupled_stable
    assert a.report_dict()["books_close"] is False
    assert "the books did not close: tighten `sim.rtol`" in a.summary_text()
    assert "The books did not close" in a.markdown()
    _consistent(a)


def test_books_close_at_the_scenario_tolerances(analysis):
    assert analysis.books_close and analysis.report_dict()["books_close"] is True
    assert "did not close" not in analysis.summary_text() and "did not close" not in analysis.markdown()
