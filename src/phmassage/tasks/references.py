"""Massage reference motions on the body surface (docs/physics.md §9.5).

Each motion is a head-centre trajectory in the *tangent frame* S of the body surface at the
massage site: origin at the surface point, z along the outward normal, x, y tangent. Depths are
measured along −z: a commanded preload ``d0`` puts the sphere's lowest point ``d0`` below the
undeformed surface, so the head centre is commanded at ``z = r_head − depth``. All three motions
keep a downward (into-the-body) command, which is what keeps the normal force positive.

A smooth ramp (quintic smoothstep, C² continuous) blends from the start position (the head at
rest above the surface) into the motion, so the reference starts with zero velocity and
acceleration.

Motions (defaults of docs/physics.md §9.5):

* pressing (an fa): ``z = −d0 − A (1 − cos 2πft)/2``; d0 = 10 mm, A = 10 mm, f = 0.5 Hz.
* kneading (rou fa): a circle of radius r in the tangent plane at constant preload; r = 15 mm,
  f = 1 Hz, d0 = 12 mm.
* plucking (bo fa): ``x = (S/2) sin 2πft`` across the fibres at preload d0; S = 30 mm, f = 0.5 Hz,
  d0 = 15 mm.
* tapping and rolling (the paper's future work): :mod:`phmassage.tasks.tapping` and
  :mod:`phmassage.tasks.rolling`; their strokes begin after the ramp-in.

These d0 are the records' defaults. A scenario run replaces them unless ``motion.preload`` is
set: :func:`~phmassage.tasks.scenarios.configure` derives the preload from ``site.target_force``
(the depth where the elastic tissue force reaches it, less half the pressing amplitude), e.g.
20.2 mm for pressing and 25.2 mm for kneading and plucking on the lying person's tissue.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import as_pose, as_vector, require_choice, require_nonnegative, require_positive
from .names import TASKS
from .rolling import RollingParams, rolling_local
from .tapping import TappingParams, tapping_local

__all__ = [
    "PressingParams",
    "KneadingParams",
    "PluckingParams",
    "TappingParams",
    "RollingParams",
    "MassageMotion",
    "TASKS",
    "default_motion_params",
    "smoothstep",
    "CompensatedMotion",
]


@dataclass(frozen=True)
class PressingParams:
    """Pressing: cyclic motion normal to the surface with a preload."""

    preload: float = 0.010  # d0, m: commanded depth at the top of the cycle
    amplitude: float = 0.010  # A, m: extra depth at the bottom of the cycle
    frequency: float = 0.5  # f, Hz

    def __post_init__(self):
        require_nonnegative("preload", self.preload, scalar=True)
        require_nonnegative("amplitude", self.amplitude, scalar=True)
        require_positive("frequency", self.frequency, scalar=True)


@dataclass(frozen=True)
class KneadingParams:
    """Kneading: a circle in the tangent plane at constant preload."""

    preload: float = 0.012  # d0, m
    radius: float = 0.015  # r, m
    frequency: float = 1.0  # f, Hz

    def __post_init__(self):
        require_nonnegative("preload", self.preload, scalar=True)
        require_nonnegative("radius", self.radius, scalar=True)
        require_positive("frequency", self.frequency, scalar=True)


@dataclass(frozen=True)
class PluckingParams:
    """Plucking: a rectilinear stroke across the fibres (tangent x) at constant preload."""

    preload: float = 0.015  # d0, m
    stroke: float = 0.030  # S, m, peak to peak
    frequency: float = 0.5  # f, Hz

    def __post_init__(self):
        require_nonnegative("preload", self.preload, scalar=True)
        require_nonnegative("stroke", self.stroke, scalar=True)
        require_positive("frequency", self.frequency, scalar=True)


def default_motion_params(task: str):
    """The docs/physics.md §9.5 defaults for `task`."""
    require_choice("task", task, TASKS)
    kinds = {"pressing": PressingParams, "kneading": KneadingParams, "plucking": PluckingParams}
    kinds.update(tapping=TappingParams, rolling=RollingParams)
    return kinds[task]()


def smoothstep(tau: float) -> tuple[float, float, float]:
    """Quintic smoothstep s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on [0, 1] and its first two derivatives.

    >>> smoothstep(0.5)
    (0.5, 1.875, 0.0)
    """
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2 = tau * tau
    s = t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2)
    ds = 30.0 * t2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


class MassageMotion:
    """A massage head-centre reference x_d(t) in world coordinates, with its velocity.

    Parameters
    ----------
    task : {"pressing", "kneading", "plucking", "tapping", "rolling"}
    params : PressingParams | KneadingParams | PluckingParams | TappingParams | RollingParams
    T_ws : (4, 4) array
        Pose of the tangent frame S at the massage site in world (z = outward normal).
    head_radius : float
        Radius of the spherical head, m.
    start : (3,) array
        World position of the head centre at t = 0 (the arm at rest); the ramp starts there.
    ramp_time : float
        Duration of the smooth blend from `start` into the motion, s.

    Notes
    -----
    ``x_d(t) = (1 − s) start + s · x_m(t)`` with the smoothstep ``s(t/ramp_time)`` and the motion
    ``x_m`` of docs/physics.md §9.5 mapped to world by ``T_ws``; the motion's phase starts at 0 at
    t = 0, so the blend meets a motion already running, at zero reference velocity at t = 0.
    """

    def __init__(self, task, params=None, *, T_ws, head_radius, start, ramp_time=1.0):
        self.task = require_choice("task", task, TASKS)
        self.params = default_motion_params(task) if params is None else params
        expected = type(default_motion_params(task))
        if not isinstance(self.params, expected):
            from ..errors import ParameterError

            raise ParameterError(f"`params` for task {task!r} must be {expected.__name__}; got {params!r}.")
        self.T_ws = as_pose("T_ws", T_ws)
        self.head_radius = float(require_positive("head_radius", head_radius, scalar=True))
        self.start = as_vector("start", start, 3)
        self.ramp_time = float(require_positive("ramp_time", ramp_time, scalar=True))
        self._R = self.T_ws[:3, :3].copy()
        self._RT = self._R.T.copy()
        self._p = self.T_ws[:3, 3].copy()
        if self.task in ("tapping", "rolling"):  # strokes that begin after the ramp-in
            self._local_floats = self._stroke_floats

    def _stroke_floats(self, t: float):
        """:meth:`_local_floats` of tapping and rolling (their strokes begin at the ramp time)."""
        stroke = tapping_local if self.task == "tapping" else rolling_local
        return stroke(self.params, t - self.ramp_time, self.head_radius)

    # motion in the tangent frame ------------------------------------------------
    def _local_floats(self, t: float):
        """:meth:`local` as two tuples of floats (position, velocity) in the tangent frame S."""
        p = self.params
        w = 2.0 * math.pi * p.frequency
        r = self.head_radius
        if self.task == "pressing":
            depth = p.preload + p.amplitude * (1.0 - math.cos(w * t)) / 2.0
            ddepth = p.amplitude * w * math.sin(w * t) / 2.0
            return (0.0, 0.0, r - depth), (0.0, 0.0, -ddepth)
        if self.task == "kneading":
            c, s = math.cos(w * t), math.sin(w * t)
            pos = (p.radius * (c - 1.0), p.radius * s, r - p.preload)
            return pos, (-p.radius * w * s, p.radius * w * c, 0.0)
        half = p.stroke / 2.0
        return (half * math.sin(w * t), 0.0, r - p.preload), (half * w * math.cos(w * t), 0.0, 0.0)

    def local(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Head-centre position and velocity of the motion in the tangent frame S."""
        pl, vl = self._local_floats(t)
        return np.array(pl), np.array(vl)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """World position x_d(t) and velocity ẋ_d(t) of the head centre, m and m/s."""
        # rows R p_l and R v_l in one product (the rows of (p_l; v_l) times Rᵀ)
        rot = np.array(self._local_floats(t)).dot(self._RT)
        xm = rot[0] + self._p
        vm = rot[1]
        s, ds, _ = smoothstep(t / self.ramp_time)
        if s == 1.0 and ds == 0.0:  # after the ramp: (1 − s) start + s x_m = x_m exactly
            return xm, vm
        pos = (1.0 - s) * self.start + s * xm
        vel = s * vm + (ds / self.ramp_time) * (xm - self.start)
        return pos, vel

    def position(self, t: float) -> np.ndarray:
        return self(t)[0]

    def velocity(self, t: float) -> np.ndarray:
        return self(t)[1]


