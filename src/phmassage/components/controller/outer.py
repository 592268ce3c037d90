"""The outer loops of the impedance controller: what every variant provides (docs/physics.md §3.3).

An outer loop chooses the input ``u`` of the inner loop (:mod:`.inner`) from the joint state
``js = (q, θ, q̇, θ̇)`` and the setpoint of the reference at the reference time s.  It owns

* its gains (read-only) and its reference;
* its static equivalent: the load ``l`` of ``θ = q̄ + K⁻¹l(q̄)`` and the run-time solver
  (:mod:`.solvers`) that owns the warm start;
* its terms at a point (:meth:`AbstractOuterLoop.evaluate`: q̄, u, τ_m, ∂H_c/∂s and its own
  powers, one NamedTuple per variant), its shaped potential and storage part;
* its convergence check (:class:`~.contraction.ContractionBound`) and, for A and B, the closed
  form of its local Jacobian (:mod:`.jacobian`).

The variants: :class:`~.combined.CombinedImpedance` (A), :class:`~.joint.JointImpedance` (B),
:class:`~.paper.PaperImpedance` (C), :class:`~.cartesian.CartesianImpedance`.

Every variant's terms have the fields ``q_bar, u, tau_m, dH_ds, damping, variant_c`` first:
q̄ (rad), the outer-loop input u (N·m; None when computed on demand), the motor torque τ_m
(N·m), ∂H_c/∂s (W per unit rate of s), the damping power P_c when the variant computes it (else
None: the inner loop's quadratic ``θ̇ᵀD_θθ̇``), and variant C's non-passive power P_C (W).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from ..._validation import as_diagonal, require_nonnegative
from ..references import as_reference
from .gains import JointStiffness
from .laws import controller_kernels, link_potential
from .static import arm_kernels

__all__ = ["AbstractJointOuterLoop", "AbstractOuterLoop", "GainArguments"]


class GainArguments(NamedTuple):
    """The gain arguments of :class:`~.impedance.ImpedanceController`, as given (each variant
    reads its own; see the controller's docstring)."""

    stiffness: object
    damping: object
    reference: object
    motor_stiffness: object = None
    posture: object = None
    posture_stiffness: object = 0.0
    stiffness_bounds: object = None


class AbstractOuterLoop(ABC):
    """One outer loop ``u`` of docs/physics.md §3.3 (see the module docstring).

    Subclass obligations: the gains (:attr:`stiffness`, :attr:`damping`), :meth:`load`,
    :meth:`evaluate`, :meth:`storage_potential`, :meth:`contraction` (and :meth:`potential` when
    the shaped potential has a setpoint part), and set ``reference``, ``solver`` (and
    ``setpoint_size`` when not n) in ``__init__``.

    Attributes
    ----------
    variant : str
        The name in the controller's table.
    is_passive : bool
        Exactly passive (an energy tank can route its setpoint power).
    jacobian : ClosedFormJacobian or None
        The closed form of the local Jacobian (A, B); None: forward differences.
    motor_damping : ndarray (n,) or None
        D_θ of ``u = … − D_θθ̇`` (its power is the inner loop's quadratic ``θ̇ᵀD_θθ̇``); None when
        the variant computes its damping power itself.
    """

    variant: str = ""
    is_passive: bool = True
    jacobian = None
    motor_damping: np.ndarray | None = None

    def __init__(self, arm, inner):
        self.arm = arm
        self.inner = inner
        self.n = inner.n
        self._k = inner.k
        self._potential_energy = arm_kernels(arm).potential
        self.reference = None
        self.solver = None
        self.setpoint_size = inner.n
        self._kern = controller_kernels("python")

    def bind_kernels(self, kind: str) -> None:
        """Evaluate with the law kernels of `kind` (:mod:`.laws`), the solver's too."""
        self._kern = controller_kernels(kind)
        self.solver.bind_kernels(kind)

    # ------------------------------------------------------------------ gains
    @property
    @abstractmethod
    def stiffness(self):
        """The stiffness gain (read-only)."""

    @property
    @abstractmethod
    def damping(self) -> np.ndarray:
        """The damping gain (read-only)."""

    @property
    def stiffness_bounds(self):
        """``(lo, hi)`` of a time-varying stiffness, None otherwise."""
        return None

    @property
    def is_time_varying(self) -> bool:
        """Whether the storage depends on the (reference) time: a moving setpoint or K_q(s)."""
        return not self.reference.is_constant

    # ------------------------------------------------------------------ static equivalent
    @abstractmethod
    def load(self, setpoint, kq=None):
        """The load ``l(q)`` of q̄ for `setpoint` (:mod:`.static`); `kq` a K_q(s), None: constant."""

    # ------------------------------------------------------------------ terms and storage
    @abstractmethod
    def evaluate(self, js: np.ndarray, s: float, r: np.ndarray, r_s: np.ndarray):
        """The variant's terms at joint state `js`, reference time `s`, setpoint `r` and ``dr/ds``."""

    def potential(self, th, q_bar, setpoint, kq=None) -> float:
        """The shaped potential W(θ) (A, cartesian) or V_ḡ(θ) (B, C) at its q̄, J (docs/physics.md §3.3).

        This base part is ``U_g(q̄) + ½(θ − q̄)ᵀK(θ − q̄)``; A and the cartesian variant subtract
        their setpoint potential.  In all cases ``∂/∂θ = K(θ − q̄(θ))`` (envelope identity).
        """
        return float(link_potential(self._potential_energy(q_bar), th, q_bar, self._k))

    @abstractmethod
    def storage_potential(self, terms, js: np.ndarray, setpoint: np.ndarray) -> float:
        """The potential part of ``H_ctrl = H_c − H_arm`` for the variant's `terms`, J."""

    @abstractmethod
    def storage_at(self, js: np.ndarray, s: float, r: np.ndarray) -> float:
        """The potential part of ``H_ctrl`` at a point whose terms are not known, J: only what it
        needs (the same solve of q̄ as :meth:`evaluate`, the same potential kernel as
        :meth:`storage_potential`)."""

    def control_input(self, terms, js: np.ndarray) -> np.ndarray:
        """The outer-loop input u of `terms`, N·m."""
        return terms.u

    # ------------------------------------------------------------------ checks
    @abstractmethod
    def contraction(self, samples):
        """:class:`~.contraction.ContractionBound` of the gains on `samples`; ParameterError if
        the static equivalent is not guaranteed to converge (docs/physics.md §3.2)."""


class AbstractJointOuterLoop(AbstractOuterLoop):
    """An outer loop with joint gains (A, B, C): K_q (:class:`~.gains.JointStiffness`), D, q_d(t).

    Parses `stiffness` (K_q, diagonal, or a reference K_q(s) when the class accepts one), `damping`
    (diagonal ≥ 0) and `reference` (n entries).
    """

    #: Whether K_q may be a reference K_q(s) (A and B; C is not passive, so no time-varying gain).
    accepts_stiffness_reference: bool = True

    def __init__(self, arm, inner, gains: GainArguments):
        super().__init__(arm, inner)
        n = inner.n
        self.stiffness_gain = JointStiffness.parse(
            gains.stiffness, gains.stiffness_bounds, n, self.variant, varying=self.accepts_stiffness_reference
        )
        self._check_gains(gains)
        self._kq = self.stiffness_gain.constant
        self._d = require_nonnegative("damping", as_diagonal("damping", gains.damping, n))
        self._d.setflags(write=False)
        self.reference = as_reference("reference", gains.reference, n)

    def _check_gains(self, gains: GainArguments) -> None:
        """Checks of the variant's other gain arguments, after K_q (none by default)."""

    @property
    def stiffness(self):
        """K_q (n,), N·m/rad, or the reference K_q(s) when time-varying."""
        sg = self.stiffness_gain
        return sg.reference if sg.is_varying else sg.constant

    @property
    def damping(self) -> np.ndarray:
        """D_θ (A, B) or D_q (C), diagonal (n,), N·m·s/rad."""
        return self._d

    @property
    def stiffness_bounds(self):
        return self.stiffness_gain.bounds

    @property
    def is_time_varying(self) -> bool:
        return not self.reference.is_constant or self.stiffness_gain.is_varying
