"""Closed-form local Jacobians of the flexible-joint arm (docs/physics.md §2), from Pinocchio's derivatives.

With ``q̇ = M⁻¹p``, ``D = [∂M/∂q_k q̇]_k``, ``∂q̇/∂q|_p = −M⁻¹D`` and ``c = C(q,q̇)ᵀq̇ = ∂T/∂q|_q̇``
(so ``∂c/∂q̇ = Dᵀ``):

* ``∂ṗ/∂q = ∂(c + J_RᵀW)/∂q|_q̇ − DᵀM⁻¹D − K + D_jM⁻¹D − ∂g/∂q``,
  ``∂ṗ/∂θ = K``, ``∂ṗ/∂p = (Dᵀ − D_j)M⁻¹``, ``∂ṗ/∂p_θ = D_jB⁻¹``, ``∂ṗ/∂W = J_Rᵀ``;
* ``∂ṗ_θ/∂q = K − D_jM⁻¹D``, ``∂ṗ_θ/∂θ = −K``, ``∂ṗ_θ/∂p = D_jM⁻¹``,
  ``∂ṗ_θ/∂p_θ = −(D_j + D_m)B⁻¹``, ``∂ṗ_θ/∂τ_m = I``;
* ``∂V_head/∂q = ∂(J_R q̇)/∂q|_q̇ − J_RM⁻¹D``, ``∂V_head/∂p = J_RM⁻¹``;
* the dissipated power ``P_d = rᵀD_jr + θ̇ᵀD_mθ̇`` (r = θ̇ − q̇): ``∂P_d/∂q = 2(D_jr)ᵀM⁻¹D``,
  ``∂P_d/∂p = −2(D_jr)ᵀM⁻¹``, ``∂P_d/∂p_θ = 2(D_jr + D_mθ̇)ᵀB⁻¹``;
* the signals: ``∂q̇/∂q = −M⁻¹D``, ``∂q̇/∂p = M⁻¹``, ``∂θ̇/∂p_θ = B⁻¹``;
  ``∂T/∂q_k = [[ω_k]×R, v_k; 0, 0]`` with ``(v_k, ω_k)`` column k of J_R.

The first term of ``∂ṗ/∂q`` (second derivatives of M and of J_R, which Pinocchio's Python API
does not give in one call) is taken by forward differences of Pinocchio kernels
(:func:`curvature`); everything else is exact.  The functions here work on arrays and on the
arm's Pinocchio ``Model``/``Data``; :class:`~phmassage.components.arm.FlexibleJointArm` calls them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ...linearization import LocalJacobian

__all__ = [
    "ArmDerivatives",
    "JacobianTemplate",
    "curvature",
    "jacobian_template",
    "local_jacobian",
    "rigid_body_derivatives",
    "signal_jacobians",
]

_crba = pin.crba
_chol_decompose = pin.cholesky.decompose
_coriolis = pin.computeCoriolisMatrix
_frame_jacobian = pin.getFrameJacobian
_minv = pin.cholesky.computeMinv
_rnea_derivatives = pin.computeRNEADerivatives
_gravity_derivatives = pin.computeGeneralizedGravityDerivatives
_fk_derivatives = pin.computeForwardKinematicsDerivatives
_frame_velocity_derivatives = pin.getFrameVelocityDerivatives
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class ArmDerivatives(NamedTuple):
    """Pinocchio's first derivatives at one arm state (arrays of their own)."""

    Minv: np.ndarray  # M(q)⁻¹ (n, n)
    dg: np.ndarray  # ∂g/∂q (n, n)
    D: np.ndarray  # [∂M/∂q_k q̇]_k (n, n)
    dV_dq: np.ndarray  # ∂(J_R q̇)/∂q at fixed q̇ (6, n), LOCAL_WORLD_ALIGNED


class JacobianTemplate(NamedTuple):
    """The state-independent parts of the arm's Jacobian blocks, built once from its parameters."""

    K: np.ndarray  # stiffness (n,)
    Binv: np.ndarray  # B⁻¹ (n,)
    Dj: np.ndarray  # joint damping (n,)
    Dm: np.ndarray  # motor friction (n,)
    fx: np.ndarray  # ∂ẋ/∂x, constant entries (4n, 4n)
    fu: np.ndarray  # ∂ẋ/∂u (4n, n + 6), constant entries
    yx: np.ndarray  # ∂y/∂x (n + 6, 4n), constant entries
    yu: np.ndarray  # ∂y/∂u = 0 (n + 6, n + 6)
    joint_state: np.ndarray  # ∂(q, θ, q̇, θ̇)/∂x, constant entries (4n, 4n)
    eps: np.ndarray  # ε[k] = [e_k]× stacked (9, 3)
    diag: tuple  # the diagonal indices of an (n, n) block


