"""Impedance controller of the flexible-joint arm (PHYSICS.md §3; [1], [2] of its §10).

The controller is a port-Hamiltonian element connected to the arm's ``motor`` port.  It reads
the arm's joint state ``(q, θ, q̇, θ̇)`` (signal ``joint_state``) and returns the motor torque
τ_m of

* the **inner torque loop** with motor-inertia shaping (§3.1)::

      τ_m = B B_θ⁻¹ u + (I − B B_θ⁻¹) τ_J − B B_θ⁻¹ D_s τ̇,      τ_J = K(θ − q) + D_j(θ̇ − q̇),

  which turns the motor dynamics into ``B_θθ̈ + τ_J + B_θB⁻¹D_mθ̇ + D_sτ̇ = u``;
* an **outer loop** ``u`` chosen by `variant` (§3.3): ``"A"`` (combined static equivalent,
  exactly passive, default), ``"B"`` (joint impedance of [1], gravity-only q̄), ``"C"`` (the
  paper's eq. (6) literally; not passive) or ``"cartesian"`` (variant A with the head-position
  potential ``V_d = ½x̃ᵀK_x x̃ + ½(q − q_n)ᵀK_n(q − q_n)`` of [2]).

Energy books
------------
The arm books ``H_arm = ½q̇ᵀMq̇ + ½θ̇ᵀBθ̇ + ½(θ − q)ᵀK(θ − q) + U_g(q)``.  The controller books
``H_ctrl = H_c − H_arm`` so that arm + controller books the closed-loop storage ``H_c`` of
§3.3 (variant A: ``H_ctrl = ½θ̇ᵀ(B_θ − B)θ̇ − W(θ)``).  Along closed-loop motion (§3.1 with
``B θ̈ = τ_m − τ_J − D_mθ̇``)::

    d/dt ½θ̇ᵀ(B_θ − B)θ̇ = θ̇ᵀu − θ̇ᵀτ_m − θ̇ᵀ(B_θB⁻¹ − I)D_mθ̇ − θ̇ᵀD_sK(θ̇ − q̇),

so that, with ``∂W/∂θ = K(θ − q̄)`` and the power ``−θ̇ᵀτ_m`` entering through the motor port,
``dH_ctrl/dt = −θ̇ᵀτ_m − P_diss + ∂H_c/∂t + P_nonpassive`` where

* ``P_diss`` (:meth:`~ImpedanceController.dissipated_power`) is the controller damping:
  ``θ̇ᵀD_θθ̇`` (A, B), ``θ̇ᵀJ_vᵀD_xJ_vθ̇`` (cartesian), 0 (C);
* ``∂H_c/∂t`` (:meth:`~ImpedanceController.time_power`) is the setpoint power (§3.3);
* ``P_nonpassive`` (:meth:`~ImpedanceController.nonpassive_power`) collects what is neither:
  the motor-friction compensation ``θ̇ᵀ(I − B_θB⁻¹)D_mθ̇ ≥ 0`` (the inner loop cancels that part
  of the friction the arm books; never booked as negative dissipation), the torque-derivative
  term ``−θ̇ᵀD_sK(θ̇ − q̇)`` (§3.1 caveat) and, for variant C, ``P_C`` (§3.3).

Port sign
---------
The ``motor`` port is ``effort_out``: the flow θ̇ comes in, the effort goes out.  Power ``eᵀf``
is power *into* the owner and a connection is ``f_a = f_b``, ``e_a = −e_b``
(docs/conventions.md), so the effort returned by :meth:`~ImpedanceController.outputs` is
``−τ_m`` (the reaction on the controller) and the arm receives ``+τ_m``; the power into the
controller is ``−θ̇ᵀτ_m``.  :meth:`~ImpedanceController.motor_torque` returns τ_m itself.

Energy tank
-----------
With ``tank=TankParams(...)`` (§3.4, Ferraguti et al.) the state is
``(("tank", 1), ("reference_time", 1))``: the tank ``x_t`` with ``T = ½x_t²`` and the
*reference time* ``s`` at which the reference is evaluated.  ``ṡ = h(T)`` with ``h = 1`` while
``T > T_min`` and ``h = 0`` when the tank is empty: the setpoint is **held** by freezing its
time, so it resumes where it stopped.  The setpoint power ``Π = ∂H_c/∂s · ṡ`` is drawn from the
tank, ``ẋ_t = (σP_c − Π)/x_t`` with ``σ = 1`` while ``T < T_max``; the storage then has no
explicit time dependence (``time_power = 0``), the tank is part of ``H_ctrl``, and the
dissipation is ``(1 − σ)P_c``.  With ``transition > 0`` the gates σ and h ramp linearly over
that energy band instead of switching, which keeps the right-hand side continuous.  The tank
never falls below T_min (at T_min, ``h = 0`` and ``ẋ_t = σP_c/x_t ≥ 0``); a setpoint motion that
returns energy (``Π < 0``) is always stored, so T may exceed T_max by that amount.

Static equivalent
-----------------
q̄(θ) is solved by Newton (default) or the fixed point of §3.2, warm-started from the previous
solution kept in a private workspace, and stopped on ``‖q̄ + K⁻¹l(q̄) − θ‖₂ ≤ tol``
(:data:`STATIC_TOLERANCE` = 1e-13 rad).  The contraction bound ρ is checked at construction
(:class:`ContractionBound`).  For the cartesian variant Newton uses the full ∂l/∂q, its
``∂J_v/∂q`` part by central differences of the head Jacobian: dropping it (quasi-Newton) has the
same fixed point but converges only linearly when the head error x̃ is large.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import (
    as_diagonal,
    as_matrix,
    as_vector,
    require_choice,
    require_nonnegative,
    require_positive,
    require_psd,
    require_spd,
)
from ..errors import ParameterError, SimulationError
from ..linearization import LocalJacobian
from ..ports import EFFORT_OUT, PortKind, PowerPort, SignalPort
from ..system import AbstractPHSystem, Context
from .references import AbstractReference, ConstantReference, SampledReference, as_reference

__all__ = [
    "VARIANTS",
    "STATIC_TOLERANCE",
    "ImpedanceController",
    "TankParams",
    "TankEpisode",
    "StaticEquivalent",
    "ContractionBound",
    "gravity_hessian_bound",
]

#: Outer-loop variants (PHYSICS.md §3.3).
VARIANTS = ("A", "B", "C", "cartesian")
#: Default stopping tolerance of the static equivalent, rad: ‖q̄ + K⁻¹l(q̄) − θ‖₂ ≤ tol (§3.2).
STATIC_TOLERANCE = 1e-13

_MAX_ITER = {"newton": 60, "fixed_point": 5000}


def _singular_newton(theta) -> SimulationError:
    """The error of a singular Newton matrix ``K + ∂l/∂q`` in a static-equivalent solve."""
    return SimulationError(
        "static equivalent: singular Newton matrix K + ∂l/∂q (PHYSICS.md §3.2).",
        x=np.array(theta, dtype=float),
        hint="the potential is not convex here; lower the controller stiffness.",
    )


#: Central-difference step scale of the references' second s-derivatives (local_jacobian with a tank).
_CBRT_EPS = float(np.finfo(float).eps) ** (1.0 / 3.0)


# ---------------------------------------------------------------------------------- records
@dataclass(frozen=True)
class TankParams:
    """Energy tank of the controller (PHYSICS.md §3.4; Ferraguti et al. 2013, 2015).

    Parameters
    ----------
    initial_energy : float
        T(0), J; ``min_energy ≤ initial_energy ≤ max_energy``.
    min_energy : float
        T_min > 0, J: below it the setpoint motion is held (the tank never empties, so
        ``x_t = √(2T)`` stays away from 0).
    max_energy : float
        T_max, J: above it the damping power is dissipated instead of stored (σ = 0).
    transition : float
        Width of the linear ramps of the gates σ(T) and h(T), J; 0 gives the hard switches of
        Ferraguti et al.  Must be below ``(max_energy − min_energy)/2``.

    Examples
    --------
    >>> TankParams(initial_energy=1.0, min_energy=0.05, max_energy=2.0).transition
    0.01
    """

    initial_energy: float = 1.0  # T(0), J
    min_energy: float = 0.05  # T_min, J
    max_energy: float = 2.0  # T_max, J
    transition: float = 0.01  # ramp width of σ and h, J

    def __post_init__(self):
        require_positive("min_energy", self.min_energy)
        require_positive("max_energy", self.max_energy)
        require_nonnegative("transition", self.transition)
        if not self.min_energy < self.max_energy:
            raise ParameterError(
                f"`min_energy` must be below `max_energy`; got {self.min_energy!r} and {self.max_energy!r}."
            )
        if not self.min_energy <= self.initial_energy <= self.max_energy:
            raise ParameterError(
                f"`initial_energy` must lie in [min_energy, max_energy] = [{self.min_energy}, "
                f"{self.max_energy}]; got {self.initial_energy!r}."
            )
        if not self.transition < 0.5 * (self.max_energy - self.min_energy):
            raise ParameterError(
                f"`transition` must be below (max_energy − min_energy)/2 = "
                f"{0.5 * (self.max_energy - self.min_energy):g}; got {self.transition!r}."
            )

    def storage_gate(self, T: float) -> float:
        """σ(T) ∈ [0, 1]: share of the damping power stored in the tank (1 while T < T_max)."""
        if self.transition == 0.0:
            return 1.0 if T < self.max_energy else 0.0
        return min(1.0, max(0.0, (self.max_energy - T) / self.transition))

    def motion_gate(self, T: float) -> float:
        """h(T) ∈ [0, 1]: rate of the reference time (1 while T > T_min, 0 = setpoint held)."""
        if self.transition == 0.0:
            return 1.0 if T > self.min_energy else 0.0
        return min(1.0, max(0.0, (T - self.min_energy) / self.transition))


@dataclass(frozen=True)
class TankEpisode:
    """An interval during which the tank was full (σ < 1) or empty (setpoint held).

    Attributes
    ----------
    kind : {"full", "empty"}
        ``"full"``: T ≥ T_max − transition (damping power partly dissipated); ``"empty"``:
        T ≤ T_min + transition (setpoint motion slowed or held).
    t_start, t_end : float
        First and last sample time of the episode, s.
    """

    kind: str
    t_start: float
    t_end: float


@dataclass(frozen=True)
class StaticEquivalent:
    """Result of the static-equivalent solve (PHYSICS.md §3.2).

    Attributes
    ----------
    q_bar : ndarray, shape (n,)
        q̄(θ), rad.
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


@dataclass(frozen=True)
class ContractionBound:
    """Bounds behind the convergence guarantee of the static equivalent (PHYSICS.md §3.2).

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


# ---------------------------------------------------------------------------------- helpers
def _param_diagonal(value, n: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 2:
        arr = np.diag(arr).copy()
    elif arr.ndim == 0:
        arr = np.full(n if n is not None else 1, float(arr))
    return arr


def _as_cartesian_matrix(name: str, value, *, definite: bool) -> np.ndarray:
    arr = np.asarray(value, dtype=float) if not isinstance(value, np.ndarray) else value.astype(float)
    if arr.ndim == 0:
        arr = np.eye(3) * float(arr)
    elif arr.ndim == 1:
        arr = np.diag(as_vector(name, arr, 3))
    arr = as_matrix(name, arr, (3, 3))
    return require_spd(name, arr) if definite else require_psd(name, arr)


def _basis(q: np.ndarray, order: int) -> np.ndarray:
    """Per joint, the basis (1, cos q, sin q) (order 0) or its derivatives (order 1, 2); shape (n, 3)."""
    c, s = np.cos(q), np.sin(q)
    z, o = np.zeros_like(q), np.ones_like(q)
    if order == 0:
        return np.stack([o, c, s], axis=1)
    if order == 1:
        return np.stack([z, -s, c], axis=1)
    return np.stack([z, -c, -s], axis=1)


def _revolute_hessian_bound(potential, n: int, rng: np.random.Generator) -> float | None:
    """Closed-form bound of sup_q ‖∂²U_g/∂q²‖₂ for a chain of revolute joints.

    For revolute joints every rotation is linear in (1, cos q_l, sin q_l), so U_g(q) is a
    multilinear trigonometric polynomial ``U = Σ_a c_a ∏_l b_{a_l}(q_l)`` with 3ⁿ coefficients,
    recovered exactly from the 3ⁿ grid samples q_l ∈ {0, 2π/3, 4π/3}.  Each Hessian entry is
    the same sum with differentiated factors, each of modulus ≤ 1, so
    ``|H_ij(q)| ≤ Σ_{a: a_i, a_j ≠ 0} |c_a| =: β_ij`` for every q, and ``‖H‖₂ ≤ ‖β‖₂`` (β ≥ 0
    entrywise).  Returns None if the fit does not reproduce U at random configurations
    (prismatic or non-1-DOF joints) or n > 8.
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


