"""Variant C: the paper's eq. (6), gravity-only static equivalent (docs/physics.md §3.3; not passive).

::

    u = −K_q(q̄_g − q_d) − D_q q̄̇_g + g(q̄_g),      q̄̇_g = (∂q̄_g/∂θ)θ̇,
    H_c = H_0 − V_ḡ(θ) + ½(q̄_g − q_d)ᵀK_q(q̄_g − q_d),
    P_C = θ̇ᵀ[(∂q̄_g/∂θ)ᵀ − I]K_q(q̄_g − q_d) − θ̇ᵀD_q(∂q̄_g/∂θ)θ̇.

``−K_q(q̄_g(θ) − q_d)`` is not a gradient in θ (its Jacobian is not symmetric), so the balance has
the extra power P_C, neither sign-definite: booked as non-passive, never as dissipation.  Offered
only to reproduce the paper; no tank (nothing to fill it).  Its local Jacobian is differenced
(``∂u/∂θ`` needs the derivative of ``∂q̄_g/∂θ``, third derivatives of U_g), so its chord solves
are polished to round-off (:class:`~.solvers.ChordSolver`, ``polish=True``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .contraction import ContractionBound, gravity_only_contraction
from .outer import AbstractJointOuterLoop, GainArguments
from .solvers import ChordSolver, IterativeSolver
from .static import gravity_load

__all__ = ["PaperImpedance", "PaperTerms"]


class PaperTerms(NamedTuple):
    """Variant C's terms at a point (the fields of :mod:`.outer`; ``variant_c`` is P_C, W)."""

    q_bar: np.ndarray
    u: np.ndarray
    tau_m: np.ndarray
    dH_ds: float
    damping: None
    variant_c: float


class PaperImpedance(AbstractJointOuterLoop):
    """Variant C (see the module docstring): K_q, D_q (on q̄̇_g), q_d(t).

    Parameters
    ----------
    arm : FlexibleJointArm
    inner : InnerLoop
    gains : GainArguments
        ``stiffness`` K_q (constant), ``damping`` D_q, ``reference`` q_d.
    method, tol
        The run-time solver's method and tolerance.
    """

    variant = "C"
    is_passive = False
    accepts_stiffness_reference = False

    def __init__(self, arm, inner, gains: GainArguments, *, method: str, tol: float):
        super().__init__(arm, inner, gains)
        k = self._k
        self._diag_k = np.diag(k)
        if method == "newton":
            self.solver = ChordSolver(arm, k, tol=tol, polish=True)
        else:
            self.solver = IterativeSolver(arm, k, self.load, method=method, tol=tol, reads_setpoint=False)

    def load(self, setpoint, kq=None):
        return gravity_load(self.arm)

    def evaluate(self, js, s, r, r_s) -> PaperTerms:
        n = self.n
        th, dth = js[n : 2 * n], js[3 * n :]
        arm = self.arm
        qb = self.solver.solve(th, r).q_bar
        G = arm.gravity_derivative(qb)
        S = np.linalg.solve(self._diag_k + G, self._diag_k)  # ∂q̄_g/∂θ
        e = qb - r
        dqb = S @ dth
        kqe = self._kq * e
        u = arm.gravity(qb) - kqe - self._d * dqb
        dH_ds = -float(e.dot(self._kq * r_s))
        P_C = float(dth.dot(S.T @ kqe) - dth.dot(kqe) - dth.dot(self._d * dqb))
        return PaperTerms(qb, u, self.inner.torque(u, js), dH_ds, None, P_C)

    def storage_potential(self, terms, js, setpoint) -> float:
        """``−V_ḡ(θ) + ½(q̄_g − q_d)ᵀK_q(q̄_g − q_d)``, J."""
        qb = terms.q_bar
        e = qb - setpoint
        kqe = self._kq * e
        return -self.potential(js[self.n : 2 * self.n], qb, setpoint) + 0.5 * float(e.dot(kqe))

    def contraction(self, samples) -> ContractionBound:
        return gravity_only_contraction(self._k, samples)
