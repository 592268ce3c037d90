"""Impedance controller of the flexible-joint arm (docs/physics.md §3; sources [1], [2] in its §10).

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
solution kept by the run-time solver (:mod:`.solvers`, workspace), and stopped on
``‖q̄ + K⁻¹l(q̄) − θ‖₂ ≤ tol`` (:data:`STATIC_TOLERANCE` = 1e-13 rad).  The contraction bound ρ is
checked at construction (:class:`ContractionBound`).  For the cartesian variant Newton uses the
full ∂l/∂q, its ``∂J_v/∂q`` part by central differences of the head Jacobian: dropping it
(quasi-Newton) has the same fixed point but converges only linearly when the head error x̃ is
large.

Package layout
--------------
* :mod:`.impedance` — :class:`ImpedanceController`, the façade: the component contract, the
  per-point terms (cached in ``ctx.cache``), the variant table :data:`OUTER_LOOPS`;
* :mod:`.inner` — the inner loop (B_θ shaping, §3.1);
* :mod:`.outer` — what an outer loop provides; one class per variant: :mod:`.combined` (A),
  :mod:`.joint` (B), :mod:`.paper` (C), :mod:`.cartesian`, each with its terms, potential,
  convergence check and (A, B) the hooks of the closed-form Jacobian (:mod:`.jacobian`);
* :mod:`.static` — the static equivalent: its record, loads and solver steps (free functions);
  :mod:`.solvers` — the run-time solvers (the chord solver) owning the warm start;
  :mod:`.contraction` — the bound α and :class:`ContractionBound`;
* :mod:`.gains` — gains from user input (K_q(s) with its bounds); :mod:`.tank` — the energy tank.
"""

from .contraction import ContractionBound, gravity_hessian_bound
from .impedance import OUTER_LOOPS, VARIANTS, ControllerTerms, ImpedanceController
from .solvers import ChordSolver, IterativeSolver
from .static import STATIC_TOLERANCE, StaticEquivalent
from .tank import TankEpisode, TankParams

__all__ = [
    "VARIANTS",
    "OUTER_LOOPS",
    "STATIC_TOLERANCE",
    "ImpedanceController",
    "ControllerTerms",
    "TankParams",
    "TankEpisode",
    "StaticEquivalent",
    "ContractionBound",
    "ChordSolver",
    "IterativeSolver",
    "gravity_hessian_bound",
]
