"""Law kernels of the impedance controller: the numeric cores between Pinocchio calls (docs/physics.md §3).

Each function here is written once, in the subset of Python that numba compiles
(:mod:`phmassage.kernels`): the controller's classes call the plain functions (``kernels="python"``,
the reference path, the same operations in the same order as before the kernels) or their
compiled twins (``"numba"``), chosen by :meth:`~.impedance.ImpedanceController.bind_kernels`
through :func:`controller_kernels`.  Pinocchio (gravity, its derivative, the head frame) is called
by the classes between the kernels and its results are passed in as arrays.

* the chord solver of q̄ (§3.2, :class:`~.solvers.ChordSolver`): :func:`chord_start` (the problem
  ``r(q) = a∘q + K⁻¹g(q) + c``, :func:`chord_slope`, and the first-order predictor),
  :func:`chord_residual_step`
  (:func:`chord_residual` and the next :func:`chord_step` in one call), :func:`newton_matrices`
  (the frozen matrix refreshed by :func:`newton_schulz_refresh`);
* the inner loop's quadratic powers (§3.1): :func:`inner_powers`;
* each outer loop's terms and potential (§3.3): :func:`combined_terms`, :func:`combined_potential`
  (A), :func:`joint_terms`, :func:`joint_potential` (B), :func:`paper_terms`,
  :func:`paper_potential` (C), :func:`cartesian_terms`, :func:`cartesian_potential`,
  :func:`cartesian_load_value`, :func:`cartesian_load_jacobian`, :func:`perturbed_configurations`
  (cartesian);
* the tank (§3.4): :func:`tank_gate`, the law of both gates.

Arrays are float64 and contiguous where a product takes them; optional arrays are passed as a
placeholder with a flag saying whether they are read (numba needs one type per argument).  The
hot path's kernels (the chord solver's, the outer loops' terms) return their array results (on the
default plain path an operation allocating its result costs less than ``np.empty`` and an
operation writing into it); the others write them into output arrays the caller allocates (a
compiled kernel returning a new array pays more for handing it to Python than for the
arithmetic).  Scalars are returned.
"""

from __future__ import annotations

import math
from typing import final

import numpy as np

from ...errors import ParameterError
from ...kernels import entry, jitable

__all__ = [
    "ControllerKernels",
    "cartesian_load_jacobian",
    "cartesian_load_value",
    "cartesian_potential",
    "cartesian_terms",
    "chord_residual",
    "chord_residual_step",
    "chord_slope",
    "chord_start",
    "chord_step",
    "combined_potential",
    "combined_terms",
    "controller_kernels",
    "inner_powers",
    "joint_potential",
    "joint_terms",
    "link_potential",
    "newton_matrices",
    "newton_schulz_refresh",
    "paper_potential",
    "paper_terms",
    "perturbed_configurations",
    "setpoint_motor_angle",
    "tank_gate",
]


# ---------------------------------------------------------------------------------- chord solver (§3.2)
@jitable
def chord_slope(kq, kinv):
    """``(K⁻¹K_q, a = 1 − K⁻¹K_q)`` of the combined load's residual ``r(q) = a∘q + K⁻¹g(q) + c``."""
    kqk = kq * kinv
    return kqk, 1.0 - kqk


@entry
def chord_start(
    theta, setpoint, kq, kinv, kqk, a, combined, variable, predict, shift, q_prev, c_prev, a_prev, MK
):
    """``(a, c, q0, predicted)``: the residual ``r(q) = a∘q + K⁻¹g(q) + c`` of θ and its predicted start.

    Combined load (`combined`): ``c = K⁻¹K_q q_d − θ`` with ``(K⁻¹K_q, a)`` = (`kqk`, `a`), or, when
    `variable`, :func:`chord_slope` of `kq`; gravity only: ``c = −θ`` and `a` (ones) as given
    (`setpoint`, `kq`, `kqk` not read).  With `predict`, the chord step from the last solve
    ``q0 = q̄_prev − MK(c − c_prev (+ (a − a_prev)∘q̄_prev if `shift`))``, trusted (`predicted`)
    when ``‖q0 − q̄_prev‖₂ ≤ 0.05`` rad; else `q0` is a placeholder (`c`).
    """
    if combined:
        if variable:
            kqk, a = chord_slope(kq, kinv)
        c = kqk * setpoint
        c -= theta
    else:
        c = -theta
    if predict:
        dr = c - c_prev
        if shift:
            dr += (a - a_prev) * q_prev
        dq = MK.dot(dr)
        if dq.dot(dq) <= 0.0025:  # ‖Δq̄‖ ≤ 0.05 rad: the linear predictor is trustworthy
            return a, c, q_prev - dq, True
    return a, c, c, False


