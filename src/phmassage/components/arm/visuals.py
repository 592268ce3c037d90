"""What an arm looks like, for drawing: URDF visual primitives, stand-ins, frame poses over time.

:func:`arm_visuals` lists the shapes that draw an arm, each fixed to a Pinocchio frame of its model:

* the ``<visual>`` elements of its URDF that are primitives (``box``, ``cylinder``, ``sphere``, and
  ``capsule`` where a URDF has one), at their ``<origin>``, in their ``<material>`` colour;
* a **stand-in** for every joint whose links carry a ``<mesh>`` or no visual at all: a capsule
  from the joint's origin to the origin of each child joint (and, on the last joint, toward the
  head frame, its cap ending at the head centre), or a sphere where they coincide.  Meshes are
  not read, so a robot of example-robot-data (UR5, Panda: meshes only) is drawn as capsules
  along its kinematic chain, which keeps a drawing light and needs no mesh loader.

:func:`frame_poses` gives the world poses of those frames along a joint trajectory (Pinocchio
forward kinematics), so the animation (:mod:`phmassage.animation`) needs no Pinocchio of its own:
Pinocchio is imported only in this package (docs/developer.md, import order).

The URDF of an arm is found by :func:`default_urdf` for the bundled arm (``data/arm4.urdf``, whose
links carry the cylinders of its inertia model as visuals) and for the robots of example-robot-data;
any other URDF is passed by path.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from ...errors import ParameterError
from .params import BUNDLED_URDF

__all__ = [
    "VisualShape",
    "arm_visuals",
    "bundled_urdf",
    "default_urdf",
    "frame_poses",
    "urdf_visuals",
    "PRIMITIVES",
]

#: The shape kinds drawn as they are; every other URDF geometry is replaced by a stand-in.
PRIMITIVES = ("box", "cylinder", "sphere", "capsule")

#: Colour of a stand-in and of a primitive without material, RGBA in [0, 1].
STANDIN_COLOR = (0.74, 0.76, 0.80, 1.0)


@dataclass(frozen=True, eq=False)
class VisualShape:
    """One drawn shape of an arm, fixed to a frame of its Pinocchio model.

    Parameters
    ----------
    frame : str
        Name of the Pinocchio frame the shape moves with.
    kind : {"box", "cylinder", "sphere", "capsule"}
        Shape, centred at the origin of `placement`; cylinders and capsules along its z axis.
    size : tuple of float
        m: box ``(x, y, z)`` edge lengths; cylinder and capsule ``(radius, length)`` (a capsule's
        length between the centres of its caps, as in URDF); sphere ``(radius,)``.
    placement : ndarray, shape (4, 4)
        Pose of the shape in `frame`.
    color : tuple of 4 float
        RGBA in [0, 1].
    is_standin : bool
        True for a stand-in (a mesh or a missing visual), False for a URDF primitive.
    link : str
        The URDF link (or, for a stand-in, the joint) the shape stands for.
    """

    frame: str
    kind: str
    size: tuple
    placement: np.ndarray
    color: tuple = STANDIN_COLOR
    is_standin: bool = False
    link: str = ""


@dataclass(frozen=True, eq=False)
class _UrdfVisual:
    kind: str  # a PRIMITIVES kind, or "mesh" / "unknown"
    size: tuple
    placement: np.ndarray
    color: tuple | None


def _rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = R_z(y) R_y(p) R_x(r)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _floats(text: str | None, n: int, default: float = 0.0) -> tuple:
    values = [float(v) for v in (text or "").split()]
    return tuple(values) if len(values) == n else (default,) * n


def _visual(elem, materials: dict) -> _UrdfVisual:
    origin = elem.find("origin")
    T = np.eye(4)
    if origin is not None:
        T[:3, :3] = _rpy_matrix(*_floats(origin.get("rpy"), 3))
        T[:3, 3] = _floats(origin.get("xyz"), 3)
    geometry = elem.find("geometry")
    kind, size = "unknown", ()
    shape = geometry[0] if geometry is not None and len(geometry) else None
    if shape is not None:
        kind = shape.tag
        if kind == "box":
            size = _floats(shape.get("size"), 3, 0.0)
        elif kind in ("cylinder", "capsule"):
            size = (float(shape.get("radius", 0.0)), float(shape.get("length", 0.0)))
        elif kind == "sphere":
            size = (float(shape.get("radius", 0.0)),)
    color = None
    material = elem.find("material")
    if material is not None:
        rgba = material.find("color")
        color = _floats(rgba.get("rgba"), 4, 1.0) if rgba is not None else materials.get(material.get("name"))
    return _UrdfVisual(kind, size, T, color)


def urdf_visuals(path) -> dict[str, list]:
    """The ``<visual>`` elements of a URDF file, per link name (origin, geometry, material colour).

    Raises
    ------
    ParameterError
        `path` is not a readable XML file.

    Examples
    --------
    >>> path = bundled_urdf()
    >>> v = urdf_visuals(path)["upper_arm_link"][0]
    >>> v.kind, v.size, v.placement[:3, 3].tolist()
    ('cylinder', (0.04, 0.3), [0.15, 0.0, 0.0])
    """
    try:
        root = ET.parse(str(path)).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ParameterError(f"`urdf` {str(path)!r} could not be read as URDF: {exc}") from exc
    materials = {}
    for m in root.findall("material"):
        rgba = m.find("color")
        if rgba is not None:
            materials[m.get("name")] = _floats(rgba.get("rgba"), 4, 1.0)
    return {
        link.get("name"): [_visual(v, materials) for v in link.findall("visual")]
        for link in root.findall("link")
    }


def bundled_urdf() -> Path:
    """The path of the bundled arm's URDF (``data/arm4.urdf``)."""
    return Path(str(resources.files("phmassage") / "data" / BUNDLED_URDF))