def jacobian_template(K, Binv, Dj, Dm) -> JacobianTemplate:
    """The constant blocks for joint stiffness `K`, inverse rotor inertia `Binv`, damping `Dj`, `Dm`."""
    n = K.shape[0]
    i1, i2, i3 = slice(n, 2 * n), slice(2 * n, 3 * n), slice(3 * n, 4 * n)
    fx = np.zeros((4 * n, 4 * n))
    fx[i1, i3] = np.diag(Binv)
    fx[i2, i1] = np.diag(K)
    fx[i2, i3] = np.diag(Dj * Binv)
    fx[i3, i1] = -np.diag(K)
    fx[i3, i3] = -np.diag((Dj + Dm) * Binv)
    fu = np.zeros((4 * n, n + 6))
    fu[i3, :n] = np.eye(n)
    yx = np.zeros((n + 6, 4 * n))
    yx[:n, i3] = np.diag(Binv)
    js = np.zeros((4 * n, 4 * n))
    js[: 2 * n, : 2 * n] = np.eye(2 * n)
    js[3 * n :, 3 * n :] = np.diag(Binv)
    # ε[k] = [e_k]×: ([ω]×R) = Σ_k ω_k ε[k]R, stacked (3k·3i, 3c) for one product with R
    eps = np.zeros((3, 3, 3))
    for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        eps[a, c, b], eps[a, b, c] = 1.0, -1.0
    for arr in (fx, fu, yx, js, eps):
        arr.setflags(write=False)
    yu = np.zeros((n + 6, n + 6))
    yu.setflags(write=False)
    return JacobianTemplate(K, Binv, Dj, Dm, fx, fu, yx, yu, js, eps.reshape(9, 3), np.diag_indices(n))


def rigid_body_derivatives(model, data, frame_id: int, q, dq, Jr) -> ArmDerivatives:
    """M⁻¹, ∂g/∂q, ``D = [∂M/∂q_k q̇]_k`` and ∂(J_R q̇)/∂q|_q̇ at ``(q, q̇)``; `Jr` is J_R(q).

    ``D`` comes from ``computeRNEADerivatives(q, 0, a = q̇)``: ``∂τ/∂q = ∂(M(q)a)/∂q + ∂g/∂q``,
    less ``computeGeneralizedGravityDerivatives``; the head-twist derivative from
    ``computeForwardKinematicsDerivatives`` + ``getFrameVelocityDerivatives`` (LOCAL_WORLD_ALIGNED,
    plus ``[ω]×J_v`` on the linear rows).  Runs on `data` (workspace).
    """
    m, d, n = model, data, q.shape[0]
    zero = np.zeros(n)
    _crba(m, d, q)
    _chol_decompose(m, d)
    Minv = np.array(_minv(m, d))
    dg = np.array(_gravity_derivatives(m, d, q))
    _rnea_derivatives(m, d, q, zero, dq)
    D = np.array(d.dtau_dq) - dg
    _fk_derivatives(m, d, q, dq, zero)
    dV = np.array(_frame_velocity_derivatives(m, d, frame_id, _LWA)[0])
    # Pinocchio's LOCAL_WORLD_ALIGNED derivative leaves out the turning of the world-aligned
    # axes' linear part: ∂(J_v q̇)/∂q = dv_dq[:3] + [ω]×J_v (checked against differences)
    w = Jr[3:].dot(dq)
    Jv = Jr[:3]
    dV[0] += w[1] * Jv[2] - w[2] * Jv[1]
    dV[1] += w[2] * Jv[0] - w[0] * Jv[2]
    dV[2] += w[0] * Jv[1] - w[1] * Jv[0]
    return ArmDerivatives(Minv, dg, D, dV)