def gravity_hessian_bound(arm, *, joint_range=None, n_samples: int = 256, seed: int = 0):
    """Estimate and bound ``α = sup_q ‖∂g/∂q‖₂`` of an arm (PHYSICS.md §3.2, §9.1).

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
        Closed-form global upper bound for revolute chains (see ``_revolute_hessian_bound``),
        or None when it does not apply.
    """
    n = _param_diagonal(arm.params.stiffness).size
    lo, hi = _joint_range(_arm_joint_range(arm, n) if joint_range is None else joint_range, n)
    rng = np.random.default_rng(seed)
    samples = np.vstack([rng.uniform(lo, hi, size=(n_samples, n)), np.zeros((1, n))])
    alpha_sampled = max(float(np.linalg.norm(arm.gravity_derivative(q), 2)) for q in samples)
    alpha_bound = _revolute_hessian_bound(arm.potential_energy, n, rng)
    return alpha_sampled, alpha_bound


def _arm_joint_range(arm, n):
    """The arm's joint limits clipped to [−π, π], or [−π, π] if it has none."""
    limits = getattr(arm, "joint_limits", None)
    if limits is None:
        return None
    lo = np.clip(np.asarray(limits[0], dtype=float).reshape(n), -np.pi, np.pi)
    hi = np.clip(np.asarray(limits[1], dtype=float).reshape(n), -np.pi, np.pi)
    return (lo, hi) if np.all(lo < hi) else None


def _joint_range(joint_range, n):
    if joint_range is None:
        return np.full(n, -np.pi), np.full(n, np.pi)
    try:
        lo_raw, hi_raw = joint_range
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"`joint_range` must be a pair (lower, upper); got {joint_range!r}.") from exc
    lo = as_vector("joint_range[0]", np.broadcast_to(np.asarray(lo_raw, dtype=float), (n,)), n)
    hi = as_vector("joint_range[1]", np.broadcast_to(np.asarray(hi_raw, dtype=float), (n,)), n)
    if not np.all(lo < hi):
        raise ParameterError(f"`joint_range` must have lower < upper in every joint; got {lo} and {hi}.")
    return lo, hi


def _sampled_range(ref) -> tuple[np.ndarray, np.ndarray] | None:
    """Exact elementwise (min, max) of a held SampledReference (its cubic pieces' extrema), else None."""
    c = getattr(ref, "_c", None)
    breaks = getattr(ref, "_breaks", None)
    held = isinstance(ref, SampledReference) and getattr(ref, "_hold", False)
    if not held or c is None or breaks is None:
        return None
    h = np.diff(breaks)  # (N−1,)
    # stationary points of v = ((c0 τ + c1) τ + c2) τ + c3: 3c0τ² + 2c1τ + c2 = 0, per piece and entry
    a, b, cc = 3.0 * c[:, 0], 2.0 * c[:, 1], c[:, 2]
    disc = b * b - 4.0 * a * cc
    with np.errstate(divide="ignore", invalid="ignore"):
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        roots = [(-b + sq) / (2 * a), (-b - sq) / (2 * a), np.where(b != 0, -cc / b, np.nan)]
    vals = [ref.value(t) for t in breaks]
    lo, hi = np.min(vals, axis=0), np.max(vals, axis=0)
    for tau in roots:
        ok = np.isfinite(tau) & (tau > 0) & (tau < h[:, None])
        tau0 = np.where(ok, tau, 0.0)
        v = ((c[:, 0] * tau0 + c[:, 1]) * tau0 + c[:, 2]) * tau0 + c[:, 3]
        lo = np.minimum(lo, np.min(np.where(ok, v, np.inf), axis=0))
        hi = np.maximum(hi, np.max(np.where(ok, v, -np.inf), axis=0))
    return lo, hi


def _stiffness_reference(stiffness, bounds, n: int, variant: str):
    """``(K_q reference or None, (lo, hi) or None)`` of the `stiffness` argument (PHYSICS.md §3.4).

    A reference (an AbstractReference or a ``(value, derivative)`` pair) gives a time-varying
    diagonal K_q(s); a ConstantReference is the constant path.  Its range is that of a held
    SampledReference (exact) or `bounds`; it must be positive.
    """
    is_ref = (
        isinstance(stiffness, AbstractReference)
        or callable(stiffness)
        or (isinstance(stiffness, tuple) and len(stiffness) == 2 and all(callable(v) for v in stiffness))
    )
    if not is_ref or (isinstance(stiffness, ConstantReference) and bounds is None):
        if bounds is not None:
            raise ParameterError(
                "`stiffness_bounds` applies only to a time-varying `stiffness` K_q(t) (a reference)."
            )
        return None, None
    if variant not in ("A", "B"):
        raise ParameterError(
            f"`stiffness` as a time-varying reference K_q(t) is supported by variants 'A' and 'B' only; "
            f"got variant {variant!r} (variant C is not passive, the cartesian one has K_x)."
        )
    ref = as_reference("stiffness", stiffness, n)
    if bounds is not None:
        try:
            lo_raw, hi_raw = bounds
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"`stiffness_bounds` must be a pair (lo, hi); got {bounds!r}.") from exc
        lo = as_vector("stiffness_bounds[0]", np.broadcast_to(np.asarray(lo_raw, dtype=float), (n,)), n)
        hi = as_vector("stiffness_bounds[1]", np.broadcast_to(np.asarray(hi_raw, dtype=float), (n,)), n)
        if not (np.all(lo > 0) and np.all(lo <= hi)):
            raise ParameterError(
                f"`stiffness_bounds` of the `stiffness` reference must satisfy 0 < lo ≤ hi; "
                f"got {lo} and {hi}."
            )
        rng_ = _sampled_range(ref)
        if rng_ is None:
            checks = [(ref.value(0.0), "K_q(0)")]
        else:
            checks = [(rng_[0], "min K_q"), (rng_[1], "max K_q")]
        for v, what in checks:
            if not (np.all(v >= lo) and np.all(v <= hi)):
                raise ParameterError(
                    f"`stiffness` reference leaves its `stiffness_bounds` [{lo.tolist()}, {hi.tolist()}]: "
                    f"{what} = {np.asarray(v).tolist()} N·m/rad."
                )
    else:
        rng_ = _sampled_range(ref)
        if rng_ is None:
            raise ParameterError(
                "`stiffness` is a time-varying reference whose range is not known: pass "
                "`stiffness_bounds=(lo, hi)` (N·m/rad), checked at run time, or a SampledReference with "
                "extrapolate='hold' (its range is computed exactly)."
            )
        lo, hi = rng_
    if not np.all(lo > 0):
        raise ParameterError(
            f"`stiffness` reference K_q(t) must be positive; its minimum is "
            f"{np.asarray(lo).tolist()} N·m/rad."
        )
    lo, hi = np.array(lo, dtype=float), np.array(hi, dtype=float)
    lo.setflags(write=False)
    hi.setflags(write=False)
    return ref, (lo, hi)


# ---------------------------------------------------------------------------------- controller
class _Solved:
    """A run-time static-equivalent solve: the fields of :class:`StaticEquivalent` (workspace
    record, cheaper to make per right-hand side than the frozen dataclass)."""

    __slots__ = ("q_bar", "residual", "iterations", "method")

    def __init__(self, q_bar, residual, iterations, method):
        self.q_bar = q_bar
        self.residual = residual
        self.iterations = iterations
        self.method = method


class _Terms:
    """Every quantity of one controller evaluation (workspace of ImpedanceController._terms).

    A slots record instead of a dict rebuilt per call: each variant's branch of
    ``_compute_terms`` sets the attributes it has; ``t["name"]`` and ``t.get("name", default)``
    read them like a mapping (an attribute that was not set: KeyError, or the default).
    ``u`` is None for variant A until :meth:`ImpedanceController.control_input` asks for it, and
    ``potential`` until :meth:`ImpedanceController.hamiltonian` does; ``_js`` is a copy of the
    joint state the terms were computed from.
    """

    __slots__ = (
        "T",
        "sigma",
        "h",
        "setpoint",
        "setpoint_rate",
        "q_bar",
        "u",
        "tau_m",
        "potential",
        "kinetic",
        "dH_ds",
        "damping",
        "variant_c",
        "friction_compensation",
        "torque_derivative",
        "nonpassive",
        "kq",
        "kq_rate",
        "theta_d",
        "ktheta",
        "theta_d_rate",
        "ktheta_rate",
        "head_error",
        "_js",
    )

    def __getitem__(self, name):
        try:
            return getattr(self, name)
        except AttributeError:
            raise KeyError(name) from None

    def get(self, name, default=None):
        return getattr(self, name, default)


