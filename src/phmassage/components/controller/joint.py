"""Variant B: the joint impedance of [1] with the gravity-only static equivalent (docs/physics.md §3.3).

::

    u = −K_θ(θ − θ_d) − D_θθ̇ + g(q̄_g(θ)),          θ_d = q_d + K⁻¹g(q_d),
    H_c = H_0 − V_ḡ(θ) + ½(θ − θ_d)ᵀK_θ(θ − θ_d),    V_ḡ = U_g(q̄_g) + ½(θ − q̄_g)ᵀK(θ − q̄_g),
    ∂H_c/∂s = −(θ − θ_d)ᵀK_θ θ_d' (+ ½(θ − θ_d)ᵀK_θ'(θ − θ_d)),    θ_d' = (I + K⁻¹∂g/∂q(q_d)) q_d'.

Exactly passive.  K_θ = (K_q⁻¹ − K⁻¹)⁻¹ by default (static link stiffness ≈ K_q); with a
reference K_q(s), ``K_θ(s)`` and ``K_θ' = K_θ²K_q⁻²K_q'``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..._records import new_record
from ..._validation import as_diagonal, require_positive
from ...errors import ParameterError
from .contraction import ContractionBound, gravity_only_contraction
from .jacobian import ClosedFormJacobian, central_rate
from .laws import setpoint_motor_angle
from .outer import AbstractJointOuterLoop, GainArguments
from .solvers import ChordSolver, IterativeSolver
from .static import arm_kernels, gravity_load
from .tank import SetpointDerivatives

__all__ = ["JointImpedance", "JointTerms"]


class JointTerms(NamedTuple):
    """Variant B's terms at a point (the common fields: :mod:`.outer`).

    ``theta_d`` θ_d(s), ``ktheta`` K_θ(s), ``theta_d_rate`` dθ_d/ds, ``ktheta_rate`` dK_θ/ds
    (None: constant), ``kq``, ``kq_rate`` K_q(s) and dK_q/ds of a time-varying stiffness (else
    None).
    """

    q_bar: np.ndarray
    u: np.ndarray
    tau_m: np.ndarray
    dH_ds: float
    damping: None
    variant_c: float
    theta_d: np.ndarray
    ktheta: np.ndarray
    theta_d_rate: np.ndarray
    ktheta_rate: np.ndarray | None
    kq: np.ndarray | None
    kq_rate: np.ndarray | None


class JointImpedance(AbstractJointOuterLoop):
    """Variant B (see the module docstring): K_q (or K_q(s)) or K_θ, D_θ, q_d(t).

    Parameters
    ----------
    arm : FlexibleJointArm
    inner : InnerLoop
    gains : GainArguments
        ``stiffness`` K_q, ``damping`` D_θ, ``reference`` q_d, ``motor_stiffness`` K_θ (None:
        ``(K_q⁻¹ − K⁻¹)⁻¹``, which needs K_q < K), ``stiffness_bounds``.
    method, tol
        The run-time solver's method and tolerance.
    """

    variant = "B"

    def __init__(self, arm, inner, gains: GainArguments, *, method: str, tol: float):
        super().__init__(arm, inner, gains)
        k, n = self._k, self.n
        self._kinv = 1.0 / k
        self._gravity = arm_kernels(arm).gravity  # g(q_d) of a float64 setpoint, unchecked
        if gains.motor_stiffness is None:
            sg = self.stiffness_gain
            if not np.all(sg.upper < k):
                raise ParameterError(
                    f"`stiffness` K_q must be below the joint stiffness K = {k.tolist()} "
                    f"elementwise for variant B's default K_θ = (K_q⁻¹ − K⁻¹)⁻¹; got "
                    f"{sg.upper.tolist()}{' (upper bound)' if sg.is_varying else ''}. "
                    f"Hint: pass `motor_stiffness` K_θ explicitly."
                )
            self._ktheta = 1.0 / (1.0 / self._kq - 1.0 / k)
        else:
            self._ktheta = require_positive(
                "motor_stiffness", as_diagonal("motor_stiffness", gains.motor_stiffness, n)
            )
        self.motor_damping = self._d
        if method == "newton":
            self.solver = ChordSolver(arm, k, tol=tol)
        else:
            self.solver = IterativeSolver(arm, k, self.load, method=method, tol=tol, reads_setpoint=False)
        self.jacobian = ClosedFormJacobian(self, inner)

    def _check_gains(self, gains: GainArguments) -> None:
        if self.stiffness_gain.is_varying and gains.motor_stiffness is not None:
            raise ParameterError(
                "`stiffness` as a reference K_q(t) and an explicit `motor_stiffness` K_θ: variant B "
                "uses K_q only through the default K_θ = (K_q⁻¹ − K⁻¹)⁻¹, so a time-varying K_q "
                "would have no effect. Pass `motor_stiffness=None`."
            )

    @property
    def motor_stiffness(self) -> np.ndarray:
        """K_θ (diagonal, n), N·m/rad (K_θ(0) with a time-varying K_q)."""
        out = np.array(self._ktheta)
        out.setflags(write=False)
        return out

    def load(self, setpoint, kq=None):
        return gravity_load(self.arm)

    def _motor_stiffness_at(self, s):
        """``(K_θ(s), dK_θ/ds or None, K_q(s) or None, dK_q/ds or None)``."""
        sg = self.stiffness_gain
        if not sg.is_varying:
            return self._ktheta, None, None, None
        # K_θ(s) = (K_q⁻¹ − K⁻¹)⁻¹, K_θ' = K_θ²K_q⁻²K_q'
        kq, kq_s = sg.at(s)
        ktheta = 1.0 / (1.0 / kq - self._kinv)
        return ktheta, ktheta * ktheta * kq_s / (kq * kq), kq, kq_s

    def evaluate(self, js, s, r, r_s) -> JointTerms:
        n = self.n
        solver = self.solver
        qb = solver.solve(js[n : 2 * n], r).q_bar
        ktheta, ktheta_s, kq, kq_s = self._motor_stiffness_at(s)
        varying = ktheta_s is not None
        dH_ds, th_d, dth_d_ds, u, tau_m = self._kern.joint_terms(
            js,
            n,
            solver.gravity_at(qb),
            r,
            r_s,
            self._gravity(r),
            self.arm.gravity_derivative(r),
            self._kinv,
            ktheta,
            ktheta_s if varying else ktheta,
            varying,
            self._d,
            self.inner.ratio,
            self.inner.inner_map,
        )
        fields = (qb, u, tau_m, float(dH_ds), None, 0.0, th_d, ktheta, dth_d_ds, ktheta_s, kq, kq_s)
        return new_record(JointTerms, fields)

    def _potential(self, th, qb, theta_d, ktheta) -> float:
        U = self._potential_energy(qb)
        return float(self._kern.joint_potential(U, th, qb, theta_d, ktheta, self._k))

    def storage_potential(self, terms, js, setpoint) -> float:
        """``−V_ḡ(θ) + ½(θ − θ_d)ᵀK_θ(θ − θ_d)``, J."""
        return self._potential(js[self.n : 2 * self.n], terms.q_bar, terms.theta_d, terms.ktheta)

    def storage_at(self, js, s, r) -> float:
        """As :meth:`storage_potential`, from the solve of q̄_g and θ_d alone."""
        th = js[self.n : 2 * self.n]
        qb = self.solver.solve(th, r).q_bar
        theta_d = setpoint_motor_angle(r, self._gravity(r), self._kinv)
        return self._potential(th, qb, theta_d, self._motor_stiffness_at(s)[0])

    def contraction(self, samples) -> ContractionBound:
        return gravity_only_contraction(self._k, samples)

    # ------------------------------------------------------------------ closed-form Jacobian (.jacobian)
    def theta_block(self, terms: JointTerms):
        """``(∂q̄_g/∂θ, None, None, K − BB_θ⁻¹K_θ)``: ``∂u/∂θ = −K_θ + K(I − ∂q̄_g/∂θ)``."""
        MK, MKq = self.solver.sensitivity(terms.q_bar, None)
        return MK, MKq, None, self._k - self.inner.ratio * terms.ktheta

    def subtract_time_power_gradient(self, row, terms, MK) -> None:
        """Add ``∂(∂H_c/∂s)/∂θ = −K_θθ_d' + K_θ'(θ − θ_d)`` to the time-power `row`."""
        outer = terms.outer
        row -= outer.ktheta * outer.theta_d_rate
        if outer.ktheta_rate is not None:
            row += outer.ktheta_rate * (terms.joint_state[self.n : 2 * self.n] - outer.theta_d)

    def setpoint_derivatives(self, terms, s, MK, MKq, kq) -> SetpointDerivatives:
        """``∂(∂H_c/∂s)/∂θ``, ``∂u/∂s = K_θθ_d' − K_θ'(θ − θ_d)`` and ``∂²H_c/∂s²`` (docs/physics.md §3.4).

        θ_d'' holds ``∂g/∂q(q_d)``: a central difference of θ_d' in s.
        """
        outer = terms.outer
        n = self.n
        et = terms.joint_state[n : 2 * n] - outer.theta_d
        kth, kth_s, thd_s = outer.ktheta, outer.ktheta_rate, outer.theta_d_rate
        grad_th = -kth * thd_s
        du_ds = kth * thd_s
        if kth_s is not None:
            grad_th = grad_th + kth_s * et
            du_ds = du_ds - kth_s * et
        d2 = 0.0
        if terms.gates.h != 0.0:
            d2 = float(thd_s @ (kth * thd_s))
            if kth_s is not None:
                kq_, kq_s = outer.kq, outer.kq_rate
                kq_ss = central_rate(self.stiffness_gain.reference.derivative, s)
                kth_ss = (
                    2.0 * kth * kth_s * kq_s / (kq_ * kq_)
                    + kth * kth * kq_ss / (kq_ * kq_)
                    - 2.0 * kth * kth * kq_s * kq_s / (kq_ * kq_ * kq_)
                )
                d2 += float(-2.0 * et @ (kth_s * thd_s) + 0.5 * et @ (kth_ss * et))
            if not self.reference.is_constant:
                ref, arm, k = self.reference, self.arm, self._k

                def thd_rate(ss):
                    rr, rr_s = ref.value_and_derivative(ss)
                    return rr_s + (arm.gravity_derivative(rr) @ rr_s) / k

                d2 -= float(et @ (kth * central_rate(thd_rate, s)))
        return SetpointDerivatives(grad_th, du_ds, d2)
