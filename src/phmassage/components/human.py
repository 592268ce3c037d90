"""The human body: an inertial mass on a spatial spring and damper to its support (PHYSICS.md §2).

Paper V.C.3, corrected (erratum 15).  Default 3-DOF translational model: state ``(q_I, p_I)`` with
``q_I`` the world position of the body-surface frame origin and ``p_I = M_I q̇_I``;

    H_I = ½ p_Iᵀ M_I⁻¹ p_I + ½ (q_I − q_I⁰)ᵀ K_I (q_I − q_I⁰),
    q̇_I = M_I⁻¹ p_I,   ṗ_I = −K_I (q_I − q_I⁰) − D_I q̇_I + J_Iᵀ W_hum,   V_hum = J_I q̇_I,
    J_I = [I₃; 0₃]  ⇒  Ḣ_I = −q̇_Iᵀ D_I q̇_I + V_humᵀ W_hum.

Gravity on the human is balanced by its support: ``q_I⁰`` is the loaded rest position (the bed or
chair already carries ``M_I g``), so neither gravity nor the support preload appears in H_I or in ṗ_I;
only deviations from rest are stored.  The rotational part τ of ``W_hum`` does no work on a body that
cannot rotate (ω = 0) and is dropped by ``J_Iᵀ``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .._validation import as_diagonal, as_pose, require_nonnegative, require_positive
from ..errors import ParameterError
from ..ports import FLOW_OUT, PortKind, PowerPort, SignalPort
from ..system import AbstractPHSystem, Context

__all__ = ["HumanParams", "HumanBody", "damping_for_ratio"]


def damping_for_ratio(ratio, stiffness, mass: float) -> np.ndarray:
    """Viscous damping ``c = 2ζ√(k m)`` per axis, N·s/m, for damping ratio ζ (PHYSICS.md §9.3).

    >>> round(float(damping_for_ratio(0.3, 1.5e4, 30.0)[0]), 1)
    402.5
    """
    k = np.atleast_1d(np.asarray(stiffness, dtype=float))
    return 2.0 * float(ratio) * np.sqrt(k * float(mass))


def _rotation_with_normal(normal) -> np.ndarray:
    """A rotation whose z column is `normal` (unit), x chosen as the world axis least aligned with it."""
    z = np.asarray(normal, dtype=float)
    z = z / np.linalg.norm(z)
    a = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = a - (a @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


@dataclass(frozen=True, eq=False)
class HumanParams:
    """Parameters of the human body support (PHYSICS.md §2, §9.3).

    Parameters
    ----------
    mass : float
        M_I, effective (trunk) mass, kg, > 0.
    stiffness : array_like, shape (3,)
        K_I, support stiffness along the axes of the support frame, N/m, > 0: (tangential x,
        tangential y, normal z) when the surface is a Plane (its normal is the frame's z).
    damping : array_like, shape (3,)
        D_I, support damping along the same axes, N·s/m, ≥ 0.
    support_pose : array_like, shape (4, 4)
        T_w0, pose in world of the body-surface frame at rest; its origin is q_I⁰, m.
    surface : AbstractSurface or None
        The body's surface in its own frame (``phmassage.contact.surfaces``); None = ``Plane()``
        (z = 0 of the surface frame, outward normal +z).

    Examples
    --------
    >>> p = HumanParams.lying()
    >>> p.mass, [float(k) for k in p.stiffness]
    (30.0, [5000.0, 5000.0, 15000.0])
    """

    mass: float  # M_I, kg
    stiffness: np.ndarray  # K_I diagonal in the support frame, N/m, (3,)
    damping: np.ndarray  # D_I diagonal in the support frame, N·s/m, (3,)
    support_pose: np.ndarray  # T_w0, 4x4, rest pose of the surface frame in world (origin q_I⁰, m)
    surface: object | None = None  # AbstractSurface in the surface frame; None = Plane()

    def __post_init__(self):
        m = require_positive("mass", self.mass)
        K = as_diagonal("stiffness", self.stiffness, 3).copy()
        require_positive("stiffness", K)
        D = as_diagonal("damping", self.damping, 3).copy()
        require_nonnegative("damping", D)
        T = as_pose("support_pose", self.support_pose).copy()
        for arr in (K, D, T):
            arr.setflags(write=False)
        object.__setattr__(self, "mass", float(m))
        object.__setattr__(self, "stiffness", K)
        object.__setattr__(self, "damping", D)
        object.__setattr__(self, "support_pose", T)

    @property
    def rest_position(self) -> np.ndarray:
        """q_I⁰, the origin of `support_pose`, m."""
        return self.support_pose[:3, 3].copy()

    @classmethod
    def lying(cls, **changes) -> HumanParams:
        """Lying prone on a bed, back massage (PHYSICS.md §9.3), placed for the bundled arm.

        30 kg; normal support stiffness 1.5e4 N/m, tangential 5e3 N/m; ζ = 0.3 on every axis
        (c = 2ζ√(km): 402.5 N·s/m normal, 232.4 N·s/m tangential).  Surface: a Plane with outward
        normal +z (the back), at rest at q_I⁰ = (0.45, 0, −0.07) m: 0.45 m in front of the arm's
        base along +x and 0.15 m below its shoulder (J2 at z = 0.08 m).  The head-sphere centre
        touches it at z = −0.05 m, 0.47 m from the shoulder (the arm reaches 0.66 m) with the elbow
        bent.  Keyword `changes` replace fields (``HumanParams.lying(mass=35.0)``).
        """
        k = np.array([5.0e3, 5.0e3, 1.5e4])
        m = 30.0
        T = np.eye(4)
        T[:3, 3] = (0.45, 0.0, -0.07)
        p = cls(mass=m, stiffness=k, damping=damping_for_ratio(0.3, k, m), support_pose=T)
        return replace(p, **changes) if changes else p

    @classmethod
    def sitting(cls, **changes) -> HumanParams:
        """Sitting on a chair, shoulder / upper back, push ~horizontal (PHYSICS.md §9.3).

        15 kg; 5e3 N/m on every axis (relaxed); ζ = 0.5 (c = 273.9 N·s/m).  Surface: a Plane whose
        outward normal points back toward the robot (−x world), at rest at q_I⁰ = (0.55, 0, 0.05) m:
        the head pushes along +x at about shoulder height (J2 at z = 0.08 m), elbow bent.
        """
        k = np.full(3, 5.0e3)
        m = 15.0
        T = np.eye(4)
        T[:3, :3] = _rotation_with_normal([-1.0, 0.0, 0.0])
        T[:3, 3] = (0.55, 0.0, 0.05)
        p = cls(mass=m, stiffness=k, damping=damping_for_ratio(0.5, k, m), support_pose=T)
        return replace(p, **changes) if changes else p

    def __eq__(self, other):
        if not isinstance(other, HumanParams):
            return NotImplemented
        return (
            self.mass == other.mass
            and np.array_equal(self.stiffness, other.stiffness)
            and np.array_equal(self.damping, other.damping)
            and np.array_equal(self.support_pose, other.support_pose)
            and self.surface is other.surface
        )

    def __hash__(self):
        return hash((self.mass, tuple(self.stiffness), tuple(self.damping), self.support_pose.tobytes()))


class HumanBody(AbstractPHSystem):
    """3-DOF translational human body on a spring–damper support (PHYSICS.md §2, erratum 15).

    Parameters
    ----------
    params : HumanParams

    Notes
    -----
    State ``(q, p)`` (6): q = q_I, the world position of the surface-frame origin (m), p = M_I q̇_I
    (kg·m/s).  Port ``surface`` (6, spatial, flow_out, world axes): input the wrench ``W_hum = (f, τ)``
    applied on the human at the surface-frame origin; output ``V_hum = J_I q̇_I = (q̇_I, 0)``.
    World-axis stiffness and damping: ``K_I = R₀ diag(k) R₀ᵀ``, ``D_I = R₀ diag(c) R₀ᵀ`` with R₀ the
    rotation of the support pose.  Signal ``surface_pose``: the support pose translated by
    ``q_I − q_I⁰`` (16, row-major).

    Examples
    --------
    >>> body = HumanBody(HumanParams.lying())
    >>> x = body.default_state()
    >>> [float(v) for v in body.state_derivative(x, np.zeros(6))]
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    """

    def __init__(self, params: HumanParams):
        if not isinstance(params, HumanParams):
            raise ParameterError(f"`params` must be a HumanParams; got {type(params).__name__}.")
        self._params = params
        R0 = params.support_pose[:3, :3]
        self._K = R0 @ np.diag(params.stiffness) @ R0.T
        self._D = R0 @ np.diag(params.damping) @ R0.T
        # the same matrices as nested tuples of floats, for the 3×3 products of the hot path
        self._K_rows = tuple(tuple(r) for r in self._K.tolist())
        self._D_rows = tuple(tuple(r) for r in self._D.tolist())
        self._q0_floats = tuple(float(v) for v in params.rest_position)
        self._minv = 1.0 / params.mass
        self._q0 = params.rest_position
        self._T0 = params.support_pose.copy()
        self._surface = params.surface
        self._ports = (PowerPort("surface", 6, FLOW_OUT, PortKind.SPATIAL, "world"),)
        self.signal_outputs = (
            SignalPort("surface_pose", 16, "T_w,surface: pose of the body-surface frame in world, row-major"),
        )

    # ------------------------------------------------------------------ declaration
    @property
    def state_layout(self):
        return (("q", 3), ("p", 3))

    @property
    def ports(self):
        return self._ports

    @property
    def params(self) -> HumanParams:
        return self._params

    @property
    def surface(self):
        """The body surface (an AbstractSurface in the surface frame); default ``Plane()``."""
        if self._surface is None:
            from ..contact.surfaces import Plane  # lazy: contact is written beside this module

            self._surface = Plane()
        return self._surface

    @property
    def stiffness_matrix(self) -> np.ndarray:
        """K_I in world axes, N/m (3, 3)."""
        return self._K.copy()

    @property
    def damping_matrix(self) -> np.ndarray:
        """D_I in world axes, N·s/m (3, 3)."""
        return self._D.copy()

    def __repr__(self) -> str:
        return f"HumanBody(mass={self._params.mass} kg, rest={self._q0.tolist()})"

    def default_state(self) -> np.ndarray:
        """At rest: q_I = q_I⁰, p_I = 0."""
        return np.concatenate([self._q0, np.zeros(3)])

    def surface_pose(self, x) -> np.ndarray:
        """T_w,surface (4, 4): the support pose translated by q_I − q_I⁰."""
        T = self._T0.copy()
        T[:3, 3] = np.asarray(x, dtype=float)[:3]
        return T

    # ------------------------------------------------------------------ PH structure
    def hamiltonian(self, x, ctx: Context | None = None) -> float:
        """H_I = ½p_IᵀM_I⁻¹p_I + ½(q_I − q_I⁰)ᵀK_I(q_I − q_I⁰), J."""
        x = np.asarray(x, dtype=float)
        e = x[:3] - self._q0
        p = x[3:]
        return float(0.5 * self._minv * (p @ p) + 0.5 * e @ self._K @ e)

    def grad_hamiltonian(self, x, ctx: Context | None = None) -> np.ndarray:
        """(K_I(q_I − q_I⁰), M_I⁻¹p_I)."""
        x = np.asarray(x, dtype=float)
        return np.concatenate([self._K @ (x[:3] - self._q0), self._minv * x[3:]])

    def structure(self, x, ctx: Context | None = None):
        """J = [[0, I₃], [−I₃, 0]], R = blkdiag(0, D_I), g = [0; J_Iᵀ] (6, 6)."""
        J = np.zeros((6, 6))
        J[:3, 3:] = np.eye(3)
        J[3:, :3] = -np.eye(3)
        R = np.zeros((6, 6))
        R[3:, 3:] = self._D
        g = np.zeros((6, 6))
        g[3:, :3] = np.eye(3)
        return J, R, g

    def outputs(self, x, u=None, ctx: Context | None = None) -> np.ndarray:
        """V_hum = J_I q̇_I = (q̇_I, 0, 0, 0)."""
        out = np.zeros(6)
        out[:3] = self._minv * np.asarray(x, dtype=float)[3:]
        return out

    def state_derivative(self, x, u, ctx: Context | None = None) -> np.ndarray:
        """(q̇_I, ṗ_I) = (M_I⁻¹p_I, −K_I(q_I − q_I⁰) − D_I q̇_I + f)."""
        q0, q1, q2, p0, p1, p2 = (x.tolist() if isinstance(x, np.ndarray) else [float(v) for v in x])[:6]
        m = self._minv
        v0, v1, v2 = m * p0, m * p1, m * p2
        a, b, c = self._q0_floats
        e0, e1, e2 = q0 - a, q1 - b, q2 - c
        (k00, k01, k02), (k10, k11, k12), (k20, k21, k22) = self._K_rows
        (d00, d01, d02), (d10, d11, d12), (d20, d21, d22) = self._D_rows
        f0, f1, f2 = float(u[0]), float(u[1]), float(u[2])
        return np.array(
            [
                v0,
                v1,
                v2,
                f0 - (k00 * e0 + k01 * e1 + k02 * e2) - (d00 * v0 + d01 * v1 + d02 * v2),
                f1 - (k10 * e0 + k11 * e1 + k12 * e2) - (d10 * v0 + d11 * v1 + d12 * v2),
                f2 - (k20 * e0 + k21 * e1 + k22 * e2) - (d20 * v0 + d21 * v1 + d22 * v2),
            ]
        )

    def dissipated_power(self, x, u=None, ctx: Context | None = None) -> float:
        """q̇_IᵀD_I q̇_I, W (≥ 0)."""
        m = self._minv
        v0, v1, v2 = m * float(x[3]), m * float(x[4]), m * float(x[5])
        (d00, d01, d02), (d10, d11, d12), (d20, d21, d22) = self._D_rows
        return (
            v0 * (d00 * v0 + d01 * v1 + d02 * v2)
            + v1 * (d10 * v0 + d11 * v1 + d12 * v2)
            + v2 * (d20 * v0 + d21 * v1 + d22 * v2)
        )

    def signals(self, x, ctx: Context | None = None) -> dict[str, np.ndarray]:
        """``surface_pose`` (16, row-major)."""
        return {"surface_pose": self.surface_pose(x).reshape(16)}
