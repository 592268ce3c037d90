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
        solver = self.solver
        qb = solver.solve(js[n : 2 * n], r).q_bar
        dH_ds, P_C, u, tau_m = self._kern.paper_terms(
            js,
            n,
            qb,
            solver.gravity_at(qb),
            r,
            r_s,
            self.arm.gravity_derivative(qb),
            self._diag_k,
            self._kq,
            self._d,
            self.inner.ratio,
            self.inner.inner_map,
        )
        return PaperTerms(qb, u, tau_m, float(dH_ds), None, float(P_C))

    def _potential(self, th, qb, setpoint) -> float:
        U = self._potential_energy(qb)
        return float(self._kern.paper_potential(U, th, qb, setpoint, self._k, self._kq))

    def storage_potential(self, terms, js, setpoint) -> float:
        """``−V_ḡ(θ) + ½(q̄_g − q_d)ᵀK_q(q̄_g − q_d)``, J."""
        return self._potential(js[self.n : 2 * self.n], terms.q_bar, setpoint)

    def storage_at(self, js, s, r) -> float:
        """As :meth:`storage_potential`, from the solve of q̄_g alone."""
        th = js[self.n : 2 * self.n]
        return self._potential(th, self.solver.solve(th, r).q_bar, r)

    def contraction(self, samples) -> ContractionBound:
        return gravity_only_contraction(self._k, samples)
