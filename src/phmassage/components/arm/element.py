"""The flexible-joint arm as a port-Hamiltonian element (docs/physics.md §2, Spong's reduced model).

State ``x = (q, θ, p, p_θ) ∈ ℝ⁴ⁿ`` with ``p = M(q)q̇`` and ``p_θ = Bθ̇``; storage

    H = ½ pᵀM(q)⁻¹p + ½ p_θᵀB⁻¹p_θ + ½(θ − q)ᵀK(θ − q) + U_g(q),

explicit form ``ẋ = (J − R)∂H/∂x + G_m τ_m + G_e(q) W`` with ports ``motor`` (τ_m in, θ̇ out) and
``tool`` (the wrench W on the head, at the head-frame origin with world axes, in; the head twist
``V_head = J_R(q)q̇`` out).

One evaluation per point: the input-free quantities of a state (q̇ = M⁻¹p, the Coriolis, gravity
and Jacobian terms, H, the dissipated power) form one record, stored in the network's evaluation
cache (``cached(ctx, "kinematics", ...)``, :func:`phmassage.system.cached`) together with the
head pose (``"head_pose"``) and the linearization's derivatives (``"derivatives"``).  Called
without a cache (by hand), every method evaluates afresh.  The ``pinocchio.Data`` is private
scratch workspace, one per arm object (not thread-safe: use one arm object per thread); nothing
taken out of it is kept or handed out without a copy.

The array arithmetic between the Pinocchio calls is the arm's law kernels
(:mod:`phmassage.components.arm.laws`), run as plain NumPy or compiled by numba after
``bind_kernels("numba")``.
"""

from __future__ import annotations

from dataclasses import replace
from typing import final

import numpy as np
import pinocchio as pin

from ..._validation import as_params
from ...errors import ParameterError
from ...kernels import picklable_state, restore_state
from ...linearization import LocalJacobian
from ...ports import FLOW_OUT, PortKind, PowerPort, SignalPort
from ...system import AbstractPHSystem, Context, cached
from . import jacobians, laws
from .model import bundled_model, check_model, head_frame_id, load_example_robot, load_urdf
from .params import ArmParams

__all__ = ["FlexibleJointArm"]

# Module-level aliases: one attribute lookup less per call in the hot loop (state_derivative).
_ndarray = np.ndarray
_empty = np.empty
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


