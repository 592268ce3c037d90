"""Plausibility rules: what is refused, what warns, what the flag changes, IK reach messages.

Oracle: the rules and thresholds stated in :mod:`phmassage.tasks.plausibility` (fewest samples,
Nyquist with a margin of 2 against save_dt, max_step and the reference rate, step/memory/reference
limits, physical ranges); every default scenario passes them all (the suite turns warnings
into errors, so a default that warned would fail every test that builds one).
"""

from __future__ import annotations

import re
import warnings

import pytest

from phmassage.errors import ParameterError, PHMassageWarning
from phmassage.tasks.config import apply_overrides
from phmassage.tasks.names import CONTROLLERS, SCENARIOS, TASKS
from phmassage.tasks.plausibility import GOOD_PER_PERIOD, MIN_PER_PERIOD, check_plausibility, enforce
from phmassage.tasks.scenarios import build_scenario, configure, scenario_config


def _findings(overrides, scenario="lying", task="pressing", controller="A"):
    config = apply_overrides(scenario_config(scenario, task), overrides)
    return check_plausibility(config, controller)


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("task", TASKS)
def test_defaults_break_no_rule(scenario, task):
    for controller in CONTROLLERS:
        assert _findings({}, scenario, task, controller) == []


@pytest.mark.parametrize(
    ("overrides", "severity", "names", "match"),
    [
        ({"sim.save_dt": 10.0}, "error", ("sim.save_dt", "sim.duration"), "at least 20"),
        ({"motion.frequency": 1e6}, "error", ("motion.frequency", "sim.save_dt"), "aliases"),
        ({"motion.frequency": 30.0}, "error", ("motion.frequency", "sim.max_step"), "solver steps per cycle"),
        (
            {"motion.frequency": 5.0, "sim.save_dt": 0.05},
            "warning",
            ("motion.frequency", "sim.save_dt"),
            "5 %",
        ),
        (
            {"site.reference_rate": 1.5},
            "error",
            ("motion.frequency", "site.reference_rate"),
            "joint reference",
        ),
        ({"sim.max_step": 1e-8}, "limit", ("sim.max_step", "sim.duration"), "solver steps"),
        ({"sim.save_dt": 1e-7}, "limit", ("sim.duration", "sim.save_dt"), "GiB"),
        ({"sim.duration": 1e9}, "limit", ("sim.max_step", "sim.duration"), "1e\\+11 solver steps"),
        ({"human.mass": 500.0}, "warning", ("human.mass",), r"\[0.5, 150\] kg"),
        ({"tissue.stiffness": 1e8}, "warning", ("tissue.stiffness", "tissue.exponent"), "at 10 mm"),
        ({"controller.stiffness": 1e6}, "warning", ("controller.stiffness",), "physical range"),
        ({"arm.rotor_inertia": 100.0}, "warning", ("arm.rotor_inertia",), "physical range"),
        ({"motion.amplitude": 0.2}, "warning", ("motion.preload", "motion.amplitude"), "deeper than"),
    ],
)
def test_each_rule(overrides, severity, names, match):
    found = [f for f in _findings(overrides) if f.parameters == names]
    assert found, _findings(overrides)
    assert found[0].severity == severity
    assert all(f"`{n}`" in found[0].message for n in names[:1])
    assert re.search(match, found[0].message), found[0].message


@pytest.mark.parametrize(
    ("overrides", "name"),
    [
        ({"friction.force_regularization": 1e300}, "friction.force_regularization"),
        ({"arm.rotor_inertia": [0.3, 0.3, 1e40, 0.1]}, "arm.rotor_inertia"),
        ({"site.offset_x": -1e31}, "site.offset_x"),
    ],
)
def test_numbers_beyond_any_quantity_are_refused(overrides, name):
    """Oracle: the 1 000-example property run, where 1e300 overflowed a square at build time."""
    (first, *_) = _findings(overrides)
    assert first.severity == "error" and first.parameters == (name,) and "would overflow" in first.message