@jitable
def chord_residual(g, q, a, c, kinv, sloped):
    """``(r, ‖r‖₂)`` of ``r = K⁻¹g + c + a∘q`` (`g` = g(q), not modified); `sloped` False: a = 1
    (the gravity-only load), not read."""
    r = g * kinv
    r += c
    if sloped:
        r += a * q
    else:
        r += q
    return r, math.sqrt(r.dot(r))


@jitable
def chord_step(q, M, r):
    """``q − M r``: a chord (or full Newton) step."""
    return q - M.dot(r)


@entry
def chord_residual_step(g, q, a, c, kinv, sloped, M, step, stop):
    """``(r, ‖r‖₂, out)``: :func:`chord_residual` and, when `step` and ``‖r‖₂ > stop``, the chord step
    from `q` with `M` (:func:`chord_step`): the next step of a solve that has not stopped, in the
    same call (else `out` is a placeholder, `r`)."""
    r, nr = chord_residual(g, q, a, c, kinv, sloped)
    if step and nr > stop:
        return r, nr, chord_step(q, M, r)
    return r, nr, r


@jitable
def newton_schulz_refresh(A, X, eye):
    """``(X', ok)``: Newton–Schulz steps ``X ← X + XR``, ``R = I − AX``, until ``‖I − AX'‖_F ≤ 1e-12``.

    ``ok`` is False (X returned unchanged) when ``‖I − AX‖_F ≥ 0.25`` (the steps may not converge:
    factorize instead); see :func:`~.static.newton_schulz_inverse`.
    """
    R = eye - A.dot(X)
    rf = R.ravel()
    bound = float(rf.dot(rf))  # ‖I − AX‖_F² of the current X (a Python float: cheaper arithmetic)
    if bound < 0.0625:
        while bound > 1e-24:
            X = X + X.dot(R)
            bound *= bound
            if bound > 1e-24:
                R = R.dot(R)
        return X, True
    return X, False


@entry
def newton_matrices(G, D, MK, refresh, kinv, k, kq, combined, eye):
    """``(ok, A⁻¹K, A⁻¹K_q)`` of ``A = ∂g/∂q + D`` (formed in `G`; `D` diagonal (n, n)), refreshed
    from the frozen `MK` (when `refresh`); ``A⁻¹K_q`` only if `combined` (else a placeholder).
    ``ok`` False: A is to be factorized (the matrices are placeholders)."""
    G += D
    if refresh:
        X, ok = newton_schulz_refresh(G, MK * kinv, eye)
        if ok:
            MK_new = X * k
            return True, MK_new, (X * kq if combined else MK_new)
    return False, G, G


# ---------------------------------------------------------------------------------- inner loop (§3.1)
@entry
def inner_powers(quadratic, js, n, ds_k, has_torque_derivative):
    """``(row 0, friction compensation, ½θ̇ᵀ(B_θ − B)θ̇, −θ̇ᵀD_sK(θ̇ − q̇))`` of the joint state.

    The first three are ``quadratic · θ̇²`` (:meth:`~.inner.InnerLoop.quadratic_powers`: row 0 is
    ``θ̇ᵀD_θθ̇`` for A and B); the last is 0 without D_s (`ds_k` = D_sK).
    """
    dth = js[3 * n :]
    p = quadratic.dot(dth * dth)
    td = 0.0
    if has_torque_derivative:
        td = -dth.dot(ds_k * (dth - js[2 * n : 3 * n]))
    return p[0], p[1], p[2], td


@jitable
def _inner_torque(ratio, u, inner_map, js):
    """``τ_m = BB_θ⁻¹u + L js``."""
    tau_m = ratio * u
    tau_m += inner_map.dot(js)
    return tau_m


@jitable
def link_potential(U, th, qb, k):
    """``U_g(q̄) + ½(θ − q̄)ᵀK(θ − q̄)`` (U = U_g(q̄))."""
    d = th - qb
    return U + 0.5 * d.dot(k * d)


# ---------------------------------------------------------------------------------- variant A
@entry
def combined_terms(js, n, qb, r, r_s, kq, kq_s, varying, ratio_k, tau_map):
    """``(∂H_c/∂s, τ_m)`` of variant A: ``τ_m = BB_θ⁻¹K(θ − q̄) + L_A js``,
    ``∂H_c/∂s = −eᵀK_q q_d' (+ ½eᵀK_q'e)``, ``e = q̄ − q_d`` (`kq_s` read if `varying`)."""
    th = js[n : 2 * n]
    e = qb - r
    if varying:
        dH_ds = e.dot(0.5 * kq_s * e - kq * r_s)
    else:
        dH_ds = -e.dot(kq * r_s)
    tau_m = th - qb
    tau_m *= ratio_k
    tau_m += tau_map.dot(js)
    return dH_ds, tau_m


