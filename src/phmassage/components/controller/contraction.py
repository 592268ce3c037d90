"""Convergence guarantees of the static equivalent: the bound α on ‖∂g/∂q‖₂ (docs/physics.md §3.2, §9.1).

The fixed point ``q̄ ← θ − K⁻¹l(q̄)`` contracts when ``ρ = sup_q ‖K⁻¹∂l/∂q‖₂ < 1``.  With
revolute joints ``‖∂g/∂q‖₂ ≤ α`` globally, and α has a closed-form bound
(:func:`revolute_hessian_bound`); :func:`sample_gravity` draws the configurations on which each
outer loop checks its ρ and convexity margin (:class:`ContractionBound`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ...errors import ParameterError
from .gains import param_diagonal, vector_pair

__all__ = [
    "ContractionBound",
    "GravitySamples",
    "arm_joint_range",
    "gravity_hessian_bound",
    "gravity_only_contraction",
    "joint_range",
    "revolute_hessian_bound",
    "sample_gravity",
]


@dataclass(frozen=True)
class ContractionBound:
    """Bounds behind the convergence guarantee of the static equivalent (docs/physics.md §3.2).

    Attributes
    ----------
    alpha_sampled : float
        max ‖∂g/∂q‖₂ over the sampled joint range, N·m/rad (a lower estimate of the sup).
    alpha_bound : float or None
        Closed-form upper bound of ``sup_q ‖∂g/∂q‖₂`` for revolute chains, N·m/rad; None if the
        arm's potential is not a multilinear trigonometric polynomial (not a revolute chain).
    alpha : float
        The value used: `alpha_bound`, or ``1.1 × alpha_sampled`` when no bound is available.
    rho : float
        Contraction factor of the fixed point: ``α/λ_min(K)`` (gravity-only q̄) or
        ``max_i k_{q,i}/k_i + α/λ_min(K)`` (combined q̄); for the cartesian variant the sampled
        ``max ‖K⁻¹∂l/∂q‖₂`` (quasi-Newton Jacobian).
    convexity_margin : float
        Sampled ``min λ_min(K + ∂g/∂q − ∂²V/∂q²)`` of the potential whose stationary point is
        q̄ (∂J_v/∂q dropped for the cartesian variant), N·m/rad.
    n_samples : int
        Number of sampled configurations.
    """

    alpha_sampled: float
    alpha_bound: float | None
    alpha: float
    rho: float
    convexity_margin: float
    n_samples: int


class GravitySamples(NamedTuple):
    """Sampled configurations and the gravity Hessian there (input of the outer loops' checks).

    Attributes
    ----------
    q : ndarray (N, n)
        The configurations, rad (the last one is q = 0).
    hessians : list of ndarray (n, n)
        ∂g/∂q at each, N·m/rad.
    alpha_sampled, alpha_bound, alpha : float, float or None, float
        As in :class:`ContractionBound`.
    bound_kind : str
        How α was obtained, for error messages.
    """

    q: np.ndarray
    hessians: list
    alpha_sampled: float
    alpha_bound: float | None
    alpha: float
    bound_kind: str


def _basis(q: np.ndarray, order: int) -> np.ndarray:
    """Per joint, the basis (1, cos q, sin q) (order 0) or its derivatives (order 1, 2); shape (n, 3)."""
    c, s = np.cos(q), np.sin(q)
    z, o = np.zeros_like(q), np.ones_like(q)
    if order == 0:
        return np.stack([o, c, s], axis=1)
    if order == 1:
        return np.stack([z, -s, c], axis=1)
    return np.stack([z, -c, -s], axis=1)


def revolute_hessian_bound(potential, n: int, rng: np.random.Generator) -> float | None:
    """Closed-form bound of sup_q ‖∂²U_g/∂q²‖₂ for a chain of revolute joints.

    For revolute joints every rotation is linear in (1, cos q_l, sin q_l), so U_g(q) is a
    multilinear trigonometric polynomial ``U = Σ_a c_a ∏_l b_{a_l}(q_l)`` with 3ⁿ coefficients,
    recovered exactly from the 3ⁿ grid samples q_l ∈ {0, 2π/3, 4π/3}.  Each Hessian entry is
    the same sum with differentiated factors, each of modulus ≤ 1, so
    ``|H_ij(q)| ≤ Σ_{a: a_i, a_j ≠ 0} |c_a| =: β_ij`` for every q, and ``‖H‖₂ ≤ ‖β‖₂`` (β ≥ 0
    entrywise).  Returns None if the fit does not reproduce U at random configurations
    (prismatic or non-1-DOF joints) or n > 8.

    >>> bound = revolute_hessian_bound(lambda q: 3.0 * np.cos(q[0]), 1, np.random.default_rng(0))
    >>> round(bound, 12)  # |d²/dq² 3 cos q| ≤ 3
    3.0
    """
    if n > 8:
        return None
    nodes = np.array([0.0, 2.0 * np.pi / 3.0, 4.0 * np.pi / 3.0])
    grid = np.stack(np.meshgrid(*([nodes] * n), indexing="ij"), axis=-1).reshape(-1, n)
    U = np.array([potential(q) for q in grid]).reshape((3,) * n)
    Vinv = np.linalg.inv(_basis(nodes, 0))  # rows: nodes, columns: basis functions
    coeff = U
    for axis in range(n):
        coeff = np.moveaxis(np.tensordot(Vinv, coeff, axes=([1], [axis])), 0, axis)
    scale = 1.0 + float(np.max(np.abs(U)))
    for q in rng.uniform(-np.pi, np.pi, size=(8, n)):
        b = _basis(q, 0)
        val = coeff
        for axis in range(n):
            val = np.tensordot(val, b[axis], axes=([0], [0]))
        if abs(float(val) - potential(q)) > 1e-9 * scale:
            return None
    absc = np.abs(coeff)
    beta = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            sel = [slice(None)] * n
            sel[i] = slice(1, 3)
            sel[j] = slice(1, 3)
            beta[i, j] = float(np.sum(absc[tuple(sel)]))
    return float(np.linalg.norm(beta, 2))


def arm_joint_range(arm, n):
    """The arm's joint limits clipped to [−π, π], or None if it has none (or they are empty)."""
    limits = getattr(arm, "joint_limits", None)
    if limits is None:
        return None
    lo = np.clip(np.asarray(limits[0], dtype=float).reshape(n), -np.pi, np.pi)
    hi = np.clip(np.asarray(limits[1], dtype=float).reshape(n), -np.pi, np.pi)
    return (lo, hi) if np.all(lo < hi) else None


def joint_range(value, n):
    """``(lo, hi)`` (n,) each of a `joint_range` argument; None gives [−π, π] per joint."""
    if value is None:
        return np.full(n, -np.pi), np.full(n, np.pi)
    lo, hi = vector_pair("joint_range", value, n, "(lower, upper)")
    if not np.all(lo < hi):
        raise ParameterError(f"`joint_range` must have lower < upper in every joint; got {lo} and {hi}.")
    return lo, hi


def sample_gravity(arm, n: int, value_range=None, n_samples: int = 256, seed: int = 0) -> GravitySamples:
    """Uniform samples of the joint range (seeded) with ∂g/∂q there, and α (docs/physics.md §3.2).

    `value_range` None: the arm's ``joint_limits`` clipped to [−π, π] (the closed-form bound on
    α is global anyway).  The configuration q = 0 is appended to the `n_samples` draws.
    """
    if value_range is None:
        value_range = arm_joint_range(arm, n)
    lo, hi = joint_range(value_range, n)
    rng = np.random.default_rng(seed)
    samples = np.vstack([rng.uniform(lo, hi, size=(n_samples, n)), np.zeros((1, n))])
    G = [arm.gravity_derivative(q) for q in samples]
    alpha_sampled = max(float(np.linalg.norm(Gi, 2)) for Gi in G)
    alpha_bound = revolute_hessian_bound(arm.potential_energy, n, rng)
    alpha = alpha_bound if alpha_bound is not None else 1.1 * alpha_sampled
    kind = "a closed-form bound" if alpha_bound is not None else "1.1 × the sampled sup"
    return GravitySamples(samples, G, alpha_sampled, alpha_bound, alpha, kind)


def gravity_hessian_bound(arm, *, joint_range=None, n_samples: int = 256, seed: int = 0):
    """Estimate and bound ``α = sup_q ‖∂g/∂q‖₂`` of an arm (docs/physics.md §3.2, §9.1).

    Parameters
    ----------
    arm : FlexibleJointArm
        Provides ``gravity_derivative(q)`` and ``potential_energy(q)``.
    joint_range : (array_like, array_like) or None
        Lower and upper joint angles sampled, rad; default the arm's ``joint_limits`` clipped
        to ``[−π, π]``.
    n_samples : int
        Number of uniformly sampled configurations (seeded, reproducible).
    seed : int
        Seed of the sampler.

    Returns
    -------
    alpha_sampled : float
        Largest ‖∂g/∂q(q)‖₂ over the samples, N·m/rad.
    alpha_bound : float or None
        Closed-form global upper bound for revolute chains (:func:`revolute_hessian_bound`), or
        None when it does not apply.
    """
    n = param_diagonal(arm.params.stiffness).size
    s = sample_gravity(arm, n, joint_range, n_samples, seed)
    return s.alpha_sampled, s.alpha_bound


def gravity_only_contraction(k: np.ndarray, samples: GravitySamples) -> ContractionBound:
    """:class:`ContractionBound` of the gravity-only q̄_g (variants B, C): ``ρ = α/λ_min(K)``.

    The convexity margin is the sampled ``min λ_min(K + ∂g/∂q)``.

    Raises
    ------
    ParameterError
        If ρ ≥ 1 (the joint stiffness is too soft for gravity-only compensation).
    """
    kmin = float(np.min(k))
    alpha = samples.alpha
    rho = alpha / kmin
    margin = min(float(np.linalg.eigvalsh(np.diag(k) + Gi)[0]) for Gi in samples.hessians)
    if rho >= 1:
        raise ParameterError(
            f"joint stiffness K = {k.tolist()} N·m/rad is too soft for gravity-only compensation: "
            f"ρ = α/λ_min(K) = {alpha:.3g}/{kmin:.3g} = {rho:.3f} ≥ 1 (α by {samples.bound_kind}; "
            f"docs/physics.md §3.2)."
        )
    return ContractionBound(samples.alpha_sampled, samples.alpha_bound, alpha, rho, margin, len(samples.q))
