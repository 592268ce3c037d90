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
