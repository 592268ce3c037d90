"""Dotted overrides: parsing, validation naming the dotted parameter, close matches."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from phmassage._validation import require_positive
from phmassage.errors import ParameterError
from phmassage.tasks.config import apply_overrides, parameter_names, parse_assignment, parse_value


@dataclass(frozen=True)
class _Tissue:
    stiffness: float = 5e3
    exponent: float = 1.5

    def __post_init__(self):
        require_positive("stiffness", self.stiffness)


@dataclass(frozen=True)
class _Arm:
    gains: np.ndarray = None

    def __post_init__(self):
        if self.gains is not None:
            require_positive("gains", self.gains)


CONFIG = {"tissue": _Tissue(), "arm": _Arm(np.array([1.0, 2.0]))}


def test_parse():
    assert parse_value("6e3") == 6000.0 and parse_value("3") == 3 and parse_value("true") is True
    np.testing.assert_array_equal(parse_value("1,2"), [1.0, 2.0])
    assert parse_assignment("tissue.stiffness=7e3") == ("tissue.stiffness", 7000.0)
    with pytest.raises(ParameterError, match="name=value"):
        parse_assignment("tissue.stiffness")


def test_apply_and_original_untouched():
    new = apply_overrides(CONFIG, [("tissue.stiffness", 7e3), ("arm.gains", 3.0)])
    assert new["tissue"].stiffness == 7e3 and CONFIG["tissue"].stiffness == 5e3
    np.testing.assert_array_equal(new["arm"].gains, [3.0, 3.0])
    assert "tissue.exponent" in parameter_names(CONFIG)


def test_errors_name_the_dotted_parameter():
    with pytest.raises(ParameterError, match="`tissue.stiffness`"):
        apply_overrides(CONFIG, {"tissue.stiffness": -1})
    with pytest.raises(ParameterError, match="Close matches: tissue.stiffness"):
        apply_overrides(CONFIG, {"tissue.stifness": 1.0})


def test_overrides_as_name_value_texts_equal_pairs():
    """``"name=value"`` texts are parsed as ``--set`` parses them: the same configuration as pairs
    (oracle: apply_overrides with the pairs)."""
    from phmassage.tasks.config import apply_overrides
    from phmassage.tasks.scenarios import scenario_config

    base = scenario_config("lying", "pressing")
    as_text = apply_overrides(base, ["tissue.stiffness=6000", "sim.duration=2.5"])
    as_pairs = apply_overrides(base, [("tissue.stiffness", 6000.0), ("sim.duration", 2.5)])
    assert as_text == as_pairs
    assert as_text["tissue"].stiffness == 6000.0
    assert apply_overrides(base, "sim.duration=2.5")["sim"].duration == 2.5


@pytest.mark.parametrize(
    "overrides, fragment",
    [
        (["sim.duration"], "name=value"),
        ([("sim.duration", 1.0, 2.0)], "(name, value) pairs"),
        ([3.0], "(name, value) pairs"),
        (7, "mapping or an iterable"),
    ],
)
def test_malformed_overrides_are_refused_naming_them(overrides, fragment):
    """An entry that is neither a pair nor a text assignment gives ParameterError naming
    `overrides` (it was a bare unpacking ValueError from inside configure)."""
    from phmassage.errors import ParameterError
    from phmassage.tasks.scenarios import configure

    with pytest.raises(ParameterError, match="overrides") as info:
        configure("lying", "pressing", overrides=overrides)
    assert fragment in str(info.value)


def test_an_error_names_only_the_parameters_at_fault():
    """Oracle: each override replaced alone. `sim.duration` = 2 is valid, so the refusal of
    `sim.rtol` = -1 or `sim.driver` = 'bogus' beside it names that one only; a pair refused only
    together (a tank's initial energy below its new minimum) names both."""
    from phmassage.tasks.scenarios import build_scenario, scenario_config

    for bad, value in (("sim.rtol", -1.0), ("sim.driver", "bogus")):
        with pytest.raises(ParameterError, match=rf"^invalid value for `{bad}`: ") as info:
            build_scenario("lying", "pressing", duration=2.0, overrides=[(bad, value)])
        assert "`sim.duration`" not in str(info.value)
    config = scenario_config("lying", "pressing")
    pair = r"^invalid value for `tank.initial_energy`, `tank.min_energy`: "
    with pytest.raises(ParameterError, match=pair):
        apply_overrides(config, {"tank.initial_energy": 1.0, "tank.min_energy": 2.0, "tank.enabled": True})


@pytest.mark.parametrize(
    ("override", "match"),
    [
        (("arm.head_frame", "abc"), r"^invalid value for `arm.head_frame`: `head_frame` 'abc' is not"),
        (("controller.stiffness", 250.0), r"^invalid value for `controller.stiffness`: .*cannot guarantee"),
        (("human.surface", float("inf")), r"^invalid value for `human.surface`: .*not a known surface"),
    ],
)
def test_build_errors_of_an_override_name_the_dotted_parameter(override, match):
    """Oracle: the message form of apply_overrides (``invalid value for `section.field`: …``) for the
    errors a component raises at build (head frame, contraction check) and a surface that is none."""
    from phmassage.tasks.scenarios import build_scenario

    with pytest.raises(ParameterError, match=match):
        build_scenario("lying", "pressing", duration=0.5, overrides=[override])


@pytest.mark.parametrize(
    "overrides, names",
    [
        ([("sim.method", "RK45"), ("sim.jacobian", "fd")], ("`sim.jacobian`", "`sim.method` = 'RK45'")),
        ([("sim.method", "DOP853"), ("sim.jacobian", "network")], ("`sim.jacobian`", "`sim.method`")),
        ([("sim.method", "CVODE"), ("sim.driver", "solve_ivp")], ("`sim.driver`", "`sim.method` = 'CVODE'")),
    ],
)
def test_sim_overrides_the_method_would_ignore_are_refused_naming_both(overrides, names):
    """Oracle: simulate's own rule (SolverPolicy refuses a jacobian with an explicit method, the
    solve_ivp driver with CVODE): a run or sweep point setting them is refused, naming both; the
    defaults (no jacobian or driver given) go with every method."""
    from phmassage.simulate.policies import SolverPolicy
    from phmassage.tasks.scenarios import scenario_config

    config = scenario_config("lying", "pressing")
    if "CVODE" in dict(overrides).values():
        pytest.importorskip("sksundae")
    with pytest.raises(ParameterError) as info:
        apply_overrides(config, overrides)
    assert all(name in str(info.value) for name in names)
    apply_overrides(config, overrides[:1])  # the method alone, defaults for the rest: accepted
    method, (field, value) = overrides[0][1], (overrides[1][0].split(".")[1], overrides[1][1])
    with pytest.raises(ParameterError, match="has no effect with `method`"):
        SolverPolicy(method=method, **{field: value})
