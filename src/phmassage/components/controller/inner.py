"""The inner torque loop of the flexible-joint arm: motor-inertia shaping (docs/physics.md §3.1).

::

    τ_m = B B_θ⁻¹ u + (I − B B_θ⁻¹) τ_J − B B_θ⁻¹ D_s τ̇,      τ_J = K(θ − q) + D_j(θ̇ − q̇),

turns the motor dynamics ``Bθ̈ = τ_m − τ_J − D_mθ̇`` into ``B_θθ̈ + τ_J + B_θB⁻¹D_mθ̇ + D_sτ̇ = u``.
With the joint state ``js = (q, θ, q̇, θ̇)`` (4n) the loop is ``τ_m = BB_θ⁻¹u + L js`` for the
constant map ``L`` (n, 4n) of :attr:`InnerLoop.inner_map`.  Its power books: the motor storage
becomes ``½θ̇ᵀB_θθ̇`` (the controller books ``½θ̇ᵀ(B_θ − B)θ̇``), the friction compensation
``θ̇ᵀ(I − B_θB⁻¹)D_mθ̇ ≥ 0`` and the torque-derivative term ``−θ̇ᵀD_sK(θ̇ − q̇)`` are non-passive.

>>> import numpy as np
>>> loop = InnerLoop(k=np.full(2, 100.0), b=np.full(2, 0.5), d_j=np.zeros(2), d_m=np.zeros(2),
...                  shaped_inertia=np.full(2, 0.1), d_s=np.zeros(2))
>>> js = np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0])  # τ_J = K(θ − q) = (1, 0) N·m
>>> loop.torque(np.array([1.0, 0.0]), js)  # BB_θ⁻¹u + (I − BB_θ⁻¹)τ_J = 5·1 − 4·1
array([1., 0.])
"""

from __future__ import annotations

import numpy as np

from ..._validation import as_diagonal, require_nonnegative
from ...errors import ParameterError
from .gains import param_diagonal

__all__ = ["InnerLoop"]


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


