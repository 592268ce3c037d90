"""The human body: an inertial mass on a spatial spring and damper to its support (docs/physics.md §2).

Paper V.C.3, corrected (erratum 15).  Default 3-DOF translational model: state ``(q_I, p_I)`` with
``q_I`` the world position of the body-surface frame origin and ``p_I = M_I q̇_I``;

    H_I = ½ p_Iᵀ M_I⁻¹ p_I + ½ (q_I − q_I⁰)ᵀ K_I (q_I − q_I⁰),
    q̇_I = M_I⁻¹ p_I,   ṗ_I = −K_I (q_I − q_I⁰) − D_I q̇_I + J_Iᵀ W_hum,   V_hum = J_I q̇_I,
    J_I = [I₃; 0₃]  ⇒  Ḣ_I = −q̇_Iᵀ D_I q̇_I + V_humᵀ W_hum.

Gravity on the human is balanced by its support: ``q_I⁰`` is the loaded rest position (the bed or
chair already carries ``M_I g``), so neither gravity nor the support preload appears in H_I or in ṗ_I;
only deviations from rest are stored.  The rotational part τ of ``W_hum`` does no work on a body that
cannot rotate (ω = 0) and is dropped by ``J_Iᵀ``.

Optional 6-DOF body (``HumanParams.rotational_inertia`` set; docs/physics.md §9.3): the surface frame
also rotates, ``R = R₀ exp(ψ̂)`` about its origin, with body inertia I about that origin, a rotational
support spring K_r on the exponential coordinates ψ (support-frame axes) and damping D_r on the body
angular velocity ω_b.  State ``(q, ψ, p, L)`` with ``L = I ω_b`` the body angular momentum;

    H_I = ½pᵀM⁻¹p + ½(q − q⁰)ᵀK(q − q⁰) + ½LᵀI⁻¹L + ½ψᵀK_rψ,
    q̇ = ∂H/∂p,  ψ̇ = J_r(ψ)⁻¹ ∂H/∂L,
    ṗ = −∂H/∂q − D ∂H/∂p + f,  L̇ = −J_r(ψ)⁻ᵀ ∂H/∂ψ + L̂ ∂H/∂L − D_r ∂H/∂L + Rᵀτ,
    V_hum = (q̇, R ω_b)  ⇒  Ḣ_I = −q̇ᵀDq̇ − ω_bᵀD_rω_b + fᵀv + τᵀω.

The interconnection block ``[[0, J_r⁻¹], [−J_r⁻ᵀ, L̂]]`` is skew, so the balance is exact (no
linearization); ``L̂ ω_b = L × ω_b`` is Euler's gyroscopic term.  ψ must stay below π (the rotational
spring keeps it there; a free body with ``K_r = 0`` may reach it after a long rotation).

Two final classes share :class:`AbstractHumanBody` (the support, the port, the signal):
:class:`HumanBody` (3-DOF) and :class:`HumanBody6`; :func:`human_body` picks one from the
parameters.  Neither keeps a memo: both are pure functions of state and inputs.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import final

import numpy as np

from .._validation import (
    as_array,
    as_diagonal,
    as_params,
    as_pose,
    require_nonnegative,
    require_positive,
    require_spd,
)
from ..contact.surfaces import AbstractSurface, Plane
from ..errors import ParameterError
from ..lie.so3 import _exp3, _hat3, _right_jacobian3_inverse
from ..linearization import LocalJacobian
from ..ports import FLOW_OUT, PortKind, PowerPort, SignalPort
from ..system import AbstractPHSystem, Context

__all__ = ["AbstractHumanBody", "HumanBody", "HumanBody6", "HumanParams", "damping_for_ratio", "human_body"]

_F64 = np.dtype(np.float64)  # the canonical float64 dtype (a fast `is` test; others take np.asarray)


def damping_for_ratio(ratio, stiffness, mass: float) -> np.ndarray:
    """Viscous damping ``c = 2ζ√(k m)`` per axis, N·s/m, for damping ratio ζ (docs/physics.md §9.3).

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
    """Parameters of the human body support (docs/physics.md §2, §9.3).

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
    rotational_inertia : None, float, array_like (3,) or (3, 3)
        I, body inertia about the surface-frame origin in surface-frame axes, kg·m², symmetric
        positive definite (a scalar or a vector is a diagonal); None (default) = the 3-DOF
        translational body.  Trunk ~1 kg·m² (docs/physics.md §9.3).
    rotational_stiffness : float or array_like, shape (3,)
        K_r, rotational support stiffness on ψ (support-frame axes), N·m/rad, ≥ 0; default 200
        (docs/physics.md §9.3: 100–300).  Used only with `rotational_inertia`.
    rotational_damping : None, float or array_like, shape (3,)
        D_r, damping on the body angular velocity ω_b (body axes), N·m·s/rad, ≥ 0; None (default)
        = ζ = 0.3 per axis, ``2ζ√(K_r,i I_ii)``.  Used only with `rotational_inertia`.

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
    rotational_inertia: np.ndarray | None = None  # I, 3x3 SPD body frame, kg·m²; None = 3-DOF
    rotational_stiffness: np.ndarray = 200.0  # K_r diagonal on ψ, N·m/rad, (3,)
    rotational_damping: np.ndarray | None = None  # D_r diagonal on ω_b, N·m·s/rad, (3,); None = ζ 0.3

    def __post_init__(self):
        m = require_positive("mass", self.mass, scalar=True)
        K = as_diagonal("stiffness", self.stiffness, 3).copy()
        require_positive("stiffness", K)
        D = as_diagonal("damping", self.damping, 3).copy()
        require_nonnegative("damping", D)
        T = as_pose("support_pose", self.support_pose).copy()
        if self.surface is not None and not isinstance(self.surface, AbstractSurface):
            raise ParameterError(
                "`surface` must be None (the plane z = 0) or a surface of phmassage.contact.surfaces "
                f"(Plane, Sphere, Ellipsoid, Capsule); got {self.surface!r}, not a known surface."
            )
        for arr in (K, D, T):
            arr.setflags(write=False)
        object.__setattr__(self, "mass", float(m))
        object.__setattr__(self, "stiffness", K)
        object.__setattr__(self, "damping", D)
        object.__setattr__(self, "support_pose", T)
        inertia = self.rotational_inertia
        if inertia is not None:
            what = "None, a number, 3 numbers or a 3×3 matrix"
            arr = as_array("rotational_inertia", inertia, what)  # no bools, no text
            if arr.ndim in (0, 1):
                arr = np.diag(as_diagonal("rotational_inertia", arr, 3))
            inertia = require_spd("rotational_inertia", arr, 3).copy()
            inertia.setflags(write=False)
        Kr = as_diagonal("rotational_stiffness", self.rotational_stiffness, 3).copy()
        require_nonnegative("rotational_stiffness", Kr)
        Kr.setflags(write=False)
        Dr = self.rotational_damping
        if Dr is not None:
            Dr = as_diagonal("rotational_damping", Dr, 3).copy()
            require_nonnegative("rotational_damping", Dr)
            Dr.setflags(write=False)
        object.__setattr__(self, "rotational_inertia", inertia)
        object.__setattr__(self, "rotational_stiffness", Kr)
        object.__setattr__(self, "rotational_damping", Dr)

    @property
    def rotates(self) -> bool:
        """True for the 6-DOF body (`rotational_inertia` set)."""
        return self.rotational_inertia is not None

    @property
    def rotational_damping_value(self) -> np.ndarray:
        """D_r in use (3,): `rotational_damping`, or ζ = 0.3 per axis when None (zeros if 3-DOF)."""
        if self.rotational_damping is not None:
            return self.rotational_damping.copy()
        if self.rotational_inertia is None:
            return np.zeros(3)
        return 2.0 * 0.3 * np.sqrt(self.rotational_stiffness * np.diag(self.rotational_inertia))

    @property
    def rest_position(self) -> np.ndarray:
        """q_I⁰, the origin of `support_pose`, m."""
        return self.support_pose[:3, 3].copy()

    @classmethod
    def lying(cls, **changes) -> HumanParams:
        """Lying prone on a bed, back massage (docs/physics.md §9.3), placed for the bundled arm.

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
        """Sitting on a chair, shoulder / upper back, push ~horizontal (docs/physics.md §9.3).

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
            and _same_optional(self.rotational_inertia, other.rotational_inertia)
            and np.array_equal(self.rotational_stiffness, other.rotational_stiffness)
            and _same_optional(self.rotational_damping, other.rotational_damping)
        )

    def __hash__(self):
        return hash((self.mass, tuple(self.stiffness), tuple(self.damping), self.support_pose.tobytes()))


def _same_optional(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return np.array_equal(a, b)


def _six_floats(x) -> list:
    """The 6 entries of a 3-DOF body state as Python floats (a float array takes ``tolist``)."""
    if type(x) is np.ndarray and x.dtype is _F64 and x.shape == (6,):
        return x.tolist()
    x = np.asarray(x, dtype=float)
    if x.shape != (6,):
        x = x.reshape(-1)[:6]
    return x.tolist()


def _linear_jacobian_blocks(minv: float, K, D) -> tuple[np.ndarray, ...]:
    """``(fx, fu, yx, yu)`` of the 3-DOF body, constant: see :meth:`HumanBody.local_jacobian`."""
    fx = np.zeros((6, 6))
    fx[:3, 3:] = minv * np.eye(3)
    fx[3:, :3] = -K
    fx[3:, 3:] = -minv * D
    fu = np.zeros((6, 6))
    fu[3:, :3] = np.eye(3)
    yx = np.zeros((6, 6))
    yx[:3, 3:] = minv * np.eye(3)
    return fx, fu, yx, np.zeros((6, 6))


def human_body(params: HumanParams) -> HumanBody | HumanBody6:
    """The body `params` describe: :class:`HumanBody6` with ``rotational_inertia`` set, else
    :class:`HumanBody` (the factory for code that takes either).

    >>> type(human_body(HumanParams.lying())).__name__
    'HumanBody'
    >>> type(human_body(HumanParams.lying(rotational_inertia=1.0))).__name__
    'HumanBody6'
    """
    as_params("params", params, HumanParams)
    return HumanBody6(params) if params.rotates else HumanBody(params)


class AbstractHumanBody(AbstractPHSystem):
    """What the 3-DOF and the 6-DOF body share: the support, the port and the signal (abstract).

    The support stiffness and damping in world axes, ``K_I = R₀ diag(k) R₀ᵀ`` and
    ``D_I = R₀ diag(c) R₀ᵀ`` with R₀ the rotation of the support pose; the port ``surface`` (6,
    spatial, flow_out, world axes: the wrench ``W_hum = (f, τ)`` on the human at the surface-frame
    origin in, its twist out); the signal ``surface_pose`` (16, row-major); the body's surface.
    Subclasses define the state and the PH structure.
    """

    signal_outputs = (
        SignalPort("surface_pose", 16, "T_w,surface: pose of the body-surface frame in world, row-major"),
    )
    ports = (PowerPort("surface", 6, FLOW_OUT, PortKind.SPATIAL, "world"),)

    def __init__(self, params: HumanParams):
        as_params("params", params, HumanParams)
        self._params = params
        R0 = params.support_pose[:3, :3]
        self._K = R0 @ np.diag(params.stiffness) @ R0.T
        self._D = R0 @ np.diag(params.damping) @ R0.T
        self._minv = 1.0 / params.mass
        self._q0 = params.rest_position
        self._T0 = params.support_pose.copy()
        self._surface = Plane() if params.surface is None else params.surface

    # ------------------------------------------------------------------ declaration
    @property
    def params(self) -> HumanParams:
        return self._params

    @property
    def surface(self):
        """The body surface (an AbstractSurface in the surface frame); default ``Plane()``."""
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
        return f"{type(self).__name__}(mass={self._params.mass} kg, rest={self._q0.tolist()})"


@final
class HumanBody(AbstractHumanBody):
    """3-DOF translational human body on a spring–damper support (docs/physics.md §2, erratum 15).  Final.

    Parameters
    ----------
    params : HumanParams
        Without ``rotational_inertia`` (that is the 6-DOF :class:`HumanBody6`; :func:`human_body`
        picks the class from the parameters).

    Raises
    ------
    ParameterError
        `params` is not a HumanParams, or has ``rotational_inertia`` set.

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

    state_layout = (("q", 3), ("p", 3))

    def __init__(self, params: HumanParams):
        super().__init__(params)
        if params.rotates:
            raise ParameterError(
                "`params` has `rotational_inertia` set: that is the 6-DOF body; build it with "
                "`human_body(params)` (phmassage.components.human_body) or `HumanBody6(params)`."
            )
        # the support matrices as nested tuples of floats, for the 3×3 products of the hot path
        self._K_rows = tuple(tuple(r) for r in self._K.tolist())
        self._D_rows = tuple(tuple(r) for r in self._D.tolist())
        self._q0_floats = tuple(float(v) for v in params.rest_position)
        self._T0_flat = self._T0.reshape(16).copy()  # row-major; signals() copies it and sets q
        self._jac_blocks = _linear_jacobian_blocks(self._minv, self._K, self._D)

    # ------------------------------------------------------------------ declaration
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
        q0, q1, q2, p0, p1, p2 = _six_floats(x)
        a, b, c = self._q0_floats
        e0, e1, e2 = q0 - a, q1 - b, q2 - c
        (k00, k01, k02), (k10, k11, k12), (k20, k21, k22) = self._K_rows
        eKe = (e0 * k00 + e1 * k10 + e2 * k20) * e0
        eKe += (e0 * k01 + e1 * k11 + e2 * k21) * e1
        eKe += (e0 * k02 + e1 * k12 + e2 * k22) * e2
        return 0.5 * self._minv * (p0 * p0 + p1 * p1 + p2 * p2) + 0.5 * eKe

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
        _, _, _, p0, p1, p2 = _six_floats(x)
        m = self._minv
        out = np.zeros(6)  # (cheaper than np.array of a 6-tuple)
        out[0] = m * p0
        out[1] = m * p1
        out[2] = m * p2
        return out

    def state_derivative(self, x, u, ctx: Context | None = None) -> np.ndarray:
        """(q̇_I, ṗ_I) = (M_I⁻¹p_I, −K_I(q_I − q_I⁰) − D_I q̇_I + f)."""
        return self.state_derivative_and_powers(x, u, ctx)[0]

    def dissipated_power(self, x, u=None, ctx: Context | None = None) -> float:
        """q̇_IᵀD_I q̇_I, W (≥ 0)."""
        _, _, _, p0, p1, p2 = _six_floats(x)
        m = self._minv
        v0, v1, v2 = m * p0, m * p1, m * p2
        (d00, d01, d02), (d10, d11, d12), (d20, d21, d22) = self._D_rows
        return (
            v0 * (d00 * v0 + d01 * v1 + d02 * v2)
            + v1 * (d10 * v0 + d11 * v1 + d12 * v2)
            + v2 * (d20 * v0 + d21 * v1 + d22 * v2)
        )

    def signals(self, x, ctx: Context | None = None) -> dict[str, np.ndarray]:
        """``surface_pose`` (16, row-major): :meth:`surface_pose` on the flat support pose."""
        q0, q1, q2, _, _, _ = _six_floats(x)
        T = self._T0_flat.copy()
        T[3] = q0
        T[7] = q1
        T[11] = q2
        return {"surface_pose": T}

    def state_derivative_and_powers(self, x, u, ctx: Context | None = None):
        """``(ẋ, P_d, 0, 0)`` (the network's hot path): :meth:`state_derivative` and
        :meth:`dissipated_power` sharing q̇."""
        q0, q1, q2, p0, p1, p2 = _six_floats(x)
        m = self._minv
        v0, v1, v2 = m * p0, m * p1, m * p2
        a, b, c = self._q0_floats
        e0, e1, e2 = q0 - a, q1 - b, q2 - c
        (k00, k01, k02), (k10, k11, k12), (k20, k21, k22) = self._K_rows
        (d00, d01, d02), (d10, d11, d12), (d20, d21, d22) = self._D_rows
        if type(u) is np.ndarray and u.shape == (6,):
            f0, f1, f2, _, _, _ = u.tolist()
        else:
            f0, f1, f2 = float(u[0]), float(u[1]), float(u[2])
        Dv0 = d00 * v0 + d01 * v1 + d02 * v2
        Dv1 = d10 * v0 + d11 * v1 + d12 * v2
        Dv2 = d20 * v0 + d21 * v1 + d22 * v2
        xdot = np.array(
            (
                v0,
                v1,
                v2,
                f0 - (k00 * e0 + k01 * e1 + k02 * e2) - Dv0,
                f1 - (k10 * e0 + k11 * e1 + k12 * e2) - Dv1,
                f2 - (k20 * e0 + k21 * e1 + k22 * e2) - Dv2,
            )
        )
        return xdot, v0 * Dv0 + v1 * Dv1 + v2 * Dv2, 0.0, 0.0

    # ------------------------------------------------------------------ linearization
    def local_jacobian(self, x, u, ctx: Context | None = None, signal_tangents=None) -> LocalJacobian:
        """Constant (the body is linear): ``∂(q̇, ṗ)/∂(q, p) = [[0, M⁻¹], [−K_I, −D_I M⁻¹]]``,
        ``∂ṗ/∂f = I``, ``∂V_hum/∂p = [M⁻¹; 0]``; no feedthrough, no input signals.  Dissipated
        power ``q̇ᵀD_I q̇``: ``∂/∂p = 2M⁻¹D_I q̇``."""
        blocks = self._jac_blocks
        px = np.zeros((3, 6))
        m = self._minv
        px[0, 3:] = 2.0 * m * (self._D @ (m * np.asarray(x, dtype=float)[3:]))
        return LocalJacobian(*(b.copy() for b in blocks), {}, {}, px, np.zeros((3, 6)), {})

    def signal_jacobians(self, x, ctx: Context | None = None) -> dict[str, np.ndarray]:
        """``∂T/∂q_I``: the translation entries (3, 7, 11 of the row-major pose) move one-to-one."""
        S = np.zeros((16, 6))
        S[3, 0] = S[7, 1] = S[11, 2] = 1.0
        return {"surface_pose": S}