def curvature(model, data, frame_id: int, q, dq, cq, Jr, W) -> np.ndarray:
    """∂/∂q of ``C(q, q̇)ᵀq̇ + J_R(q)ᵀW`` at fixed q̇ and W, by forward differences (h = 1e-7 rad).

    `cq` is ``C(q, q̇)ᵀq̇`` and `Jr` J_R(q) at the point.  The second-order terms
    (``½q̇ᵀ∂²M/∂q²q̇`` and the kinematic Hessian contracted with W): n evaluations of the Coriolis
    and frame-Jacobian kernels on `data`; relative accuracy ~1e-7 on these (small) terms.
    """
    m, d, n = model, data, q.shape[0]
    f0 = cq + W.dot(Jr)
    h = 1e-7
    shifted = q + h * np.eye(n)
    # row j: the shifted f at q + h e_j (transposed at the end)
    out = np.empty((n, n))
    for j in range(n):
        out[j] = dq.dot(_coriolis(m, d, shifted[j], dq))
        out[j] += W.dot(_frame_jacobian(m, d, frame_id, _LWA))
    out -= f0
    out *= 1.0 / h
    return out.T


def local_jacobian(tpl: JacobianTemplate, der: ArmDerivatives, curv, Jr, dq, dth) -> LocalJacobian:
    """The arm's :class:`~phmassage.linearization.LocalJacobian` (see the module docstring).

    `curv` is :func:`curvature` at the point and its tool wrench, `Jr` J_R(q), `dq` q̇, `dth` θ̇.
    The arm reads no signals, so ``fs``/``ys`` are empty; time and non-passive powers are zero.
    """
    n = dq.shape[0]
    Minv, D, Dj = der.Minv, der.D, tpl.Dj
    MinvD = Minv.dot(D)
    DT = D.T
    fx, fu, yx, yu = tpl.fx.copy(), tpl.fu.copy(), tpl.yx.copy(), tpl.yu.copy()
    i0, i2, i3 = slice(0, n), slice(2 * n, 3 * n), slice(3 * n, 4 * n)
    fx[i0, i0] = -MinvD
    fx[i0, i2] = Minv
    DjMinvD = Dj[:, None] * MinvD
    A = curv - DT.dot(MinvD) + DjMinvD - der.dg
    A[tpl.diag] -= tpl.K
    fx[i2, i0] = A
    DjMinv = Dj[:, None] * Minv
    fx[i2, i2] = DT.dot(Minv) - DjMinv
    B = -DjMinvD
    B[tpl.diag] += tpl.K
    fx[i3, i0] = B
    fx[i3, i2] = DjMinv
    fu[i2, n:] = Jr.T
    yx[n:, i0] = der.dV_dq - Jr.dot(MinvD)
    yx[n:, i2] = Jr.dot(Minv)
    # powers: P_d = rᵀD_j r + θ̇ᵀD_mθ̇ with r = θ̇ − q̇ (time and non-passive powers are zero)
    Djr = Dj * (dth - dq)
    px = np.zeros((3, 4 * n))
    px[0, i0] = 2.0 * Djr.dot(MinvD)
    px[0, i2] = -2.0 * Djr.dot(Minv)
    px[0, i3] = 2.0 * (Djr + tpl.Dm * dth) * tpl.Binv
    return LocalJacobian(fx, fu, yx, yu, {}, {}, px, np.zeros((3, n + 6)), {})


def signal_jacobians(tpl: JacobianTemplate, der: ArmDerivatives, Jr, pose) -> dict[str, np.ndarray]:
    """∂σ/∂x of ``joint_state`` and ``head_pose`` (16, row-major `pose`; see the module docstring)."""
    n = Jr.shape[1]
    js = tpl.joint_state.copy()
    js[2 * n : 3 * n, :n] = -der.Minv.dot(der.D)
    js[2 * n : 3 * n, 2 * n : 3 * n] = der.Minv
    R = pose.reshape(4, 4)[:3, :3]
    w = Jr[3:]  # (3, n): column j is ω_j
    # ([ω_j]×R)[i, c] = Σ_k ω_kj (ε[k]R)[i, c]: one (9, 3)·(3, n) product
    ER = tpl.eps.dot(R).reshape(3, 3, 3).transpose(1, 2, 0).reshape(9, 3)  # (i·c, k)
    dT = np.zeros((4, 4, 4 * n))
    dT[:3, :3, :n] = ER.dot(w).reshape(3, 3, n)
    dT[:3, 3, :n] = Jr[:3]
    return {"joint_state": js, "head_pose": dT.reshape(16, 4 * n)}
