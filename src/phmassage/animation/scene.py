"""The animated scene of a run: meshes fixed to moving frames, and what happens at the contact.

:func:`build_scene` turns a run into an :class:`AnimationScene`: the arm's shapes
(:func:`phmassage.components.arm.visuals.arm_visuals`: URDF primitives, capsule stand-ins for
meshes), the head sphere (radius of the contact interface), the body's surface
(:func:`~phmassage.animation.mesh.surface_mesh`) and, per frame, the world pose of every moving
frame (Pinocchio forward kinematics of the saved ``arm.q``, the body's ``surface_pose`` of the saved
human state), the contact point, the contact force on the head (world axes, N) and the mode.
Both the page (:mod:`~phmassage.animation.page`) and the GIF (:mod:`~phmassage.animation.gif`)
draw this one description.

A run is given as ``(scenario, result)`` (or ``(network, result)`` for any network with one
:class:`~phmassage.components.arm.FlexibleJointArm`, one human body and one
:class:`~phmassage.components.interface.ContactInterface` or ball head
:class:`~phmassage.components.ball.BallContactInterface`), or as the folder ``phmassage run``
wrote (:func:`load_run`: the scenario is rebuilt from ``report.json["run"]``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import ParameterError, ResourceError
from .mesh import TriangleMesh, shape_mesh, sphere, surface_mesh

__all__ = [
    "SceneMesh",
    "AnimationScene",
    "LoadedRun",
    "load_run",
    "build_scene",
    "animated_components",
    "frame_indices",
]

HEAD_COLOR = (0.96, 0.95, 0.92, 1.0)  # the ceramic head
MOUNT_COLOR = (0.45, 0.47, 0.50, 1.0)  # the column under the arm's base
MOUNT_RADIUS = 0.045  # m
BODY_COLOR = (0.91, 0.74, 0.62, 0.85)  # skin, a little transparent: the sunk head shows
PATCH_MARGIN = 0.12  # plane patch beyond the head's path on the surface, m
PATCH_HALF_MIN = 0.15  # smallest half-width of a plane patch, m


@dataclass(frozen=True, eq=False)
class SceneMesh:
    """A mesh fixed to one moving frame (`track`, an index into ``AnimationScene.poses``)."""

    name: str
    mesh: TriangleMesh  # in the track's frame, m
    color: tuple  # RGBA in [0, 1]
    track: int


@dataclass(frozen=True, eq=False)
class AnimationScene:
    """Everything drawn, frame by frame.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Time of each frame, s.
    meshes : tuple of SceneMesh
    track_names : tuple of str
        The moving frames (arm frames, ``"head"``, ``"body"``).
    poses : ndarray, shape (N, K, 4, 4)
        World pose of every track per frame.
    contact_point : ndarray, shape (N, 3)
        The surface point nearest the head centre, world, m (drawn in contact only).
    force : ndarray, shape (N, 3)
        Contact force of the body on the head, world axes, N (zero out of contact).
    in_contact : ndarray of bool, shape (N,)
    normal_force : ndarray, shape (N,)
        f_n, N.
    stride : int
        Every `stride`-th saved sample is a frame (1: every saved sample).
    n_saved : int
        Number of saved samples of the run.
    title : str
    notes : tuple of str
        What the drawing leaves out or replaces (stand-ins), for the page and the report.
    """

    t: np.ndarray
    meshes: tuple
    track_names: tuple
    poses: np.ndarray
    contact_point: np.ndarray
    force: np.ndarray
    in_contact: np.ndarray
    normal_force: np.ndarray
    stride: int = 1
    n_saved: int = 0
    title: str = ""
    notes: tuple = field(default_factory=tuple)

    @property
    def n_frames(self) -> int:
        return int(self.t.size)

    def world_vertices(self, frame: int, mesh: SceneMesh) -> np.ndarray:
        """The vertices of `mesh` in world at `frame`, m."""
        T = self.poses[frame, mesh.track]
        return mesh.mesh.vertices @ T[:3, :3].T + T[:3, 3]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper world corners of everything drawn over the run, m."""
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for frame in sorted({0, self.n_frames // 2, self.n_frames - 1}):
            for m in self.meshes:
                v = self.world_vertices(frame, m)
                lo, hi = np.minimum(lo, v.min(axis=0)), np.maximum(hi, v.max(axis=0))
        return lo, hi


class LoadedRun(NamedTuple):
    """A run folder read back: the rebuilt scenario and the saved result."""

    scenario: object  # phmassage.tasks.scenarios.Scenario
    result: object  # phmassage.simulate.SimulationResult


def load_run(folder) -> LoadedRun:
    """Read a folder written by ``phmassage run``: ``result.npz`` and the scenario it came from.

    Raises
    ------
    ResourceError
        No such folder, or no ``result.npz`` or ``report.json`` in it (``phmassage animate``
        exits with 4, input/output).
    FileFormatError
        A ``report.json`` or ``result.npz`` that is not what it should be (exit 4 as well).
    ParameterError
        The rebuilt scenario's state layout is not the saved one.
    """
    from ..simulate import SimulationResult
    from ..tasks.record import scenario_of_run

    folder = Path(folder)
    npz = folder / "result.npz"
    if not folder.is_dir():
        raise ResourceError(f"`result_dir` {str(folder)!r} cannot be read: no such folder.")
    if not npz.is_file():
        raise ResourceError(
            f"`result_dir` {str(folder)!r} holds no result.npz: not the output folder of `phmassage run`."
        )
    scenario = scenario_of_run(folder)
    result = SimulationResult.load(npz)
    layout = tuple(scenario.network.layout.entries)
    if layout != result.layout:
        raise ParameterError(
            f"`result_dir` {str(folder)!r}: the rebuilt scenario's state layout differs from the saved one."
        )
    return LoadedRun(scenario, result)


def frame_indices(n_saved: int, max_frames: int | None) -> np.ndarray:
    """Every `stride`-th saved sample, and the last one, so that at most `max_frames` remain.

    >>> frame_indices(10, None).tolist()
    [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
    >>> frame_indices(10, 4).tolist()   # stride 3
    [0, 3, 6, 9]
    """
    if max_frames is None or max_frames >= n_saved:
        return np.arange(n_saved)
    if int(max_frames) < 2:
        raise ParameterError(f"`max_frames` must be at least 2; got {max_frames!r}.")
    stride = math.ceil((n_saved - 1) / (int(max_frames) - 1))
    idx = np.arange(0, n_saved, stride)
    return idx if idx[-1] == n_saved - 1 else np.append(idx, n_saved - 1)


def _one(network, kind, what: str) -> str:
    found = [n for n, c in network.components.items() if isinstance(c, kind)]
    if len(found) != 1:
        raise ParameterError(
            f"the run's network must hold exactly one {what} to animate; found {len(found)} "
            f"({', '.join(found) or 'none'})."
        )
    return found[0]


def animated_components(network) -> tuple[str, str, str]:
    """The names of the arm, the human body and the contact interface :func:`build_scene` draws.

    Cheap (the network's components only): :func:`phmassage.tasks.run.run_task` asks it before
    simulating a run it is to animate.

    Raises
    ------
    ParameterError
        Unless the network holds exactly one of each (the contact interface a
        :class:`~phmassage.components.interface.ContactInterface` or a
        :class:`~phmassage.components.ball.BallContactInterface`).
    """
    from ..components.arm import FlexibleJointArm
    from ..components.ball import BallContactInterface
    from ..components.human import AbstractHumanBody
    from ..components.interface import ContactInterface

    contact_kinds = (ContactInterface, BallContactInterface)  # the ball: a sphere of its radius
    return (
        _one(network, FlexibleJointArm, "FlexibleJointArm"),
        _one(network, AbstractHumanBody, "human body"),
        _one(network, contact_kinds, "contact interface (ContactInterface, BallContactInterface)"),
    )


def _network_of(source, result):
    network = getattr(source, "network", None) if hasattr(source, "config") else source
    network = network if network is not None else getattr(result, "network", None)
    if network is None or not hasattr(network, "components"):
        raise ParameterError(
            f"`source` must be a Scenario or a Network (or a run folder); got {type(source).__name__}."
        )
    return network


def _plane_extent(surface_local_head: np.ndarray) -> tuple[float, float, float, float]:
    """The patch of a plane around the head's path (surface-frame x, y), with a margin."""
    lo = surface_local_head[:, :2].min(axis=0) - PATCH_MARGIN
    hi = surface_local_head[:, :2].max(axis=0) + PATCH_MARGIN
    centre, half = (lo + hi) / 2.0, np.maximum((hi - lo) / 2.0, PATCH_HALF_MIN)
    return (centre[0] - half[0], centre[0] + half[0], centre[1] - half[1], centre[1] + half[1])


def _contact_points(surface, T_ws: np.ndarray, centres: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per frame: the surface point nearest the head centre (world) and the centre in surface axes."""
    local = np.einsum("nji,nj->ni", T_ws[:, :3, :3], centres - T_ws[:, :3, 3])
    points = np.array([surface.closest_point(c).point for c in local])
    world = np.einsum("nij,nj->ni", T_ws[:, :3, :3], points) + T_ws[:, :3, 3]
    return world, local


def _mount(meshes, poses0, track: int) -> list:
    """A column from the lowest point of the scene up to the arm's base (the world origin)."""
    lowest = min(
        float((m.mesh.vertices @ poses0[m.track, :3, :3].T)[:, 2].min() + poses0[m.track, 2, 3])
        for m in meshes
    )
    top = -0.01
    if top - lowest < 0.02:
        return []
    T = np.eye(4)
    T[2, 3] = (top + lowest) / 2.0
    return [
        SceneMesh(
            "mount", shape_mesh("cylinder", (MOUNT_RADIUS, top - lowest)).transformed(T), MOUNT_COLOR, track
        )
    ]


def build_scene(
    source,
    result,
    *,
    analysis=None,
    urdf=None,
    max_frames: int | None = None,
    standin_radius: float = 0.04,
    title: str | None = None,
) -> AnimationScene:
    """The :class:`AnimationScene` of a run.

    Parameters
    ----------
    source : Scenario or Network
        What `result` was simulated from.
    result : SimulationResult
    analysis : TaskAnalysis, optional
        Its analysis (:func:`phmassage.tasks.report.analyze`), computed when not given.
    urdf : str or Path, optional
        The URDF of the arm's visual geometry; default the bundled arm's or the example-robot-data
        robot's (:func:`~phmassage.components.arm.visuals.default_urdf`), else stand-ins only.
    max_frames : int, optional
        At most this many frames (every k-th saved sample and the last); default every sample.
    standin_radius : float
        Radius of the capsules standing in for mesh (or missing) link geometry, m.
    title : str, optional
        Default: task, scenario and controller.

    Raises
    ------
    ParameterError
        No single arm, human body or contact interface (a :class:`ContactInterface`, or a
        :class:`~phmassage.components.ball.BallContactInterface` whose ball is drawn as the head
        sphere of its radius) in the network; `result` not of it.
    """
    from ..components.arm.visuals import arm_visuals, frame_poses
    from ..tasks.report import analyze

    network = _network_of(source, result)
    arm_name, human_name, contact_name = animated_components(network)
    arm, human = network.components[arm_name], network.components[human_name]
    contact = network.components[contact_name]
    if tuple(network.layout.entries) != tuple(result.layout):
        raise ParameterError("`result` was not simulated from `source`: the state layouts differ.")
    if analysis is None:
        analysis = analyze(source, result, contact=contact_name)
    idx = frame_indices(result.t.size, max_frames)

    shapes = arm_visuals(arm, urdf, standin_radius=standin_radius)
    head_frame = arm.params.head_frame
    frames = list(dict.fromkeys([s.frame for s in shapes] + [head_frame]))
    q = result.state(f"{arm_name}.q")[idx]
    arm_poses = frame_poses(arm, q, frames)
    x_h = result.x[idx][:, network.component_slice(human_name)]
    T_ws = np.array([human.surface_pose(x) for x in x_h])
    T_head = arm_poses[:, frames.index(head_frame)]
    points, local = _contact_points(contact.surface, T_ws, T_head[:, :3, 3])

    world = np.broadcast_to(np.eye(4), T_ws.shape)
    poses = np.concatenate([arm_poses, T_head[:, None], T_ws[:, None], world[:, None]], axis=1)
    head_track, body_track, world_track = len(frames), len(frames) + 1, len(frames) + 2
    meshes = [
        SceneMesh(f"{s.link}:{s.kind}", shape_mesh(s.kind, s.size).transformed(s.placement), s.color, i)
        for s, i in ((s, frames.index(s.frame)) for s in shapes)
    ]
    meshes.append(SceneMesh("head", sphere(contact.head_radius), HEAD_COLOR, head_track))
    meshes.append(
        SceneMesh("body", surface_mesh(contact.surface, extent=_plane_extent(local)), BODY_COLOR, body_track)
    )
    meshes.extend(_mount(meshes, poses[0], world_track))
    force = np.einsum("nij,nj->ni", T_head[:, :3, :3], analysis.sensor_wrench[idx, :3])
    in_contact = np.asarray(analysis.in_contact, bool)[idx]
    force[~in_contact] = 0.0
    notes = []
    standins = sorted({s.link for s in shapes if s.is_standin})
    if standins:
        notes.append(f"capsules between joint frames stand in for mesh geometry ({len(standins)} joints)")
    if idx.size < result.t.size:
        notes.append(f"decimated: 1 in {int(idx[1] - idx[0])} of the {result.t.size} saved samples")
    if title is None:
        title = f"{analysis.task}, {analysis.scenario}, controller {analysis.controller}"
    return AnimationScene(
        t=np.asarray(result.t, float)[idx],
        meshes=tuple(meshes),
        track_names=(*frames, "head", "body", "world"),
        poses=poses,
        contact_point=points,
        force=force,
        in_contact=in_contact,
        normal_force=np.asarray(analysis.normal_force, float)[idx],
        stride=int(idx[1] - idx[0]) if idx.size > 1 else 1,
        n_saved=int(result.t.size),
        title=title,
        notes=tuple(notes),
    )
