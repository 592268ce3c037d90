"""Inverse kinematics of the massage-head position by damped least squares.

Used to place the arm at the start of a task and to turn a Cartesian reference into a joint
reference for the joint-impedance variants. Works on any :class:`FlexibleJointArm` through its
``head_pose(q)`` and ``head_jacobian(q)`` (Pinocchio underneath).

:func:`solve_head_position` solves one target; :func:`solve_head_path` a sequence of targets,
each solve warm-started at the previous solution (the joint reference of a task, 200 samples a
second). Both run the same iteration (:func:`_iterate`): the path checks its arguments once and
keeps the constant matrices, so a sample costs its Pinocchio calls and a few small products, and
gives the numbers of one :func:`solve_head_position` call per sample, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import as_matrix, as_vector, require_positive
from ..errors import ParameterError

__all__ = ["IKResult", "IKPath", "solve_head_position", "solve_head_path"]


@dataclass(frozen=True)
class IKResult:
    """Outcome of :func:`solve_head_position`."""

    q: np.ndarray  # joint angles, rad
    error: float  # |x(q) − target|, m
    iterations: int
    converged: bool


@dataclass(frozen=True)
class IKPath:
    """Outcome of :func:`solve_head_path`: the solved samples, and the first failure if any."""

    q: np.ndarray  # (N, n) joint angles, rad; rows from `failed_at` on are not filled (NaN)
    errors: np.ndarray  # (N,) |x(q_i) − target_i|, m (NaN after a failure)
    iterations: np.ndarray  # (N,) iterations per sample (−1 after a failure)
    failed_at: int | None  # index of the first sample not reached, or None

    @property
    def converged(self) -> bool:
        """True when every target was reached."""
        return self.failed_at is None


@dataclass(frozen=True)
class _Constants:
    """What every iteration of a solve reuses: λ²I₃, I_n, w, the tolerance and the iteration cap."""

    lam2_eye: np.ndarray  # λ² I₃
    eye_n: np.ndarray  # I_n
    posture_weight: float
    tol: float
    max_iterations: int


def _constants(n: int, posture_weight, damping, tol, max_iterations) -> _Constants:
    require_positive("damping", damping, scalar=True)
    return _Constants(float(damping) ** 2 * np.eye(3), np.eye(n), posture_weight, tol, max_iterations)


def _iterate(arm, target: np.ndarray, q: np.ndarray, q_n: np.ndarray, c: _Constants):
    """The damped-least-squares iteration from `q`: ``(q, error, iterations, converged)``."""
    for k in range(1, c.max_iterations + 1):
        e = target - arm.head_pose(q)[:3, 3]
        err = math.sqrt(e.dot(e))  # np.linalg.norm's own formula for a vector
        if err < c.tol:
            return q, err, k - 1, True
        Jv = arm.head_jacobian(q)[:3]
        Jpinv = Jv.T @ np.linalg.inv(Jv @ Jv.T + c.lam2_eye)
        dq = Jpinv @ e
        if err > 1e-5:  # the posture pull; the final Gauss–Newton steps converge quadratically
            dq = dq + (c.eye_n - Jpinv @ Jv) @ (c.posture_weight * (q_n - q))
        # limit the step to keep the linearization honest
        step = float(np.abs(dq).max())
        if step > 0.3:
            dq *= 0.3 / step
        q = q + dq
    e = target - arm.head_pose(q)[:3, 3]
    err = math.sqrt(e.dot(e))
    return q, err, c.max_iterations, err < max(c.tol, 1e-9)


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
    w = `posture_weight`; the pull is dropped once ``|e| ≤ 1e-5`` m). The posture term lies in
    the null space, so it does not bias the position at the fixed point.

    Raises
    ------
    ParameterError
        If the target is not reached within `max_iterations` (and `raise_on_failure`).
    """
    target = as_vector("target", target, 3)
    n = arm.n_joints
    q = np.zeros(n) if q_init is None else as_vector("q_init", q_init, n).copy()
    q_n = q.copy() if posture is None else as_vector("posture", posture, n)
    c = _constants(n, posture_weight, damping, tol, max_iterations)
    q, err, iterations, converged = _iterate(arm, target, q, q_n, c)
    if not converged and raise_on_failure:
        raise ParameterError(
            f"`target` {np.round(target, 4).tolist()} m is not reachable by the head: residual "
            f"{err:.3e} m after {max_iterations} iterations. Hint: move the target closer to the arm."
        )
    return IKResult(q, err, iterations, converged)


def solve_head_path(
    arm,
    targets,
    q_init,
    *,
    posture=None,
    posture_weight: float = 0.1,
    damping: float = 1e-4,
    tol: float = 1e-10,
    max_iterations: int = 200,
) -> IKPath:
    """Joint angles for a sequence of head targets, each solve started at the previous solution.

    The same as calling :func:`solve_head_position` for ``targets[i]`` with ``q_init`` the
    solution of sample ``i − 1`` (`q_init` for the first) and the other arguments unchanged, bit
    for bit; it stops at the first target not reached (:attr:`IKPath.failed_at`) instead of
    raising, so the caller can say which sample left the arm's reach.

    Parameters
    ----------
    targets : array_like, shape (N, 3)
        Head-centre positions in world, m.
    q_init : array_like, shape (n,)
        Start of the first solve, rad.
    posture : array_like, shape (n,), optional
        Null-space posture (default `q_init`).
    """
    targets = as_matrix("targets", targets, (None, 3))
    n = arm.n_joints
    q = as_vector("q_init", q_init, n).copy()
    q_n = q.copy() if posture is None else as_vector("posture", posture, n)
    c = _constants(n, posture_weight, damping, tol, max_iterations)
    n_samples = targets.shape[0]
    qs = np.full((n_samples, n), np.nan)
    errors = np.full(n_samples, np.nan)
    iterations = np.full(n_samples, -1, dtype=int)
    for i in range(n_samples):
        q, err, k, converged = _iterate(arm, targets[i], q, q_n, c)
        errors[i], iterations[i] = err, k
        if not converged:
            return IKPath(qs, errors, iterations, i)
        qs[i] = q
    return IKPath(qs, errors, iterations, None)
