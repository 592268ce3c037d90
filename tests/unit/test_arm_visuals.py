"""What an arm looks like (components/arm/visuals.py): URDF primitives, stand-ins, frame poses."""

from __future__ import annotations

import numpy as np
import pytest
from tests.helpers import assert_close

from phmassage.components.arm import FlexibleJointArm
from phmassage.components.arm.visuals import (
    arm_visuals,
    bundled_urdf,
    default_urdf,
    frame_poses,
    urdf_visuals,
)
from phmassage.errors import ParameterError


def test_bundled_arm_is_drawn_from_its_urdf_cylinders(arm):
    """Oracle: data/arm4.urdf's comments and data/README.md (cylinders of the inertia model; the
    head housing ends at the sphere centre, 0.36 m from the elbow)."""
    shapes = arm_visuals(arm)
    assert not any(s.is_standin for s in shapes)
    by_link = {s.link: s for s in shapes}
    assert by_link["upper_arm_link"].size == (0.04, 0.30)
    assert by_link["forearm_link"].size == (0.03, 0.28)
    assert_close(by_link["forearm_link"].placement[:3, 3], [0.14, 0.0, 0.0], atol=1e-15)
    # the cylinder axis (placement z) runs along the link's x axis
    assert_close(by_link["upper_arm_link"].placement[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)
    housing = by_link["head_link"]
    tip = housing.placement[:3, 3] + housing.placement[:3, 2] * housing.size[1] / 2.0
    assert_close(tip, [0.08, 0.0, 0.0], atol=1e-12)  # massage_head is 0.08 m along head_link


def test_urdf_roll_pitch_yaw_is_fixed_axis_zyx():
    """Oracle: URDF's rpy = R_z(y) R_y(p) R_x(r); here rpy = (π/2, 0, 0) maps z to −y."""
    v = urdf_visuals(bundled_urdf())["shoulder_pitch_link"][0]
    assert_close(v.placement[:3, :3] @ [0.0, 0.0, 1.0], [0.0, -1.0, 0.0], atol=1e-12)
    assert v.color == (0.35, 0.38, 0.44, 1.0)  # the robot-level material named in the visual


def test_frame_poses_match_the_arms_own_kinematics(arm, rng):
    """Oracle: FlexibleJointArm.head_pose (the contact's head pose) at random configurations."""
    q = rng.uniform(-1.0, 1.0, size=(5, 4))
    T = frame_poses(arm, q, ["massage_head", "forearm_link"])
    for i in range(5):
        assert_close(T[i, 0], arm.head_pose(q[i]), atol=1e-12)
    # the forearm link frame sits 0.36 m behind the head along its own x axis
    assert_close(T[:, 0, :3, 3] - T[:, 1, :3, 3], 0.36 * T[:, 1, :3, 0], atol=1e-12)


def test_a_urdf_without_visuals_is_drawn_as_capsules_between_joints(arm, tmp_path):
    """Oracle: the joint placements of data/README.md: shoulder → elbow 0.30 m; elbow → head centre
    0.36 m less the stand-in radius (the cap ends at the head centre); J2/J3 coincide: a sphere."""
    text = bundled_urdf().read_text()
    bare = tmp_path / "bare.urdf"
    start, end = "<visual>", "</visual>"
    while start in text:
        i = text.index(start)
        text = text[:i] + text[text.index(end, i) + len(end) :]
    bare.write_text(text)
    shapes = arm_visuals(arm, bare, standin_radius=0.03)
    assert all(s.is_standin for s in shapes)
    by_joint = {s.link: s for s in shapes}
    assert set(by_joint) == {"shoulder_yaw", "shoulder_pitch", "upper_arm_roll", "elbow_pitch"}
    assert by_joint["shoulder_yaw"].kind == "capsule" and by_joint["shoulder_yaw"].size == (0.03, 0.08)
    assert by_joint["shoulder_pitch"].kind == "sphere"  # its child J3 sits on its axis
    assert by_joint["upper_arm_roll"].size == pytest.approx((0.03, 0.30))
    assert by_joint["elbow_pitch"].size == pytest.approx((0.03, 0.36 - 0.03))


def test_example_robot_meshes_get_stand_ins():
    """Oracle: UR5's URDF has mesh visuals only, so every joint (and the base) gets a capsule whose
    length is the distance to its child joint (UR5 upper arm: 0.425 m along z, 0.1197 m aside)."""
    pytest.importorskip("example_robot_data")
    ur5 = FlexibleJointArm.from_example_robot_data("ur5")
    assert default_urdf(ur5).name == "ur5_robot.urdf"
    shapes = arm_visuals(ur5)
    assert all(s.is_standin and s.kind == "capsule" for s in shapes)
    lift = next(s for s in shapes if s.link == "shoulder_lift_joint")
    assert lift.size[1] == pytest.approx(np.hypot(0.425, 0.1197), abs=1e-9)


def test_errors_name_the_argument(arm, tmp_path):
    with pytest.raises(ParameterError, match="`urdf`"):
        arm_visuals(arm, tmp_path / "missing.urdf")
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot><link")
    with pytest.raises(ParameterError, match="`urdf`"):
        arm_visuals(arm, broken)
    with pytest.raises(ParameterError, match="`standin_radius`"):
        arm_visuals(arm, standin_radius=0.0)
    with pytest.raises(ParameterError, match="`q`"):
        frame_poses(arm, np.zeros(4), ["massage_head"])
    with pytest.raises(ParameterError, match="`frames`"):
        frame_poses(arm, np.zeros((1, 4)), ["elbow"])