def test_indentation_deeper_than_a_body_is_refused():
    (first, *_) = _findings({"motion.preload": 1e3})
    assert first.severity == "error" and "deeper than a body is thick" in first.message
    with pytest.raises(ParameterError, match="deeper than a body"):
        configure(overrides={"motion.preload": 0.6})


def test_thresholds_are_nyquist_with_margin():
    """4 samples per period is the edge of refusal, 10 the edge of the warning (module docstring)."""
    assert (MIN_PER_PERIOD, GOOD_PER_PERIOD) == (4, 10)
    f = 2.0
    ok = _findings({"motion.frequency": f, "sim.save_dt": 1 / (GOOD_PER_PERIOD * f)})
    assert not [x for x in ok if "sim.save_dt" in x.parameters]
    warn = _findings({"motion.frequency": f, "sim.save_dt": 1 / (MIN_PER_PERIOD * f)})
    assert [x.severity for x in warn if "sim.save_dt" in x.parameters] == ["warning"]
    err = _findings({"motion.frequency": f, "sim.save_dt": 1 / (3 * f)})
    assert [x.severity for x in err if "sim.save_dt" in x.parameters] == ["error"]


def test_enforce_and_the_flag():
    """Errors always raise; limits raise unless allowed (then warn); warnings silenced when allowed."""
    with pytest.raises(ParameterError, match="`sim.save_dt`"):
        configure(overrides={"sim.save_dt": 10.0, "sim.allow_implausible": True})
    with pytest.raises(ParameterError, match=r"`sim.max_step`.*allow_implausible"):
        configure(overrides={"sim.max_step": 1e-8})
    with pytest.warns(PHMassageWarning, match="`sim.max_step`"):
        configure(overrides={"sim.max_step": 1e-8, "sim.allow_implausible": "yes"})
    with pytest.warns(PHMassageWarning, match="`human.mass` = 500 kg"):
        configure(overrides={"human.mass": 500.0})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        configure(overrides={"human.mass": 500.0, "sim.allow_implausible": True})
    with pytest.raises(ParameterError, match=r"also refused: `sim.save_dt`"):
        enforce(_findings({"sim.duration": 1e9}))


def test_unreachable_start_names_the_site_parameters():
    with pytest.raises(ParameterError) as info:
        build_scenario("lying", "pressing", overrides={"site.offset_x": 0.5})
    msg = str(info.value)
    assert "out of the arm's reach" in msg and "0.301 m short" in msg
    for name in ("`site.offset_x` = 0.5 m", "`human.support_pose`", "`arm.head_radius`", "`site.start_gap`"):
        assert name in msg
    assert "\n" not in msg


def test_unreachable_reference_names_the_motion_and_feed_forward():
    with pytest.raises(ParameterError) as info:
        build_scenario("lying", "plucking", overrides={"motion.stroke": 0.9}, duration=2.0)
    msg = str(info.value)
    assert "the head reference at t =" in msg and "`motion.stroke` = 0.9 m" in msg
    assert "`site.compensate=false`" in msg and "\n" not in msg


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_every_task_passes_the_rules_at_its_defaults(task, scenario):
    """Every task's motion record meets the rules' expectations (repetition rate, commanded depth):
    tapping has a rate and a hold depth instead of a frequency and a preload."""
    config = configure(scenario, task)
    assert [f for f in check_plausibility(config, "A") if f.severity == "error"] == []


@pytest.mark.parametrize(("duration", "left"), [(0.5, 0), (1.0, 1), (1.18, 19), (1.19, None)])
def test_too_few_samples_after_the_ramp_warn(duration, left):
    """Oracle: the saved samples at t ≥ site.ramp_time (1 s) of a 0.01-s grid: floor((d − 1)/0.01)
    + 1, none for d < 1; fewer than MIN_SAMPLES (20) is a warning, the run is not refused."""
    found = [f for f in _findings({"sim.duration": duration}) if "after the" in f.message]
    if left is None:
        assert found == []
        return
    assert [(f.severity, f.parameters) for f in found] == [("warning", ("sim.duration", "site.ramp_time"))]
    assert f"leaves {left} saved sample" in found[0].message and "not assess" in found[0].message
    assert ("the whole run" in found[0].message) == (left == 0)