class CompensatedMotion:
    """A massage motion with the static compliance feed-forward added to the command.

    Impedance control applies force through deflection: to indent the tissue by ``d(t)`` the
    head must be *commanded* deeper by the deflection of the controller's static stiffness and
    of the human support under the tissue force ``f(d)``. With ``n`` the surface normal, the
    head compliance ``C`` (3×3, world, m/N; ``J_v K_q⁻¹ J_vᵀ`` for the joint variants, whose static
    link stiffness is exactly ``K_q``, docs/physics.md §3.3; ``K_x⁻¹`` for the Cartesian one) and the
    normal support compliance ``c_s`` (m/N)::

        x_cmd(t) = x_m(t) − b f(d(t)),   ẋ_cmd = ẋ_m − b f'(d) ḋ,   b = (c_s I + C) n,

    where ``d = r − nᵀ(x_m − p_s)`` is the indentation the motion asks for and ``f`` the elastic
    part of the tissue law (``k dⁿ`` for Hunt–Crossley). It is a model-based reference: with the
    true tissue equal to the model the static indentation is ``d(t)``.

    Parameters
    ----------
    motion : MassageMotion
    elastic_force : callable
        ``d -> (f, df/dd)``, N and N/m, for d > 0.
    compliance : (3, 3) array
        C, m/N.
    support_compliance : float
        c_s, m/N.
    """

    def __init__(self, motion: MassageMotion, elastic_force, compliance, support_compliance: float):
        self.motion = motion
        self.elastic_force = elastic_force
        n = motion.T_ws[:3, 2]
        self._n = n.copy()
        self._ps = motion.T_ws[:3, 3].copy()
        C = np.asarray(compliance, float).reshape(3, 3)
        self.b = float(support_compliance) * n + C @ n
        self._memo = None  # (t, x_cmd, ẋ_cmd) of the last evaluation (workspace)

    def indentation(self, t: float) -> tuple[float, float]:
        """The commanded tissue indentation d(t) and its rate, m and m/s (negative = gap)."""
        x, v = self.motion(t)
        return self._indentation(x, v)

    def _indentation(self, x, v) -> tuple[float, float]:
        n = self._n
        return self.motion.head_radius - float(n.dot(x - self._ps)), -float(n.dot(v))

    def _evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(x_cmd(t), ẋ_cmd(t))``, memoized on t: the controller asks for the position and the
        velocity at the same t one after the other (a FunctionReference of the two).  The memo is
        workspace (the motion is pure in t); callers get copies."""
        memo = self._memo
        if memo is not None and memo[0] == t:
            return memo[1], memo[2]
        x, v = self.motion(t)
        d, dd = self._indentation(x, v)
        if d > 0.0:
            f, df = self.elastic_force(d)
            x = x - self.b * f
            v = v - self.b * (df * dd)
        self._memo = (t, x, v)
        return x, v

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        x, v = self._evaluate(t)
        return x.copy(), v.copy()

    def position(self, t: float) -> np.ndarray:
        return self._evaluate(t)[0].copy()

    def velocity(self, t: float) -> np.ndarray:
        return self._evaluate(t)[1].copy()
