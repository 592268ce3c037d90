"""Flexible-joint robot arm in port-Hamiltonian form (PHYSICS.md §2, Spong's reduced model).

State ``x = (q, θ, p, p_θ) ∈ ℝ⁴ⁿ`` with ``p = M(q)q̇`` and ``p_θ = Bθ̇``; storage

    H = ½ pᵀM(q)⁻¹p + ½ p_θᵀB⁻¹p_θ + ½(θ − q)ᵀK(θ − q) + U_g(q),

explicit form ``ẋ = (J − R)∂H/∂x + G_m τ_m + G_e(q) W`` with ports ``motor`` (τ_m in, θ̇ out) and
``tool`` (the wrench W on the head, at the head-frame origin with world axes, in; the head twist
``V_head = J_R(q)q̇`` out).  Spong's assumption (erratum 11): each rotor is symmetric about its axis,
its mass is lumped into the preceding link and its kinetic energy comes only from its own spin.

The Pinocchio ``Model`` is a parameter (constant, shared); the ``pinocchio.Data`` is private scratch
workspace, one per arm object (not thread-safe: use one arm object per thread).
Pinocchio is imported here only (docs/developer.md, import order).
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from .._validation import as_diagonal, as_params, require_nonnegative, require_positive
from ..errors import ParameterError
from ..linearization import LocalJacobian
from ..ports import FLOW_OUT, PortKind, PowerPort, SignalPort
from ..system import AbstractPHSystem, Context

__all__ = ["ArmParams", "FlexibleJointArm", "BUNDLED_URDF"]

#: Name of the bundled 4-DOF arm's URDF inside the package data (PHYSICS.md §9.1).
BUNDLED_URDF = "arm4.urdf"

# Module-level aliases: one attribute lookup less per call in the hot loop (state_derivative).
_ndarray = np.ndarray
_F64 = np.dtype(np.float64)
_crba = pin.crba
_chol_decompose = pin.cholesky.decompose
_chol_solve = pin.cholesky.solve
_coriolis = pin.computeCoriolisMatrix
_gravity = pin.computeGeneralizedGravity
_frame_jacobian = pin.getFrameJacobian
_frame_placement = pin.updateFramePlacement
_potential = pin.computePotentialEnergy
_forward_kinematics = pin.forwardKinematics
_minv = pin.cholesky.computeMinv
_rnea_derivatives = pin.computeRNEADerivatives
_gravity_derivatives = pin.computeGeneralizedGravityDerivatives
_fk_derivatives = pin.computeForwardKinematicsDerivatives
_frame_velocity_derivatives = pin.getFrameVelocityDerivatives

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}

# Defaults for robots of example-robot-data: head frame, and the joints kept (None = all).
_ROBOT_DEFAULTS = {
    "ur5": ("tool0", None),
    "ur5_limited": ("tool0", None),
    "ur3": ("tool0", None),
    "ur10": ("tool0", None),
    "panda": ("panda_hand_tcp", tuple(f"panda_joint{i}" for i in range(1, 8))),
    "panda_collision": ("panda_hand_tcp", tuple(f"panda_joint{i}" for i in range(1, 8))),
}


def _vector_field(name: str, value, size: int | None) -> np.ndarray:
    """A diagonal given as a vector (or a diagonal matrix; a scalar only if `size` is known)."""
    arr = np.asarray(value, dtype=float) if not isinstance(value, np.ndarray) else value
    if size is None:
        if arr.ndim == 0:
            raise ParameterError(
                f"`{name}` must be a vector (n,) of the joint values (or a diagonal (n, n) matrix); "
                f"got a scalar. Hint: FlexibleJointArm.from_example_robot_data accepts scalars."
            )
        size = arr.shape[0]
    out = as_diagonal(name, arr, size).copy()
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class ArmParams:
    """Elasticity, rotor and damping parameters of a flexible-joint arm (PHYSICS.md §2, §9.1).

    Diagonal matrices are given as vectors of length n (the number of joints); a diagonal (n, n)
    matrix is accepted too.  `motor_friction` may be a scalar (the same for every joint).

    Parameters
    ----------
    stiffness : array_like, shape (n,)
        K, joint stiffness, N·m/rad, > 0.
    rotor_inertia : array_like, shape (n,)
        B = diag(N²J_rotor), reflected rotor inertia (link side), kg·m², > 0.
    joint_damping : array_like, shape (n,)
        D_j, physical joint damping parallel to the spring, N·m·s/rad, ≥ 0.
    motor_friction : array_like or float, shape (n,)
        D_m, viscous motor friction, N·m·s/rad, ≥ 0 (default 0).
    head_frame : str
        Name of the Pinocchio frame of the massage head: the centre of its sphere.
    head_radius : float
        Radius of the spherical head, m, > 0.

    Examples
    --------
    >>> p = ArmParams.default()
    >>> p.n_joints, float(p.stiffness[0]), p.head_frame
    (4, 400.0, 'massage_head')
    """

    stiffness: np.ndarray  # K, N·m/rad, (n,)
    rotor_inertia: np.ndarray  # B, kg·m², (n,)
    joint_damping: np.ndarray  # D_j, N·m·s/rad, (n,)
    motor_friction: np.ndarray | float = 0.0  # D_m, N·m·s/rad, (n,) or scalar
    head_frame: str = "massage_head"  # frame at the centre of the spherical head
    head_radius: float = 0.02  # R, m

    def __post_init__(self):
        K = _vector_field("stiffness", self.stiffness, None)
        n = K.shape[0]
        if n == 0:
            raise ParameterError("`stiffness` must have at least one entry; got shape (0,).")
        require_positive("stiffness", K)
        B = _vector_field("rotor_inertia", self.rotor_inertia, n)
        require_positive("rotor_inertia", B)
        Dj = _vector_field("joint_damping", self.joint_damping, n)
        require_nonnegative("joint_damping", Dj)
        Dm = _vector_field("motor_friction", self.motor_friction, n)
        require_nonnegative("motor_friction", Dm)
        if not isinstance(self.head_frame, str) or not self.head_frame:
            raise ParameterError(f"`head_frame` must be a non-empty frame name; got {self.head_frame!r}.")
        r = require_positive("head_radius", self.head_radius)
        object.__setattr__(self, "stiffness", K)
        object.__setattr__(self, "rotor_inertia", B)
        object.__setattr__(self, "joint_damping", Dj)
        object.__setattr__(self, "motor_friction", Dm)
        object.__setattr__(self, "head_radius", float(r))

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self.stiffness.shape[0])

    @classmethod
    def default(cls) -> ArmParams:
        """The defaults of the bundled 4-DOF arm (PHYSICS.md §9.1)."""
        return cls(
            stiffness=np.array([400.0, 400.0, 200.0, 200.0]),
            rotor_inertia=np.array([0.30, 0.30, 0.10, 0.10]),
            joint_damping=np.array([1.0, 1.0, 0.5, 0.5]),
            motor_friction=0.0,
            head_frame="massage_head",
            head_radius=0.02,
        )

    def without_damping(self) -> ArmParams:
        """The same parameters with D_j = D_m = 0 (a conservative arm, for tests)."""
        return replace(self, joint_damping=np.zeros(self.n_joints), motor_friction=0.0)

    def __eq__(self, other):
        if not isinstance(other, ArmParams):
            return NotImplemented
        return (
            self.head_frame == other.head_frame
            and self.head_radius == other.head_radius
            and all(
                np.array_equal(getattr(self, f), getattr(other, f))
                for f in ("stiffness", "rotor_inertia", "joint_damping", "motor_friction")
            )
        )

    def __hash__(self):
        return hash(
            (
                self.head_frame,
                self.head_radius,
                *(tuple(getattr(self, f)) for f in ("stiffness", "rotor_inertia", "joint_damping")),
                tuple(self.motor_friction),
            )
        )


class FlexibleJointArm(AbstractPHSystem):
    """A flexible-joint serial arm as a PH system (PHYSICS.md §2).

    Build it with :meth:`bundled`, :meth:`from_urdf`, :meth:`from_model` or
    :meth:`from_example_robot_data`.

    Parameters
    ----------
    model : pinocchio.Model
        Rigid-link model with fixed base, revolute joints only (nq = nv = n); gravity from the model.
    params : ArmParams
        Elasticity and damping; ``params.n_joints`` must equal n and ``params.head_frame`` must name
        a frame of `model`.

    Notes
    -----
    State ``(q, θ, p, p_θ)`` (4n).  Input ``u = (τ_m, W)`` (n + 6): motor torque (link side, N·m) and
    the wrench on the head ``(f, τ)`` at the head-frame origin in world axes.  Output ``y = (θ̇, V_head)``
    with ``V_head = J_R(q)q̇`` the head twist ``(v, ω)`` at the same point and axes
    (LOCAL_WORLD_ALIGNED).  Power balance (PHYSICS.md §2):
    ``Ḣ = −(θ̇ − q̇)ᵀD_j(θ̇ − q̇) − θ̇ᵀD_mθ̇ + θ̇ᵀτ_m + V_headᵀW``.

    Examples
    --------
    >>> arm = FlexibleJointArm.bundled()
    >>> x = arm.rest_state(np.zeros(4))
    >>> round(float(arm.gravity(np.zeros(4))[1]), 2)  # shoulder pitch, arm horizontal, N·m
    -13.24
    >>> u = np.concatenate([arm.gravity(np.zeros(4)), np.zeros(6)])  # motor holds τ_m = g(q)
    >>> bool(np.allclose(arm.state_derivative(x, u), 0.0, atol=1e-12))
    True
    """

    def __init__(self, model, params: ArmParams):
        as_params("params", params, ArmParams)
        _check_model(model)
        n = int(model.nv)
        if params.n_joints != n:
            raise ParameterError(
                f"`params` has {params.n_joints} joints (length of `stiffness`) but the model has {n}."
            )
        names = [f.name for f in model.frames]
        if not model.existFrame(params.head_frame):
            close = difflib.get_close_matches(params.head_frame, names, n=3)
            hint = f" Close matches: {', '.join(repr(c) for c in close)}." if close else ""
            raise ParameterError(f"`head_frame` {params.head_frame!r} is not a frame of the model.{hint}")
        # ---- parameters (constant)
        self._model = model
        self._params = params
        self._n = n
        self._fid = int(model.getFrameId(params.head_frame))
        self._K = params.stiffness
        self._Binv = 1.0 / params.rotor_inertia
        self._Dj = params.joint_damping
        self._Dm = params.motor_friction
        self._has_motor_friction = bool(np.any(self._Dm != 0))
        self._layout = (("q", n), ("theta", n), ("p", n), ("p_theta", n))
        self._ports = (
            PowerPort("motor", n, FLOW_OUT, PortKind.JOINT, "joint"),
            PowerPort("tool", 6, FLOW_OUT, PortKind.SPATIAL, "world"),
        )
        self.signal_outputs = (
            SignalPort("joint_state", 4 * n, "q (rad), θ (rad), q̇ (rad/s), θ̇ (rad/s), n each"),
            SignalPort("head_pose", 16, "T_w,head: pose of the head-sphere centre in world, 4x4 row-major"),
        )
        # ---- workspace (scratch, private)
        self._data = model.createData()
        self._LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        # one-entry memo of the x-only quantities (workspace, see _Kinematics); key = x.tobytes()
        self._memo_key: bytes | None = None
        self._memo: _Kinematics | None = None
        self._js_scale = np.concatenate([np.ones(2 * n), np.zeros(n), self._Binv])  # x ↦ (q, θ, 0, θ̇)
        # joint state ↦ (θ − q, θ̇ − q̇) (each column one +1 and one −1: exact differences)
        self._diff_map = np.zeros((4 * n, 2 * n))
        self._diff_map[n : 2 * n, :n] = self._diff_map[3 * n :, n:] = np.eye(n)
        self._diff_map[:n, :n] = self._diff_map[2 * n : 3 * n, n:] = -np.eye(n)
        self._KDj = np.concatenate([self._K, self._Dj])
        self._copy_results = self._results_are_views()
        self._jac_tpl = None  # constant blocks of local_jacobian (workspace, built on first use)
        self._diag = np.diag_indices(n)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_model(cls, model, params: ArmParams) -> FlexibleJointArm:
        """Arm from a Pinocchio model (copied, so later changes to `model` do not leak in)."""
        if not isinstance(model, pin.Model):
            raise ParameterError(f"`model` must be a pinocchio.Model; got {type(model).__name__}.")
        return cls(pin.Model(model), params)

    @classmethod
    def from_urdf(cls, path, params: ArmParams, *, head_frame: str | None = None) -> FlexibleJointArm:
        """Arm from a URDF file (fixed base); `head_frame` overrides ``params.head_frame``."""
        p = Path(path)
        if not p.is_file():
            raise ParameterError(f"`path` must be an existing URDF file; got {str(path)!r}.")
        try:
            model = pin.buildModelFromUrdf(str(p))
        except (RuntimeError, ValueError) as exc:
            raise ParameterError(f"`path` {str(path)!r} could not be parsed as URDF: {exc}") from exc
        if head_frame is not None:
            params = replace(params, head_frame=head_frame)
        return cls(model, params)

    @classmethod
    def bundled(cls, params: ArmParams | None = None) -> FlexibleJointArm:
        """Our 4-DOF anthropomorphic compliant arm (PHYSICS.md §9.1; ``data/arm4.urdf``).

        `params` defaults to :meth:`ArmParams.default`.  The head frame ``massage_head`` is the centre
        of the R = 0.02 m head sphere, 0.36 m from the elbow.
        """
        params = ArmParams.default() if params is None else params
        with resources.as_file(resources.files("phmassage") / "data" / BUNDLED_URDF) as path:
            return cls.from_urdf(path, params)

    @classmethod
    def from_example_robot_data(
        cls,
        name: str,
        params: ArmParams | None = None,
        *,
        joints=None,
        head_frame: str | None = None,
        stiffness=1000.0,
        rotor_inertia=0.3,
        joint_damping=1.0,
        motor_friction=0.0,
        head_radius: float = 0.02,
    ) -> FlexibleJointArm:
        """Arm from a robot of ``example-robot-data`` (the ``robots`` extra).

        Parameters
        ----------
        name : str
            Robot name (``"ur5"``, ``"panda"``, ...).
        params : ArmParams, optional
            Full parameters; if None they are built from the scalar-or-vector keywords below.
        joints : sequence of str, optional
            Joints to keep; the others are locked at the neutral configuration
            (``pin.buildReducedModel``).  Default: all, except for ``panda`` (its 7 arm joints).
        head_frame : str, optional
            Overrides ``params.head_frame``; default ``tool0`` (UR), ``panda_hand_tcp`` (panda),
            else the last frame of the model.
        stiffness, rotor_inertia, joint_damping, motor_friction : float or array_like
            K (N·m/rad), B (kg·m²), D_j, D_m (N·m·s/rad), used when `params` is None.
        head_radius : float
            R, m, used when `params` is None.

        Raises
        ------
        ParameterError
            Unknown robot `name` (with close matches), a joint that is not revolute or nq ≠ nv.
        ModuleNotFoundError
            ``example_robot_data`` is not installed.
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
        _check_model(model, what=f"robot {name!r}")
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
        return cls(model, params)

    # ------------------------------------------------------------------ declaration
    @property
    def state_layout(self):
        return self._layout

    @property
    def ports(self):
        return self._ports

    @property
    def params(self) -> ArmParams:
        return self._params

    @property
    def model(self):
        """The Pinocchio model (a parameter: do not modify)."""
        return self._model

    @property
    def n_joints(self) -> int:
        return self._n

    @property
    def head_frame_id(self) -> int:
        return self._fid

    @property
    def head_radius(self) -> float:
        """Radius of the spherical head, m; the head frame is the sphere centre."""
        return self._params.head_radius

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(self._model.names[i] for i in range(1, self._model.njoints))

    @property
    def lower_limits(self) -> np.ndarray:
        """Lower joint position limits, rad."""
        return np.array(self._model.lowerPositionLimit, dtype=float)

    @property
    def upper_limits(self) -> np.ndarray:
        """Upper joint position limits, rad."""
        return np.array(self._model.upperPositionLimit, dtype=float)

    @property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` joint position limits, rad."""
        return self.lower_limits, self.upper_limits

    @property
    def effort_limits(self) -> np.ndarray:
        """Joint effort limits, N·m."""
        return np.array(self._model.effortLimit, dtype=float)

    @property
    def velocity_limits(self) -> np.ndarray:
        """Joint velocity limits, rad/s."""
        return np.array(self._model.velocityLimit, dtype=float)

    def __repr__(self) -> str:
        return f"FlexibleJointArm({self._model.name!r}, n={self._n}, head_frame={self._params.head_frame!r})"

    # ------------------------------------------------------------------ rigid-body quantities
    def mass_matrix(self, q) -> np.ndarray:
        """M(q), link inertia matrix (n, n), kg·m², symmetric (from ``pin.crba``, upper triangle)."""
        M = pin.crba(self._model, self._data, np.asarray(q, dtype=float))
        return np.triu(M) + np.triu(M, 1).T

    def gravity(self, q) -> np.ndarray:
        """g(q) = ∂U_g/∂q, N·m (sign of ``Mq̈ + Cq̇ + g = τ``)."""
        return pin.computeGeneralizedGravity(self._model, self._data, np.asarray(q, dtype=float)).copy()

    def _gravity_unchecked(self, q: np.ndarray) -> np.ndarray:
        """:meth:`gravity` without the conversion: internal, for hot loops (the controller's chord
        solver).  `q` must be a float64 array of shape (n,); the result is an array of its own.

        Runs Pinocchio on the private Data (as :meth:`gravity` does); the memo keeps no views of it.
        """
        g = _gravity(self._model, self._data, q)
        return g.copy() if self._copy_results else g

    def _potential_unchecked(self, q: np.ndarray) -> float:
        """:meth:`potential_energy` without the conversion: internal, for hot paths (the
        controller's storage).  `q` must be a float64 array of shape (n,)."""
        return float(_potential(self._model, self._data, q))

    def gravity_derivative(self, q) -> np.ndarray:
        """∂g/∂q (n, n), N·m/rad, symmetric (the Hessian of U_g)."""
        dg = pin.computeGeneralizedGravityDerivatives(self._model, self._data, np.asarray(q, dtype=float))
        return np.array(dg, dtype=float)

    def potential_energy(self, q) -> float:
        """U_g(q), gravitational potential energy, J (Pinocchio's zero)."""
        return float(pin.computePotentialEnergy(self._model, self._data, np.asarray(q, dtype=float)))

    def kinetic_energy(self, q, dq) -> float:
        """½q̇ᵀM(q)q̇, link kinetic energy, J (the rotors' ½θ̇ᵀBθ̇ is not included)."""
        dq = np.asarray(dq, dtype=float)
        return float(0.5 * dq @ self.mass_matrix(q) @ dq)

    def coriolis_matrix(self, q, v) -> np.ndarray:
        """C(q, v) (n, n) with ``Ṁ = C + Cᵀ`` (``pin.computeCoriolisMatrix``)."""
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        return pin.computeCoriolisMatrix(self._model, self._data, q, v).copy()

    def head_pose(self, q) -> np.ndarray:
        """T_w,head (4, 4): pose of the head frame (sphere centre) in world."""
        m, d = self._model, self._data
        pin.forwardKinematics(m, d, np.asarray(q, dtype=float))
        return pin.updateFramePlacement(m, d, self._fid).homogeneous.copy()

    def head_jacobian(self, q) -> np.ndarray:
        """J_R(q) (6, n): head twist ``(v, ω)`` at the head-frame origin, world axes (LOCAL_WORLD_ALIGNED)."""
        q = np.asarray(q, dtype=float)
        return pin.computeFrameJacobian(self._model, self._data, q, self._fid, self._LWA).copy()

    # ------------------------------------------------------------------ memo of one state (workspace)
    def _kin(self, x) -> _Kinematics:
        """The input-free quantities of the state `x`, computed once per distinct x.

        A network evaluation asks the arm for its signals, outputs, state derivative and
        dissipation at the same x; the Pinocchio passes run once (``crba`` + Cholesky here,
        the rest in :meth:`_fill`).  The memo holds arrays of its own only (never views of the
        Pinocchio Data, which the controller's gravity calls overwrite) and is keyed on the bytes
        of x, so a caller mutating its array in place gets a fresh evaluation.  The hot-path
        methods (:meth:`signals`, :meth:`outputs`, :meth:`state_derivative_and_powers`,
        :meth:`hamiltonian`) inline this lookup.
        """
        if type(x) is not _ndarray or x.dtype is not _F64:
            x = np.asarray(x, dtype=float)
        key = x.tobytes()
        if key == self._memo_key:
            return self._memo
        return self._evaluate(x, key)

    def _evaluate(self, x, key: bytes) -> _Kinematics:
        """A new memo entry for `x` (float64 array, bytes `key`): q̇ = M⁻¹p, θ̇ = B⁻¹p_θ, joint state."""
        m, d, n = self._model, self._data, self._n
        js = x * self._js_scale  # (q, θ, 0, B⁻¹p_θ): a copy of its own, q̇ goes in below
        _crba(m, d, js[:n])
        _chol_decompose(m, d)
        dq = _chol_solve(m, d, x[2 * n : 3 * n])
        if self._copy_results:
            dq = dq.copy()
        js[2 * n : 3 * n] = dq
        k = _Kinematics()
        k.js, k.dq, k.dth = js, dq, js[3 * n :]
        k.full = False
        k.pose = k.diss = k.U = k.H = k.Minv = None
        self._memo_key, self._memo = key, k
        return k

    def _full(self, x) -> _Kinematics:
        """:meth:`_kin` plus the Coriolis, gravity, Jacobian and head-pose quantities (PHYSICS.md §2)."""
        k = self._kin(x)
        if not k.full:
            self._fill(k)
        return k

    def _fill(self, k: _Kinematics) -> None:
        """Complete the memo entry `k`: C(q,q̇)ᵀq̇, g, τ, τ_J, J_R, the pose, ṗ without W, P_d."""
        m, d, n, fid = self._model, self._data, self._n, self._fid
        js, dq, dth = k.js, k.dq, k.dth
        q = js[:n]
        C = _coriolis(m, d, q, dq)  # also fills the joint placements and Jacobians for q
        Jr = _frame_jacobian(m, d, fid, self._LWA)
        if k.pose is None:
            pose = _frame_placement(m, d, fid).homogeneous.reshape(16)
            k.pose = pose.copy() if self._copy_results else pose
        g = _gravity(m, d, q)
        if self._copy_results:
            Jr, g = Jr.copy(), g.copy()
        cq = dq.dot(C)  # C(q, q̇)ᵀq̇
        diff = js.dot(self._diff_map)  # (θ − q, θ̇ − q̇), exactly (one ±1 pair per column)
        td = diff * self._KDj  # (τ, D_j r) = (K(θ − q), D_j(θ̇ − q̇))
        tau, djr = td[:n], td[n:]
        tau_j = tau + djr
        if self._has_motor_friction:
            k.fric = self._Dm * dth
            k.diss = float(diff[n:].dot(djr) + dth.dot(k.fric))
        else:
            k.diss = float(diff[n:].dot(djr))
        k.cq, k.g, k.tau, k.tau_j, k.Jr = cq, g, tau, tau_j, Jr
        k.sd_base = cq + tau_j - g  # ṗ without the tool wrench
        k.full = True

    def _pose(self, k: _Kinematics) -> np.ndarray:
        """T_w,head (16, row-major) of the memo entry `k` (forward kinematics only)."""
        m, d = self._model, self._data
        _forward_kinematics(m, d, k.js[: self._n])
        pose = _frame_placement(m, d, self._fid).homogeneous.reshape(16)
        k.pose = pose = pose.copy() if self._copy_results else pose
        return pose

    def _results_are_views(self) -> bool:
        """Whether a Pinocchio result the memo keeps (q̇, J_R, g, the head pose) may be a view.

        The bindings of this Pinocchio return copies (numpy owns them); a binding that returned
        views of the Data (which the controller's gravity calls overwrite) makes the memo copy them.
        """
        m, d, n = self._model, self._data, self._n
        q, v = np.zeros(n), np.zeros(n)
        _crba(m, d, q)
        _chol_decompose(m, d)
        kept = [_chol_solve(m, d, v)]
        _coriolis(m, d, q, v)
        kept.append(_frame_jacobian(m, d, self._fid, self._LWA))
        kept.append(_frame_placement(m, d, self._fid).homogeneous)
        kept.append(_gravity(m, d, q))
        return not all(type(a) is _ndarray and a.flags.owndata for a in kept)

    # ------------------------------------------------------------------ state helpers
    def velocities(self, x) -> tuple[np.ndarray, np.ndarray]:
        """``(q̇, θ̇)`` = ``(M⁻¹p, B⁻¹p_θ)``, rad/s."""
        k = self._kin(x)
        return k.dq.copy(), k.dth.copy()

    def joint_torque(self, x) -> np.ndarray:
        """τ_J = K(θ − q) + D_j(θ̇ − q̇), the torque transmitted by the joints, N·m."""
        n = self._n
        x = np.asarray(x, dtype=float)
        dq, dth = self.velocities(x)
        return self._K * (x[n : 2 * n] - x[:n]) + self._Dj * (dth - dq)

    def spring_torque(self, x) -> np.ndarray:
        """τ = K(θ − q), N·m."""
        n = self._n
        x = np.asarray(x, dtype=float)
        return self._K * (x[n : 2 * n] - x[:n])

    def state_from(self, q, theta, dq, dtheta) -> np.ndarray:
        """The state ``(q, θ, M(q)q̇, Bθ̇)`` from angles (rad) and velocities (rad/s)."""
        n = self._n
        q = np.asarray(q, dtype=float).reshape(n)
        dq = np.asarray(dq, dtype=float).reshape(n)
        theta = np.asarray(theta, dtype=float).reshape(n)
        dtheta = np.asarray(dtheta, dtype=float).reshape(n)
        return np.concatenate([q, theta, self.mass_matrix(q) @ dq, dtheta / self._Binv])

    def rest_state(self, q) -> np.ndarray:
        """Static equilibrium at link angles q: θ = q + K⁻¹g(q), zero velocities.

        It is an equilibrium of the arm with the motor torque ``τ_m = K(θ − q) = g(q)`` and ``W = 0``
        (with ``τ_m = 0`` the rotors start to accelerate: ``ṗ_θ = −g(q)``).
        """
        q = np.asarray(q, dtype=float).reshape(self._n)
        z = np.zeros(self._n)
        return np.concatenate([q, q + self.gravity(q) / self._K, z, z])

    def default_state(self) -> np.ndarray:
        """:meth:`rest_state` at q = 0 (the bundled arm: horizontal along +x)."""
        return self.rest_state(np.zeros(self._n))

    def _lookup(self, x):
        """``(x as a float array, its memo entry)`` (keyed on the bytes, evaluated if new)."""
        if type(x) is not _ndarray or x.dtype is not _F64:
            x = np.asarray(x, dtype=float)
        key = x.tobytes()
        return x, (self._memo if key == self._memo_key else self._evaluate(x, key))

    # ------------------------------------------------------------------ PH structure
    def hamiltonian(self, x, ctx: Context | None = None) -> float:
        """H = ½pᵀM⁻¹p + ½p_θᵀB⁻¹p_θ + ½(θ − q)ᵀK(θ − q) + U_g(q), J (PHYSICS.md §2)."""
        x, k = self._lookup(x)
        H = k.H
        if H is None:
            n = self._n
            js = k.js
            q = js[:n]
            if k.U is None:
                k.U = float(_potential(self._model, self._data, q))
            delta = js[n : 2 * n] - q
            tau = k.tau if k.full else self._K * delta  # K(θ − q)
            # ½aᵀb = ½(aᵀb) exactly; B⁻¹p_θ = θ̇ (the memo's)
            H = k.H = (
                0.5 * float(x[2 * n : 3 * n].dot(k.dq))
                + 0.5 * float(x[3 * n :].dot(k.dth))
                + 0.5 * float(delta.dot(tau))
                + k.U
            )
        return H

    def grad_hamiltonian(self, x, ctx: Context | None = None) -> np.ndarray:
        """∂H/∂x = (−C(q,q̇)ᵀq̇ − τ + g(q), τ, q̇, θ̇), τ = K(θ − q) (PHYSICS.md §2)."""
        k = self._full(x)
        return np.concatenate([-k.cq - k.tau + k.g, k.tau, k.dq, k.dth])

    def structure(self, x, ctx: Context | None = None):
        """``(J, R, g)`` of PHYSICS.md §2: J = [[0, I₂ₙ], [−I₂ₙ, 0]],
        R = blkdiag(0₂ₙ, [[D_j, −D_j], [−D_j, D_j + D_m]]), g = [G_m | G_e(q)]."""
        n = self._n
        N = 4 * n
        J = np.zeros((N, N))
        J[: 2 * n, 2 * n :] = np.eye(2 * n)
        J[2 * n :, : 2 * n] = -np.eye(2 * n)
        R = np.zeros((N, N))
        Dj = np.diag(self._Dj)
        R[2 * n : 3 * n, 2 * n : 3 * n] = Dj
        R[2 * n : 3 * n, 3 * n :] = -Dj
        R[3 * n :, 2 * n : 3 * n] = -Dj
        R[3 * n :, 3 * n :] = Dj + np.diag(self._Dm)
        g = np.zeros((N, n + 6))
        g[3 * n :, :n] = np.eye(n)
        g[2 * n : 3 * n, n:] = self.head_jacobian(np.asarray(x, dtype=float)[:n]).T
        return J, R, g

    # ------------------------------------------------------------------ evaluation
    def outputs(self, x, u=None, ctx: Context | None = None) -> np.ndarray:
        """y = (θ̇, V_head), V_head = J_R(q)q̇ (LOCAL_WORLD_ALIGNED, linear first)."""
        x, k = self._lookup(x)
        if not k.full:
            self._fill(k)
        return np.concatenate((k.dth, k.Jr.dot(k.dq)))

    def state_derivative(self, x, u, ctx: Context | None = None) -> np.ndarray:
        """ẋ = (J − R)∂H/∂x + G_m τ_m + G_e(q)W, evaluated in component form (PHYSICS.md §2).

        ``q̇ = M⁻¹p``, ``θ̇ = B⁻¹p_θ``, ``ṗ = C(q,q̇)ᵀq̇ + τ_J − g(q) + J_RᵀW``,
        ``ṗ_θ = τ_m − τ_J − D_mθ̇``.  Pinocchio calls on the private Data, once per distinct x
        (:meth:`_kin`, :meth:`_fill`): ``crba``, the sparse Cholesky of M (decompose, solve),
        ``computeCoriolisMatrix``, ``getFrameJacobian`` and ``updateFramePlacement`` (joint
        Jacobians and placements from the Coriolis pass), ``computeGeneralizedGravity``.
        """
        return self.state_derivative_and_powers(x, u, ctx)[0]

    def state_derivative_and_powers(self, x, u, ctx: Context | None = None):
        """``(ẋ, P_d, 0, 0)`` from one memo lookup (the network's hot path)."""
        x, k = self._lookup(x)
        if not k.full:
            self._fill(k)
        if type(u) is not _ndarray:
            u = np.asarray(u, dtype=float)
        n = self._n
        dpth = u[:n] - k.tau_j
        if self._has_motor_friction:
            dpth -= k.fric
        # (q̇, θ̇) = js[2n:]; ṗ = Cᵀq̇ + τ_J − g + J_RᵀW; ṗ_θ = τ_m − τ_J − D_mθ̇
        return np.concatenate((k.js[2 * n :], k.sd_base + u[n:].dot(k.Jr), dpth)), k.diss, 0.0, 0.0

    def dissipated_power(self, x, u=None, ctx: Context | None = None) -> float:
        """(θ̇ − q̇)ᵀD_j(θ̇ − q̇) + θ̇ᵀD_mθ̇, W (≥ 0)."""
        k = self._kin(x)
        if k.diss is None:  # as in _fill
            r = k.dth - k.dq
            diss = r.dot(self._Dj * r)
            if self._has_motor_friction:
                diss = diss + k.dth.dot(self._Dm * k.dth)
            k.diss = float(diss)
        return k.diss

    def signals(self, x, ctx: Context | None = None) -> dict[str, np.ndarray]:
        """``joint_state`` (q, θ, q̇, θ̇) and ``head_pose`` (T_w,head, 16, row-major)."""
        x, k = self._lookup(x)
        pose = k.pose
        if pose is None:
            pose = self._pose(k)
        return {"joint_state": k.js.copy(), "head_pose": pose.copy()}

    def signal(self, name: str, x, ctx: Context | None = None) -> np.ndarray:
        """One signal; ``head_pose`` of a state not in the memo by forward kinematics and the frame
        placement only (no crba, Cholesky or q̇; the memo is left as it is)."""
        if name != "head_pose":
            return self.signals(x, ctx)[name]
        if type(x) is not _ndarray or x.dtype is not _F64:
            x = np.asarray(x, dtype=float)
        key = x.tobytes()
        if key == self._memo_key:
            k = self._memo
            pose = k.pose
            if pose is None:
                pose = self._pose(k)
            return pose.copy()
        m, d = self._model, self._data
        _forward_kinematics(m, d, x[: self._n])
        return _frame_placement(m, d, self._fid).homogeneous.reshape(16).copy()

    # ------------------------------------------------------------------ linearization
    def _derivatives(self, x) -> _Kinematics:
        """:meth:`_full` plus M⁻¹, ``D = [∂M/∂q_k q̇]_k`` and ∂(J_R q̇)/∂q|_q̇ (Pinocchio's derivatives).

        ``D`` comes from ``computeRNEADerivatives(q, 0, a = q̇)``: ``∂τ/∂q = ∂(M(q)a)/∂q + ∂g/∂q``,
        less ``computeGeneralizedGravityDerivatives``; the head-twist derivative from
        ``computeForwardKinematicsDerivatives`` + ``getFrameVelocityDerivatives`` (LOCAL_WORLD_ALIGNED,
        plus ``[ω]×J_v`` on the linear rows).
        """
        k = self._full(x)
        if k.Minv is not None:
            return k
        m, d, n = self._model, self._data, self._n
        q = k.js[:n]
        dq = k.dq
        zero = np.zeros(n)
        _crba(m, d, q)
        _chol_decompose(m, d)
        k.Minv = np.array(_minv(m, d))
        k.dg = np.array(_gravity_derivatives(m, d, q))
        _rnea_derivatives(m, d, q, zero, dq)
        k.D = np.array(d.dtau_dq) - k.dg
        _fk_derivatives(m, d, q, dq, zero)
        dV = np.array(_frame_velocity_derivatives(m, d, self._fid, self._LWA)[0])
        # Pinocchio's LOCAL_WORLD_ALIGNED derivative leaves out the turning of the world-aligned
        # axes' linear part: ∂(J_v q̇)/∂q = dv_dq[:3] + [ω]×J_v (checked against differences)
        w = k.Jr[3:].dot(dq)
        Jv = k.Jr[:3]
        dV[0] += w[1] * Jv[2] - w[2] * Jv[1]
        dV[1] += w[2] * Jv[0] - w[0] * Jv[2]
        dV[2] += w[0] * Jv[1] - w[1] * Jv[0]
        k.dV_dq = dV
        return k

    def _curvature(self, k, W) -> np.ndarray:
        """∂/∂q of ``C(q, q̇)ᵀq̇ + J_R(q)ᵀW`` at fixed q̇ and W, by forward differences (h = 1e-7 rad).

        The second-order terms (``½q̇ᵀ∂²M/∂q²q̇`` and the kinematic Hessian contracted with W),
        which Pinocchio's Python API does not give in one call: n evaluations of the Coriolis
        and frame-Jacobian kernels; relative accuracy ~1e-7 on these (small) terms.
        """
        m, d, n, fid, lwa = self._model, self._data, self._n, self._fid, self._LWA
        q, dq = k.js[:n], k.dq
        f0 = k.cq + W.dot(k.Jr)
        h = 1e-7
        shifted = q + h * np.eye(n)
        # row j: the shifted f at q + h e_j (transposed at the end)
        out = np.empty((n, n))
        for j in range(n):
            out[j] = dq.dot(_coriolis(m, d, shifted[j], dq))
            out[j] += W.dot(_frame_jacobian(m, d, fid, lwa))
        out -= f0
        out *= 1.0 / h
        return out.T

    def local_jacobian(self, x, u, ctx: Context | None = None, signal_tangents=None) -> LocalJacobian:
        """Closed-form derivatives of ``(ẋ, y)`` (PHYSICS.md §2), from Pinocchio's derivatives.

        With ``q̇ = M⁻¹p``, ``D = [∂M/∂q_k q̇]_k``, ``∂q̇/∂q|_p = −M⁻¹D`` and
        ``c = C(q,q̇)ᵀq̇ = ∂T/∂q|_q̇`` (so ``∂c/∂q̇ = Dᵀ``):

        * ``∂ṗ/∂q = ∂(c + J_RᵀW)/∂q|_q̇ − DᵀM⁻¹D − K + D_jM⁻¹D − ∂g/∂q``,
          ``∂ṗ/∂θ = K``, ``∂ṗ/∂p = (Dᵀ − D_j)M⁻¹``, ``∂ṗ/∂p_θ = D_jB⁻¹``, ``∂ṗ/∂W = J_Rᵀ``;
        * ``∂ṗ_θ/∂q = K − D_jM⁻¹D``, ``∂ṗ_θ/∂θ = −K``, ``∂ṗ_θ/∂p = D_jM⁻¹``,
          ``∂ṗ_θ/∂p_θ = −(D_j + D_m)B⁻¹``, ``∂ṗ_θ/∂τ_m = I``;
        * ``∂V_head/∂q = ∂(J_R q̇)/∂q|_q̇ − J_RM⁻¹D``, ``∂V_head/∂p = J_RM⁻¹``;
        * the dissipated power ``P_d = rᵀD_jr + θ̇ᵀD_mθ̇`` (r = θ̇ − q̇): ``∂P_d/∂q = 2(D_jr)ᵀM⁻¹D``,
          ``∂P_d/∂p = −2(D_jr)ᵀM⁻¹``, ``∂P_d/∂p_θ = 2(D_jr + D_mθ̇)ᵀB⁻¹``.

        The first term of ``∂ṗ/∂q`` (second derivatives of M and of J_R) is taken by forward
        differences of Pinocchio kernels (:meth:`_curvature`); everything else is exact.
        The arm reads no signals, so ``fs``/``ys`` are empty.
        """
        n = self._n
        k = self._derivatives(x)
        W = u[n:] if type(u) is np.ndarray else np.asarray(u, dtype=float)[n:]
        Minv, D, Dj = k.Minv, k.D, self._Dj
        MinvD = Minv.dot(D)
        DT = D.T
        Jr = k.Jr
        fx, fu, yx, yu = self._jac_template()
        i0, i2, i3 = slice(0, n), slice(2 * n, 3 * n), slice(3 * n, 4 * n)
        fx[i0, i0] = -MinvD
        fx[i0, i2] = Minv
        DjMinvD = Dj[:, None] * MinvD
        A = self._curvature(k, W) - DT.dot(MinvD) + DjMinvD - k.dg
        A[self._diag] -= self._K
        fx[i2, i0] = A
        DjMinv = Dj[:, None] * Minv
        fx[i2, i2] = DT.dot(Minv) - DjMinv
        B = -DjMinvD
        B[self._diag] += self._K
        fx[i3, i0] = B
        fx[i3, i2] = DjMinv
        fu[i2, n:] = Jr.T
        yx[n:, i0] = k.dV_dq - Jr.dot(MinvD)
        yx[n:, i2] = Jr.dot(Minv)
        # powers: P_d = rᵀD_j r + θ̇ᵀD_mθ̇ with r = θ̇ − q̇ (time and non-passive powers are zero)
        Djr = Dj * (k.dth - k.dq)
        px = np.zeros((3, 4 * n))
        px[0, i0] = 2.0 * Djr.dot(MinvD)
        px[0, i2] = -2.0 * Djr.dot(Minv)
        px[0, i3] = 2.0 * (Djr + self._Dm * k.dth) * self._Binv
        return LocalJacobian(fx, fu, yx, yu, {}, {}, px, np.zeros((3, n + 6)), {})

    def _jac_template(self):
        """Copies of the state-independent parts of :meth:`local_jacobian`'s blocks (built once)."""
        tpl = self._jac_tpl
        if tpl is None:
            n = self._n
            i1, i2, i3 = slice(n, 2 * n), slice(2 * n, 3 * n), slice(3 * n, 4 * n)
            fx = np.zeros((4 * n, 4 * n))
            fx[i1, i3] = np.diag(self._Binv)
            fx[i2, i1] = np.diag(self._K)
            fx[i2, i3] = np.diag(self._Dj * self._Binv)
            fx[i3, i1] = -np.diag(self._K)
            fx[i3, i3] = -np.diag((self._Dj + self._Dm) * self._Binv)
            fu = np.zeros((4 * n, n + 6))
            fu[i3, :n] = np.eye(n)
            yx = np.zeros((n + 6, 4 * n))
            yx[:n, i3] = np.diag(self._Binv)
            js = np.zeros((4 * n, 4 * n))
            js[: 2 * n, : 2 * n] = np.eye(2 * n)
            js[3 * n :, 3 * n :] = np.diag(self._Binv)
            # ε[k] = [e_k]×: ([ω]×R) = Σ_k ω_k ε[k]R, stacked (3k·3i, 3c) for one product with R
            eps = np.zeros((3, 3, 3))
            for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
                eps[a, c, b], eps[a, b, c] = 1.0, -1.0
            tpl = self._jac_tpl = (fx, fu, yx, np.zeros((n + 6, n + 6)), js, eps.reshape(9, 3))
        return tuple(a.copy() for a in tpl[:4])

    def signal_jacobians(self, x, ctx: Context | None = None) -> dict[str, np.ndarray]:
        """∂σ/∂x of ``joint_state`` and ``head_pose``: ``∂q̇/∂q = −M⁻¹D``, ``∂q̇/∂p = M⁻¹``,
        ``∂θ̇/∂p_θ = B⁻¹``; ``∂T/∂q_k = [[ω_k]×R, v_k; 0, 0]`` with ``(v_k, ω_k)`` column k of J_R."""
        n = self._n
        k = self._derivatives(x)
        if self._jac_tpl is None:
            self._jac_template()
        tpl = self._jac_tpl
        js = tpl[4].copy()
        js[2 * n : 3 * n, :n] = -k.Minv.dot(k.D)
        js[2 * n : 3 * n, 2 * n : 3 * n] = k.Minv
        R = k.pose.reshape(4, 4)[:3, :3]
        w = k.Jr[3:]  # (3, n): column j is ω_j
        # ([ω_j]×R)[i, c] = Σ_k ω_kj (ε[k]R)[i, c]: one (9, 3)·(3, n) product
        ER = tpl[5].dot(R).reshape(3, 3, 3).transpose(1, 2, 0).reshape(9, 3)  # (i·c, k)
        dT = np.zeros((4, 4, 4 * n))
        dT[:3, :3, :n] = ER.dot(w).reshape(3, 3, n)
        dT[:3, 3, :n] = k.Jr[:3]
        return {"joint_state": js, "head_pose": dT.reshape(16, 4 * n)}


class _Kinematics:
    """Input-free quantities of one arm state (private workspace of :meth:`FlexibleJointArm._kin`).

    ``js`` the joint state (q, θ, q̇, θ̇) (q and θ copied from x), ``dq`` q̇, ``dth`` θ̇ (a view of
    ``js``), lazily ``pose`` T_w,head (16), ``U`` U_g, ``H`` and ``diss``; with ``full``
    (:meth:`FlexibleJointArm._fill`): ``cq`` C(q,q̇)ᵀq̇, ``g``, ``tau`` K(θ − q), ``tau_j`` τ_J,
    ``Jr`` J_R(q), ``sd_base`` ``Cᵀq̇ + τ_J − g`` (ṗ without the tool wrench), ``diss``, ``fric``
    D_mθ̇ (with motor friction); ``Minv``, ``dg``, ``D``, ``dV_dq`` for the linearization
    (:meth:`FlexibleJointArm._derivatives`).  Nothing here is handed out without a copy.
    """

    __slots__ = (
        "js",
        "dq",
        "dth",
        "full",
        "pose",
        "U",
        "H",
        "diss",
        "cq",
        "g",
        "tau",
        "tau_j",
        "Jr",
        "sd_base",
        "fric",
        "Minv",
        "dg",
        "D",
        "dV_dq",
    )


def _broadcast(value, n: int):
    arr = np.asarray(value, dtype=float)
    return np.full(n, float(arr)) if arr.ndim == 0 else arr


def _check_model(model, what: str = "`model`") -> None:
    """Fixed-base, revolute joints only, nq = nv (PHYSICS.md §2)."""
    if not isinstance(model, pin.Model):
        raise ParameterError(f"`model` must be a pinocchio.Model; got {type(model).__name__}.")
    if model.nv == 0:
        raise ParameterError(f"{what} has no joints.")
    bad = [
        f"{model.names[i]} ({model.joints[i].shortname()})"
        for i in range(1, model.njoints)
        if model.joints[i].shortname() not in _REVOLUTE
    ]
    if model.nq != model.nv or bad:
        raise ParameterError(
            f"{what} must have revolute joints only with nq = nv (a flexible-joint arm); got nq = "
            f"{model.nq}, nv = {model.nv}, non-revolute joints: {', '.join(bad) or 'none'}. Hint: lock "
            f"them with `joints=` (from_example_robot_data) or pin.buildReducedModel."
        )