@entry
def combined_potential(U, th, qb, setpoint, k, kq):
    """``W(θ) = U_g(q̄) + ½(θ − q̄)ᵀK(θ − q̄) − ½(q̄ − q_d)ᵀK_q(q̄ − q_d)``, J (U = U_g(q̄))."""
    val = link_potential(U, th, qb, k)
    e = qb - setpoint
    val -= 0.5 * e.dot(kq * e)
    return val


# ---------------------------------------------------------------------------------- variant B
@jitable
def setpoint_motor_angle(r, g_r, kinv):
    """``θ_d = q_d + K⁻¹g(q_d)`` (`g_r` = g(q_d)): the motor angle holding q_d against gravity."""
    return r + g_r * kinv


@entry
def joint_terms(
    js,
    n,
    g_qb,
    r,
    r_s,
    g_r,
    G_r,
    kinv,
    ktheta,
    ktheta_s,
    varying,
    d,
    ratio,
    inner_map,
):
    """``(∂H_c/∂s, θ_d, θ_d', u, τ_m)`` of variant B (`g_qb` = g(q̄_g), `g_r`, `G_r` = g, ∂g/∂q at q_d).

    ``θ_d = q_d + K⁻¹g(q_d)``, ``θ_d' = q_d' + K⁻¹∂g/∂q(q_d) q_d'``, ``u = g(q̄_g) − K_θ(θ − θ_d) − D_θθ̇``,
    ``∂H_c/∂s = −(θ − θ_d)ᵀK_θθ_d' (+ ½(θ − θ_d)ᵀK_θ'(θ − θ_d))`` (`ktheta_s` read if `varying`).
    """
    th = js[n : 2 * n]
    th_d = setpoint_motor_angle(r, g_r, kinv)
    dth_d_ds = r_s + G_r.dot(r_s) * kinv
    et = th - th_d
    dH_ds = -et.dot(ktheta * dth_d_ds)
    if varying:
        dH_ds += 0.5 * et.dot(ktheta_s * et)
    u = g_qb - ktheta * et
    u -= d * js[3 * n :]
    return dH_ds, th_d, dth_d_ds, u, _inner_torque(ratio, u, inner_map, js)


@entry
def joint_potential(U, th, qb, theta_d, ktheta, k):
    """``−V_ḡ(θ) + ½(θ − θ_d)ᵀK_θ(θ − θ_d)``, J (U = U_g(q̄_g))."""
    val = -link_potential(U, th, qb, k)
    et = th - theta_d
    val += 0.5 * et.dot(ktheta * et)
    return val


# ---------------------------------------------------------------------------------- variant C
@entry
def paper_terms(js, n, qb, g_qb, r, r_s, G, diag_k, kq, d, ratio, inner_map):
    """``(∂H_c/∂s, P_C, u, τ_m)`` of variant C (`G` = ∂g/∂q at q̄_g, `g_qb` = g(q̄_g)).

    ``S = (K + ∂g/∂q)⁻¹K = ∂q̄_g/∂θ``, ``u = g(q̄_g) − K_q e − D_q Sθ̇``, ``e = q̄_g − q_d``,
    ``P_C = θ̇ᵀSᵀK_q e − θ̇ᵀK_q e − θ̇ᵀD_q Sθ̇``.
    """
    dth = js[3 * n :]
    S = np.linalg.solve(diag_k + G, diag_k)
    e = qb - r
    dqb = S @ dth
    kqe = kq * e
    u = g_qb - kqe
    u -= d * dqb
    dH_ds = -e.dot(kq * r_s)
    P_C = dth.dot(S.T @ kqe) - dth.dot(kqe) - dth.dot(d * dqb)
    return dH_ds, P_C, u, _inner_torque(ratio, u, inner_map, js)


@entry
def paper_potential(U, th, qb, setpoint, k, kq):
    """``−V_ḡ(θ) + ½(q̄_g − q_d)ᵀK_q(q̄_g − q_d)``, J (U = U_g(q̄_g))."""
    e = qb - setpoint
    kqe = kq * e
    return -link_potential(U, th, qb, k) + 0.5 * e.dot(kqe)


# ---------------------------------------------------------------------------------- cartesian variant
@entry
def cartesian_load_value(g, Jv, p, setpoint, kx, kn, q, qn, val, f):
    """``l = g − J_vᵀf − K_n(q − q_n)`` into `val`, ``f = K_x(x − x_d)`` into `f`.

    `p` = x(q), `Jv` = J_v(q) (3, n).
    """
    f[:] = kx @ (p - setpoint)
    np.subtract(g, Jv.T @ f, val)
    val -= kn * (q - qn)


@entry
def perturbed_configurations(q, h, out):
    """Rows ``q + h e_i`` (even) and ``q − h e_i`` (odd) of `out` (2n, n): the central differences' points."""
    n = q.size
    for i in range(n):
        dq = np.zeros(n)
        dq[i] = h
        out[2 * i] = q + dq
        out[2 * i + 1] = q - dq


