"""The rigid-link Pinocchio model of a flexible-joint arm: loading and validation (docs/physics.md §2).

The model is a parameter of the arm (constant, shared): loaded from a URDF, the bundled 4-DOF arm
(``data/arm4.urdf``, docs/physics.md §9.1) or a robot of ``example-robot-data``, and checked to be a
fixed-base chain of revolute joints (nq = nv = n) with the head frame among its frames.
"""

from __future__ import annotations

import difflib
from dataclasses import replace
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from ...errors import ParameterError
from .params import BUNDLED_URDF, ArmParams

__all__ = [
    "bundled_model",
    "check_inertias",
    "check_model",
    "head_frame_id",
    "load_example_robot",
    "load_urdf",
]

REVOLUTE_JOINTS = frozenset({"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"})

# Defaults for robots of example-robot-data: head frame, and the joints kept (None = all).
_ROBOT_DEFAULTS = {
    "ur5": ("tool0", None),
    "ur5_limited": ("tool0", None),
    "ur3": ("tool0", None),
    "ur10": ("tool0", None),
    "panda": ("panda_hand_tcp", tuple(f"panda_joint{i}" for i in range(1, 8))),
    "panda_collision": ("panda_hand_tcp", tuple(f"panda_joint{i}" for i in range(1, 8))),
}


def check_model(model, what: str = "`model`") -> None:
    """Refuse a model that is not a fixed-base chain of revolute joints with nq = nv (docs/physics.md §2).

    Raises
    ------
    ParameterError
        Not a ``pinocchio.Model``, no joints, a joint that is not revolute (named, with a hint),
        or a body whose inertia is not a rigid body's (:func:`check_inertias`).
    """
    if not isinstance(model, pin.Model):
        raise ParameterError(f"`model` must be a pinocchio.Model; got {type(model).__name__}.")
    if model.nv == 0:
        raise ParameterError(f"{what} has no joints.")
    bad = [
        f"{model.names[i]} ({model.joints[i].shortname()})"
        for i in range(1, model.njoints)
        if model.joints[i].shortname() not in REVOLUTE_JOINTS
    ]
    if model.nq != model.nv or bad:
        raise ParameterError(
            f"{what} must have revolute joints only with nq = nv (a flexible-joint arm); got nq = "
            f"{model.nq}, nv = {model.nv}, non-revolute joints: {', '.join(bad) or 'none'}. Hint: lock "
            f"them with `joints=` (from_example_robot_data) or pin.buildReducedModel."
        )
    check_inertias(model, what)


def check_inertias(model, what: str = "`model`") -> None:
    """Refuse a model whose link inertias are not those of rigid bodies.

    Every joint's body (its links merged by Pinocchio) must have a positive, finite mass, a
    finite centre of mass and a symmetric positive-definite rotational inertia about it; a
    negative or NaN mass read from a URDF would otherwise surface later as a mass matrix that is
    not positive definite, blamed on something else.

    Raises
    ------
    ParameterError
        Naming the joint and its link, what is wrong and by how much.
    """
    for i in range(1, model.njoints):
        body = model.inertias[i]
        links = [f.name for f in model.frames if f.parentJoint == i and f.type == pin.FrameType.BODY]
        where = f"{what}: the body of joint `{model.names[i]}` (link {', '.join(links) or '?'})"
        mass = float(body.mass)
        if not (np.isfinite(mass) and mass > 0.0):
            raise ParameterError(
                f"{where} has mass {mass!r} kg; a link mass must be positive and finite (a URDF "
                "<inertial> that cannot be parsed, NaN or inf, leaves its link massless)."
            )
        if not np.all(np.isfinite(body.lever)):
            raise ParameterError(f"{where} has a centre of mass {body.lever.tolist()} that is not finite.")
        inertia = np.asarray(body.inertia, dtype=float)
        if not np.all(np.isfinite(inertia)):
            raise ParameterError(f"{where} has a rotational inertia that is not finite.")
        eig = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
        if not eig[0] > 0.0:
            raise ParameterError(
                f"{where} has a rotational inertia that is not positive definite (eigenvalues "
                f"{', '.join(f'{e:.3g}' for e in eig)} kg·m²)."
            )


