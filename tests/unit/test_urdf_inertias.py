"""URDF inertias checked at load: positive finite masses, positive-definite inertia tensors.

Oracle: the bundled URDF with one value changed; the refusal names the file, the joint and the
link, and says what is wrong; the unchanged file still loads.
"""

from __future__ import annotations

from importlib import resources

import pytest

from phmassage.components.arm import ArmParams, FlexibleJointArm
from phmassage.errors import ParameterError

URDF = (resources.files("phmassage") / "data" / "arm4.urdf").read_text()
UPPER_ARM_MASS = '<mass value="2.5"/>'
UPPER_ARM_INERTIA = '<inertia ixx="0.002" ixy="0" ixz="0" iyy="0.01975" iyz="0" izz="0.01975"/>'


def _arm(tmp_path, old, new):
    assert old in URDF
    path = tmp_path / "arm.urdf"
    path.write_text(URDF.replace(old, new, 1))
    return FlexibleJointArm.from_urdf(path, ArmParams.default())


def test_unchanged_file_loads(tmp_path):
    assert _arm(tmp_path, UPPER_ARM_MASS, UPPER_ARM_MASS).n_joints == 4


@pytest.mark.parametrize(
    ("new", "match"),
    [
        ('<mass value="-1.0"/>', r"has mass -1.0 kg; a link mass must be positive and finite"),
        # urdfdom drops an <inertial> it cannot parse (NaN, inf): the body is left massless
        ('<mass value="nan"/>', r"has mass 0.0 kg"),
        ('<mass value="0"/>', r"has mass 0.0 kg"),
    ],
)
def test_bad_masses(tmp_path, new, match):
    with pytest.raises(ParameterError, match=match) as info:
        _arm(tmp_path, UPPER_ARM_MASS, new)
    msg = str(info.value)
    assert "arm.urdf" in msg and "joint `" in msg and "(link " in msg and "\n" not in msg


@pytest.mark.parametrize(
    "new",
    [
        UPPER_ARM_INERTIA.replace('ixx="0.002"', 'ixx="-0.002"'),
        UPPER_ARM_INERTIA.replace('ixy="0"', 'ixy="0.5"'),
        UPPER_ARM_INERTIA.replace('izz="0.01975"', 'izz="nan"'),
    ],
)
def test_inertia_tensors_must_be_positive_definite(tmp_path, new):
    with pytest.raises(ParameterError, match=r"rotational inertia that is not (positive definite|finite)"):
        _arm(tmp_path, UPPER_ARM_INERTIA, new)