class ImpedanceController(AbstractPHSystem):
    """Flexible-joint impedance controller with motor-inertia shaping (PHYSICS.md §3).

    Parameters
    ----------
    arm : FlexibleJointArm
        The arm whose ``motor`` port this controller drives; gravity, kinematics and the
        parameters K, B, D_j, D_m are read from it (``arm.params.stiffness``,
        ``rotor_inertia``, ``joint_damping``, ``motor_friction``).
    variant : {"A", "B", "C", "cartesian"}
        Outer loop (PHYSICS.md §3.3); see the module docstring.
    stiffness : array_like, AbstractReference or (callable, callable)
        Joint variants: link stiffness K_q, diagonal (scalar, (n,) or diagonal (n, n)),
        N·m/rad.  Cartesian: head stiffness K_x (scalar, (3,) or SPD (3, 3)), N/m.
        Variants A and B also take a reference of size n (as `reference` accepts): the
        diagonal K_q(s) and its derivative, evaluated at the same time s as the setpoint (the
        reference time with a tank, so an empty tank holds the stiffness too).  The storage uses
        K_q(s) and the time power gains ``½(q̄ − q_d)ᵀK̇_q(q̄ − q_d)`` (A) or
        ``½(θ − θ_d)ᵀK̇_θ(θ − θ_d)`` with ``K_θ = (K_q⁻¹ − K⁻¹)⁻¹`` (B, default K_θ only).  Its
        range must be known: a SampledReference with ``extrapolate="hold"`` (exact range) or
        `stiffness_bounds`.  The public q̄ helpers (:meth:`static_equivalent`, …) use K_q(0).
    damping : array_like
        A, B: motor damping D_θ (diagonal, N·m·s/rad); C: D_q on q̄̇ (diagonal, N·m·s/rad);
        cartesian: head damping D_x (PSD (3, 3), N·s/m).
    reference : array_like, AbstractReference or (callable, callable)
        Setpoint q_d(t) (n, rad) for the joint variants, head position x_d(t) (3, m, world
        axes) for the cartesian one; see :mod:`phmassage.components.references`.
    shaped_inertia : array_like or None
        B_θ, diagonal, ``0 < B_θ < B`` elementwise, kg·m²; None gives B/5 (PHYSICS.md §9.1).
    motor_stiffness : array_like or None
        Variant B only: K_θ (diagonal, N·m/rad); None gives ``(K_q⁻¹ − K⁻¹)⁻¹``.
    posture : array_like or None
        Cartesian only: q_n (n, rad) of the posture potential; None gives zeros.
    posture_stiffness : array_like
        Cartesian only: K_n (diagonal, ≥ 0, N·m/rad) of ``½(q − q_n)ᵀK_n(q − q_n)``.
    torque_derivative_damping : array_like
        D_s (diagonal, ≥ 0, s): the optional ``−BB_θ⁻¹D_sτ̇`` term of §3.1; its power is
        booked as non-passive.
    tank : TankParams or None
        Energy tank (§3.4); not available for variant C (no dissipation to fill it).
    stiffness_bounds : (array_like, array_like) or None
        Elementwise ``0 < lo ≤ K_q(s) ≤ hi`` of a time-varying `stiffness`, N·m/rad: the
        contraction bound ρ (§3.2) is checked with `hi`, and K_q(s) is checked against them at
        run time (SimulationError).  Only with a stiffness reference.
    joint_range : (array_like, array_like) or None
        Configurations sampled for the contraction and convexity checks, rad; default the arm's
        ``joint_limits`` clipped to [−π, π] (the closed-form bound on α is global anyway).
    method : {"newton", "fixed_point"}
        Solver of the static equivalent used at run time (§3.2).
    tol : float
        Residual tolerance of the static equivalent, rad (default :data:`STATIC_TOLERANCE`).
    n_samples : int
        Number of sampled configurations for the checks.

    Raises
    ------
    ParameterError
        For a bad value or shape; ``shaped_inertia`` outside ``0 < B_θ < B``; gains whose
        contraction bound ρ ≥ 1 (message quotes ρ and α); a cartesian potential that is not
        convex on the sampled range; a tank with variant C.

    Notes
    -----
    State: ``()``, or ``(("tank", 1), ("reference_time", 1))`` with a tank.  Port ``motor``
    (n, joint, effort_out: θ̇ in, −τ_m out); signal input ``joint_state`` (4n: q, θ, q̇, θ̇).
    The last static equivalent is kept in a private workspace as the warm start of the next
    solve; results do not depend on it beyond the tolerance (``‖δq̄‖ ≤ tol/(1 − ρ)``).

    Examples
    --------
    >>> from phmassage.components.arm import FlexibleJointArm
    >>> arm = FlexibleJointArm.bundled()
    >>> ctrl = ImpedanceController(arm, "A", stiffness=[150, 150, 80, 80],
    ...                            damping=[8, 8, 3, 3], reference=[0.0, 0.3, 0.0, 0.6])
    >>> round(ctrl.contraction.rho, 3)  # 0.4 + α/λ_min(K), α by the closed-form bound
    0.511
    >>> theta_d = np.array([0.0, 0.3, 0.0, 0.6]) + arm.gravity([0.0, 0.3, 0.0, 0.6]) / arm.params.stiffness
    >>> np.round(ctrl.static_equivalent(theta_d), 12)  # q̄(θ_d) = q_d
    array([0. , 0.3, 0. , 0.6])
    """

    def __init__(
        self,
        arm,
        variant: str = "A",
        *,
        stiffness,
        damping,
        reference,
        shaped_inertia=None,
        motor_stiffness=None,
        posture=None,
        posture_stiffness=0.0,
        torque_derivative_damping=0.0,
        tank: TankParams | None = None,
        stiffness_bounds=None,
        joint_range=None,
        method: str = "newton",
        tol: float = STATIC_TOLERANCE,
        n_samples: int = 256,
    ):
        require_choice("variant", variant, VARIANTS)
        require_choice("method", method, ("newton", "fixed_point"))
        require_positive("tol", tol)
        if tank is not None and not isinstance(tank, TankParams):
            raise ParameterError(f"`tank` must be a TankParams or None; got {tank!r}.")
        if tank is not None and variant == "C":
            raise ParameterError(
                "`tank` requires an exactly passive variant ('A', 'B' or 'cartesian'); variant 'C' "
                "has no damping power to fill it (its power P_C is non-passive, PHYSICS.md §3.3)."
            )
        P = arm.params
        k = _param_diagonal(P.stiffness)
        n = k.size
        b = _param_diagonal(P.rotor_inertia, n)
        self.arm = arm
        # the chord solver's gravity: the arm's unchecked path when it has one (q is always a
        # float64 (n,) array there)
        self._gravity_fast = getattr(arm, "_gravity_unchecked", None) or arm.gravity
        self.variant = variant
        self.n = n
        self.method = method
        self.tol = float(tol)
        self.tank = tank
        self._k = k
        self._b = b
        self._dj = _param_diagonal(P.joint_damping, n)
        self._dm = _param_diagonal(getattr(P, "motor_friction", 0.0), n)

        # inner loop (§3.1)
        if shaped_inertia is None:
            b_theta = b / 5.0
        else:
            b_theta = as_diagonal("shaped_inertia", shaped_inertia, n)
            if not (np.all(b_theta > 0) and np.all(b_theta < b)):
                raise ParameterError(
                    f"`shaped_inertia` B_θ must satisfy 0 < B_θ < B elementwise (B = rotor_inertia = "
                    f"{b.tolist()} kg·m²); got {b_theta.tolist()}."
                )
        self._b_theta = b_theta
        self._ratio = b / b_theta  # B B_θ⁻¹ (diagonal)
        self._ds = require_nonnegative(
            "torque_derivative_damping",
            as_diagonal("torque_derivative_damping", torque_derivative_damping, n),
        )

        # outer loop (§3.3)
        if variant == "cartesian":
            self._kq_ref = None
            if stiffness_bounds is not None:
                raise ParameterError(
                    "`stiffness_bounds` applies only to a time-varying joint stiffness (A, B)."
                )
            self._kx = _as_cartesian_matrix("stiffness", stiffness, definite=True)
            self._dx = _as_cartesian_matrix("damping", damping, definite=False)
            self._qn = np.zeros(n) if posture is None else as_vector("posture", posture, n)
            self._kn = require_nonnegative(
                "posture_stiffness", as_diagonal("posture_stiffness", posture_stiffness, n)
            )
            self.reference: AbstractReference = as_reference("reference", reference, 3)
        else:
            kq_ref, kq_bounds = _stiffness_reference(stiffness, stiffness_bounds, n, variant)
            self._kq_ref = kq_ref
            if kq_ref is None:
                if isinstance(stiffness, AbstractReference):  # a ConstantReference
                    stiffness = stiffness.value(0.0)
                kq = require_positive("stiffness", as_diagonal("stiffness", stiffness, n))
                kq_hi = kq
            else:
                kq = kq_ref.value(0.0)  # K_q(0): the default of the public helpers
                kq_hi = kq_bounds[1]
                if variant == "B" and motor_stiffness is not None:
                    raise ParameterError(
                        "`stiffness` as a reference K_q(t) and an explicit `motor_stiffness` K_θ: variant B "
                        "uses K_q only through the default K_θ = (K_q⁻¹ − K⁻¹)⁻¹, so a time-varying K_q "
                        "would have no effect. Pass `motor_stiffness=None`."
                    )
            self._kq = kq
            self._kq_bounds = kq_bounds  # (lo, hi) of a time-varying K_q, else None
            self._kq_hi = kq_hi  # elementwise upper bound of K_q (the contraction check)
            self._d = require_nonnegative("damping", as_diagonal("damping", damping, n))
            self.reference = as_reference("reference", reference, n)
            if variant == "B":
                if motor_stiffness is None:
                    if not np.all(kq_hi < k):
                        raise ParameterError(
                            f"`stiffness` K_q must be below the joint stiffness K = {k.tolist()} "
                            f"elementwise for variant B's default K_θ = (K_q⁻¹ − K⁻¹)⁻¹; got "
                            f"{kq_hi.tolist()}{' (upper bound)' if kq_ref is not None else ''}. "
                            f"Hint: pass `motor_stiffness` K_θ explicitly."
                        )
                    self._ktheta = 1.0 / (1.0 / kq - 1.0 / k)
                else:
                    self._ktheta = require_positive(
                        "motor_stiffness", as_diagonal("motor_stiffness", motor_stiffness, n)
                    )
        # warm starts and the last solve (workspace, not state)
        self._warm: dict[str, np.ndarray] = {}
        self._memo = None  # last (key, terms) of _terms, key = (t, joint_state bytes, x bytes)
        self._last: dict[str, tuple[bytes, np.ndarray]] = {}
        # per kind, (q̄, θ, setpoint, (K + ∂l/∂q)⁻¹K, (K + ∂l/∂q)⁻¹K_q, K_q or None, factorized at
        # this q̄?) of the last run-time solve: predictor and frozen Jacobian of _solve_chord, and the
        # sensitivities of local_jacobian when factorized at q̄ (workspace)
        self._chord: dict[str, tuple] = {}
        self._ref_memo = None  # (s, q_d(s), dq_d/ds) of the last reference evaluation
        self._kq_memo = None  # (s, K_q(s), dK_q/ds) of the last stiffness evaluation
        # constant coefficients of the per-call terms (parameters)
        self._kinv = 1.0 / k
        self._eye = np.eye(self.n)  # workspace constant of the chord solver
        self._b_shaped_minus_b = b_theta - b
        self._friction_comp = (1.0 - b_theta / b) * self._dm
        self._one_minus_ratio = 1.0 - self._ratio
        self._ratio_ds = self._ratio * self._ds
        self._has_ds = bool(np.any(self._ds != 0.0))
        self._ratio_k = self._ratio * k
        # τ_m = BB_θ⁻¹u + L js with the inner-loop map L (n, 4n) of js = (q, θ, q̇, θ̇):
        # (I − BB_θ⁻¹)(K(θ − q) + D_j(θ̇ − q̇)) − BB_θ⁻¹D_sK(θ̇ − q̇) (PHYSICS.md §3.1); variant A's
        # u = K(θ − q̄) − D_θθ̇ gives τ_m = BB_θ⁻¹K(θ − q̄) + L_A js, L_A = L − BB_θ⁻¹D_θ on θ̇
        idx = np.arange(n)
        inner = np.zeros((n, 4 * n))
        omr = self._one_minus_ratio
        inner[idx, idx] = -omr * k
        inner[idx, n + idx] = omr * k
        inner[idx, 2 * n + idx] = -omr * self._dj + self._ratio_ds * k
        inner[idx, 3 * n + idx] = omr * self._dj - self._ratio_ds * k
        inner.setflags(write=False)
        self._inner_map = inner
        if variant == "A":
            inner_a = inner.copy()
            inner_a[idx, 3 * n + idx] -= self._ratio * self._d
            inner_a.setflags(write=False)
            self._tau_map = inner_a
        # (P_c, friction compensation, kinetic part of H_ctrl) = this (3, n) · θ̇² (elementwise):
        # θ̇ᵀD_θθ̇ (A, B; the others book P_c apart), θ̇ᵀ(I − B_θB⁻¹)D_mθ̇, ½θ̇ᵀ(B_θ − B)θ̇
        pw = np.zeros((3, n))
        if variant in ("A", "B"):
            pw[0] = self._d
        pw[1] = self._friction_comp
        pw[2] = 0.5 * self._b_shaped_minus_b
        pw.setflags(write=False)
        self._quadratic_powers = pw
        # the chord solver (_residual_terms, _chord_matrices): r(q) = q + K⁻¹l(q) − θ = a∘q +
        # K⁻¹g(q) + c, for the combined load a = 1 − K⁻¹K_q, and the diagonal K (− K_q) of the
        # Newton matrix K + ∂l/∂q, for the constant K_q (K_q(0) with a time-varying one: the
        # public helpers' constant)
        self._diag_k = np.diag(k)
        if variant != "cartesian":
            self._kqk = self._kq * self._kinv
            self._one_minus_kqk = 1.0 - self._kqk
            self._diag_k_minus_kq = np.diag(k - self._kq)
        # constant blocks of ∂y/∂(q, θ, q̇, θ̇) = −∂τ_m/∂(…) for local_jacobian (A, B; the θ block
        # is filled per call): (I − BB_θ⁻¹)K, (I − BB_θ⁻¹)D_j − BB_θ⁻¹D_sK and
        # BB_θ⁻¹D_θ − (I − BB_θ⁻¹)D_j + BB_θ⁻¹D_sK (PHYSICS.md §3.1)
        self._jy_template = None
        if variant in ("A", "B"):
            jy = np.zeros((n, 4 * n))
            idx = np.arange(n)
            jy[idx, idx] = self._one_minus_ratio * k
            jy[idx, 2 * n + idx] = self._one_minus_ratio * self._dj - self._ratio_ds * k
            jy[idx, 3 * n + idx] = (
                self._ratio * self._d - self._one_minus_ratio * self._dj + self._ratio_ds * k
            )
            jy.setflags(write=False)
            self._jy_template = jy
            self._diag_rows = idx
            self._diag_theta = n + idx
            # the power rows ∂P/∂(q, θ, q̇, θ̇) without the time power are linear in v = (q̇, θ̇):
            # flattened (3·4n,) = this (3·4n, 2n) @ v, with ∂P_c/∂θ̇ = 2D_θθ̇ and, for the friction
            # compensation θ̇ᵀFθ̇ (F = (I − B_θB⁻¹)D_m) plus the torque-derivative term
            # −θ̇ᵀD_sK(θ̇ − q̇), ∂/∂θ̇ = 2(F − D_sK)θ̇ + D_sKq̇, ∂/∂q̇ = D_sKθ̇ (PHYSICS.md §3.1)
            ds_k = self._ds * k
            pm = np.zeros((3, 4 * n, 2 * n))
            pm[0, 3 * n + idx, n + idx] = 2.0 * self._d
            pm[2, 3 * n + idx, n + idx] = 2.0 * (self._friction_comp - ds_k)
            pm[2, 3 * n + idx, idx] = ds_k
            pm[2, 2 * n + idx, n + idx] = ds_k
            pm = pm.reshape(12 * n, 2 * n)
            pm.setflags(write=False)
            self._power_velocity_map = pm

        self.contraction = self._check_convergence(joint_range, int(n_samples))

        self.signal_inputs = (
            SignalPort("joint_state", 4 * n, "arm joint state (q, θ, q̇, θ̇): rad, rad, rad/s, rad/s"),
        )
        self._ports = (PowerPort("motor", n, EFFORT_OUT, PortKind.JOINT, "joint"),)

    # ------------------------------------------------------------------ declaration
    @property
    def state_layout(self) -> tuple[tuple[str, int], ...]:
        return (("tank", 1), ("reference_time", 1)) if self.tank is not None else ()

    @property
    def ports(self) -> tuple[PowerPort, ...]:
        return self._ports

    @property
    def shaped_inertia(self) -> np.ndarray:
        """B_θ (diagonal), kg·m²."""
        return self._b_theta.copy()

    def default_state(self, t0: float = 0.0) -> np.ndarray:
        """``(x_t, s) = (√(2 T(0)), t0)`` with a tank, else an empty vector."""
        if self.tank is None:
            return np.zeros(0)
        return np.array([math.sqrt(2.0 * self.tank.initial_energy), float(t0)])

    def __repr__(self) -> str:
        tank = ", tank" if self.tank is not None else ""
        return f"ImpedanceController(variant={self.variant!r}, n={self.n}{tank})"

    # ------------------------------------------------------------------ convergence checks (§3.2)
    def _check_convergence(self, joint_range, n_samples: int) -> ContractionBound:
        k, n = self._k, self.n
        if joint_range is None:
            joint_range = _arm_joint_range(self.arm, n)
        lo, hi = _joint_range(joint_range, n)
        rng = np.random.default_rng(0)
        samples = np.vstack([rng.uniform(lo, hi, size=(n_samples, n)), np.zeros((1, n))])
        G = [self.arm.gravity_derivative(q) for q in samples]
        alpha_sampled = max(float(np.linalg.norm(Gi, 2)) for Gi in G)
        alpha_bound = _revolute_hessian_bound(self.arm.potential_energy, n, rng)
        alpha = alpha_bound if alpha_bound is not None else 1.1 * alpha_sampled
        kmin = float(np.min(k))
        kind = "a closed-form bound" if alpha_bound is not None else "1.1 × the sampled sup"
        if self.variant == "cartesian":
            kx, kn = self._kx, self._kn
            rho, margin = 0.0, np.inf
            for q, Gi in zip(samples, G):
                Jv = self.arm.head_jacobian(q)[:3]
                dl = Gi - Jv.T @ kx @ Jv - np.diag(kn)
                rho = max(rho, float(np.linalg.norm(dl / k[:, None], 2)))
                margin = min(margin, float(np.linalg.eigvalsh(np.diag(k) + dl)[0]))
            if margin <= 0:
                raise ParameterError(
                    f"`stiffness` K_x = {np.diag(kx).tolist()} N/m (with `posture_stiffness`) is too stiff "
                    f"for the joint stiffness K = {k.tolist()}: K + ∂g/∂q − J_vᵀK_xJ_v − K_n has "
                    f"eigenvalue {margin:.3g} N·m/rad ≤ 0 on the sampled joint range, so q̄(θ) is not "
                    f"unique (PHYSICS.md §3.3). Hint: lower K_x below about λ_min(K)/reach²."
                )
            if self.method == "fixed_point" and rho >= 1:
                raise ParameterError(
                    f"`method` 'fixed_point' does not contract for these gains: sampled "
                    f"ρ = max ‖K⁻¹∂l/∂q‖₂ = {rho:.3f} ≥ 1 (PHYSICS.md §3.2). Hint: use 'newton'."
                )
            return ContractionBound(alpha_sampled, alpha_bound, alpha, rho, margin, len(samples))
        if self.variant == "A":
            kq = self._kq_hi  # = K_q, or the upper bound of a time-varying K_q(t)
            rho = float(np.max(kq / k)) + alpha / kmin
            margin = min(float(np.linalg.eigvalsh(np.diag(k - kq) + Gi)[0]) for Gi in G)
            if rho >= 1:
                raise ParameterError(
                    f"`stiffness` K_q{' (upper bound)' if self._kq_ref is not None else ''} = {kq.tolist()} "
                    f"N·m/rad cannot guarantee convergence of the combined "
                    f"static equivalent: ρ = max_i k_q,i/k_i + α/λ_min(K) = {np.max(kq / k):.3f} + "
                    f"{alpha:.3g}/{kmin:.3g} = {rho:.3f} ≥ 1 (α = sup‖∂g/∂q‖₂ by {kind}; sampled "
                    f"{alpha_sampled:.3g} N·m/rad; PHYSICS.md §3.2). Hint: keep K_q well below K."
                )
        else:
            rho = alpha / kmin
            margin = min(float(np.linalg.eigvalsh(np.diag(k) + Gi)[0]) for Gi in G)
            if rho >= 1:
                raise ParameterError(
                    f"joint stiffness K = {k.tolist()} N·m/rad is too soft for gravity-only compensation: "
                    f"ρ = α/λ_min(K) = {alpha:.3g}/{kmin:.3g} = {rho:.3f} ≥ 1 (α by {kind}; PHYSICS.md §3.2)."
                )
        return ContractionBound(alpha_sampled, alpha_bound, alpha, rho, margin, len(samples))

    # ------------------------------------------------------------------ static equivalent (§3.2)
    def _load(self, kind: str, setpoint: np.ndarray, kq=None):
        """``l(q)`` and its (quasi-)Jacobian ``∂l/∂q`` for the q̄ of `kind` (K_q: `kq`, None = constant)."""
        arm = self.arm
        if kind == "gravity":

            def load(q, jac):
                return arm.gravity(q), (arm.gravity_derivative(q) if jac else None)

        elif kind == "combined":
            kq = self._kq if kq is None else kq

            def load(q, jac):
                val = arm.gravity(q) - kq * (q - setpoint)
                return val, (arm.gravity_derivative(q) - np.diag(kq) if jac else None)

        else:  # cartesian: l = g − J_vᵀK_x x̃ − K_n(q − q_n) (PHYSICS.md §3.3)
            kx, kn, qn = self._kx, self._kn, self._qn
            n = self.n

            def load(q, jac):
                Jv = arm.head_jacobian(q)[:3]
                f = kx @ (arm.head_pose(q)[:3, 3] - setpoint)
                val = arm.gravity(q) - Jv.T @ f - kn * (q - qn)
                if not jac:
                    return val, None
                dl = arm.gravity_derivative(q) - Jv.T @ kx @ Jv - np.diag(kn)
                # the ∂J_v/∂q part, by central differences (h = 1e-6 rad): the quasi-Newton step
                # without it has the same fixed point but contracts only linearly when x̃ is large
                h = 1e-6
                for i in range(n):
                    dq = np.zeros(n)
                    dq[i] = h
                    dJ = (arm.head_jacobian(q + dq)[:3] - arm.head_jacobian(q - dq)[:3]) / (2.0 * h)
                    dl[:, i] -= dJ.T @ f
                return val, dl

        return load

    def _kind(self) -> str:
        return {"A": "combined", "B": "gravity", "C": "gravity", "cartesian": "cartesian"}[self.variant]

    def _solve(
        self, kind, theta, setpoint, *, method=None, tol=None, initial_guess=None, kq=None
    ) -> StaticEquivalent:
        """q̄ of `kind`; `kq` is K_q of a time-varying stiffness (None: the constant K_q).

        With the controller's own method and tolerance and no `initial_guess`, the run-time solve
        (:meth:`_solve_runtime`, memoized).
        """
        method = self.method if method is None else method
        tol = self.tol if tol is None else tol
        if initial_guess is None and method == self.method and tol == self.tol:
            res = self._solve_runtime(kind, theta, setpoint, kq)
        else:
            res = self._solve_iterate(kind, theta, setpoint, method, tol, initial_guess, kq)
        return StaticEquivalent(res.q_bar, res.residual, res.iterations, res.method)

    def _solve_runtime(self, kind, theta, setpoint, kq=None) -> _Solved:
        """The run-time q̄ solve (the controller's method and tolerance, warm-started).

        Memoized on (θ, setpoint, K_q) (one entry per kind, ``_last``); Newton by
        :meth:`_solve_chord` (joint loads), else :meth:`_solve_iterate`.
        """
        if kind == "gravity":
            key = theta.tobytes()
        elif kq is None or kind != "combined":
            key = theta.tobytes() + setpoint.tobytes()
        else:
            key = theta.tobytes() + setpoint.tobytes() + kq.tobytes()
        last = self._last.get(kind)
        if last is not None and last[0] == key:
            return last[1]
        if self.method == "newton" and kind != "cartesian":
            result = self._solve_chord(kind, theta, setpoint, kq)
        else:
            result = self._solve_iterate(kind, theta, setpoint, self.method, self.tol, None, kq)
        self._last[kind] = (key, result)
        return result

    def _solve_iterate(self, kind, theta, setpoint, method, tol, initial_guess, kq) -> _Solved:
        """Newton (with backtracking) or the fixed point from `initial_guess` or the warm start."""
        k = self._k
        l = self._load(kind, setpoint, kq)
        if initial_guess is not None:
            q = as_vector("initial_guess", initial_guess, self.n).copy()
        else:
            q = self._warm.get(kind, theta).copy()
        use_jac = method == "newton"
        lq, dl = l(q, use_jac)
        r = q + lq / k - theta
        nr = float(np.linalg.norm(r))
        it = 0
        while nr > tol:
            if it >= _MAX_ITER[method]:
                raise SimulationError(
                    f"static equivalent q̄(θ) did not converge: residual ‖q̄ + K⁻¹l(q̄) − θ‖ = {nr:.2e} rad "
                    f"after {it} {method} iterations (tolerance {tol:.0e} rad, PHYSICS.md §3.2).",
                    x=theta.copy(),
                    hint="lower the controller stiffness, or use method='newton'.",
                )
            it += 1
            if use_jac:
                try:
                    step = np.linalg.solve(np.diag(k) + dl, k * r)
                except np.linalg.LinAlgError as exc:
                    raise _singular_newton(theta) from exc
                lam = 1.0
                for _ in range(30):  # backtracking on the residual norm
                    q_new = q - lam * step
                    lq_new, dl_new = l(q_new, True)
                    r_new = q_new + lq_new / k - theta
                    nr_new = float(np.linalg.norm(r_new))
                    if nr_new < nr or nr_new <= tol:
                        break
                    lam *= 0.5
                q, lq, dl, r, nr = q_new, lq_new, dl_new, r_new, nr_new
            else:
                q = theta - lq / k
                lq, _ = l(q, False)
                r = q + lq / k - theta
                nr = float(np.linalg.norm(r))
        q.setflags(write=False)
        self._warm[kind] = q
        return _Solved(q, nr, it, method)

    def _residual_terms(self, kind, theta, setpoint, kq=None):
        """``(a, c)`` of ``q + K⁻¹l(q) − θ = a∘q + K⁻¹g(q) + c`` (PHYSICS.md §3.2).

        Combined load ``l = g − K_q(q − q_d)``: ``a = 1 − K⁻¹K_q``, ``c = K⁻¹K_q q_d − θ``;
        gravity only: ``a = None`` (1), ``c = −θ``.  `kq` None: the constant K_q.
        """
        if kind != "combined":
            return None, -theta
        if kq is None:
            return self._one_minus_kqk, self._kqk * setpoint - theta
        kqk = kq * self._kinv
        return 1.0 - kqk, kqk * setpoint - theta

    def _inverse(self, A, MK, theta):
        """``(A⁻¹, exact)`` for the Newton matrix ``A = K + ∂l/∂q`` of the chord solver.

        With a previous frozen matrix ``MK = A_old⁻¹K`` close to A⁻¹ (``R = I − A A_old⁻¹`` with
        ‖R‖_F < 0.25), Newton–Schulz steps ``X ← X + XR``: the residual of the new X is exactly
        R², so after j steps ``‖I − AX‖_F ≤ ‖R‖_F^(2^j)`` and the steps are taken until that bound
        is below 1e-12 (two for the usual ‖R‖_F ~ 1e-5; at most five), each one 4×4 product for X
        and one for the next R, cheaper than a factorization; ``exact`` is then False (the
        workspace flag local_jacobian reads).  Otherwise ``np.linalg.inv``.
        """
        if MK is not None:
            X = MK * self._kinv
            R = self._eye - A.dot(X)
            rf = R.ravel()
            bound = float(rf.dot(rf))  # ‖I − AX‖_F² of the current X
            if bound < 0.0625:
                while bound > 1e-24:
                    X = X + X.dot(R)
                    bound *= bound
                    if bound > 1e-24:
                        R = R.dot(R)
                return X, False
        try:
            return np.linalg.inv(A), True
        except np.linalg.LinAlgError as exc:
            raise _singular_newton(theta) from exc

    def _solve_chord(self, kind, theta, setpoint, kq=None) -> _Solved:
        """Run-time Newton solve of ``θ = q̄ + K⁻¹l(q̄)`` (gravity-only or combined, PHYSICS.md §3.2).

        The same stopping rule as :meth:`_solve` (``‖q̄ + K⁻¹l(q̄) − θ‖₂ ≤ tol``), cheaper per
        right-hand side:

        * the residual as ``r(q) = a∘q + K⁻¹g(q) + c`` (:meth:`_residual_terms`: ``a``, ``c``
          once per solve), one gravity evaluation and four elementwise operations per point;
        * start from the first-order predictor, one chord step from the last solution q̄_prev
          with the last factorization (``(K + ∂l/∂q)⁻¹K``) for the new (θ, q_d, K_q): as
          ``r_prev(q̄_prev) ≈ 0``, ``r(q̄_prev) ≈ c − c_prev (+ (a − a_prev)∘q̄_prev)``, i.e.
          ``q̄_prev + (∂q̄/∂θ)Δθ − (K + ∂l/∂q)⁻¹K_q Δq_d (+ (K + ∂l/∂q)⁻¹ΔK_q(q̄_prev − q_d))``,
          when the step is small (‖Δq̄‖₂ ≤ 0.05 rad);
        * simplified Newton: steps ``−(K + ∂l/∂q)⁻¹K r`` with that frozen matrix as long as
          each reduces the residual tenfold; otherwise a Newton step with ``∂l/∂q`` at the
          current point (backtracking on the residual norm, as :meth:`_solve`), whose inverse
          becomes the new frozen matrix.  Only gravity is evaluated per step; ``∂g/∂q`` only
          when the frozen matrix stops contracting;
        * variant C only (whose Jacobian is differenced): once the tolerance is met, up to three
          more frozen-matrix steps while they halve the residual (round-off accuracy, so that a
          solve does not depend on its start);
        * after a solve that took two or more steps with an old frozen matrix, refactorize at
          the new q̄ (a matrix factorized during the solve is kept).

        With a time-varying K_q (`kq` not None) the frozen matrix may be that of an earlier K_q
        (a simplified Newton all the same).  Workspace ``_chord[kind]``: ``(q̄, c, a or None,
        (K + ∂l/∂q)⁻¹K, (K + ∂l/∂q)⁻¹K_q or None, K_q or None, factorized at this q̄?)`` (None:
        constant K_q).
        """
        tol = self.tol
        kinv = self._kinv
        combined = kind == "combined"
        variable = kq is not None and combined
        if not combined:
            a, c = None, -theta
        elif variable:
            a, c = self._residual_terms(kind, theta, setpoint, kq)
        else:  # as _residual_terms, inlined
            kq = self._kq
            a = self._one_minus_kqk
            c = self._kqk * setpoint
            c -= theta
        gravity = self._gravity_fast

        def residual(q):  # q + K⁻¹l(q) − θ
            r = gravity(q)
            r *= kinv
            r += c
            r += q if a is None else a * q
            return r

        ws = self._chord.get(kind)
        MK = MKq = None
        q = None
        if ws is not None:
            q_prev, c_prev, a_prev, MK, MKq, _, _ = ws
            # r(q̄_prev) = r_prev(q̄_prev) + (a − a_prev)∘q̄_prev + c − c_prev, the first term within
            # the tolerance
            dr = c - c_prev
            if variable and a_prev is not None:
                dr += (a - a_prev) * q_prev
            dq = MK.dot(dr)
            if dq.dot(dq) <= 0.0025:  # ‖Δq̄‖ ≤ 0.05 rad: the linear predictor is trustworthy
                q = q_prev - dq
        if q is None:
            q = self._warm.get(kind, theta).copy()
        r = gravity(q)  # residual(q), written out on the hot path (g is an array of its own)
        r *= kinv
        r += c
        r += q if a is None else a * q
        nr = math.sqrt(r.dot(r))
        it = 0
        newton_here = False  # the frozen matrix was refactorized during this solve
        # variant C's Jacobian is differenced (local_jacobian falls back to forward differences):
        # its solves are polished to round-off, so that they do not depend on their start
        polish = self.variant == "C"
        n_polish = 0
        while nr > (0.01 * tol if polish else tol):
            if nr <= tol:
                # converged: frozen-matrix steps while they still halve the residual, at most 3
                if MK is None or n_polish >= 3:
                    break
                q_new = q - MK.dot(r)
                r_new = residual(q_new)
                nr_new = math.sqrt(r_new.dot(r_new))
                if not nr_new < 0.5 * nr:
                    break
                q, r, nr = q_new, r_new, nr_new
                n_polish += 1
                continue
            if it >= _MAX_ITER["newton"]:
                raise SimulationError(
                    f"static equivalent q̄(θ) did not converge: residual ‖q̄ + K⁻¹l(q̄) − θ‖ = {nr:.2e} rad "
                    f"after {it} newton iterations (tolerance {tol:.0e} rad, PHYSICS.md §3.2).",
                    x=theta.copy(),
                    hint="lower the controller stiffness, or use method='newton'.",
                )
            it += 1
            if MK is not None:
                q_new = q - MK.dot(r)
                r_new = gravity(q_new)  # residual(q_new), written out on the hot path
                r_new *= kinv
                r_new += c
                r_new += q_new if a is None else a * q_new
                nr_new = math.sqrt(r_new.dot(r_new))
                if nr_new <= 0.1 * nr or nr_new <= tol:
                    q, r, nr = q_new, r_new, nr_new
                    continue
                if nr_new < nr:
                    q, r, nr = q_new, r_new, nr_new
            # Newton step with the Jacobian at q; its inverse is the next frozen matrix
            MK, MKq, _ = self._chord_matrices(combined, q, kq, variable, MK, theta)
            newton_here = True
            step = MK.dot(r)
            lam = 1.0
            for _ in range(30):  # backtracking on the residual norm
                q_new = q - lam * step
                r_new = residual(q_new)
                nr_new = math.sqrt(r_new.dot(r_new))
                if nr_new < nr or nr_new <= tol:
                    break
                lam *= 0.5
            q, r, nr = q_new, r_new, nr_new
        fresh = False
        if MK is None or (it >= 2 and not newton_here):
            # no factorization yet, or an old frozen one needed two or more steps: refresh it at
            # q̄, so that the next predictor is first-order accurate (a factorization made during
            # this solve is at a point within the tolerance's reach of q̄ and is kept)
            MK, MKq, fresh = self._chord_matrices(combined, q, kq, variable, MK, theta)
        q.setflags(write=False)
        # the last entry: MK, MKq were factorized at this q̄ (with this K_q), i.e. they are the exact
        # sensitivities local_jacobian may reuse
        self._chord[kind] = (q, c, a if variable else None, MK, MKq, kq.copy() if variable else None, fresh)
        self._warm[kind] = q  # read-only; the solves copy their start
        return _Solved(q, nr, it, "newton")

    def _chord_matrices(self, combined, q, kq, variable, MK, theta):
        """``((K + ∂l/∂q)⁻¹K, (K + ∂l/∂q)⁻¹K_q or None, exact)`` at `q` for the chord solver
        (``exact``: the inverse was factorized, not refreshed; see :meth:`_inverse`)."""
        A = self.arm.gravity_derivative(q)
        if not combined:
            A += self._diag_k
        elif variable:
            A.flat[:: self.n + 1] += self._k - kq
        else:
            A += self._diag_k_minus_kq
        Minv, exact = self._inverse(A, MK, theta)
        return Minv * self._k, (Minv * kq if combined else None), exact

    def _setpoint_arg(self, setpoint) -> np.ndarray:
        size = 3 if self.variant == "cartesian" else self.n
        if setpoint is None:
            return self.reference.value(0.0)
        return as_vector("setpoint", setpoint, size)

    def solve_static_equivalent(
        self, theta, setpoint=None, *, method: str | None = None, tol: float | None = None, initial_guess=None
    ) -> StaticEquivalent:
        """Solve ``θ = q̄ + K⁻¹l(q̄)`` for q̄ (PHYSICS.md §3.2), with diagnostics.

        Parameters
        ----------
        theta : array_like, shape (n,)
            Motor angles (link side), rad.
        setpoint : array_like or None
            q_d (n, rad) for variant A, x_d (3, m) for the cartesian variant; ignored by B and C
            (gravity-only q̄_g).  None: the reference at t = 0.
        method : {"newton", "fixed_point"} or None
            Newton ``q̄ ← q̄ − (K + ∂l/∂q)⁻¹K r`` with backtracking, or the fixed point
            ``q̄ ← θ − K⁻¹l(q̄)``; None: the controller's `method`.
        tol : float or None
            Stop when ``‖q̄ + K⁻¹l(q̄) − θ‖₂ ≤ tol`` (rad); None: the controller's `tol`.
        initial_guess : array_like or None
            Start; None: the previous solution (warm start) or θ.

        Returns
        -------
        StaticEquivalent
            q̄, the residual reached, the iteration count and the method.

        Raises
        ------
        SimulationError
            If the iteration does not reach `tol`.
        """
        th = as_vector("theta", theta, self.n)
        sp = self._setpoint_arg(setpoint)
        if method is not None:
            require_choice("method", method, ("newton", "fixed_point"))
        return self._solve(self._kind(), th, sp, method=method, tol=tol, initial_guess=initial_guess)

    def static_equivalent(self, theta, setpoint=None, *, method: str | None = None, tol: float | None = None):
        """q̄(θ) of the variant (PHYSICS.md §3.2): combined (A), gravity-only (B, C), cartesian.

        See :meth:`solve_static_equivalent` for the parameters; returns q̄, shape (n,), rad.
        """
        return self.solve_static_equivalent(theta, setpoint, method=method, tol=tol).q_bar.copy()

    def _full_load_jacobian(self, q, setpoint) -> np.ndarray:
        """∂l/∂q; the cartesian one includes the ∂J_v/∂q term by central differences."""
        return self._load(self._kind(), setpoint)(q, True)[1]

    def static_equivalent_jacobian(self, theta, setpoint=None) -> np.ndarray:
        """Sensitivity ``∂q̄/∂θ = (K + ∂l/∂q)⁻¹K`` at q̄(θ) (PHYSICS.md §3.2), shape (n, n).

        For the cartesian variant the ``∂J_v/∂q`` part of ∂l/∂q is taken by central differences
        (relative accuracy ~1e-9).
        """
        th = as_vector("theta", theta, self.n)
        sp = self._setpoint_arg(setpoint)
        q = self._solve(self._kind(), th, sp).q_bar
        return np.linalg.solve(np.diag(self._k) + self._full_load_jacobian(q, sp), np.diag(self._k))

    def shaped_potential(self, theta, setpoint=None) -> float:
        """The shaped potential of θ, J (PHYSICS.md §3.3).

        A: ``W(θ) = U_g(q̄) + ½(θ − q̄)ᵀK(θ − q̄) − ½(q̄ − q_d)ᵀK_q(q̄ − q_d)``;
        cartesian: ``W(θ) = U_g(q̄) + ½(θ − q̄)ᵀK(θ − q̄) − V_d(q̄)``;
        B, C: ``V_ḡ(θ) = U_g(q̄_g) + ½(θ − q̄_g)ᵀK(θ − q̄_g)``.  In all cases
        ``∂/∂θ = K(θ − q̄(θ))`` (envelope identity).
        """
        th = as_vector("theta", theta, self.n)
        sp = self._setpoint_arg(setpoint)
        q = self._solve(self._kind(), th, sp).q_bar
        return self._potential_of(th, q, sp)

    def _potential_of(self, th, q, sp, kq=None) -> float:
        d = th - q
        val = self.arm.potential_energy(q) + 0.5 * float(d.dot(self._k * d))
        if self.variant == "A":
            e = q - sp
            val -= 0.5 * float(e.dot((self._kq if kq is None else kq) * e))
        elif self.variant == "cartesian":
            xt = self.arm.head_pose(q)[:3, 3] - sp
            e = q - self._qn
            val -= 0.5 * float(xt.dot(self._kx.dot(xt))) + 0.5 * float(e.dot(self._kn * e))
        return val

    # ------------------------------------------------------------------ evaluation
    def _joint_state_vector(self, ctx: Context | None) -> np.ndarray:
        """The signal ``joint_state`` (q, θ, q̇, θ̇) as a float array (4n,)."""
        js = ctx.signals.get("joint_state") if ctx is not None else None
        if js is None:
            raise ParameterError(
                "the controller needs the signal `joint_state` (q, θ, q̇, θ̇) in `ctx.signals`; "
                "connect `arm.joint_state` to `controller.joint_state`."
            )
        if type(js) is not np.ndarray or js.dtype != np.float64:
            js = np.asarray(js, dtype=float)
        return js

    def _joint_state(self, ctx: Context | None):
        js = self._joint_state_vector(ctx)
        n = self.n
        return js[:n], js[n : 2 * n], js[2 * n : 3 * n], js[3 * n : 4 * n]

    def _terms(self, x, ctx) -> _Terms:
        """Every quantity of one evaluation (PHYSICS.md §3.1, §3.3, §3.4).

        Memoized on (t, joint state) and, with a tank, the own state, keyed on their bytes
        (copies): a network evaluation asks for the outputs, the dissipation, the setpoint and the
        non-passive power at the same point, and all of them come from this one computation.
        Without a tank the controller has no state, so x does not enter.  The memo is workspace,
        not state; the shaped potential is filled in on demand (:meth:`hamiltonian`).
        """
        js = ctx.signals.get("joint_state") if ctx is not None else None
        if js is None:
            return self._compute_terms(x, ctx)
        if type(js) is not np.ndarray or js.dtype != np.float64:
            js = np.asarray(js, dtype=float)
        if self.tank is None:
            key = (ctx.t, js.tobytes())
        else:
            if type(x) is not np.ndarray or x.dtype != np.float64:
                x = np.asarray(x, dtype=float)
            key = (ctx.t, js.tobytes(), x.tobytes())
        memo = self._memo
        if memo is not None and memo[0] == key:
            return memo[1]
        out = self._compute_terms(x, ctx, js)
        self._memo = (key, out)
        return out

    def _reference(self, s: float):
        """``(q_d(s), dq_d/ds)``, memoized on s (the same s recurs across a Jacobian's columns)."""
        memo = self._ref_memo
        if memo is not None and memo[0] == s:
            return memo[1], memo[2]
        r, r_s = self.reference.value_and_derivative(s)
        self._ref_memo = (s, r, r_s)
        return r, r_s

    def _stiffness(self, s: float):
        """``(K_q(s), dK_q/ds)`` of a time-varying stiffness, memoized on s; checked against its bounds."""
        memo = self._kq_memo
        if memo is not None and memo[0] == s:
            return memo[1], memo[2]
        kq, kq_s = self._kq_ref.value_and_derivative(s)
        kq = np.asarray(kq, dtype=float)
        kq_s = np.asarray(kq_s, dtype=float)
        lo, hi = self._kq_bounds
        slack = 1e-12 * hi
        if not (np.all(kq >= lo - slack) and np.all(kq <= hi + slack)):
            raise SimulationError(
                f"`stiffness` reference K_q(s = {s:g}) = {kq.tolist()} N·m/rad left its bounds "
                f"[{lo.tolist()}, {hi.tolist()}] (the contraction bound of PHYSICS.md §3.2 was checked "
                f"on them).",
                hint="widen `stiffness_bounds`, or keep the stiffness reference inside them.",
            )
        self._kq_memo = (s, kq, kq_s)
        return kq, kq_s

    def _compute_terms(self, x, ctx, js=None) -> _Terms:
        if js is None:
            js = self._joint_state_vector(ctx)
        n = self.n
        th = js[n : 2 * n]
        dth = js[3 * n :]
        k = self._k
        tank = self.tank
        out = _Terms()
        if tank is None:
            s, gate_h, sigma, T = (ctx.t if ctx is not None else 0.0), 1.0, 1.0, 0.0
        else:
            xt_, s = float(x[0]), float(x[1])
            T = 0.5 * xt_ * xt_
            gate_h, sigma = tank.motion_gate(T), tank.storage_gate(T)
        r, r_s = self._reference(s)  # r_s = d r / d s
        out.T, out.sigma, out.h, out.setpoint = T, sigma, gate_h, r
        out.setpoint_rate = r_s if gate_h == 1.0 else gate_h * r_s
        out._js = js.copy()
        out.potential = None  # −W(θ) (+ …) of the variant; filled in on demand, see hamiltonian()
        out.kq = out.kq_rate = None
        P_C = 0.0
        v = self.variant
        # (P_c of A and B, friction compensation, kinetic part of H_ctrl), one product
        P_c, fc, kinetic = self._quadratic_powers.dot(dth * dth).tolist()
        if v == "A":
            if self._kq_ref is None:
                kq = self._kq
                qb = self._solve_runtime("combined", th, r).q_bar
                e = qb - r
                dH_ds = -float(e.dot(kq * r_s))
            else:  # time-varying K_q(s): ∂H_c/∂s = −eᵀK_q q_d' + ½eᵀK_q'e (PHYSICS.md §3.3)
                kq, kq_s = self._stiffness(s)
                qb = self._solve_runtime("combined", th, r, kq).q_bar
                e = qb - r
                dH_ds = float(e.dot(0.5 * kq_s * e - kq * r_s))
                out.kq = kq
                out.kq_rate = kq_s  # dK_q/ds, for local_jacobian
            out.u = None  # K(θ − q̄) − D_θθ̇, on demand (control_input)
            # τ_m = BB_θ⁻¹(K(θ − q̄) − D_θθ̇) + inner loop = BB_θ⁻¹K(θ − q̄) + L_A js
            tau_m = self._ratio_k * (th - qb)
            tau_m += self._tau_map.dot(js)
        else:
            if v == "B":
                arm = self.arm
                qb = self._solve_runtime("gravity", th, r).q_bar
                th_d = r + arm.gravity(r) * self._kinv
                dth_d_ds = r_s + arm.gravity_derivative(r).dot(r_s) * self._kinv
                et = th - th_d
                if self._kq_ref is None:
                    ktheta, ktheta_s = self._ktheta, None
                    dH_ds = -float(et.dot(ktheta * dth_d_ds))
                else:  # K_θ(s) = (K_q⁻¹ − K⁻¹)⁻¹, K_θ' = K_θ²K_q⁻²K_q': + ½(θ − θ_d)ᵀK_θ'(θ − θ_d)
                    kq, kq_s = self._stiffness(s)
                    ktheta = 1.0 / (1.0 / kq - self._kinv)
                    ktheta_s = ktheta * ktheta * kq_s / (kq * kq)
                    dH_ds = -float(et.dot(ktheta * dth_d_ds)) + 0.5 * float(et.dot(ktheta_s * et))
                    out.kq = kq
                u = arm.gravity(qb) - ktheta * et - self._d * dth
                out.theta_d = th_d
                out.ktheta = ktheta
                out.theta_d_rate = dth_d_ds  # dθ_d/ds and dK_θ/ds (None: constant), for local_jacobian
                out.ktheta_rate = ktheta_s
            elif v == "C":
                qb = self._solve_runtime("gravity", th, r).q_bar
                G = self.arm.gravity_derivative(qb)
                S = np.linalg.solve(np.diag(k) + G, np.diag(k))  # ∂q̄_g/∂θ
                e = qb - r
                dqb = S @ dth
                kqe = self._kq * e
                u = self.arm.gravity(qb) - kqe - self._d * dqb
                out.potential = -self._potential_of(th, qb, r) + 0.5 * float(e.dot(kqe))
                dH_ds = -float(e.dot(self._kq * r_s))
                P_C = float(dth.dot(S.T @ kqe) - dth.dot(kqe) - dth.dot(self._d * dqb))
            else:
                qb = self._solve_runtime("cartesian", th, r).q_bar
                Jv = self.arm.head_jacobian(qb)[:3]
                xt = self.arm.head_pose(qb)[:3, 3] - r
                vJ = Jv @ dth
                u = k * (th - qb) - Jv.T @ (self._dx @ vJ)
                dH_ds = -float(xt @ (self._kx @ r_s))
                P_c = float(vJ @ self._dx @ vJ)
                out.head_error = xt
            out.u = u
            tau_m = self._ratio * u
            tau_m += self._inner_map.dot(js)
        if self._has_ds:
            torque_derivative = -float(dth.dot(self._ds * k * (dth - js[2 * n : 3 * n])))
        else:
            torque_derivative = 0.0
        out.q_bar = qb
        out.tau_m = tau_m
        out.kinetic = kinetic
        out.dH_ds = dH_ds
        out.damping = P_c
        out.variant_c = P_C
        out.friction_compensation = fc
        out.torque_derivative = torque_derivative
        out.nonpassive = fc + torque_derivative + P_C
        return out

    def _potential_term(self, t: _Terms) -> float:
        """The shaped-potential part of H_ctrl for the terms `t` (computed once, on demand)."""
        if t.potential is None:
            n = self.n
            th, qb, r = t._js[n : 2 * n], t.q_bar, t.setpoint
            val = -self._potential_of(th, qb, r, t.kq)
            if self.variant == "B":
                et = th - t.theta_d
                val += 0.5 * float(et.dot(t.ktheta * et))
            t.potential = val
        return t.potential

    def _control_input(self, t: _Terms) -> np.ndarray:
        """The outer-loop input u of the terms `t` (variant A's computed once, on demand)."""
        if t.u is None:
            n = self.n
            js = t._js
            t.u = self._k * (js[n : 2 * n] - t.q_bar) - self._d * js[3 * n :]
        return t.u

    def motor_torque(self, x, ctx: Context) -> np.ndarray:
        """τ_m = BB_θ⁻¹u + (I − BB_θ⁻¹)τ_J − BB_θ⁻¹D_sτ̇ (PHYSICS.md §3.1), N·m (link side)."""
        return self._terms(x, ctx).tau_m.copy()

    def control_input(self, x, ctx: Context) -> np.ndarray:
        """The outer-loop input u of the variant (PHYSICS.md §3.3), N·m."""
        return self._control_input(self._terms(x, ctx)).copy()

    def hamiltonian(self, x, ctx: Context | None = None) -> float:
        """H_ctrl = H_c − H_arm (+ T with a tank), J; e.g. ``½θ̇ᵀ(B_θ − B)θ̇ − W(θ)`` for A."""
        if self.variant == "A" and self.tank is None and ctx is not None:
            js = ctx.signals.get("joint_state")
            if js is not None:
                return self._hamiltonian_a(ctx.t, js)
        t = self._terms(x, ctx)
        return t.kinetic + self._potential_term(t) + t.T

    def _hamiltonian_a(self, s: float, js) -> float:
        """H_ctrl of variant A without a tank at (t = s, joint state `js`): the storages' path.

        From the memo of :meth:`_terms` when it holds this point; otherwise only what H needs (the
        kinetic part, q̄ by the run-time solve, the shaped potential), by the same operations as
        :meth:`_compute_terms` and :meth:`_potential_term` (the same value, bit for bit), and
        without touching that memo (the q̄ solve keeps its own, as in any evaluation).
        """
        if type(js) is not np.ndarray or js.dtype != np.float64:
            js = np.asarray(js, dtype=float)
        memo = self._memo
        if memo is not None and memo[0] == (s, js.tobytes()):
            t = memo[1]
            return t.kinetic + self._potential_term(t) + t.T
        n = self.n
        th = js[n : 2 * n]
        dth = js[3 * n :]
        kinetic = float(self._quadratic_powers.dot(dth * dth)[2])
        r = self._reference(s)[0]
        if self._kq_ref is None:
            kq = self._kq
            qb = self._solve_runtime("combined", th, r).q_bar
        else:
            kq = self._stiffness(s)[0]
            qb = self._solve_runtime("combined", th, r, kq).q_bar
        # −W(θ) as _potential_of (variant A), with the arm's potential without its conversions
        d = th - qb
        e = qb - r
        val = self.arm._potential_unchecked(qb) + 0.5 * float(d.dot(self._k * d))
        val -= 0.5 * float(e.dot(kq * e))
        return kinetic + -val + 0.0

    def grad_hamiltonian(self, x, ctx: Context | None = None) -> np.ndarray:
        """∂H_ctrl/∂(x_t, s) = (x_t, ∂H_c/∂s) with a tank; empty without."""
        if self.tank is None:
            return np.zeros(0)
        return np.array([float(x[0]), self._terms(x, ctx).dH_ds])

    def structure(self, x, ctx: Context | None = None):
        """Zero (J, R, g) of the controller's own state.

        The controller is a modulated element whose storage depends on the arm's joint state
        (docs/developer.md): its dynamics and outputs are given by :meth:`state_derivative` and
        :meth:`outputs`, and its balance holds along network trajectories.
        """
        m = self.n_states
        return np.zeros((m, m)), np.zeros((m, m)), np.zeros((m, self.n))

    def outputs(self, x, u=None, ctx: Context | None = None) -> np.ndarray:
        """Effort of the ``motor`` port: ``−τ_m`` (the arm receives +τ_m; see "Port sign")."""
        return -self._terms(x, ctx).tau_m

    def state_derivative(self, x, u=None, ctx: Context | None = None) -> np.ndarray:
        """``(ẋ_t, ṡ) = ((σP_c − h ∂H_c/∂s)/x_t, h)`` with a tank (PHYSICS.md §3.4); empty without."""
        if self.tank is None:
            return np.zeros(0)
        t = self._terms(x, ctx)
        xt_ = float(x[0])
        return np.array([(t.sigma * t.damping - t.h * t.dH_ds) / xt_, t.h])

    # ------------------------------------------------------------------ linearization
    def local_jacobian(
        self, x, u, ctx: Context | None = None, signal_tangents: dict | None = None
    ) -> LocalJacobian:
        """Derivatives of ``(ẋ, y) = ((ẋ_t, ṡ), −τ_m)``, closed form for variants A and B.

        The blocks of :class:`~phmassage.linearization.LocalJacobian`, with the shapes of
        :func:`~phmassage.linearization.fd_local_jacobian` (zero-size without a tank).  Neither ẋ
        nor y depends on the port input θ̇ (it is read from the signal): ``fu = 0``, ``yu = 0``.
        The signal block is the full ``∂(ẋ, y)/∂(q, θ, q̇, θ̇)`` (4n columns) times the tangents of
        ``joint_state``; without that entry ``fs`` and ``ys`` are empty.

        * Inner loop (PHYSICS.md §3.1): ``∂τ_m/∂(q, θ, q̇, θ̇) = BB_θ⁻¹∂u/∂(…) + (I − BB_θ⁻¹)(−K,
          K, −D_j, D_j) − BB_θ⁻¹D_sK(0, 0, −I, I)``; the motor-friction compensation changes the
          power books only.
        * Static equivalent (§3.2): ``∂q̄/∂θ = (K + ∂l/∂q)⁻¹K`` at q̄, ``∂l/∂q = ∂g/∂q (− K_q)``,
          taken from the solver's workspace when it was factorized at this q̄, else factorized
          here (and left there as the next predictor's matrix); for A with a tank also
          ``∂q̄/∂s = (K + ∂l/∂q)⁻¹(K_q'(q̄ − q_d) − K_q q_d')``.
        * Outer loop (§3.3): ``∂u/∂θ = K(I − ∂q̄/∂θ)`` (A) and ``−K_θ + ∂g/∂q ∂q̄_g/∂θ =
          −K_θ + K(I − ∂q̄_g/∂θ)`` (B), ``∂u/∂θ̇ = −D_θ``; with a tank ``∂u/∂s = −K ∂q̄/∂s`` (A) and
          ``K_θθ_d' − K_θ'(θ − θ_d)`` (B), ``' = d/ds``.
        * Tank (§3.4): ``ẋ_t = (σ(T)P_c − h(T)∂H_c/∂s)/x_t``, ``ṡ = h(T)``, ``T = ½x_t²``: the
          gates' slopes (right derivatives at their kinks, the side forward differences see),
          ``∂P_c/∂θ̇ = 2D_θθ̇``, ``∂(∂H_c/∂s)/∂θ`` (A ``(∂q̄/∂θ)ᵀ(−K_q q_d' + K_q'(q̄ − q_d))``,
          B ``−K_θθ_d' + K_θ'(θ − θ_d)``) and ``∂²H_c/∂s²``.  The references give values and first
          derivatives only, so the second derivatives q_d'', K_q'' (and θ_d'' of B, which holds
          ``∂g/∂q(q_d)``) inside ``∂²H_c/∂s²`` are central differences of the first ones in s
          (step ``ε^{1/3} max(1, |s|)``), evaluated only while the setpoint moves (h > 0).
        * Ledger powers ``P = (dissipated, time, nonpassive)`` (``px``, ``pu = 0``, ``ps``; ``ps`` has
          an entry per tangent, zero for signals the controller does not read): ``∂/∂θ̇`` of
          ``g P_c`` is ``2gD_θθ̇`` with ``g = 1 − σ(T)`` (tank) or 1, and ``∂/∂x_t = −σ'(T)x_tP_c``;
          without a tank and with a moving setpoint or K_q(s), ``∂(∂H_c/∂s)/∂θ`` as above (the
          time power is 0 with a tank or a constant reference); the friction compensation and the
          torque-derivative term give ``∂/∂θ̇ = 2(F − D_sK)θ̇ + D_sKq̇``, ``∂/∂q̇ = D_sKθ̇``,
          ``F = (I − B_θB⁻¹)D_m``.  No power depends on s with a tank (nor on t as a variable
          without one), so no second s-derivative enters these rows.

        Variants C (``∂u/∂θ`` needs the derivative of ``∂q̄_g/∂θ``, third derivatives of U_g) and
        cartesian (``∂J_v/∂q`` terms) use the forward differences of the base class.
        Checked against central differences and :func:`~phmassage.linearization.fd_local_jacobian`
        in ``tests/unit/test_controller_jacobian.py``.
        """
        v = self.variant
        if v != "A" and v != "B":
            return super().local_jacobian(x, u, ctx, signal_tangents)
        if type(x) is not np.ndarray or x.dtype != np.float64:
            x = np.asarray(x, dtype=float)
        t = self._terms(x, ctx)
        n = self.n
        qb = t.q_bar
        if v == "A":
            kq = t.kq
            if kq is None:
                kq = self._kq
            MK, MKq = self._sensitivity("combined", qb, kq)
            diag_theta = self._k
        else:
            kq = None
            MK, MKq = self._sensitivity("gravity", qb, None)
            diag_theta = self._k - self._ratio * t.ktheta
        # ∂y/∂(q, θ, q̇, θ̇) = −∂τ_m/∂(…): constant blocks, θ block −K + BB_θ⁻¹K ∂q̄/∂θ (A)
        # or −(K − BB_θ⁻¹K_θ) + BB_θ⁻¹K ∂q̄_g/∂θ (B)
        jy = self._jy_template.copy()
        jy[:, n : 2 * n] = self._ratio_k[:, None] * MK
        jy[self._diag_rows, self._diag_theta] -= diag_theta
        if self.tank is None:
            nx, fx, yx, jf = 0, np.zeros((0, 0)), np.zeros((n, 0)), None
            px = np.zeros((3, 0))
        else:
            nx = 2
            fx, yx, jf, px = self._tank_jacobian(x, ctx, t, MK, MKq, kq)
        fs, ys, ps = {}, {}, {}
        if signal_tangents:
            for name, tangents in signal_tangents.items():
                if name == "joint_state":
                    dS = np.asarray(tangents, dtype=float).reshape(4 * n, -1)
                    ys[name] = jy @ dS
                    fs[name] = jf @ dS if jf is not None else np.zeros((0, dS.shape[1]))
                    ps[name] = self._power_rows(ctx, t, MK, kq) @ dS
                else:  # a signal the controller does not read
                    size = np.asarray(ctx.signals[name]).size
                    kk = np.asarray(tangents).reshape(size, -1).shape[1]
                    fs[name], ys[name], ps[name] = np.zeros((nx, kk)), np.zeros((n, kk)), np.zeros((3, kk))
        return LocalJacobian(fx, np.zeros((nx, n)), yx, np.zeros((n, n)), fs, ys, px, np.zeros((3, n)), ps)

    def _power_rows(self, ctx, t, MK, kq):
        """``∂P/∂(q, θ, q̇, θ̇)`` (3, 4n) of ``P = (dissipated, time, nonpassive)`` (variants A, B).

        See :meth:`local_jacobian`; `t` are the terms at the point, `MK` = ∂q̄/∂θ, `kq` = K_q.
        """
        n = self.n
        js = ctx.signals["joint_state"]  # present: the terms were computed from it
        if type(js) is not np.ndarray or js.dtype != np.float64:
            js = np.asarray(js, dtype=float)
        # dissipated g θ̇ᵀD_θθ̇ (g = 1 − σ(T) with a tank), nonpassive θ̇ᵀFθ̇ − θ̇ᵀD_sK(θ̇ − q̇)
        jp = (self._power_velocity_map @ js[2 * n :]).reshape(3, 4 * n)
        if self.tank is not None:
            g = 1.0 - t.sigma
            if g != 1.0:
                jp[0] *= g
            return jp  # the time power is 0 with a tank (the setpoint power is drawn from it)
        if self.reference.is_constant and self._kq_ref is None:
            return jp
        # θ gradient of the time power ∂H_c/∂s at s = t (h = 1: setpoint_rate = dq_d/ds); row 1 is 0
        row = jp[1, n : 2 * n]
        if self.variant == "A":
            w = kq * t.setpoint_rate
            kq_s = t.kq_rate
            if kq_s is not None:
                w -= kq_s * (t.q_bar - t.setpoint)
            row -= w @ MK
        else:
            row -= t.ktheta * t.theta_d_rate
            kth_s = t.ktheta_rate
            if kth_s is not None:
                row += kth_s * (js[n : 2 * n] - t.theta_d)
        return jp

    def _sensitivity(self, kind, qb, kq):
        """``((K + ∂l/∂q)⁻¹K, (K + ∂l/∂q)⁻¹K_q or None)`` at q̄ = `qb` (PHYSICS.md §3.2).

        Reused from the chord workspace when it was factorized at this very q̄ (the solve's own
        array), else factorized here and stored there (it is then the exact frozen matrix).
        """
        ws = self._chord.get(kind)
        same = ws is not None and ws[0] is qb
        if same and ws[6]:
            return ws[3], ws[4]
        k = self._k
        A = self.arm.gravity_derivative(qb)
        A[np.diag_indices_from(A)] += k - kq if kind == "combined" else k
        Minv = np.linalg.inv(A)
        MK = Minv * k
        MKq = Minv * kq if kind == "combined" else None
        if same:
            self._chord[kind] = (*ws[:3], MK, MKq, ws[5], True)
        return MK, MKq

    def _tank_jacobian(self, x, ctx, t, MK, MKq, kq):
        """``(fx (2, 2), yx (n, 2), ∂ẋ/∂(q, θ, q̇, θ̇) (2, 4n), px (3, 2))`` of the tank (PHYSICS.md §3.4).

        See :meth:`local_jacobian`; `t` are the terms at the point, `MK`, `MKq` the sensitivities.
        """
        n, k = self.n, self._k
        p = self.tank
        xt_, s = float(x[0]), float(x[1])
        T, sig, hg, Pc, dH = t.T, t.sigma, t.h, t.damping, t.dH_ds
        tr = p.transition
        dsig = dh = 0.0  # dσ/dT, dh/dT: right derivatives of the linear ramps
        if tr > 0.0:
            if p.max_energy - tr <= T < p.max_energy:
                dsig = -1.0 / tr
            if p.min_energy <= T < p.min_energy + tr:
                dh = 1.0 / tr
        js = self._joint_state(ctx)
        th, dth = js[1], js[3]
        ref = self.reference
        moving = not ref.is_constant
        hs = _CBRT_EPS * max(1.0, abs(s))
        d2 = 0.0  # ∂²H_c/∂s², needed only while h > 0
        if self.variant == "A":
            r, r_s = self._reference(s)
            kq_s = None if self._kq_ref is None else self._stiffness(s)[1]
            qb = t.q_bar
            e = qb - r
            w = -kq * r_s  # ∂(∂H_c/∂s)/∂q̄
            dqb_ds = -(MKq @ r_s)  # ∂q̄/∂q_d = −(K + ∂l/∂q)⁻¹K_q
            if kq_s is not None:
                w = w + kq_s * e
                dqb_ds = dqb_ds + MK @ (kq_s * e * self._kinv)
            grad_th = w @ MK
            du_ds = -k * dqb_ds
            if hg != 0.0:
                de = dqb_ds - r_s
                d2 = -float(de @ (kq * r_s))
                if kq_s is not None:
                    kref = self._kq_ref
                    kq_ss = (kref.derivative(s + hs) - kref.derivative(s - hs)) / (2.0 * hs)
                    d2 += float(de @ (kq_s * e) - e @ (kq_s * r_s) + 0.5 * e @ (kq_ss * e))
                if moving:
                    r_ss = (ref.derivative(s + hs) - ref.derivative(s - hs)) / (2.0 * hs)
                    d2 -= float(e @ (kq * r_ss))
        else:
            et = th - t.theta_d
            kth, kth_s, thd_s = t.ktheta, t.ktheta_rate, t.theta_d_rate
            grad_th = -kth * thd_s
            du_ds = kth * thd_s
            if kth_s is not None:
                grad_th = grad_th + kth_s * et
                du_ds = du_ds - kth_s * et
            if hg != 0.0:
                d2 = float(thd_s @ (kth * thd_s))
                if kth_s is not None:
                    kq_, kq_s = self._stiffness(s)
                    kref = self._kq_ref
                    kq_ss = (kref.derivative(s + hs) - kref.derivative(s - hs)) / (2.0 * hs)
                    kth_ss = (
                        2.0 * kth * kth_s * kq_s / (kq_ * kq_)
                        + kth * kth * kq_ss / (kq_ * kq_)
                        - 2.0 * kth * kth * kq_s * kq_s / (kq_ * kq_ * kq_)
                    )
                    d2 += float(-2.0 * et @ (kth_s * thd_s) + 0.5 * et @ (kth_ss * et))
                if moving:
                    arm = self.arm

                    def thd_rate(ss):
                        rr, rr_s = ref.value_and_derivative(ss)
                        return rr_s + (arm.gravity_derivative(rr) @ rr_s) / k

                    thd_ss = (thd_rate(s + hs) - thd_rate(s - hs)) / (2.0 * hs)
                    d2 -= float(et @ (kth * thd_ss))
        xtdot = (sig * Pc - hg * dH) / xt_
        fx = np.array([[dsig * Pc - dh * dH - xtdot / xt_, -hg * d2 / xt_], [dh * xt_, 0.0]])
        yx = np.zeros((n, 2))
        yx[:, 1] = -self._ratio * du_ds
        jf = np.zeros((2, 4 * n))
        jf[0, n : 2 * n] = (-hg / xt_) * grad_th
        jf[0, 3 * n :] = (2.0 * sig / xt_) * (self._d * dth)
        # powers: only the dissipated (1 − σ(T))P_c depends on the own state, through T = ½x_t²
        px = np.zeros((3, 2))
        px[0, 0] = -dsig * xt_ * Pc
        return fx, yx, jf, px

    def state_derivative_and_powers(self, x, u, ctx: Context | None = None):
        """``(ẋ, P_diss, P_time, P_nonpassive)`` from one evaluation (the network's hot path)."""
        t = self._terms(x, ctx)
        if self.tank is None:
            if self._kq_ref is None and self.reference.is_constant:
                return None, t.damping, 0.0, t.nonpassive
            return None, t.damping, t.dH_ds, t.nonpassive
        xt_ = float(x[0])
        xdot = np.array([(t.sigma * t.damping - t.h * t.dH_ds) / xt_, t.h])
        return xdot, (1.0 - t.sigma) * t.damping, 0.0, t.nonpassive

    def dissipated_power(self, x, u=None, ctx: Context | None = None) -> float:
        """Controller damping power, W (≥ 0): ``θ̇ᵀD_θθ̇`` (A, B), ``θ̇ᵀJ_vᵀD_xJ_vθ̇`` (cartesian), 0 (C).

        With a tank only ``(1 − σ)P_c`` is dissipated; ``σP_c`` is stored in the tank.
        """
        t = self._terms(x, ctx)
        return (1.0 - t.sigma) * t.damping if self.tank is not None else t.damping

    def time_power(self, x, ctx: Context | None = None) -> float:
        """∂H_c/∂t, W: the setpoint power of PHYSICS.md §3.3.

        A: ``−(q̄ − q_d)ᵀK_q q̇_d``; B: ``−(θ − θ_d)ᵀK_θ θ̇_d``; C: ``−(q̄_g − q_d)ᵀK_q q̇_d``;
        cartesian: ``∂V_d/∂t = −x̃ᵀK_x ẋ_d``.  Zero with a tank: the reference time is then a
        state and this power is drawn from the tank (PHYSICS.md §3.4).
        """
        if self.tank is not None or (self.reference.is_constant and self._kq_ref is None):
            return 0.0
        return self._terms(x, ctx).dH_ds

    def nonpassive_power(self, x, u=None, ctx: Context | None = None) -> float:
        """Power that is neither stored, dissipated nor port power, W (PHYSICS.md §3.1, §3.3).

        Sum of the motor-friction compensation ``θ̇ᵀ(I − B_θB⁻¹)D_mθ̇`` (≥ 0), the
        torque-derivative term ``−θ̇ᵀD_sK(θ̇ − q̇)`` and, for variant C,
        ``P_C = θ̇ᵀ[(∂q̄_g/∂θ)ᵀ − I]K_q(q̄_g − q_d) − θ̇ᵀD_q(∂q̄_g/∂θ)θ̇``.
        """
        return self._terms(x, ctx).nonpassive

    def power_terms(self, x, ctx: Context) -> dict[str, float]:
        """Every ledger line of the controller, W, by name.

        ``port`` (−θ̇ᵀτ_m, into the controller), ``damping`` (P_c), ``dissipated``,
        ``tank_transfer`` (σP_c, with a tank), ``setpoint`` (``∂H_c/∂s · ṡ``),
        ``time`` (:meth:`time_power`), ``friction_compensation``, ``torque_derivative``,
        ``variant_c`` and ``nonpassive`` (their sum).
        """
        t = self._terms(x, ctx)
        dth = self._joint_state(ctx)[3]
        has_tank = self.tank is not None
        nonpassive = t.nonpassive
        constant = self.reference.is_constant and self._kq_ref is None
        setpoint = t.h * t.dH_ds if has_tank else (0.0 if constant else t.dH_ds)
        return {
            "port": -float(dth.dot(t.tau_m)),
            "damping": t.damping,
            "dissipated": (1.0 - t.sigma) * t.damping if has_tank else t.damping,
            "tank_transfer": t.sigma * t.damping if has_tank else 0.0,
            "setpoint": setpoint,
            "time": 0.0 if has_tank else setpoint,
            "friction_compensation": t.friction_compensation,
            "torque_derivative": t.torque_derivative,
            "variant_c": t.variant_c,
            "nonpassive": nonpassive,
        }

    # ------------------------------------------------------------------ closed loop helpers
    def joint_state_of(self, x_arm) -> np.ndarray:
        """The arm's joint state (q, θ, q̇, θ̇) of an arm state ``x_arm`` (the signal's value)."""
        x_arm = np.asarray(x_arm, dtype=float)
        n = self.n
        vel = self.arm.velocities(x_arm)
        vel = np.concatenate([np.ravel(v) for v in vel]) if isinstance(vel, tuple) else np.ravel(vel)
        return np.concatenate([x_arm[:n], x_arm[n : 2 * n], vel[:n], vel[n : 2 * n]])

    def closed_loop_storage(self, x_arm, x=None, t: float = 0.0) -> float:
        """``H_c = H_arm + H_ctrl`` of PHYSICS.md §3.3 (+ T with a tank), J.

        Parameters
        ----------
        x_arm : array_like, shape (4n,)
            Arm state (q, θ, p, p_θ).
        x : array_like or None
            Controller state (tank, reference time); None for :meth:`default_state` (at `t`).
        t : float
            Time, s.
        """
        x_arm = np.asarray(x_arm, dtype=float)
        xc = self.default_state(t) if x is None else np.asarray(x, dtype=float)
        ctx = Context(t=t, signals={"joint_state": self.joint_state_of(x_arm)})
        return float(self.arm.hamiltonian(x_arm)) + self.hamiltonian(xc, ctx)

    def tank_energy(self, x) -> np.ndarray | float:
        """T = ½x_t², J, of a controller state (n_states,) or time-first states (N, n_states)."""
        if self.tank is None:
            raise ParameterError("this controller has no `tank`.")
        arr = np.asarray(x, dtype=float)
        xt_ = arr[..., 0]
        return 0.5 * xt_ * xt_

    def tank_episodes(self, t, x) -> tuple[TankEpisode, ...]:
        """Intervals of a trajectory during which the tank was full or empty (PHYSICS.md §3.4).

        Parameters
        ----------
        t : array_like, shape (N,)
            Sample times, s.
        x : array_like, shape (N, 2)
            Controller states (x_t, s), time-first.

        Returns
        -------
        tuple of TankEpisode
            In time order; ``"full"`` where T ≥ T_max − max(transition, 1e-9·T_max) (σ < 1),
            ``"empty"`` where T ≤ T_min + max(transition, 1e-9·T_min) (setpoint slowed or held).
        """
        if self.tank is None:
            raise ParameterError("this controller has no `tank`.")
        tt = as_vector("t", t)
        arr = np.asarray(x, dtype=float)
        if arr.ndim != 2 or arr.shape != (tt.size, 2):
            raise ParameterError(f"`x` must have shape ({tt.size}, 2) (time-first); got {arr.shape}.")
        T = self.tank_energy(arr)
        p = self.tank
        full = T >= p.max_energy - max(p.transition, 1e-9 * p.max_energy)
        empty = T <= p.min_energy + max(p.transition, 1e-9 * p.min_energy)
        episodes = []
        for kind, mask in (("full", full), ("empty", empty)):
            i = 0
            while i < tt.size:
                if mask[i]:
                    j = i
                    while j + 1 < tt.size and mask[j + 1]:
                        j += 1
                    episodes.append(TankEpisode(kind, float(tt[i]), float(tt[j])))
                    i = j + 1
                else:
                    i += 1
        return tuple(sorted(episodes, key=lambda e: e.t_start))