def head_frame_id(model, params: ArmParams) -> int:
    """The id of ``params.head_frame`` in `model`, after checking the joint count matches.

    Raises
    ------
    ParameterError
        ``params.n_joints`` is not the model's nv, or the frame is unknown (with close matches).
    """
    n = int(model.nv)
    if params.n_joints != n:
        raise ParameterError(
            f"`params` has {params.n_joints} joints (length of `stiffness`) but the model has {n}."
        )
    if not model.existFrame(params.head_frame):
        names = [f.name for f in model.frames]
        close = difflib.get_close_matches(params.head_frame, names, n=3)
        hint = f" Close matches: {', '.join(repr(c) for c in close)}." if close else ""
        raise ParameterError(f"`head_frame` {params.head_frame!r} is not a frame of the model.{hint}")
    return int(model.getFrameId(params.head_frame))


def load_urdf(path):
    """A fixed-base ``pinocchio.Model`` from the URDF file `path`.

    Raises
    ------
    ParameterError
        `path` is not a file, or Pinocchio cannot parse it.
    """
    p = Path(path)
    if not p.is_file():
        raise ParameterError(f"`path` must be an existing URDF file; got {str(path)!r}.")
    try:
        model = pin.buildModelFromUrdf(str(p))
    except (RuntimeError, ValueError) as exc:
        raise ParameterError(f"`path` {str(path)!r} could not be parsed as URDF: {exc}") from exc
    check_inertias(model, f"the URDF {str(path)!r}")
    return model


def bundled_model():
    """The model of our 4-DOF anthropomorphic arm (``data/arm4.urdf``, docs/physics.md §9.1)."""
    with resources.as_file(resources.files("phmassage") / "data" / BUNDLED_URDF) as path:
        return load_urdf(path)


def _broadcast(value, n: int):
    arr = np.asarray(value, dtype=float)
    return np.full(n, float(arr)) if arr.ndim == 0 else arr


def load_example_robot(
    name: str,
    params: ArmParams | None,
    *,
    joints,
    head_frame: str | None,
    stiffness,
    rotor_inertia,
    joint_damping,
    motor_friction,
    head_radius: float,
):
    """``(model, params)`` of a robot of ``example-robot-data`` (see
    ``FlexibleJointArm.from_example_robot_data`` for the arguments).

    Joints not in `joints` are locked at the neutral configuration (``pin.buildReducedModel``);
    `params` None is built from the scalar-or-vector keywords.
    """
    try:
        import example_robot_data as erd
        from example_robot_data.robots_loader import ROBOTS
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ModuleNotFoundError(
            "FlexibleJointArm.from_example_robot_data needs `example_robot_data`: install the "
            "`robots` extra, `pip install 'phmassage[robots]'` (example-robot-data-loaders)."
        ) from exc
    if not isinstance(name, str) or name not in ROBOTS:
        close = difflib.get_close_matches(str(name), list(ROBOTS), n=4)
        hint = f" Close matches: {', '.join(repr(c) for c in close)}." if close else ""
        raise ParameterError(f"`name` {name!r} is not a robot of example-robot-data.{hint}")
    default_frame, default_joints = _ROBOT_DEFAULTS.get(name, (None, None))
    model = erd.load(name).model
    keep = default_joints if joints is None else tuple(joints)
    if keep is not None:
        unknown = [j for j in keep if not model.existJointName(j)]
        if unknown:
            known = [model.names[i] for i in range(1, model.njoints)]
            raise ParameterError(f"`joints` {unknown} are not joints of {name!r}; it has {known}.")
        lock = [i for i in range(1, model.njoints) if model.names[i] not in keep]
        if lock:
            model = pin.buildReducedModel(model, lock, pin.neutral(model))
    check_model(model, what=f"robot {name!r}")
    if params is None:
        n = int(model.nv)
        params = ArmParams(
            stiffness=_broadcast(stiffness, n),
            rotor_inertia=_broadcast(rotor_inertia, n),
            joint_damping=_broadcast(joint_damping, n),
            motor_friction=_broadcast(motor_friction, n),
            head_frame=head_frame or default_frame or model.frames[len(model.frames) - 1].name,
            head_radius=head_radius,
        )
    elif head_frame is not None:
        params = replace(params, head_frame=head_frame)
    return model, params
