"""The impedance controller as a PH component: a façade over the inner loop, an outer loop and the tank.

:class:`ImpedanceController` ``(arm, variant, ...)`` looks its outer loop up in :data:`OUTER_LOOPS`
(:mod:`.combined` A, :mod:`.joint` B, :mod:`.paper` C, :mod:`.cartesian`), builds the inner loop
(:mod:`.inner`) and, with ``tank=TankParams(...)``, routes the setpoint power through the tank
(:mod:`.tank`).  One evaluation per point, :meth:`ImpedanceController.terms`, gives every
quantity the component reports (outputs, powers, storage, Jacobian); the network caches it per
point (``ctx.cache``, :func:`phmassage.system.cached`), and the controller keeps no memo of its
own: its only workspace is the run-time solver's warm start (:mod:`.solvers`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..._records import new_record
from ..._validation import as_vector, require_choice, require_positive
from ...errors import ParameterError
from ...linearization import LocalJacobian, fd_local_jacobian
from ...ports import EFFORT_OUT, PortKind, PowerPort, SignalPort
from ...system import AbstractPHSystem, Context, cached
from .cartesian import CartesianImpedance
from .combined import CombinedImpedance
from .contraction import GravitySamples, sample_gravity
from .inner import InnerLoop
from .jacobian import PerturbedPointCaches
from .joint import JointImpedance
from .laws import controller_kernels
from .outer import GainArguments
from .paper import PaperImpedance
from .static import STATIC_TOLERANCE, StaticEquivalent
from .tank import (
    TankEpisode,
    TankGates,
    TankParams,
    tank_energy,
    tank_episodes,
    tank_gates,
    tank_state_derivative,
)

__all__ = ["OUTER_LOOPS", "VARIANTS", "ControllerTerms", "ImpedanceController"]

#: The outer loop of each variant (docs/physics.md §3.3).
OUTER_LOOPS = {
    "A": CombinedImpedance,
    "B": JointImpedance,
    "C": PaperImpedance,
    "cartesian": CartesianImpedance,
}
#: Outer-loop variants (docs/physics.md §3.3).
VARIANTS = tuple(OUTER_LOOPS)

_NO_TANK = TankGates(0.0, 1.0, 1.0)  # T = 0, h = σ = 1: the setpoint time is t, P_c is dissipated


class ControllerTerms(NamedTuple):
    """Every quantity of one controller evaluation (docs/physics.md §3.1, §3.3, §3.4).

    Attributes
    ----------
    outer : NamedTuple
        The outer loop's terms (:mod:`.outer`: ``q_bar``, ``u``, ``tau_m``, ``dH_ds``, …).
    joint_state : ndarray (4n,)
        The signal ``joint_state`` (q, θ, q̇, θ̇) they were computed from.
    s : float
        Reference time, s (t without a tank).
    gates : TankGates
        T, h(T), σ(T); ``(0, 1, 1)`` without a tank.
    setpoint, setpoint_rate, reference_rate : ndarray
        The reference r(s), ``h dr/ds`` and ``dr/ds``.
    kinetic : float
        ``½θ̇ᵀ(B_θ − B)θ̇``, J.
    damping : float
        The damping power P_c, W (``θ̇ᵀD_θθ̇`` A, B; ``θ̇ᵀJ_vᵀD_xJ_vθ̇`` cartesian; 0 C).
    friction_compensation, torque_derivative, nonpassive : float
        ``θ̇ᵀ(I − B_θB⁻¹)D_mθ̇``, ``−θ̇ᵀD_sK(θ̇ − q̇)`` and their sum with variant C's P_C, W.
    """

    outer: NamedTuple
    joint_state: np.ndarray
    s: float
    gates: TankGates
    setpoint: np.ndarray
    setpoint_rate: np.ndarray
    reference_rate: np.ndarray
    kinetic: float
    damping: float
    friction_compensation: float
    torque_derivative: float
    nonpassive: float


class ImpedanceController(AbstractPHSystem):
    """Flexible-joint impedance controller with motor-inertia shaping (docs/physics.md §3).

    Parameters
    ----------
    arm : FlexibleJointArm
        The arm whose ``motor`` port this controller drives; gravity, kinematics and the
        parameters K, B, D_j, D_m are read from it (``arm.params.stiffness``,
        ``rotor_inertia``, ``joint_damping``, ``motor_friction``).
    variant : {"A", "B", "C", "cartesian"}
        Outer loop (docs/physics.md §3.3); see the package docstring.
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
        B_θ, diagonal, ``0 < B_θ < B`` elementwise, kg·m²; None gives B/5 (docs/physics.md §9.1).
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
    gravity_samples : GravitySamples or None
        The samples of the checks computed beforehand, ``sample_gravity(arm, n, joint_range,
        n_samples)`` of this arm (:mod:`.contraction`; the scenarios keep them per process,
        :mod:`phmassage.tasks.build_cache`); None computes them here.  Refused unless it holds
        ``n_samples + 1`` configurations of n joints.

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
    The last static equivalent is kept by the run-time solver (:attr:`solver`) as the warm
    start of the next solve; results do not depend on it beyond the tolerance
    (``‖δq̄‖ ≤ tol/(1 − ρ)``).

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
    >>> ctrl.stiffness
    array([150., 150.,  80.,  80.])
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
        gravity_samples: GravitySamples | None = None,
    ):
        require_choice("variant", variant, VARIANTS)
        require_choice("method", method, ("newton", "fixed_point"))
        require_positive("tol", tol, scalar=True)
        loop_class = OUTER_LOOPS[variant]
        if tank is not None and not isinstance(tank, TankParams):
            raise ParameterError(f"`tank` must be a TankParams or None; got {tank!r}.")
        if tank is not None and not loop_class.is_passive:
            raise ParameterError(
                f"`tank` requires an exactly passive variant ('A', 'B' or 'cartesian'); variant {variant!r} "
                "has no damping power to fill it (its power P_C is non-passive, docs/physics.md §3.3)."
            )
        self.arm = arm
        self.variant = variant
        self.method = method
        self.tol = float(tol)
        self.tank = tank
        self._inner = InnerLoop.from_arm(arm, shaped_inertia, torque_derivative_damping)
        self.n = n = self._inner.n
        gains = GainArguments(
            stiffness, damping, reference, motor_stiffness, posture, posture_stiffness, stiffness_bounds
        )
        self._outer = loop_class(arm, self._inner, gains, method=method, tol=self.tol)
        self.reference = self._outer.reference
        # (P_c, friction compensation, kinetic part of H_ctrl) = this (3, n) · θ̇² (elementwise)
        self._quadratic_powers = self._inner.quadratic_powers(self._outer.motor_damping)
        self._has_time_power = tank is None and self._outer.is_time_varying
        self._kern = controller_kernels("python")
        expected = (int(n_samples) + 1, n)  # the draws and q = 0
        if gravity_samples is None:
            gravity_samples = sample_gravity(arm, n, joint_range, int(n_samples))
        elif not isinstance(gravity_samples, GravitySamples) or np.shape(gravity_samples.q) != expected:
            raise ParameterError(
                f"`gravity_samples` must be `sample_gravity(arm, {n}, joint_range, {n_samples})` of this "
                f"arm: a GravitySamples of {expected[0]} configurations of {n} joints."
            )
        self.contraction = self._outer.contraction(gravity_samples)
        self.signal_inputs = (
            SignalPort("joint_state", 4 * n, "arm joint state (q, θ, q̇, θ̇): rad, rad, rad/s, rad/s"),
        )
        self.ports = (PowerPort("motor", n, EFFORT_OUT, PortKind.JOINT, "joint"),)
        self.state_layout = (("tank", 1), ("reference_time", 1)) if tank is not None else ()

    # ------------------------------------------------------------------ declaration
    @property
    def stiffness(self):
        """The stiffness gain, read-only: K_q (n,) N·m/rad (A, B, C; the reference K_q(s) when
        time-varying) or K_x (3, 3) N/m (cartesian)."""
        return self._outer.stiffness

    @property
    def damping(self) -> np.ndarray:
        """The damping gain, read-only: D_θ (A, B) or D_q (C), (n,) N·m·s/rad; D_x (3, 3) N·s/m."""
        return self._outer.damping

    @property
    def stiffness_bounds(self):
        """``(lo, hi)`` (n,) of a time-varying K_q(s), N·m/rad; None otherwise."""
        return self._outer.stiffness_bounds

    @property
    def shaped_inertia(self) -> np.ndarray:
        """B_θ (diagonal), kg·m²."""
        return self._inner.shaped_inertia.copy()

    @property
    def solver(self):
        """The run-time static-equivalent solver (:mod:`.solvers`; workspace: its warm start)."""
        return self._outer.solver

    def reset_workspace(self) -> None:
        """Forget the run-time solver's warm start, so that the next evaluation depends only on its
        arguments (:func:`~phmassage.simulate.simulate` calls this through the network before a
        run: two runs of one built network give the same floats)."""
        self._outer.solver.reset()

    @property
    def outer_loop(self):
        """The variant's outer loop (:data:`OUTER_LOOPS`)."""
        return self._outer

    def bind_kernels(self, kind: str) -> None:
        """Compute with the law kernels of `kind` (``"numba"`` or ``"python"``, :mod:`.laws`): the
        network's choice at build (``"python"`` before any bind; the same results to round-off)."""
        self._kern = controller_kernels(kind)
        self._outer.bind_kernels(kind)

    def default_state(self, t0: float = 0.0) -> np.ndarray:
        """``(x_t, s) = (√(2 T(0)), t0)`` with a tank, else an empty vector."""
        if self.tank is None:
            return np.zeros(0)
        return np.array([math.sqrt(2.0 * self.tank.initial_energy), float(t0)])

    def __repr__(self) -> str:
        tank = ", tank" if self.tank is not None else ""
        return f"ImpedanceController(variant={self.variant!r}, n={self.n}{tank})"

    # ------------------------------------------------------------------ static equivalent (§3.2)
    def _setpoint_arg(self, setpoint) -> np.ndarray:
        if setpoint is None:
            return self.reference.value(0.0)
        return as_vector("setpoint", setpoint, self._outer.setpoint_size)

    def _solve(self, theta, setpoint, *, method=None, tol=None, initial_guess=None) -> StaticEquivalent:
        """q̄ of the variant: the run-time solve with the controller's method and tolerance and no
        `initial_guess` (the solver's last solve when it is this problem), else a solve with options."""
        method = self.method if method is None else method
        tol = self.tol if tol is None else tol
        if initial_guess is None and method == self.method and tol == self.tol:
            return self.solver.solve(theta, setpoint)
        if initial_guess is not None:
            initial_guess = as_vector("initial_guess", initial_guess, self.n)
        return self.solver.solve_from(theta, setpoint, method=method, tol=tol, initial_guess=initial_guess)

    def solve_static_equivalent(
        self, theta, setpoint=None, *, method: str | None = None, tol: float | None = None, initial_guess=None
    ) -> StaticEquivalent:
        """Solve ``θ = q̄ + K⁻¹l(q̄)`` for q̄ (docs/physics.md §3.2), with diagnostics.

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
        return self._solve(th, sp, method=method, tol=tol, initial_guess=initial_guess)

    def static_equivalent(self, theta, setpoint=None, *, method: str | None = None, tol: float | None = None):
        """q̄(θ) of the variant (docs/physics.md §3.2): combined (A), gravity-only (B, C), cartesian.

        See :meth:`solve_static_equivalent` for the parameters; returns q̄, shape (n,), rad.
        """
        return self.solve_static_equivalent(theta, setpoint, method=method, tol=tol).q_bar.copy()

    def static_equivalent_jacobian(self, theta, setpoint=None) -> np.ndarray:
        """Sensitivity ``∂q̄/∂θ = (K + ∂l/∂q)⁻¹K`` at q̄(θ) (docs/physics.md §3.2), shape (n, n).

        For the cartesian variant the ``∂J_v/∂q`` part of ∂l/∂q is taken by central differences
        (relative accuracy ~1e-9).
        """
        th = as_vector("theta", theta, self.n)
        sp = self._setpoint_arg(setpoint)
        q = self._solve(th, sp).q_bar
        K = np.diag(self._inner.k)
        return np.linalg.solve(K + self._outer.load(sp)(q, True)[1], K)

    def shaped_potential(self, theta, setpoint=None) -> float:
        """The shaped potential of θ, J (docs/physics.md §3.3).

        A: ``W(θ) = U_g(q̄) + ½(θ − q̄)ᵀK(θ − q̄) − ½(q̄ − q_d)ᵀK_q(q̄ − q_d)``;
        cartesian: ``W(θ) = U_g(q̄) + ½(θ − q̄)ᵀK(θ − q̄) − V_d(q̄)``;
        B, C: ``V_ḡ(θ) = U_g(q̄_g) + ½(θ − q̄_g)ᵀK(θ − q̄_g)``.  In all cases
        ``∂/∂θ = K(θ − q̄(θ))`` (envelope identity).
        """
        th = as_vector("theta", theta, self.n)
        sp = self._setpoint_arg(setpoint)
        return self._outer.potential(th, self._solve(th, sp).q_bar, sp)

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

    def terms(self, x, ctx: Context) -> ControllerTerms:
        """Every quantity of one evaluation at ``(x, ctx)``, cached per point (``ctx.cache``).

        A network evaluation asks for the outputs, the powers, the storage and the Jacobian at
        the same point, and all of them come from this one computation (the network's cache;
        a context without one recomputes).  Without a tank the controller has no state and x is not read.
        """
        return cached(ctx, "terms", self._compute_terms, x, ctx)

    def _reference_time(self, x, ctx):
        """``(s, gates)``: the reference time and the tank's gates (t and ``(0, 1, 1)`` without)."""
        if self.tank is None:
            return ctx.t, _NO_TANK
        return float(x[1]), tank_gates(self.tank, x)

    def _inner_powers(self, js):
        """(P_c of A and B, friction compensation, kinetic part of H_ctrl, torque-derivative power)."""
        inner = self._inner
        return self._kern.inner_powers(
            self._quadratic_powers, js, self.n, inner.ds_k, inner.has_torque_derivative
        )

    def _compute_terms(self, x, ctx) -> ControllerTerms:
        js = self._joint_state_vector(ctx)
        s, gates = self._reference_time(x, ctx)
        r, r_s = self.reference.value_and_derivative(s)
        P_c, fc, kinetic, td = self._inner_powers(js)
        outer = self._outer.evaluate(js, s, r, r_s)
        if outer.damping is not None:
            P_c = outer.damping
        rate = r_s if gates.h == 1.0 else gates.h * r_s
        fields = (outer, js, s, gates, r, rate, r_s, kinetic, P_c, fc, td, fc + td + outer.variant_c)
        return new_record(ControllerTerms, fields)

    def motor_torque(self, x, ctx: Context) -> np.ndarray:
        """τ_m = BB_θ⁻¹u + (I − BB_θ⁻¹)τ_J − BB_θ⁻¹D_sτ̇ (docs/physics.md §3.1), N·m (link side)."""
        return self.terms(x, ctx).outer.tau_m.copy()

    def control_input(self, x, ctx: Context) -> np.ndarray:
        """The outer-loop input u of the variant (docs/physics.md §3.3), N·m."""
        t = self.terms(x, ctx)
        return np.array(self._outer.control_input(t.outer, t.joint_state))

    def hamiltonian(self, x, ctx: Context | None = None) -> float:
        """H_ctrl = H_c − H_arm (+ T with a tank), J; e.g. ``½θ̇ᵀ(B_θ − B)θ̇ − W(θ)`` for A.

        Cached per point.  From the point's terms when they are known; otherwise (the save points
        of a run) from what H needs only: the solve of q̄ and the potential, through the same
        kernels (the outer loop's :meth:`~.outer.AbstractOuterLoop.storage_at`).
        """
        return cached(ctx, "storage", self._storage, x, ctx)

    def _storage(self, x, ctx) -> float:
        cache = None if ctx is None else ctx.cache
        t = None if cache is None else cache.get("terms")
        if t is not None:
            return t.kinetic + self._outer.storage_potential(t.outer, t.joint_state, t.setpoint) + t.gates.T
        js = self._joint_state_vector(ctx)
        s, gates = self._reference_time(x, ctx)
        r, _ = self.reference.value_and_derivative(s)
        return self._inner_powers(js)[2] + self._outer.storage_at(js, s, r) + gates.T

    def grad_hamiltonian(self, x, ctx: Context | None = None) -> np.ndarray:
        """∂H_ctrl/∂(x_t, s) = (x_t, ∂H_c/∂s) with a tank; empty without."""
        if self.tank is None:
            return np.zeros(0)
        return np.array([float(x[0]), self.terms(x, ctx).outer.dH_ds])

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
        return -self.terms(x, ctx).outer.tau_m

    def state_derivative(self, x, u=None, ctx: Context | None = None) -> np.ndarray:
        """``(ẋ_t, ṡ) = ((σP_c − h ∂H_c/∂s)/x_t, h)`` with a tank (docs/physics.md §3.4); empty without."""
        if self.tank is None:
            return np.zeros(0)
        t = self.terms(x, ctx)
        return tank_state_derivative(x, t.gates, t.damping, t.outer.dH_ds)

    def state_derivative_and_powers(self, x, u, ctx: Context | None = None):
        """``(ẋ, P_diss, P_time, P_nonpassive)`` from one evaluation (the network's hot path)."""
        t = self.terms(x, ctx)
        if self.tank is None:
            return None, t.damping, (t.outer.dH_ds if self._has_time_power else 0.0), t.nonpassive
        xdot = tank_state_derivative(x, t.gates, t.damping, t.outer.dH_ds)
        return xdot, (1.0 - t.gates.sigma) * t.damping, 0.0, t.nonpassive

    def dissipated_power(self, x, u=None, ctx: Context | None = None) -> float:
        """Controller damping power, W (≥ 0): ``θ̇ᵀD_θθ̇`` (A, B), ``θ̇ᵀJ_vᵀD_xJ_vθ̇`` (cartesian), 0 (C).

        With a tank only ``(1 − σ)P_c`` is dissipated; ``σP_c`` is stored in the tank.
        """
        t = self.terms(x, ctx)
        return (1.0 - t.gates.sigma) * t.damping if self.tank is not None else t.damping

    def time_power(self, x, ctx: Context | None = None) -> float:
        """∂H_c/∂t, W: the setpoint power of docs/physics.md §3.3.

        A: ``−(q̄ − q_d)ᵀK_q q̇_d``; B: ``−(θ − θ_d)ᵀK_θ θ̇_d``; C: ``−(q̄_g − q_d)ᵀK_q q̇_d``;
        cartesian: ``∂V_d/∂t = −x̃ᵀK_x ẋ_d``.  Zero with a tank: the reference time is then a
        state and this power is drawn from the tank (docs/physics.md §3.4).
        """
        if not self._has_time_power:
            return 0.0
        return self.terms(x, ctx).outer.dH_ds

    def nonpassive_power(self, x, u=None, ctx: Context | None = None) -> float:
        """Power that is neither stored, dissipated nor port power, W (docs/physics.md §3.1, §3.3).

        Sum of the motor-friction compensation ``θ̇ᵀ(I − B_θB⁻¹)D_mθ̇`` (≥ 0), the
        torque-derivative term ``−θ̇ᵀD_sK(θ̇ − q̇)`` and, for variant C,
        ``P_C = θ̇ᵀ[(∂q̄_g/∂θ)ᵀ − I]K_q(q̄_g − q_d) − θ̇ᵀD_q(∂q̄_g/∂θ)θ̇``.
        """
        return self.terms(x, ctx).nonpassive

    def power_terms(self, x, ctx: Context) -> dict[str, float]:
        """Every ledger line of the controller, W, by name.

        ``port`` (−θ̇ᵀτ_m, into the controller), ``damping`` (P_c), ``dissipated``,
        ``tank_transfer`` (σP_c, with a tank), ``setpoint`` (``∂H_c/∂s · ṡ``),
        ``time`` (:meth:`time_power`), ``friction_compensation``, ``torque_derivative``,
        ``variant_c`` and ``nonpassive`` (their sum).
        """
        t = self.terms(x, ctx)
        dth = t.joint_state[3 * self.n :]
        has_tank = self.tank is not None
        sigma, dH_ds = t.gates.sigma, t.outer.dH_ds
        setpoint = t.gates.h * dH_ds if has_tank else (dH_ds if self._has_time_power else 0.0)
        return {
            "port": -float(dth.dot(t.outer.tau_m)),
            "damping": t.damping,
            "dissipated": (1.0 - sigma) * t.damping if has_tank else t.damping,
            "tank_transfer": sigma * t.damping if has_tank else 0.0,
            "setpoint": setpoint,
            "time": 0.0 if has_tank else setpoint,
            "friction_compensation": t.friction_compensation,
            "torque_derivative": t.torque_derivative,
            "variant_c": t.outer.variant_c,
            "nonpassive": t.nonpassive,
        }

    # ------------------------------------------------------------------ linearization
    def local_jacobian(
        self, x, u, ctx: Context | None = None, signal_tangents: dict | None = None
    ) -> LocalJacobian:
        """Derivatives of ``(ẋ, y) = ((ẋ_t, ṡ), −τ_m)``: closed form for variants A and B.

        See :mod:`.jacobian` for the blocks.  Variants C (``∂u/∂θ`` needs the derivative of
        ``∂q̄_g/∂θ``, third derivatives of U_g) and cartesian (``∂J_v/∂q`` terms) use the
        forward differences of the base class (:func:`~phmassage.linearization.fd_local_jacobian`),
        with the terms of each perturbed point computed once (:class:`~.jacobian.PerturbedPointCaches`).
        """
        jac = self._outer.jacobian
        if jac is None:
            return fd_local_jacobian(PerturbedPointCaches(self, x, ctx), x, u, ctx, signal_tangents)
        if type(x) is not np.ndarray or x.dtype != np.float64:
            x = np.asarray(x, dtype=float)
        return jac.local_jacobian(x, ctx, self.terms(x, ctx), self.tank, signal_tangents)

    # ------------------------------------------------------------------ closed loop helpers
    def joint_state_of(self, x_arm) -> np.ndarray:
        """The arm's joint state (q, θ, q̇, θ̇) of an arm state ``x_arm`` (the signal's value)."""
        x_arm = np.asarray(x_arm, dtype=float)
        n = self.n
        vel = self.arm.velocities(x_arm)
        vel = np.concatenate([np.ravel(v) for v in vel]) if isinstance(vel, tuple) else np.ravel(vel)
        return np.concatenate([x_arm[:n], x_arm[n : 2 * n], vel[:n], vel[n : 2 * n]])

    def closed_loop_storage(self, x_arm, x=None, t: float = 0.0) -> float:
        """``H_c = H_arm + H_ctrl`` of docs/physics.md §3.3 (+ T with a tank), J.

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
        return tank_energy(x)

    def tank_episodes(self, t, x) -> tuple[TankEpisode, ...]:
        """Intervals of a trajectory during which the tank was full or empty (docs/physics.md §3.4).

        See :func:`~.tank.tank_episodes`: `t` (N,) sample times, s; `x` (N, 2) controller states
        (x_t, s), time-first.
        """
        if self.tank is None:
            raise ParameterError("this controller has no `tank`.")
        return tank_episodes(self.tank, t, x)
