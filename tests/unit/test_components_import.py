"""Importing ``phmassage.components`` and its light modules does not load Pinocchio (PEP 562 names).

Oracle: ``sys.modules`` of a fresh interpreter (a subprocess, so that this test session's imports
do not count) after the import; then the lazy names resolve to the arm package's objects.
"""

from __future__ import annotations

import pytest
from tests.helpers import run_python


@pytest.mark.parametrize(
    "statement",
    [
        "import phmassage.components.linear",
        "import phmassage.components",
        "from phmassage.components import Mass, HumanBody, human_body, HuntCrossleyContact",
    ],
)
def test_light_imports_do_not_load_pinocchio(statement):
    code = f"import sys\n{statement}\nprint('pinocchio' in sys.modules)"
    assert run_python(code) == "False"


def test_lazy_names_are_the_arm_and_controller_objects():
    code = (
        "import sys, phmassage.components as c\n"
        "from phmassage.components.arm import ArmParams, FlexibleJointArm\n"
        "from phmassage.components.controller import ImpedanceController, TankParams\n"
        "print(c.FlexibleJointArm is FlexibleJointArm, c.ArmParams is ArmParams,\n"
        "      c.ImpedanceController is ImpedanceController, c.TankParams is TankParams,\n"
        "      set(c.__all__) <= set(dir(c)), 'pinocchio' in sys.modules)"
    )
    assert run_python(code) == "True True True True True True"


def test_unknown_name_raises_attribute_error():
    import phmassage.components as c

    with pytest.raises(AttributeError, match="no attribute 'NoSuchComponent'"):
        c.NoSuchComponent  # noqa: B018