@final
class FlexibleJointArm(AbstractPHSystem):
    """A flexible-joint serial arm as a PH system (docs/physics.md §2).  Final.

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
    (LOCAL_WORLD_ALIGNED).  Power balance (docs/physics.md §2):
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
        check_model(model)
        fid = head_frame_id(model, params)
        n = int(model.nv)
        # ---- parameters (constant)
        self._model = model
        self._params = params
        self._n = n
        self._fid = fid
        self._K = params.stiffness
        self._Binv = 1.0 / params.rotor_inertia
        self._Dj = params.joint_damping
        self._Dm = params.motor_friction
        self._has_motor_friction = bool(np.any(self._Dm != 0))
        self._n4 = 4 * n
        self._terms_size = 7 * n + 6 if self._has_motor_friction else 6 * n + 6  # laws.TERMS
        self._y_block = slice(5 * n, 6 * n + 6)  # y = (θ̇, J_R q̇) in the terms (laws.TERMS.y)
        self.state_layout = (("q", n), ("theta", n), ("p", n), ("p_theta", n))
        self.ports = (
            PowerPort("motor", n, FLOW_OUT, PortKind.JOINT, "joint"),
            PowerPort("tool", 6, FLOW_OUT, PortKind.SPATIAL, "world"),
        )
        self.signal_outputs = (
            SignalPort("joint_state", 4 * n, "q (rad), θ (rad), q̇ (rad/s), θ̇ (rad/s), n each"),
            SignalPort("head_pose", 16, "T_w,head: pose of the head-sphere centre in world, 4x4 row-major"),
        )
        self._js_scale = np.concatenate([np.ones(2 * n), np.zeros(n), self._Binv])  # x ↦ (q, θ, 0, θ̇)
        # joint state ↦ (θ − q, θ̇ − q̇) (each column one +1 and one −1: exact differences)
        self._diff_map = np.zeros((4 * n, 2 * n))
        self._diff_map[n : 2 * n, :n] = self._diff_map[3 * n :, n:] = np.eye(n)
        self._diff_map[:n, :n] = self._diff_map[2 * n : 3 * n, n:] = -np.eye(n)
        self._KDj = np.concatenate([self._K, self._Dj])
        self._jac = jacobians.jacobian_template(self._K, self._Binv, self._Dj, self._Dm)
        self._LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        # ---- workspace (scratch, private)
        self._data = model.createData()
        self._copy_results = self._results_are_views()
        self.bind_kernels("python")

    def bind_kernels(self, kind: str) -> None:
        """Run the arm's law kernels (:mod:`phmassage.components.arm.laws`) as `kind`
        (``"python"`` or ``"numba"``; :mod:`phmassage.kernels`); ``"python"`` until bound."""
        laws.arm_terms.bind(self, "_terms_kernel", kind)
        laws.arm_rates.bind(self, "_rates_kernel", kind)
        laws.arm_storage.bind(self, "_storage_kernel", kind)

    def __getstate__(self):
        """The parameters; the bound kernels are bound again and the workspace (the
        ``pinocchio.Data``, which does not survive a pickle intact) made anew on unpickling."""
        state = picklable_state(self)
        state.pop("_data", None)
        return state

    def __setstate__(self, state):
        restore_state(self, state)
        self._data = self._model.createData()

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
        model = load_urdf(path)
        if head_frame is not None:
            params = replace(params, head_frame=head_frame)
        return cls(model, params)

    @classmethod
    def bundled(cls, params: ArmParams | None = None) -> FlexibleJointArm:
        """Our 4-DOF anthropomorphic compliant arm (docs/physics.md §9.1; ``data/arm4.urdf``).

        `params` defaults to :meth:`ArmParams.default`.  The head frame ``massage_head`` is the centre
        of the R = 0.02 m head sphere, 0.36 m from the elbow.
        """
        return cls(bundled_model(), ArmParams.default() if params is None else params)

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
        model, params = load_example_robot(
            name,
            params,
            joints=joints,
            head_frame=head_frame,
            stiffness=stiffness,
            rotor_inertia=rotor_inertia,
            joint_damping=joint_damping,
            motor_friction=motor_friction,
            head_radius=head_radius,
        )
        return cls(model, params)

    # ------------------------------------------------------------------ declaration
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

    def gravity_unchecked(self, q: np.ndarray) -> np.ndarray:
        """:meth:`gravity` with no input checks; for hot paths (the controller's chord solver).

        `q` must be a float64 array of shape (n,); the result is an array of its own.  Runs
        Pinocchio on the private Data (as :meth:`gravity` does).
        """
        g = _gravity(self._model, self._data, q)
        return g.copy() if self._copy_results else g

    def potential_energy_unchecked(self, q: np.ndarray) -> float:
        """:meth:`potential_energy` with no input checks; for hot paths (the controller's storage).

        `q` must be a float64 array of shape (n,).
        """
        return float(_potential(self._model, self._data, q))

    #: Former private names of :meth:`gravity_unchecked` and :meth:`potential_energy_unchecked`,
    #: kept until the controller calls the public ones.
    _gravity_unchecked = gravity_unchecked
    _potential_unchecked = potential_energy_unchecked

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

    # ------------------------------------------------------------------ one evaluation per point
    def _point(self, x, ctx) -> _Kinematics:
        """The point's record (a :class:`_Kinematics`), cached as ``"kinematics"``.

        A network evaluation asks the arm for its signals, outputs, state derivative and
        dissipation at the same point; through ``ctx.cache`` the Pinocchio passes run once
        (``crba`` + Cholesky in :meth:`_evaluate`, the rest in :meth:`_fill`, on first need).
        """
        return cached(ctx, "kinematics", self._evaluate, x)

    def _point_full(self, x, ctx) -> _Kinematics:
        """:meth:`_point` with the record completed by :meth:`_fill`."""
        k = self._point(x, ctx)
        if not k.full:
            self._fill(k)
        return k

    def _evaluate(self, x) -> _Kinematics:
        """A new record for the state `x`: q̇ = M⁻¹p, θ̇ = B⁻¹p_θ, the joint state."""
        if type(x) is not _ndarray or x.dtype is not _F64 or not x.flags.c_contiguous:
            x = np.ascontiguousarray(x, dtype=float)  # (the kernels: contiguous)
        m, d, n = self._model, self._data, self._n
        js = x * self._js_scale  # (q, θ, 0, B⁻¹p_θ): a copy of its own, q̇ goes in below
        q = js[:n]
        _crba(m, d, q)
        _chol_decompose(m, d)
        dq = _chol_solve(m, d, x[2 * n : 3 * n])
        if self._copy_results:
            dq = dq.copy()
        js[2 * n : 3 * n] = dq
        k = _Kinematics()
        k.js, k.q, k.dq = js, q, dq
        k.full = False
        k.diss = k.U = k.H = None
        return k

    def _fill(self, k: _Kinematics) -> None:
        """Complete the record `k`: C(q,q̇)ᵀq̇, g, τ, τ_J, J_R, ṗ without W, y, P_d (docs/physics.md §2).

        Pinocchio's C, J_R and g, then the kernel :func:`~phmassage.components.arm.laws.arm_terms`
        into the record's buffer ``terms``.
        """
        m, d, js, q, dq = self._model, self._data, k.js, k.q, k.dq
        C = _coriolis(m, d, q, dq)  # also fills the joint placements and Jacobians for q
        Jr = _frame_jacobian(m, d, self._fid, self._LWA)
        g = _gravity(m, d, q)
        if self._copy_results:
            Jr, g = Jr.copy(), g.copy()
        k.terms = terms = _empty(self._terms_size)
        k.diss = self._terms_kernel(
            js, dq, C, Jr, g, self._diff_map, self._KDj, self._Dm, self._has_motor_friction, terms
        )
        k.g, k.Jr = g, Jr
        k.full = True

    def _fk_pose(self, q) -> np.ndarray:
        """T_w,head (16, row-major) at link angles `q` by forward kinematics only (no crba, no q̇)."""
        m, d = self._model, self._data
        _forward_kinematics(m, d, q)
        pose = _frame_placement(m, d, self._fid).homogeneous.reshape(16)
        return pose.copy() if self._copy_results else pose

    def _pose(self, x, ctx) -> np.ndarray:
        """The head pose of the point (16), cached as ``"head_pose"``; the cache's own, copy it out."""
        return cached(ctx, "head_pose", lambda: self._fk_pose(self._q_of(x)))

    def _q_of(self, x) -> np.ndarray:
        """The link angles q of the state `x`, a float64 array."""
        if type(x) is not _ndarray or x.dtype is not _F64:
            x = np.asarray(x, dtype=float)
        return x[: self._n]

    def _results_are_views(self) -> bool:
        """Whether a Pinocchio result the cache keeps (q̇, J_R, g, the head pose) may be a view.

        The bindings of this Pinocchio return copies (numpy owns them); a binding that returned
        views of the Data (which the controller's gravity calls overwrite) makes the arm copy them.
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

    # ------------------------------------------------------------------ PH structure
    def hamiltonian(self, x, ctx: Context | None = None) -> float:
        """H = ½pᵀM⁻¹p + ½p_θᵀB⁻¹p_θ + ½(θ − q)ᵀK(θ − q) + U_g(q), J (docs/physics.md §2)."""
        k = self._point(x, ctx)
        H = k.H
        if H is None:
            if k.U is None:
                k.U = float(_potential(self._model, self._data, k.q))
            if type(x) is not _ndarray or x.dtype is not _F64 or not x.flags.c_contiguous:
                x = np.ascontiguousarray(x, dtype=float)  # (the kernels: contiguous)
            # the kernel arm_storage; B⁻¹p_θ = θ̇ and M⁻¹p = q̇ are the record's
            H = k.H = float(self._storage_kernel(x, k.js, k.q, k.dq, self._K, k.U))
        return H

    def grad_hamiltonian(self, x, ctx: Context | None = None) -> np.ndarray:
        """∂H/∂x = (−C(q,q̇)ᵀq̇ − τ + g(q), τ, q̇, θ̇), τ = K(θ − q) (docs/physics.md §2)."""
        k = self._point_full(x, ctx)
        return np.concatenate([-k.cq - k.tau + k.g, k.tau, k.dq, k.dth])

    def structure(self, x, ctx: Context | None = None):
        """``(J, R, g)`` of docs/physics.md §2: J = [[0, I₂ₙ], [−I₂ₙ, 0]],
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

    # ------------------------------------------------------------------ evaluation (fast paths)
    def outputs(self, x, u=None, ctx: Context | None = None) -> np.ndarray:
        """y = (θ̇, V_head), V_head = J_R(q)q̇ (LOCAL_WORLD_ALIGNED, linear first)."""
        k = self._point_full(x, ctx)
        return k.terms[self._y_block].copy()

    def state_derivative(self, x, u, ctx: Context | None = None) -> np.ndarray:
        """ẋ = (J − R)∂H/∂x + G_m τ_m + G_e(q)W, evaluated in component form (docs/physics.md §2).

        ``q̇ = M⁻¹p``, ``θ̇ = B⁻¹p_θ``, ``ṗ = C(q,q̇)ᵀq̇ + τ_J − g(q) + J_RᵀW``,
        ``ṗ_θ = τ_m − τ_J − D_mθ̇``.  Pinocchio calls on the private Data, once per point
        (:meth:`_evaluate`, :meth:`_fill`): ``crba``, the sparse Cholesky of M (decompose, solve),
        ``computeCoriolisMatrix``, ``getFrameJacobian`` (joint Jacobians from the Coriolis
        pass), ``computeGeneralizedGravity``.
        """
        return self.state_derivative_and_powers(x, u, ctx)[0]

    def state_derivative_and_powers(self, x, u, ctx: Context | None = None):
        """``(ẋ, P_d, 0, 0)`` from one evaluation of the point (the network's hot path)."""
        k = self._point_full(x, ctx)
        if type(u) is not _ndarray or u.dtype is not _F64 or not u.flags.c_contiguous:
            u = np.ascontiguousarray(u, dtype=float)  # (the kernels: contiguous)
        # (q̇, θ̇) = js[2n:]; ṗ = Cᵀq̇ + τ_J − g + J_RᵀW; ṗ_θ = τ_m − τ_J − D_mθ̇ (kernel arm_rates)
        xdot = _empty(self._n4)
        self._rates_kernel(k.js, k.terms, k.Jr, u, self._has_motor_friction, xdot)
        return xdot, k.diss, 0.0, 0.0

    def dissipated_power(self, x, u=None, ctx: Context | None = None) -> float:
        """(θ̇ − q̇)ᵀD_j(θ̇ − q̇) + θ̇ᵀD_mθ̇, W (≥ 0)."""
        k = self._point(x, ctx)
        if k.diss is None:  # as in _fill
            r = k.dth - k.dq
            diss = r.dot(self._Dj * r)
            if self._has_motor_friction:
                diss = diss + k.dth.dot(self._Dm * k.dth)
            k.diss = float(diss)
        return k.diss

    def signals(self, x, ctx: Context | None = None) -> dict[str, np.ndarray]:
        """``joint_state`` (q, θ, q̇, θ̇) and ``head_pose`` (T_w,head, 16, row-major)."""
        k = self._point(x, ctx)
        pose = cached(ctx, "head_pose", self._fk_pose, k.q)
        return {"joint_state": k.js.copy(), "head_pose": pose.copy()}

    def signal(self, name: str, x, ctx: Context | None = None) -> np.ndarray:
        """One signal: ``head_pose`` by forward kinematics and the frame placement only (no crba,
        Cholesky or q̇), ``joint_state`` without the head pose."""
        if name == "head_pose":
            return self._pose(x, ctx).copy()
        if name == "joint_state":
            return self._point(x, ctx).js.copy()
        return self.signals(x, ctx)[name]  # raises KeyError for an unknown name, as the default

    # ------------------------------------------------------------------ state helpers
    def velocities(self, x) -> tuple[np.ndarray, np.ndarray]:
        """``(q̇, θ̇)`` = ``(M⁻¹p, B⁻¹p_θ)``, rad/s."""
        k = self._point(x, None)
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

    # ------------------------------------------------------------------ linearization
    def _derivatives(self, k: _Kinematics, ctx) -> jacobians.ArmDerivatives:
        """Pinocchio's derivatives at the point of the completed record `k`, cached as ``"derivatives"``."""

        def compute():
            return jacobians.rigid_body_derivatives(self._model, self._data, self._fid, k.q, k.dq, k.Jr)

        return cached(ctx, "derivatives", compute)

    def local_jacobian(self, x, u, ctx: Context | None = None, signal_tangents=None) -> LocalJacobian:
        """Closed-form derivatives of ``(ẋ, y)`` and of the powers (docs/physics.md §2).

        The formulas are in :mod:`phmassage.components.arm.jacobians`: exact but for the
        second-order curvature terms, by n forward differences of Pinocchio kernels.  The arm reads
        no signals, so ``fs``/``ys`` are empty.
        """
        n = self._n
        k = self._point_full(x, ctx)
        der = self._derivatives(k, ctx)
        W = u[n:] if type(u) is np.ndarray else np.asarray(u, dtype=float)[n:]
        curv = jacobians.curvature(self._model, self._data, self._fid, k.q, k.dq, k.cq, k.Jr, W)
        return jacobians.local_jacobian(self._jac, der, curv, k.Jr, k.dq, k.dth)

    def signal_jacobians(self, x, ctx: Context | None = None) -> dict[str, np.ndarray]:
        """∂σ/∂x of ``joint_state`` and ``head_pose`` in closed form
        (:func:`phmassage.components.arm.jacobians.signal_jacobians`)."""
        k = self._point_full(x, ctx)
        der = self._derivatives(k, ctx)
        return jacobians.signal_jacobians(self._jac, der, k.Jr, self._pose(x, ctx))


class _Kinematics:
    """Input-free quantities of one arm state, built lazily (the arm's record of a point).

    ``js`` the joint state (q, θ, q̇, θ̇) (q and θ copied from x), ``q`` and ``dth`` θ̇ views of
    ``js`` (``dth`` made on demand), ``dq`` q̇ (an array of its own, equal to ``js[2n:3n]``), ``n``
    the joints, lazily ``U`` U_g, ``H`` and ``diss``; with ``full``
    (:meth:`FlexibleJointArm._fill`): ``g``, ``Jr`` J_R(q), ``diss`` and the buffer ``terms`` of
    :func:`~phmassage.components.arm.laws.arm_terms`, read as ``cq`` C(q,q̇)ᵀq̇, ``tau`` K(θ − q),
    ``tau_j`` τ_J, ``sd_base`` ``Cᵀq̇ + τ_J − g`` (ṗ without the tool wrench) and ``fric`` D_mθ̇
    (views).  Arrays of its own only (never views of the Pinocchio Data); nothing here is handed
    out without a copy.
    """

    __slots__ = ("js", "q", "dq", "full", "U", "H", "diss", "g", "Jr", "terms")

    @property
    def n(self) -> int:
        return self.dq.shape[0]

    @property
    def dth(self) -> np.ndarray:
        return self.js[3 * self.dq.shape[0] :]

    def _block(self, which: int) -> np.ndarray:
        n = self.n
        start = which * n if which < laws.TERMS.fric else 6 * n + 6
        return self.terms[start : start + n]

    cq = property(lambda self: self._block(laws.TERMS.cq))
    tau = property(lambda self: self._block(laws.TERMS.tau))
    tau_j = property(lambda self: self._block(laws.TERMS.tau_j))
    sd_base = property(lambda self: self._block(laws.TERMS.sd_base))
    fric = property(lambda self: self._block(laws.TERMS.fric))
