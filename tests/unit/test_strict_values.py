"""Strict values: numbers never from bools or text, booleans only from their words, vector lengths.

Oracle: the documented rules of :mod:`phmassage._validation` and
:func:`phmassage.tasks.config.coerce_value`; every refusal is a ``ParameterError`` naming the
parameter (the dotted name for overrides).
"""

from __future__ import annotations

import numpy as np
import pytest

from phmassage._validation import (
    as_diagonal,
    as_matrix,
    as_vector,
    require_bool,
    require_finite,
    require_nonnegative,
    require_positive,
)
from phmassage.components.arm import ArmParams
from phmassage.components.human import HumanParams
from phmassage.components.springs import TangentialTissueParams
from phmassage.components.tissue import HuntCrossleyParams
from phmassage.errors import ParameterError
from phmassage.tasks.config import BOOL_WORDS, apply_overrides, coerce_value
from phmassage.tasks.scenarios import SiteParams, TankOption, build_scenario, scenario_config


@pytest.mark.parametrize("bad", [True, False, np.bool_(True), "3", b"3", "abc", None, 1j])
def test_scalars_are_numbers_only(bad):
    for check in (require_finite, require_positive, require_nonnegative):
        with pytest.raises(ParameterError, match="`k`"):
            check("k", bad)


@pytest.mark.parametrize("bad", [[1.0, True], ["1", "2"], np.array([True, False]), [1.0, None], "1,2"])
def test_arrays_are_numbers_only(bad):
    for check in (as_vector, require_positive, as_matrix):
        with pytest.raises(ParameterError, match="`v`"):
            check("v", bad if check is not as_matrix else [bad, bad])
    with pytest.raises(ParameterError, match="`v`"):
        as_diagonal("v", bad, 2)


def test_numbers_still_accepted():
    """Ints, numpy scalars and integer arrays are numbers; values as before."""
    assert require_positive("k", 3) == 3.0 and require_positive("k", np.float32(2.5)) == 2.5
    np.testing.assert_array_equal(as_vector("v", np.array([1, 2])), [1.0, 2.0])
    np.testing.assert_array_equal(as_diagonal("v", 2, 3), [2.0, 2.0, 2.0])
    assert require_bool("b", np.bool_(False)) is False
    with pytest.raises(ParameterError, match="`b` must be true or false"):
        require_bool("b", 1)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (
            lambda: ArmParams(
                stiffness=[400.0, True, 200.0, 200.0], rotor_inertia=[0.3] * 4, joint_damping=[1.0] * 4
            ),
            "`stiffness`",
        ),
        (
            lambda: ArmParams(stiffness=["400"] * 4, rotor_inertia=[0.3] * 4, joint_damping=[1.0] * 4),
            "`stiffness`",
        ),
        (
            lambda: ArmParams(
                stiffness=[400.0] * 4, rotor_inertia=[0.3] * 4, joint_damping=[1.0] * 4, head_radius="0.02"
            ),
            "`head_radius`",
        ),
        (
            lambda: HumanParams(mass=True, stiffness=[1e3] * 3, damping=[1.0] * 3, support_pose=np.eye(4)),
            "`mass`",
        ),
        (
            lambda: HumanParams(mass="30", stiffness=[1e3] * 3, damping=[1.0] * 3, support_pose=np.eye(4)),
            "`mass`",
        ),
        (
            lambda: HumanParams(
                mass=30.0,
                stiffness=[1e3] * 3,
                damping=[1.0] * 3,
                support_pose=np.eye(4),
                rotational_inertia=True,
            ),
            "`rotational_inertia`",
        ),
        (lambda: HuntCrossleyParams(stiffness="5e3"), "`stiffness`"),
        (lambda: HuntCrossleyParams(exponent=True), "`exponent`"),
        (lambda: TangentialTissueParams(friction_coefficient="0.4"), "`friction_coefficient`"),
        (lambda: SiteParams(compensate="disabled"), "`compensate`"),
        (lambda: SiteParams(offset_x="0.1"), "`offset_x`"),
        (lambda: TankOption(enabled=1), "`enabled`"),
    ],
)
def test_records_refuse_bools_and_text(make, match):
    with pytest.raises(ParameterError, match=match):
        make()


@pytest.mark.parametrize(("word", "value"), sorted(BOOL_WORDS.items()))
def test_boolean_words(word, value):
    assert coerce_value("site.compensate", word, True) is value
    assert coerce_value("site.compensate", word.upper(), True) is value


@pytest.mark.parametrize("bad", ["disabled", "2", "1.0", "", 2, 1.0, None])
def test_boolean_refusals_name_the_parameter(bad):
    with pytest.raises(ParameterError, match=r"`site.compensate` must be true or false"):
        coerce_value("site.compensate", bad, True)


@pytest.mark.parametrize("bad", ["true", "yes", "abc", True, None, [1.0, 2.0], "1,2"])
def test_numbers_never_from_words_or_bools(bad):
    with pytest.raises(ParameterError, match="`human.mass`"):
        coerce_value("human.mass", bad, 30.0)


def test_vectors_have_the_length_of_their_parameter():
    np.testing.assert_array_equal(coerce_value("arm.stiffness", "7", np.ones(4)), [7.0] * 4)
    np.testing.assert_array_equal(coerce_value("arm.stiffness", "1,2,3,4", np.ones(4)), [1, 2, 3, 4])
    for bad, match in (
        ("1,2,3", "4 entries"),
        ([1.0, 2.0], "4 entries"),
        ("1,x,3,4", "number"),
        ([1, True, 3, 4], "number"),
    ):
        with pytest.raises(ParameterError, match=f"`arm.stiffness`.*{match}"):
            coerce_value("arm.stiffness", bad, np.ones(4))
    pose = coerce_value("human.support_pose", ",".join(str(v) for v in np.eye(4).ravel()), np.eye(4))
    np.testing.assert_array_equal(pose, np.eye(4))


def test_issue_examples_through_build_scenario():
    """The issue's examples: each refused with a message naming the dotted parameter."""
    for overrides, match in (
        ({"site.compensate": "disabled"}, "`site.compensate` must be true or false"),
        ({"human.mass": True}, "`human.mass` must be a number"),
        ({"arm.stiffness": "1,2,3"}, "`arm.stiffness` must have 4 entries"),
        ({"arm.stiffness": [400.0, 400.0, 200.0, True]}, "`arm.stiffness`"),
        ({"tank.enabled": "maybe"}, "`tank.enabled`"),
        ({"sim.method": 3}, "`sim.method` must be text"),
    ):
        with pytest.raises(ParameterError, match=match):
            build_scenario("lying", "pressing", overrides=overrides)


def test_repeated_name_and_duration_given_twice():
    config = scenario_config("lying", "pressing")
    with pytest.raises(ParameterError, match=r"`human.mass` is set twice \(30 and 40\)"):
        apply_overrides(config, [("human.mass", 30), ("human.mass", 40)])
    with pytest.raises(ParameterError, match="given twice"):
        build_scenario("lying", "pressing", duration=1.0, overrides={"sim.duration": 2.0})


def test_valid_overrides_give_the_same_records():
    """Typed coercion changes nothing for valid values: same records as the constructors give."""
    config = scenario_config("lying", "pressing")
    new = apply_overrides(
        config, {"tissue.stiffness": "6e3", "site.compensate": "off", "controller.stiffness": 100}
    )
    assert new["tissue"] == HuntCrossleyParams(stiffness=6e3)
    assert new["site"].compensate is False
    np.testing.assert_array_equal(new["controller"].stiffness, [100.0] * 4)
