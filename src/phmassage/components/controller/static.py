"""The static equivalent q̄(θ) of the flexible-joint arm: record, loads, solver steps (docs/physics.md §3.2).

q̄(θ) solves ``θ = q̄ + K⁻¹l(q̄)`` for the load ``l`` of an outer loop:

* ``l = g`` (:func:`gravity_load`, variants B and C: the gravity-only q̄_g),
* ``l = g − K_q(q − q_d)`` (:func:`combined_load`, variant A),
* ``l = g − J_vᵀK_x x̃ − K_n(q − q_n)`` (:func:`cartesian_load`, the cartesian variant, docs/physics.md §3.3).

A load is a function ``load(q, jac) -> (l(q), ∂l/∂q or None)``.  :func:`solve_static` iterates
Newton (with backtracking on the residual norm) or the fixed point ``q̄ ← θ − K⁻¹l(q̄)`` until
``‖q̄ + K⁻¹l(q̄) − θ‖₂ ≤ tol``; :func:`newton_schulz_inverse` and :func:`newton_sensitivities` are
the matrix steps of the run-time chord solver (:mod:`.solvers`), which owns the warm start.

>>> import numpy as np
>>> k = np.array([100.0, 100.0])
>>> linear = lambda q, jac: (10.0 * q, 10.0 * np.eye(2) if jac else None)  # l(q) = 10 q
>>> res = solve_static(linear, k, np.array([1.1, 2.2]), np.zeros(2), method="newton", tol=1e-13)
>>> np.round(res.q_bar, 12), res.iterations  # θ = q̄ + q̄/10
(array([1., 2.]), 1)
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...errors import SimulationError
from .laws import controller_kernels, newton_schulz_refresh

__all__ = [
    "STATIC_TOLERANCE",
    "ArmKernels",
    "StaticEquivalent",
    "arm_kernels",
    "cartesian_load",
    "combined_load",
    "gravity_load",
    "newton_schulz_inverse",
    "newton_sensitivities",
    "not_converged",
    "singular_newton",
    "solve_static",
]

#: Default stopping tolerance of the static equivalent, rad: ‖q̄ + K⁻¹l(q̄) − θ‖₂ ≤ tol (§3.2).
STATIC_TOLERANCE = 1e-13

#: Iteration limits per method.
_MAX_ITER = {"newton": 60, "fixed_point": 5000}

#: Central-difference step of the ∂J_v/∂q part of the cartesian load's Jacobian, rad.
_HEAD_JACOBIAN_STEP = 1e-6


class StaticEquivalent(NamedTuple):
    """Result of a static-equivalent solve (docs/physics.md §3.2).

    Attributes
    ----------
    q_bar : ndarray, shape (n,)
        q̄(θ), rad (read-only: the solver keeps it as its warm start).
    residual : float
        ‖q̄ + K⁻¹l(q̄) − θ‖₂ at return, rad.
    iterations : int
        Iterations taken (0 if the start already met the tolerance).
    method : str
        ``"newton"`` or ``"fixed_point"``.
    """

    q_bar: np.ndarray
    residual: float
    iterations: int
    method: str


def singular_newton(theta) -> SimulationError:
    """The error of a singular Newton matrix ``K + ∂l/∂q`` in a static-equivalent solve."""
    return SimulationError(
        "static equivalent: singular Newton matrix K + ∂l/∂q (docs/physics.md §3.2).",
        x=np.array(theta, dtype=float),
        hint="the potential is not convex here; lower the controller stiffness.",
    )


def not_converged(theta, residual: float, iterations: int, method: str, tol: float) -> SimulationError:
    """The error of a static-equivalent solve that reached its iteration limit."""
    return SimulationError(
        f"static equivalent q̄(θ) did not converge: residual ‖q̄ + K⁻¹l(q̄) − θ‖ = {residual:.2e} rad "
        f"after {iterations} {method} iterations (tolerance {tol:.0e} rad, docs/physics.md §3.2).",
        x=np.array(theta, dtype=float),
        hint="lower the controller stiffness, or use method='newton'.",
    )


# ---------------------------------------------------------------------------------- loads
def gravity_load(arm):
    """``l(q) = g(q)``, ``∂l/∂q = ∂g/∂q`` (the gravity-only q̄_g of variants B and C)."""

    def load(q, jac):
        return arm.gravity(q), (arm.gravity_derivative(q) if jac else None)

    return load


def combined_load(arm, kq: np.ndarray, setpoint: np.ndarray):
    """``l(q) = g(q) − K_q(q − q_d)``, ``∂l/∂q = ∂g/∂q − K_q`` (variant A; K_q diagonal (n,))."""

    def load(q, jac):
        val = arm.gravity(q) - kq * (q - setpoint)
        return val, (arm.gravity_derivative(q) - np.diag(kq) if jac else None)

    return load


def cartesian_load(arm, kx: np.ndarray, kn: np.ndarray, qn: np.ndarray, setpoint: np.ndarray, kernels=None):
    """``l = g − J_vᵀK_x x̃ − K_n(q − q_n)`` with ``x̃ = x(q) − x_d`` (docs/physics.md §3.3).

    ``∂l/∂q = ∂g/∂q − J_vᵀK_xJ_v − K_n − (∂J_v/∂q)ᵀK_x x̃``, the last part by central differences of
    the head Jacobian (h = 1e-6 rad): the quasi-Newton step without it has the same fixed point
    but contracts only linearly when x̃ is large.  `kernels`: the
    :class:`~.laws.ControllerKernels` to compute with (None: the plain functions).  The load of
    one solve keeps the head Jacobian and K_x x̃ of its last point (workspace of that solve), so
    that asking for ∂l/∂q at the point just evaluated does not repeat them.
    """
    kern = controller_kernels("python") if kernels is None else kernels
    n = qn.size
    h = _HEAD_JACOBIAN_STEP
    last = [None, None, None, None]  # q, J_v, f, l of the last point

    def load(q, jac):
        if last[0] is q:
            Jv, f, val = last[1], last[2], last[3]
        else:
            Jv = arm.head_jacobian(q)[:3]
            val, f = np.empty(n), np.empty(3)
            kern.cartesian_load_value(
                arm.gravity(q), Jv, arm.head_pose(q)[:3, 3], setpoint, kx, kn, q, qn, val, f
            )
            last[:] = q, Jv, f, val
        if not jac:
            return val, None
        Q = np.empty((2 * n, n))
        kern.perturbed_configurations(q, h, Q)
        J_pm = np.empty((2 * n, 3, n))
        for i in range(2 * n):
            J_pm[i] = arm.head_jacobian(Q[i])[:3]
        dl = arm.gravity_derivative(q)
        kern.cartesian_load_jacobian(dl, Jv, kx, kn, f, J_pm, h)
        return val, dl

    return load


# ---------------------------------------------------------------------------------- solver steps
def solve_static(load, k: np.ndarray, theta: np.ndarray, q0: np.ndarray, *, method: str, tol: float):
    """Solve ``θ = q̄ + K⁻¹l(q̄)`` from `q0` by Newton or the fixed point (docs/physics.md §3.2).

    Parameters
    ----------
    load : callable
        ``load(q, jac) -> (l(q), ∂l/∂q or None)``; asked for ∂l/∂q only at the points a Newton
        step starts from (the value first, the Jacobian at the same point after).
    k : ndarray (n,)
        The joint stiffness K (diagonal), N·m/rad.
    theta : ndarray (n,)
        Motor angles, rad.
    q0 : ndarray (n,)
        Start (overwritten: pass a copy).
    method : {"newton", "fixed_point"}
        Newton ``q̄ ← q̄ − λ(K + ∂l/∂q)⁻¹K r`` with λ halved until the residual norm decreases, or
        the fixed point ``q̄ ← θ − K⁻¹l(q̄)``.
    tol : float
        Stop when ``‖q̄ + K⁻¹l(q̄) − θ‖₂ ≤ tol``, rad.

    Returns
    -------
    StaticEquivalent
        With a read-only q̄.

    Raises
    ------
    SimulationError
        After the iteration limit (60 Newton, 5000 fixed-point steps), or for a singular Newton
        matrix.
    """
    q = q0
    use_jac = method == "newton"
    lq, _ = load(q, False)
    r = q + lq / k - theta
    nr = float(np.linalg.norm(r))
    it = 0
    while nr > tol:
        if it >= _MAX_ITER[method]:
            raise not_converged(theta, nr, it, method, tol)
        it += 1
        if use_jac:
            _, dl = load(q, True)  # ∂l/∂q only where a step is taken
            try:
                step = np.linalg.solve(np.diag(k) + dl, k * r)
            except np.linalg.LinAlgError as exc:
                raise singular_newton(theta) from exc
            lam = 1.0
            for _ in range(30):  # backtracking on the residual norm
                q_new = q - lam * step
                lq_new, _ = load(q_new, False)
                r_new = q_new + lq_new / k - theta
                nr_new = float(np.linalg.norm(r_new))
                if nr_new < nr or nr_new <= tol:
                    break
                lam *= 0.5
            q, lq, r, nr = q_new, lq_new, r_new, nr_new
        else:
            q = theta - lq / k
            lq, _ = load(q, False)
            r = q + lq / k - theta
            nr = float(np.linalg.norm(r))
    q.setflags(write=False)
    return StaticEquivalent(q, nr, it, method)


def newton_schulz_inverse(A: np.ndarray, X: np.ndarray | None, eye: np.ndarray, theta):
    """``(A⁻¹, exact)`` of a Newton matrix ``A = K + ∂l/∂q``, refreshed from a nearby inverse `X`.

    With ``R = I − AX``, ``‖R‖_F < 0.25``, Newton–Schulz steps ``X ← X + XR``: the residual of the
    new X is exactly R², so after j steps ``‖I − AX‖_F ≤ ‖R‖_F^(2^j)``; the steps are taken until
    that bound is below 1e-12 (two for the usual ‖R‖_F ~ 1e-5; at most five), each one n×n product
    for X and one for the next R, cheaper than a factorization; ``exact`` is then False.
    Otherwise (no `X`, or it is too far) ``np.linalg.inv`` and ``exact`` True.

    Raises
    ------
    SimulationError
        If A is singular (the error names `theta`).

    >>> A = np.array([[2.0, 0.1], [0.1, 3.0]])
    >>> X, exact = newton_schulz_inverse(A, np.linalg.inv(A + 1e-4), np.eye(2), np.zeros(2))
    >>> exact, bool(np.max(np.abs(A @ X - np.eye(2))) < 1e-12)
    (False, True)
    """
    if X is not None:
        X, ok = newton_schulz_refresh(A, X, eye)
        if ok:
            return X, False
    try:
        return np.linalg.inv(A), True
    except np.linalg.LinAlgError as exc:
        raise singular_newton(theta) from exc


def newton_sensitivities(arm, k: np.ndarray, q_bar: np.ndarray, kq: np.ndarray | None):
    """``((K + ∂l/∂q)⁻¹K, (K + ∂l/∂q)⁻¹K_q or None)`` at q̄, factorized (docs/physics.md §3.2).

    ``∂l/∂q = ∂g/∂q − K_q`` (combined load, `kq` given) or ``∂g/∂q`` (`kq` None): the sensitivities
    ``∂q̄/∂θ`` and ``−∂q̄/∂q_d``.
    """
    A = arm.gravity_derivative(q_bar)
    A[np.diag_indices_from(A)] += k - kq if kq is not None else k
    Minv = np.linalg.inv(A)
    return Minv * k, (Minv * kq if kq is not None else None)


class ArmKernels(NamedTuple):
    """The arm's ``g(q)`` and ``U_g(q)`` for hot loops (q a float64 array of shape (n,))."""

    gravity: object  # q -> g(q), an array of its own
    potential: object  # q -> U_g(q), float


def arm_kernels(arm) -> ArmKernels:
    """The arm's gravity and potential without input conversion, when it has them.

    A :class:`~phmassage.components.arm.FlexibleJointArm` offers ``gravity_unchecked`` and
    ``potential_energy_unchecked`` (the same Pinocchio kernels as ``gravity`` and
    ``potential_energy``, the same values, without ``np.asarray``); another arm object gives its
    public methods.
    """
    return ArmKernels(
        getattr(arm, "gravity_unchecked", None) or arm.gravity,
        getattr(arm, "potential_energy_unchecked", None) or arm.potential_energy,
    )
