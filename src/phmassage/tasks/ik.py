"""Inverse kinematics of the massage-head position by damped least squares.

Used to place the arm at the start of a task and to turn a Cartesian reference into a joint
reference for the joint-impedance variants. Works on any :class:`FlexibleJointArm` through its
``head_pose(q)`` and ``head_jacobian(q)`` (Pinocchio underneath).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import as_vector, require_positive
from ..errors import ParameterError

__all__ = ["IKResult", "solve_head_position"]


@dataclass(frozen=True)
class IKResult:
    """Outcome of :func:`solve_head_position`."""

    q: np.ndarray  # joint angles, rad
    error: float  # |x(q) − target|, m
    iterations: int
    converged: bool


def solve_head_position(
    arm,
    target,
    q_init=None,
    *,
    posture=None,
    posture_weight: float = 0.1,
    damping: float = 1e-4,
    tol: float = 1e-10,
    max_iterations: int = 200,
    raise_on_failure: bool = True,
) -> IKResult:
    """Joint angles q with the head centre at `target` (world, m).

    Damped least squares on the position rows ``J_v`` of the head Jacobian, with a pull towards
    `posture` projected onto the null space of ``J_v`` for the redundant joints:
    ``Δq = J⁺ e + (I − J⁺J_v) w (q_n − q)``, ``J⁺ = J_vᵀ(J_vJ_vᵀ + λ²I)⁻¹`` (λ = `damping`,
    w = `posture_weight`). The posture term lies in the null space, so it does not bias the
    position at the fixed point.

    Raises
    ------
    ParameterError
        If the target is not reached within `max_iterations` (and `raise_on_failure`).
    """
    target = as_vector("target", target, 3)
    n = arm.n_joints
    q = np.zeros(n) if q_init is None else as_vector("q_init", q_init, n).copy()
    q_n = q.copy() if posture is None else as_vector("posture", posture, n)
    require_positive("damping", damping)
    lam2 = float(damping) ** 2
    err = np.inf
    for k in range(1, max_iterations + 1):
        x = arm.head_pose(q)[:3, 3]
        e = target - x
        err = float(np.linalg.norm(e))
        if err < tol:
            return IKResult(q, err, k - 1, True)
        Jv = arm.head_jacobian(q)[:3]
        Jpinv = Jv.T @ np.linalg.inv(Jv @ Jv.T + lam2 * np.eye(3))
        w = posture_weight if err > 1e-5 else 0.0  # final Gauss–Newton steps converge quadratically
        dq = Jpinv @ e + (np.eye(n) - Jpinv @ Jv) @ (w * (q_n - q))
        # limit the step to keep the linearization honest
        step = float(np.max(np.abs(dq)))
        if step > 0.3:
            dq *= 0.3 / step
        q = q + dq
    x = arm.head_pose(q)[:3, 3]
    err = float(np.linalg.norm(target - x))
    converged = err < max(tol, 1e-9)
    if not converged and raise_on_failure:
        raise ParameterError(
            f"`target` {np.round(target, 4).tolist()} m is not reachable by the head: residual "
            f"{err:.3e} m after {max_iterations} iterations. Hint: move the target closer to the arm."
        )
    return IKResult(q, err, max_iterations, converged)