@entry
def cartesian_load_jacobian(G, Jv, kx, kn, f, J_pm, h):
    """``∂l/∂q = ∂g/∂q − J_vᵀK_xJ_v − K_n − (∂J_v/∂q)ᵀf`` in `G` (given ∂g/∂q), the last part by
    central differences; `J_pm` (2n, 3, n): the head Jacobians J_v at :func:`perturbed_configurations`.
    """
    n = kn.size
    G -= Jv.T @ kx @ Jv
    G -= np.diag(kn)
    for i in range(n):
        dJ = (J_pm[2 * i] - J_pm[2 * i + 1]) / (2.0 * h)
        G[:, i] -= dJ.T @ f


@entry
def cartesian_terms(js, n, qb, Jv, p, r, r_s, k, dx, kx, ratio, inner_map):
    """``(∂H_c/∂s, P_c, x̃, u, τ_m)`` of the cartesian variant (`p` = x(q̄), `Jv` = J_v(q̄) (3, n)).

    ``u = K(θ − q̄) − J_vᵀD_xJ_vθ̇``, ``∂H_c/∂s = −x̃ᵀK_x x_d'``, ``P_c = θ̇ᵀJ_vᵀD_xJ_vθ̇``.
    """
    th = js[n : 2 * n]
    dth = js[3 * n :]
    xt = p - r
    vJ = Jv @ dth
    u = th - qb
    u *= k
    u -= Jv.T @ (dx @ vJ)
    dH_ds = -(xt @ (kx @ r_s))
    P_c = vJ @ dx @ vJ
    return dH_ds, P_c, xt, u, _inner_torque(ratio, u, inner_map, js)


@entry
def cartesian_potential(U, th, qb, p, setpoint, k, kx, kn, qn):
    """``W(θ) = U_g(q̄) + ½(θ − q̄)ᵀK(θ − q̄) − ½x̃ᵀK_x x̃ − ½(q̄ − q_n)ᵀK_n(q̄ − q_n)``, J."""
    val = link_potential(U, th, qb, k)
    xt = p - setpoint
    e = qb - qn
    val -= 0.5 * xt.dot(kx.dot(xt)) + 0.5 * e.dot(kn * e)
    return val


# ---------------------------------------------------------------------------------- tank (§3.4)
@jitable
def tank_gate(x, lower, upper, transition, rising):
    """A gate in [0, 1] of the tank energy `x` (docs/physics.md §3.4).

    `rising` (h): 1 above ``lower + transition``, 0 at or below `lower`, linear between; else (σ):
    1 below ``upper − transition``, 0 at or above `upper`.  ``transition = 0``: the hard switches.
    """
    if transition == 0.0:
        if rising:
            return 1.0 if x > lower else 0.0
        return 1.0 if x < upper else 0.0
    if rising:
        return min(1.0, max(0.0, (x - lower) / transition))
    return min(1.0, max(0.0, (upper - x) / transition))


# ---------------------------------------------------------------------------------- binding
_ENTRIES = (
    "chord_start",
    "chord_residual_step",
    "newton_matrices",
    "inner_powers",
    "combined_terms",
    "combined_potential",
    "joint_terms",
    "link_potential",
    "joint_potential",
    "paper_terms",
    "paper_potential",
    "cartesian_load_value",
    "perturbed_configurations",
    "cartesian_load_jacobian",
    "cartesian_terms",
    "cartesian_potential",
)


@final
class ControllerKernels:
    """The controller's entry kernels of one kind (attributes named as the functions above).

    Held by the controller's parts as a parameter (not a memo).  An attribute is resolved on
    first use (so that numba is imported only when a kernel is first called, not at build); the
    record pickles as its kind, so that a controller sent to another process binds the same kind
    there.
    """

    def __init__(self, kind: str):
        self.kind = kind

    def __getattr__(self, name: str):
        if name not in _ENTRIES:
            raise AttributeError(name)
        fn = globals()[name].get(self.kind)
        setattr(self, name, fn)
        return fn

    def __reduce__(self):
        return controller_kernels, (self.kind,)

    def __repr__(self) -> str:
        return f"ControllerKernels({self.kind!r})"


_BOUND: dict[str, ControllerKernels] = {}  # one record per kind (the functions, not results)


def controller_kernels(kind: str = "python") -> ControllerKernels:
    """The :class:`ControllerKernels` of `kind` (``"python"`` or ``"numba"``; validated); numba
    compiles each kernel on its first call."""
    bound = _BOUND.get(kind)
    if bound is None:
        if kind not in ("python", "numba"):
            raise ParameterError(f"`kind` must be 'numba' or 'python'; got {kind!r}.")
        bound = _BOUND[kind] = ControllerKernels(kind)
    return bound
