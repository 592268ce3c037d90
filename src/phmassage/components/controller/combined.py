"""Variant A: exact gradient, combined static equivalent (docs/physics.md §3.3; default, exactly passive).

::

    u = K(θ − q̄(θ)) − D_θθ̇,          θ = q̄ + K⁻¹(g(q̄) − K_q(q̄ − q_d)),
    W(θ) = U_g(q̄) + ½(θ − q̄)ᵀK(θ − q̄) − ½(q̄ − q_d)ᵀK_q(q̄ − q_d),     ∂W/∂θ = K(θ − q̄),
    ∂H_c/∂s = −(q̄ − q_d)ᵀK_q q_d' + ½(q̄ − q_d)ᵀK_q'(q̄ − q_d)         (' = d/ds).

The controller books ``H_ctrl = ½θ̇ᵀ(B_θ − B)θ̇ − W(θ)``; the damping power is ``θ̇ᵀD_θθ̇``.  K_q
may be a reference K_q(s) (:class:`~.gains.JointStiffness`).  With ``u`` folded into the inner
loop, ``τ_m = BB_θ⁻¹K(θ − q̄) + L_A js`` (:meth:`~.inner.InnerLoop.damped_map`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..._records import new_record
from ...errors import ParameterError
from .contraction import ContractionBound
from .jacobian import ClosedFormJacobian, central_rate
from .outer import AbstractJointOuterLoop, GainArguments
from .solvers import ChordSolver, IterativeSolver
from .static import combined_load
from .tank import SetpointDerivatives

__all__ = ["CombinedImpedance", "CombinedTerms"]


class CombinedTerms(NamedTuple):
    """Variant A's terms at a point (the common fields: :mod:`.outer`).

    ``u`` is None (computed on demand by :meth:`CombinedImpedance.control_input`); ``kq`` is
    K_q(s) (the constant K_q when not time-varying), ``kq_rate`` dK_q/ds or None.
    """

    q_bar: np.ndarray
    u: None
    tau_m: np.ndarray
    dH_ds: float
    damping: None
    variant_c: float
    kq: np.ndarray
    kq_rate: np.ndarray | None


class CombinedImpedance(AbstractJointOuterLoop):
    """Variant A (see the module docstring): K_q (or K_q(s)), D_θ, q_d(t).

    Parameters
    ----------
    arm : FlexibleJointArm
    inner : InnerLoop
    gains : GainArguments
        ``stiffness`` K_q, ``damping`` D_θ, ``reference`` q_d, ``stiffness_bounds``.
    method : {"newton", "fixed_point"}
        Run-time solver: the chord solver, or the fixed point.
    tol : float
        Its tolerance, rad.
    """

    variant = "A"

    def __init__(self, arm, inner, gains: GainArguments, *, method: str, tol: float):
        super().__init__(arm, inner, gains)
        self.motor_damping = self._d
        self._varying = self.stiffness_gain.is_varying
        self._kinv = 1.0 / self._k
        self._ratio_k = inner.ratio_k
        self._tau_map = inner.damped_map(self._d)
        if method == "newton":
            self.solver = ChordSolver(arm, self._k, self._kq, tol=tol)
        else:
            self.solver = IterativeSolver(
                arm, self._k, self.load, method=method, tol=tol, reads_setpoint=True
            )
        self.jacobian = ClosedFormJacobian(self, inner)

    def load(self, setpoint, kq=None):
        return combined_load(self.arm, self._kq if kq is None else kq, setpoint)

    def _static(self, th, s, r):
        """``(q̄, K_q(s), dK_q/ds or None)``: the run-time solve of the point."""
        if not self._varying:
            return self.solver.solve(th, r).q_bar, self._kq, None
        kq, kq_s = self.stiffness_gain.at(s)  # time-varying K_q(s): the solve reads K_q(s)
        return self.solver.solve(th, r, kq).q_bar, kq, kq_s

    def evaluate(self, js, s, r, r_s) -> CombinedTerms:
        n = self.n
        qb, kq, kq_s = self._static(js[n : 2 * n], s, r)
        # τ_m = BB_θ⁻¹(K(θ − q̄) − D_θθ̇) + inner loop = BB_θ⁻¹K(θ − q̄) + L_A js;
        # ∂H_c/∂s = −eᵀK_q q_d' (+ ½eᵀK_q'e) (docs/physics.md §3.3)
        varying = kq_s is not None
        dH_ds, tau_m = self._kern.combined_terms(
            js, n, qb, r, r_s, kq, kq_s if varying else kq, varying, self._ratio_k, self._tau_map
        )
        return new_record(CombinedTerms, (qb, None, tau_m, float(dH_ds), None, 0.0, kq, kq_s))

    def potential(self, th, q_bar, setpoint, kq=None) -> float:
        """W(θ) at its q̄ (docs/physics.md §3.3), J; `kq` K_q(s), None: the constant K_q."""
        U = self._potential_energy(q_bar)
        return float(
            self._kern.combined_potential(U, th, q_bar, setpoint, self._k, self._kq if kq is None else kq)
        )

    def storage_potential(self, terms, js, setpoint) -> float:
        """``−W(θ)``, J."""
        return -self.potential(js[self.n : 2 * self.n], terms.q_bar, setpoint, terms.kq)

    def storage_at(self, js, s, r) -> float:
        """``−W(θ)``, J, from the solve of q̄ alone."""
        th = js[self.n : 2 * self.n]
        qb, kq, _ = self._static(th, s, r)
        return -self.potential(th, qb, r, kq)

    def control_input(self, terms, js) -> np.ndarray:
        """``u = K(θ − q̄) − D_θθ̇``, N·m."""
        n = self.n
        return self._k * (js[n : 2 * n] - terms.q_bar) - self._d * js[3 * n :]

    def contraction(self, samples) -> ContractionBound:
        """``ρ = max_i k_{q,i}/k_i + α/λ_min(K)`` with the upper bound of K_q (docs/physics.md §3.2)."""
        k = self._k
        kmin = float(np.min(k))
        kq = self.stiffness_gain.upper  # = K_q, or the upper bound of a time-varying K_q(t)
        alpha = samples.alpha
        rho = float(np.max(kq / k)) + alpha / kmin
        margin = min(float(np.linalg.eigvalsh(np.diag(k - kq) + Gi)[0]) for Gi in samples.hessians)
        if rho >= 1:
            upper = " (upper bound)" if self.stiffness_gain.is_varying else ""
            raise ParameterError(
                f"`stiffness` K_q{upper} = {kq.tolist()} N·m/rad cannot guarantee convergence of the "
                f"combined static equivalent: ρ = max_i k_q,i/k_i + α/λ_min(K) = {np.max(kq / k):.3f} + "
                f"{alpha:.3g}/{kmin:.3g} = {rho:.3f} ≥ 1 (α = sup‖∂g/∂q‖₂ by {samples.bound_kind}; sampled "
                f"{samples.alpha_sampled:.3g} N·m/rad; docs/physics.md §3.2). Hint: keep K_q well below K."
            )
        return ContractionBound(
            samples.alpha_sampled, samples.alpha_bound, alpha, rho, margin, len(samples.q)
        )

    # ------------------------------------------------------------------ closed-form Jacobian (.jacobian)
    def theta_block(self, terms: CombinedTerms):
        """``(∂q̄/∂θ, (K + ∂l/∂q)⁻¹K_q, K_q, K)``: ``∂u/∂θ = K(I − ∂q̄/∂θ)``."""
        MK, MKq = self.solver.sensitivity(terms.q_bar, terms.kq)
        return MK, MKq, terms.kq, self._k

    def subtract_time_power_gradient(self, row, terms, MK) -> None:
        """Add ``∂(∂H_c/∂s)/∂θ = (∂q̄/∂θ)ᵀ(−K_q q_d' + K_q'(q̄ − q_d))`` to the time-power `row`."""
        outer = terms.outer
        w = outer.kq * terms.setpoint_rate
        if outer.kq_rate is not None:
            w -= outer.kq_rate * (outer.q_bar - terms.setpoint)
        row -= w @ MK

    def setpoint_derivatives(self, terms, s, MK, MKq, kq) -> SetpointDerivatives:
        """``∂(∂H_c/∂s)/∂θ``, ``∂u/∂s = −K ∂q̄/∂s`` and ``∂²H_c/∂s²`` (docs/physics.md §3.4).

        ``∂q̄/∂s = (K + ∂l/∂q)⁻¹(K_q'(q̄ − q_d) − K_q q_d')``.
        """
        outer = terms.outer
        r, r_s = terms.setpoint, terms.reference_rate
        kq_s = outer.kq_rate
        e = outer.q_bar - r
        w = -kq * r_s  # ∂(∂H_c/∂s)/∂q̄
        dqb_ds = -(MKq @ r_s)  # ∂q̄/∂q_d = −(K + ∂l/∂q)⁻¹K_q
        if kq_s is not None:
            w = w + kq_s * e
            dqb_ds = dqb_ds + MK @ (kq_s * e * self._kinv)
        d2 = 0.0
        if terms.gates.h != 0.0:
            de = dqb_ds - r_s
            d2 = -float(de @ (kq * r_s))
            if kq_s is not None:
                kq_ss = central_rate(self.stiffness_gain.reference.derivative, s)
                d2 += float(de @ (kq_s * e) - e @ (kq_s * r_s) + 0.5 * e @ (kq_ss * e))
            if not self.reference.is_constant:
                d2 -= float(e @ (kq * central_rate(self.reference.derivative, s)))
        return SetpointDerivatives(w @ MK, -self._k * dqb_ds, d2)