@final
class HumanBody6(AbstractHumanBody):
    """6-DOF human body: translation and rotation of the surface frame on a spring–damper support.

    Final.  Needs ``params.rotational_inertia`` (see the module docstring for the equations);
    :func:`human_body` builds it from such parameters.

    Notes
    -----
    State ``(q, psi, p, L)`` (12): q the world position of the surface-frame origin (m), ψ the
    exponential coordinates of ``R₀ᵀR`` (rad), p = M q̇ (kg·m/s), L = I ω_b the body angular momentum
    (kg·m²/s).  Port ``surface`` as for the 3-DOF body, with output ``V_hum = (q̇, R ω_b)``; signal
    ``surface_pose`` = (R₀ exp(ψ̂), q).  Nonlinear (J_r⁻¹ kinematics, Euler term): its local
    Jacobians are the component-local forward differences of the contract's defaults.

    Examples
    --------
    >>> body = HumanBody6(HumanParams.lying(rotational_inertia=[0.8, 1.2, 1.0]))
    >>> body.n_states, float(np.abs(body.state_derivative(body.default_state(), np.zeros(6))).max())
    (12, 0.0)
    """

    state_layout = (("q", 3), ("psi", 3), ("p", 3), ("L", 3))

    def __init__(self, params: HumanParams):
        super().__init__(params)
        if not params.rotates:
            raise ParameterError(
                "HumanBody6 needs `rotational_inertia`; got None. Hint: `human_body(params)` picks "
                "the 3-DOF HumanBody for these parameters."
            )
        self._I = np.array(params.rotational_inertia)
        self._Iinv = np.linalg.inv(self._I)
        self._Iinv = 0.5 * (self._Iinv + self._Iinv.T)
        self._Kr = np.array(params.rotational_stiffness)
        self._Dr = params.rotational_damping_value
        self._R0 = params.support_pose[:3, :3].copy()

    @property
    def inertia_matrix(self) -> np.ndarray:
        """I, body inertia about the surface-frame origin, body axes, kg·m² (3, 3)."""
        return self._I.copy()

    @property
    def rotational_damping_matrix(self) -> np.ndarray:
        """D_r on ω_b, body axes, N·m·s/rad (3, 3)."""
        return np.diag(self._Dr)

    def default_state(self) -> np.ndarray:
        """At rest: q = q⁰, ψ = 0, p = 0, L = 0."""
        return np.concatenate([self._q0, np.zeros(9)])

    def rotation(self, x) -> np.ndarray:
        """R = R₀ exp(ψ̂), the world rotation of the surface frame (3, 3)."""
        return self._R0 @ _exp3(np.asarray(x, dtype=float)[3:6])

    def angular_velocity(self, x) -> np.ndarray:
        """ω = R ω_b = R I⁻¹ L, world axes, rad/s."""
        x = np.asarray(x, dtype=float)
        return self.rotation(x) @ (self._Iinv @ x[9:12])

    def surface_pose(self, x) -> np.ndarray:
        """T_w,surface (4, 4): rotation R₀ exp(ψ̂), origin q."""
        x = np.asarray(x, dtype=float)
        T = np.eye(4)
        T[:3, :3] = self.rotation(x)
        T[:3, 3] = x[:3]
        return T

    # ------------------------------------------------------------------ PH structure
    def hamiltonian(self, x, ctx: Context | None = None) -> float:
        """½pᵀM⁻¹p + ½(q − q⁰)ᵀK(q − q⁰) + ½LᵀI⁻¹L + ½ψᵀK_rψ, J."""
        x = np.asarray(x, dtype=float)
        e, psi, p, L = x[:3] - self._q0, x[3:6], x[6:9], x[9:12]
        return float(
            0.5 * self._minv * (p @ p)
            + 0.5 * e @ self._K @ e
            + 0.5 * L @ self._Iinv @ L
            + 0.5 * psi @ (self._Kr * psi)
        )

    def grad_hamiltonian(self, x, ctx: Context | None = None) -> np.ndarray:
        """(K(q − q⁰), K_rψ, M⁻¹p, I⁻¹L)."""
        x = np.asarray(x, dtype=float)
        return np.concatenate(
            [self._K @ (x[:3] - self._q0), self._Kr * x[3:6], self._minv * x[6:9], self._Iinv @ x[9:12]]
        )

    def structure(self, x, ctx: Context | None = None):
        """J = [[0, 0, I, 0], [0, 0, 0, J_r⁻¹], [−I, 0, 0, 0], [0, −J_r⁻ᵀ, 0, L̂]],
        R = blkdiag(0, 0, D, D_r), g = [0; 0; (I, 0); (0, Rᵀ)] (12×12, 12×12, 12×6)."""
        x = np.asarray(x, dtype=float)
        Jri = _right_jacobian3_inverse(x[3:6])
        J = np.zeros((12, 12))
        J[0:3, 6:9] = np.eye(3)
        J[6:9, 0:3] = -np.eye(3)
        J[3:6, 9:12] = Jri
        J[9:12, 3:6] = -Jri.T
        J[9:12, 9:12] = _hat3(x[9:12])
        R = np.zeros((12, 12))
        R[6:9, 6:9] = self._D
        R[9:12, 9:12] = np.diag(self._Dr)
        g = np.zeros((12, 6))
        g[6:9, 0:3] = np.eye(3)
        g[9:12, 3:6] = self.rotation(x).T
        return J, R, g

    def outputs(self, x, u=None, ctx: Context | None = None) -> np.ndarray:
        """V_hum = (M⁻¹p, R I⁻¹L)."""
        x = np.asarray(x, dtype=float)
        return np.concatenate([self._minv * x[6:9], self.angular_velocity(x)])

    def state_derivative(self, x, u, ctx: Context | None = None) -> np.ndarray:
        """(q̇, ψ̇, ṗ, L̇); see the module docstring."""
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        psi, L = x[3:6], x[9:12]
        v = self._minv * x[6:9]
        w = self._Iinv @ L
        Jri = _right_jacobian3_inverse(psi)
        R = self._R0 @ _exp3(psi)
        out = np.empty(12)
        out[0:3] = v
        out[3:6] = Jri @ w
        out[6:9] = u[0:3] - self._K @ (x[:3] - self._q0) - self._D @ v
        out[9:12] = -Jri.T @ (self._Kr * psi) + np.cross(L, w) - self._Dr * w + R.T @ u[3:6]
        return out

    def dissipated_power(self, x, u=None, ctx: Context | None = None) -> float:
        """q̇ᵀDq̇ + ω_bᵀD_rω_b, W (≥ 0)."""
        x = np.asarray(x, dtype=float)
        v = self._minv * x[6:9]
        w = self._Iinv @ x[9:12]
        return float(v @ self._D @ v + w @ (self._Dr * w))

    def signals(self, x, ctx: Context | None = None) -> dict[str, np.ndarray]:
        """``surface_pose`` (16, row-major)."""
        return {"surface_pose": self.surface_pose(x).reshape(16)}

    def state_derivative_and_powers(self, x, u, ctx: Context | None = None):
        """``(ẋ, P_d, 0, 0)`` (the network's hot path)."""
        return self.state_derivative(x, u, ctx), self.dissipated_power(x), 0.0, 0.0