class InnerLoop:
    """Motor-inertia shaping ``τ_m = BB_θ⁻¹u + (I − BB_θ⁻¹)τ_J − BB_θ⁻¹D_sτ̇`` (docs/physics.md §3.1).

    Parameters
    ----------
    k, b, d_j, d_m : ndarray (n,)
        The arm's joint stiffness K, rotor inertia B, joint damping D_j and motor friction D_m
        (diagonals).
    shaped_inertia : ndarray (n,)
        B_θ, ``0 < B_θ < B`` (checked by :meth:`from_arm`), kg·m².
    d_s : ndarray (n,)
        Torque-derivative damping D_s ≥ 0, s.

    Attributes
    ----------
    ratio : ndarray (n,)
        ``BB_θ⁻¹`` (diagonal).
    inner_map : ndarray (n, 4n)
        ``L`` with ``τ_m = BB_θ⁻¹u + L js``: ``(I − BB_θ⁻¹)(K(θ − q) + D_j(θ̇ − q̇)) − BB_θ⁻¹D_sK(θ̇ − q̇)``.
    """

    def __init__(self, *, k, b, d_j, d_m, shaped_inertia, d_s):
        n = k.size
        self.n = n
        self.k, self.b, self.d_j, self.d_m = k, b, d_j, d_m
        self.shaped_inertia = _frozen(shaped_inertia)
        self.d_s = d_s
        self.ratio = b / shaped_inertia  # B B_θ⁻¹ (diagonal)
        self.one_minus_ratio = 1.0 - self.ratio
        self.ratio_k = self.ratio * k
        self.ratio_ds = self.ratio * d_s
        self.ds_k = d_s * k  # D_sK of the torque-derivative power
        self.has_torque_derivative = bool(np.any(d_s != 0.0))
        self.friction_compensation = (1.0 - shaped_inertia / b) * d_m  # (I − B_θB⁻¹)D_m
        self._half_shaped_minus_b = 0.5 * (shaped_inertia - b)
        idx = np.arange(n)
        inner = np.zeros((n, 4 * n))
        omr = self.one_minus_ratio
        inner[idx, idx] = -omr * k
        inner[idx, n + idx] = omr * k
        inner[idx, 2 * n + idx] = -omr * d_j + self.ratio_ds * k
        inner[idx, 3 * n + idx] = omr * d_j - self.ratio_ds * k
        self.inner_map = _frozen(inner)

    @classmethod
    def from_arm(cls, arm, shaped_inertia=None, torque_derivative_damping=0.0) -> InnerLoop:
        """The loop of `arm` (its ``params``: stiffness, rotor_inertia, joint_damping, motor_friction).

        `shaped_inertia` None gives B/5 (docs/physics.md §9.1).

        Raises
        ------
        ParameterError
            `shaped_inertia` outside ``0 < B_θ < B``, a negative `torque_derivative_damping`.
        """
        P = arm.params
        k = param_diagonal(P.stiffness)
        n = k.size
        b = param_diagonal(P.rotor_inertia, n)
        if shaped_inertia is None:
            b_theta = b / 5.0
        else:
            b_theta = as_diagonal("shaped_inertia", shaped_inertia, n)
            if not (np.all(b_theta > 0) and np.all(b_theta < b)):
                raise ParameterError(
                    f"`shaped_inertia` B_θ must satisfy 0 < B_θ < B elementwise (B = rotor_inertia = "
                    f"{b.tolist()} kg·m²); got {b_theta.tolist()}."
                )
        d_s = require_nonnegative(
            "torque_derivative_damping",
            as_diagonal("torque_derivative_damping", torque_derivative_damping, n),
        )
        return cls(
            k=k,
            b=b,
            d_j=param_diagonal(P.joint_damping, n),
            d_m=param_diagonal(getattr(P, "motor_friction", 0.0), n),
            shaped_inertia=b_theta,
            d_s=d_s,
        )

    def torque(self, u: np.ndarray, js: np.ndarray) -> np.ndarray:
        """τ_m of the outer-loop input `u` at the joint state `js` (4n), N·m."""
        tau_m = self.ratio * u
        tau_m += self.inner_map.dot(js)
        return tau_m

    def damped_map(self, d: np.ndarray) -> np.ndarray:
        """``L − BB_θ⁻¹D_θ`` on θ̇: ``τ_m = BB_θ⁻¹K(θ − q̄) + (this) js`` for ``u = K(θ − q̄) − D_θθ̇``."""
        n = self.n
        idx = np.arange(n)
        out = self.inner_map.copy()
        out[idx, 3 * n + idx] -= self.ratio * d
        return _frozen(out)

    def quadratic_powers(self, d: np.ndarray | None) -> np.ndarray:
        """(3, n): ``(θ̇ᵀD_θθ̇, friction compensation, ½θ̇ᵀ(B_θ − B)θ̇) = (this) · θ̇²`` (elementwise θ̇²).

        The first row is the motor damping D_θ of variants A and B (`d`), zero otherwise (their
        damping power is computed apart); one product gives the three quadratic terms.
        """
        pw = np.zeros((3, self.n))
        if d is not None:
            pw[0] = d
        pw[1] = self.friction_compensation
        pw[2] = self._half_shaped_minus_b
        return _frozen(pw)

    def torque_derivative_power(self, js: np.ndarray) -> float:
        """``−θ̇ᵀD_sK(θ̇ − q̇)``, W (0 without D_s): not sign-definite, booked as non-passive (§3.1)."""
        if not self.has_torque_derivative:
            return 0.0
        n = self.n
        dth = js[3 * n :]
        return -float(dth.dot(self.ds_k * (dth - js[2 * n : 3 * n])))

    def output_jacobian_template(self, d: np.ndarray) -> np.ndarray:
        """Constant blocks of ``∂y/∂(q, θ, q̇, θ̇) = −∂τ_m/∂(…)`` for ``u = … − D_θθ̇`` (n, 4n).

        ``(I − BB_θ⁻¹)K``, zero θ block (filled per call by the outer loop),
        ``(I − BB_θ⁻¹)D_j − BB_θ⁻¹D_sK`` and ``BB_θ⁻¹D_θ − (I − BB_θ⁻¹)D_j + BB_θ⁻¹D_sK``.
        """
        n, k = self.n, self.k
        idx = np.arange(n)
        jy = np.zeros((n, 4 * n))
        jy[idx, idx] = self.one_minus_ratio * k
        jy[idx, 2 * n + idx] = self.one_minus_ratio * self.d_j - self.ratio_ds * k
        jy[idx, 3 * n + idx] = self.ratio * d - self.one_minus_ratio * self.d_j + self.ratio_ds * k
        return _frozen(jy)

    def power_velocity_map(self, d: np.ndarray) -> np.ndarray:
        """(3·4n, 2n): the flattened ``∂P/∂(q, θ, q̇, θ̇)`` = this @ (q̇, θ̇) for A and B.

        The rows of ``P = (dissipated, time, nonpassive)`` without the time power are linear in
        the velocities: ``∂P_c/∂θ̇ = 2D_θθ̇``; for the friction compensation ``θ̇ᵀFθ̇``
        (F = (I − B_θB⁻¹)D_m) plus the torque-derivative term ``−θ̇ᵀD_sK(θ̇ − q̇)``,
        ``∂/∂θ̇ = 2(F − D_sK)θ̇ + D_sKq̇`` and ``∂/∂q̇ = D_sKθ̇``.
        """
        n = self.n
        idx = np.arange(n)
        ds_k = self.d_s * self.k
        pm = np.zeros((3, 4 * n, 2 * n))
        pm[0, 3 * n + idx, n + idx] = 2.0 * d
        pm[2, 3 * n + idx, n + idx] = 2.0 * (self.friction_compensation - ds_k)
        pm[2, 3 * n + idx, idx] = ds_k
        pm[2, 2 * n + idx, n + idx] = ds_k
        return _frozen(pm.reshape(12 * n, 2 * n))
