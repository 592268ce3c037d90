"""The cartesian variant: variant A with a head-position potential ([2]; docs/physics.md §3.3).

::

    V_d(q, s) = ½x̃ᵀK_x x̃ + ½(q − q_n)ᵀK_n(q − q_n),      x̃ = x(q) − x_d(s)  (head position),
    l = g − J_vᵀK_x x̃ − K_n(q − q_n),      θ = q̄ + K⁻¹l(q̄),
    u = K(θ − q̄) − J_v(q̄)ᵀD_x J_v(q̄) θ̇,     W = U_g(q̄) + ½(θ − q̄)ᵀK(θ − q̄) − V_d(q̄, s),
    ∂H_c/∂s = −x̃ᵀK_x x_d',      P_c = θ̇ᵀJ_vᵀD_xJ_vθ̇.

Exactly passive when ``K + ∂g/∂q − ∂²V_d/∂q² ≻ 0`` (checked on the sampled joint range).  q̄ is
solved by :func:`~.static.solve_static` (Newton with the full ∂l/∂q, its ``∂J_v/∂q`` part by
central differences), the local Jacobian by forward differences.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..._validation import as_diagonal, as_vector, require_nonnegative
from ...errors import ParameterError
from ..references import as_reference
from .contraction import ContractionBound
from .gains import cartesian_matrix
from .outer import AbstractOuterLoop, GainArguments
from .solvers import IterativeSolver
from .static import cartesian_load

__all__ = ["CartesianImpedance", "CartesianTerms"]


class CartesianTerms(NamedTuple):
    """The cartesian variant's terms at a point (the fields of :mod:`.outer`; ``damping`` is P_c,
    ``head_error`` x̃ (3,), m)."""

    q_bar: np.ndarray
    u: np.ndarray
    tau_m: np.ndarray
    dH_ds: float
    damping: float
    variant_c: float
    head_error: np.ndarray


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


class CartesianImpedance(AbstractOuterLoop):
    """The cartesian variant (see the module docstring): K_x, D_x, x_d(t), q_n, K_n.

    Parameters
    ----------
    arm : FlexibleJointArm
    inner : InnerLoop
    gains : GainArguments
        ``stiffness`` K_x (scalar, (3,) or SPD (3, 3), N/m), ``damping`` D_x (PSD, N·s/m),
        ``reference`` x_d (3, m, world axes), ``posture`` q_n (None: zeros), ``posture_stiffness``
        K_n (diagonal ≥ 0, N·m/rad).
    method, tol
        The run-time solver's method and tolerance.
    """

    variant = "cartesian"

    def __init__(self, arm, inner, gains: GainArguments, *, method: str, tol: float):
        super().__init__(arm, inner)
        n = self.n
        if gains.stiffness_bounds is not None:
            raise ParameterError("`stiffness_bounds` applies only to a time-varying joint stiffness (A, B).")
        self._kx = _frozen(cartesian_matrix("stiffness", gains.stiffness, definite=True))
        self._dx = _frozen(cartesian_matrix("damping", gains.damping, definite=False))
        self._qn = np.zeros(n) if gains.posture is None else as_vector("posture", gains.posture, n)
        self._kn = require_nonnegative(
            "posture_stiffness", as_diagonal("posture_stiffness", gains.posture_stiffness, n)
        )
        self.reference = as_reference("reference", gains.reference, 3)
        self.setpoint_size = 3
        self.method = method
        self.solver = IterativeSolver(arm, self._k, self.load, method=method, tol=tol, reads_setpoint=True)

    @property
    def stiffness(self) -> np.ndarray:
        """K_x (3, 3), N/m."""
        return self._kx

    @property
    def damping(self) -> np.ndarray:
        """D_x (3, 3), N·s/m."""
        return self._dx

    def load(self, setpoint, kq=None):
        return cartesian_load(self.arm, self._kx, self._kn, self._qn, setpoint, self._kern)

    def evaluate(self, js, s, r, r_s) -> CartesianTerms:
        n = self.n
        arm = self.arm
        qb = self.solver.solve(js[n : 2 * n], r).q_bar
        dH_ds, P_c, xt, u, tau_m = self._kern.cartesian_terms(
            js,
            n,
            qb,
            arm.head_jacobian(qb)[:3],
            arm.head_pose(qb)[:3, 3],
            r,
            r_s,
            self._k,
            self._dx,
            self._kx,
            self.inner.ratio,
            self.inner.inner_map,
        )
        return CartesianTerms(qb, u, tau_m, float(dH_ds), float(P_c), 0.0, xt)

    def potential(self, th, q_bar, setpoint, kq=None) -> float:
        """W(θ) at its q̄ (docs/physics.md §3.3), J."""
        U = self._potential_energy(q_bar)
        p = self.arm.head_pose(q_bar)[:3, 3]
        return float(
            self._kern.cartesian_potential(U, th, q_bar, p, setpoint, self._k, self._kx, self._kn, self._qn)
        )

    def storage_potential(self, terms, js, setpoint) -> float:
        """``−W(θ)``, J."""
        return -self.potential(js[self.n : 2 * self.n], terms.q_bar, setpoint)

    def storage_at(self, js, s, r) -> float:
        """``−W(θ)``, J, from the solve of q̄ alone."""
        th = js[self.n : 2 * self.n]
        return -self.potential(th, self.solver.solve(th, r).q_bar, r)

    def contraction(self, samples) -> ContractionBound:
        """The sampled ``ρ = max ‖K⁻¹∂l/∂q‖₂`` and convexity margin (∂J_v/∂q dropped).

        Raises
        ------
        ParameterError
            If ``K + ∂g/∂q − J_vᵀK_xJ_v − K_n`` is not positive definite on the samples (q̄ not
            unique), or the fixed point does not contract (ρ ≥ 1) with ``method="fixed_point"``.
        """
        k, kx, kn = self._k, self._kx, self._kn
        rho, margin = 0.0, np.inf
        for q, Gi in zip(samples.q, samples.hessians):
            Jv = self.arm.head_jacobian(q)[:3]
            dl = Gi - Jv.T @ kx @ Jv - np.diag(kn)
            rho = max(rho, float(np.linalg.norm(dl / k[:, None], 2)))
            margin = min(margin, float(np.linalg.eigvalsh(np.diag(k) + dl)[0]))
        if margin <= 0:
            raise ParameterError(
                f"`stiffness` K_x = {np.diag(kx).tolist()} N/m (with `posture_stiffness`) is too stiff "
                f"for the joint stiffness K = {k.tolist()}: K + ∂g/∂q − J_vᵀK_xJ_v − K_n has "
                f"eigenvalue {margin:.3g} N·m/rad ≤ 0 on the sampled joint range, so q̄(θ) is not "
                f"unique (docs/physics.md §3.3). Hint: lower K_x below about λ_min(K)/reach²."
            )
        if self.method == "fixed_point" and rho >= 1:
            raise ParameterError(
                f"`method` 'fixed_point' does not contract for these gains: sampled "
                f"ρ = max ‖K⁻¹∂l/∂q‖₂ = {rho:.3f} ≥ 1 (docs/physics.md §3.2). Hint: use 'newton'."
            )
        return ContractionBound(
            samples.alpha_sampled, samples.alpha_bound, samples.alpha, rho, margin, len(samples.q)
        )