def default_urdf(arm) -> Path | None:
    """The URDF an arm was most likely loaded from: the bundled one, or an example-robot-data robot's.

    Matched by the Pinocchio model's name (``phmassage_arm4``, or a robot name of example-robot-data
    such as ``ur5``, ``panda``); None when nothing matches or example-robot-data is missing.

    >>> from phmassage.components.arm import FlexibleJointArm
    >>> default_urdf(FlexibleJointArm.bundled()).name
    'arm4.urdf'
    """
    name = arm.model.name
    if name == "phmassage_arm4":
        return bundled_urdf()
    try:
        from example_robot_data.robots_loader import ROBOTS, load
    except ImportError:  # pragma: no cover - depends on the environment
        return None
    if name not in ROBOTS:
        return None
    urdf = getattr(load(name), "urdf", None)
    return Path(urdf) if urdf and Path(urdf).is_file() else None


def _segment(a: np.ndarray, b: np.ndarray, radius: float) -> tuple[str, tuple, np.ndarray]:
    """A capsule from point a to point b (or a sphere at a when they coincide), in one frame."""
    d = b - a
    length = float(np.linalg.norm(d))
    T = np.eye(4)
    T[:3, 3] = (a + b) / 2.0
    if length < 1e-6:
        return "sphere", (radius,), T
    z = d / length
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    return "capsule", (radius, length), T


def _standins(model, joint: int, head_fid: int, radius: float) -> list[VisualShape]:
    """Capsules from joint `joint`'s origin to its children's origins (and the head frame)."""
    ends = [np.asarray(model.jointPlacements[c].translation) for c in range(1, model.njoints)]
    ends = [e for c, e in zip(range(1, model.njoints), ends) if model.parents[c] == joint]
    head = model.frames[head_fid]
    if int(head.parentJoint) == joint:  # end the cap at the head centre, so the head shows
        e = np.asarray(head.placement.translation)
        length = float(np.linalg.norm(e))
        ends.append(e * max(length - radius, 0.0) / length if length > 0.0 else e)
    segments = [_segment(np.zeros(3), e, radius) for e in ends]
    capsules = [s for s in segments if s[0] == "capsule"]
    if not capsules:  # a joint whose children all sit on its axis: a sphere (none for the base)
        if joint == 0:
            return []
        capsules = [("sphere", (radius,), np.eye(4))]
    name = model.names[joint]
    return [VisualShape(name, k, s, T, STANDIN_COLOR, True, name) for k, s, T in capsules]


def arm_visuals(arm, urdf=None, *, standin_radius: float = 0.04) -> tuple[VisualShape, ...]:
    """The shapes that draw `arm`: its URDF primitives, and capsule stand-ins elsewhere.

    Parameters
    ----------
    arm : FlexibleJointArm
    urdf : str, Path or None
        The URDF to read visuals from; None = :func:`default_urdf` (no URDF found: the whole arm
        is drawn as stand-ins).
    standin_radius : float
        Radius of the stand-in capsules, m, > 0.

    Returns
    -------
    tuple of VisualShape
        Primitives first (URDF order), then the stand-ins per joint.  A joint gets a stand-in when
        none of its links has a visual, or any has a mesh (the mesh is not drawn).

    Examples
    --------
    >>> from phmassage.components.arm import FlexibleJointArm
    >>> shapes = arm_visuals(FlexibleJointArm.bundled())
    >>> [s.kind for s in shapes], any(s.is_standin for s in shapes)
    (['cylinder', 'cylinder', 'cylinder', 'cylinder', 'cylinder', 'cylinder'], False)
    """
    if not standin_radius > 0.0:
        raise ParameterError(f"`standin_radius` must be positive, m; got {standin_radius!r}.")
    model = arm.model
    path = default_urdf(arm) if urdf is None else Path(urdf)
    if path is not None and not path.is_file():
        raise ParameterError(f"`urdf` must be an existing URDF file; got {str(urdf)!r}.")
    visuals = urdf_visuals(path) if path is not None else {}
    shapes: list[VisualShape] = []
    drawn: dict[int, bool] = {}  # joint -> every visual of its links a primitive (and at least one)
    for link, items in visuals.items():
        if not items or not model.existFrame(link):
            continue
        frame = model.frames[model.getFrameId(link)]
        joint = int(frame.parentJoint)
        ok = all(v.kind in PRIMITIVES for v in items)
        drawn[joint] = drawn.get(joint, True) and ok
        for v in items:
            if v.kind in PRIMITIVES:
                color = v.color if v.color is not None else STANDIN_COLOR
                shapes.append(VisualShape(link, v.kind, v.size, v.placement, tuple(color), False, link))
    for joint in range(model.njoints):
        if not drawn.get(joint, False):
            shapes.extend(_standins(model, joint, arm.head_frame_id, float(standin_radius)))
    return tuple(shapes)


def frame_poses(arm, q, frames) -> np.ndarray:
    """World poses of the named frames of `arm` along the joint trajectory `q` (forward kinematics).

    Parameters
    ----------
    arm : FlexibleJointArm
    q : array_like, shape (N, n)
        Joint angles, rad, one row per sample.
    frames : sequence of str
        Frame names of ``arm.model``.

    Returns
    -------
    ndarray, shape (N, len(frames), 4, 4)
        ``T_w,frame`` per sample.

    Raises
    ------
    ParameterError
        An unknown frame name, or `q` not of shape (N, n).

    Examples
    --------
    >>> from phmassage.components.arm import FlexibleJointArm
    >>> T = frame_poses(FlexibleJointArm.bundled(), np.zeros((1, 4)), ["massage_head"])
    >>> T[0, 0, :3, 3].tolist()
    [0.66, 0.0, 0.08]
    """
    model = arm.model
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != model.nq:
        raise ParameterError(f"`q` must have shape (N, {model.nq}); got {q.shape}.")
    unknown = [f for f in frames if not model.existFrame(f)]
    if unknown:
        raise ParameterError(f"`frames` {unknown} are not frames of the arm's model.")
    ids = [int(model.getFrameId(f)) for f in frames]
    data = model.createData()
    out = np.empty((q.shape[0], len(ids), 4, 4))
    for i, qi in enumerate(q):
        pin.framesForwardKinematics(model, data, qi)
        for k, fid in enumerate(ids):
            out[i, k] = data.oMf[fid].homogeneous
    return out
