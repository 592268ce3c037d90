"""The flexible-joint arm's numeric core between Pinocchio calls: its law kernels (docs/physics.md §2).

Pinocchio gives, at a state ``x = (q, θ, p, p_θ)``, ``q̇ = M(q)⁻¹p`` (crba and the sparse
Cholesky), ``C(q, q̇)``, ``J_R(q)`` and ``g(q)`` (and ``U_g(q)``); everything else the hot path
needs is array arithmetic on those results, written once here as entry kernels
(:func:`phmassage.kernels.entry`: plain NumPy as ``"python"``, compiled by numba as ``"numba"``):

* :func:`arm_terms`: the input-free terms of a point into the caller's buffer (layout :data:`TERMS`):
  ``C(q,q̇)ᵀq̇``, ``τ = K(θ − q)``, ``τ_J = τ + D_j(θ̇ − q̇)``, ``ṗ`` without the tool wrench
  ``Cᵀq̇ + τ_J − g``, the motor friction ``D_mθ̇``, the port output ``y = (θ̇, J_R q̇)`` and the
  dissipated power ``P_d = (θ̇ − q̇)ᵀD_j(θ̇ − q̇) + θ̇ᵀD_mθ̇``;
* :func:`arm_rates`: ``ẋ = (q̇, θ̇, ṗ₀ + J_RᵀW, τ_m − τ_J − D_mθ̇)`` from the terms and the input
  ``u = (τ_m, W)``, into the caller's buffer;
* :func:`arm_storage`: ``H = ½pᵀq̇ + ½p_θᵀθ̇ + ½(θ − q)ᵀK(θ − q) + U_g``.

The operations and their order are those of the arm's reference path (the differences
``θ − q`` are exact; the products and the sums of the dot products are NumPy's), so the
``"python"`` kind gives the same floats as the arm always did.  Products are the array method
``a.dot(b)``: the routine of ``np.dot(a, b)`` (the same floats) without its dispatch, about
0.4 µs a call less in plain Python; numba compiles both alike.  Element-wise results go straight
into their blocks of the buffer (``np.add(a, b, out_block)``: the same floats as ``a + b``, one
temporary and one copy less).  The two array-valued kernels write
into buffers the caller makes (``np.empty``): a compiled kernel that made and returned a new array
would pay numba's boxing of it, about 1 µs, more than the arithmetic.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...kernels import entry

__all__ = ["TERMS", "TermsLayout", "arm_rates", "arm_storage", "arm_terms"]


class TermsLayout(NamedTuple):
    """Where each term of :func:`arm_terms` starts in its buffer, in blocks of n (the joints)."""

    cq: int  # C(q, q̇)ᵀq̇
    tau: int  # K(θ − q)
    djr: int  # D_j(θ̇ − q̇)
    tau_j: int  # τ_J
    sd_base: int  # ṗ without the tool wrench
    y: int  # (θ̇, J_R q̇): n + 6 entries
    fric: int  # D_mθ̇, n entries after y (with motor friction only)


#: The block offsets (times n; ``fric`` at ``6n + 6``) of :func:`arm_terms`' buffer.
TERMS = TermsLayout(0, 1, 2, 3, 4, 5, 6)


@entry
def arm_terms(js, dq, C, Jr, g, diff_map, KDj, Dm, has_friction, out):
    """The input-free terms of a point into `out`; returns ``P_d``.

    Parameters
    ----------
    js : ndarray (4n,)
        The joint state ``(q, θ, q̇, θ̇)``.
    dq : ndarray (n,)
        q̇, equal to ``js[2n:3n]`` (an array of its own: no slice made here).
    C, Jr, g : ndarray (n, n), (6, n), (n,)
        Pinocchio's ``C(q, q̇)``, ``J_R(q)`` (LOCAL_WORLD_ALIGNED) and ``g(q)``.
    diff_map : ndarray (4n, 2n)
        The map ``js ↦ (θ − q, θ̇ − q̇)`` (one +1 and one −1 per column: exact differences).
    KDj : ndarray (2n,)
        Joint stiffness and joint damping (diagonals), stacked.
    Dm : ndarray (n,)
        Motor friction (diagonal); read only with `has_friction`.
    has_friction : bool
        Whether ``D_m ≠ 0``.
    out : ndarray (6n + 6,), or (7n + 6,) with friction
        Filled with the terms ``(Cᵀq̇, τ, D_j(θ̇ − q̇), τ_J, Cᵀq̇ + τ_J − g, θ̇, J_R q̇[, D_mθ̇])``
        (:data:`TERMS`); written in place (no array made and handed back: the caller's buffer).

    Returns
    -------
    P_d : float
        ``(θ̇ − q̇)ᵀD_j(θ̇ − q̇) + θ̇ᵀD_mθ̇``, W.
    """
    n = g.shape[0]
    cq = dq.dot(C)  # C(q, q̇)ᵀq̇
    out[:n] = cq
    diff = js.dot(diff_map)  # (θ − q, θ̇ − q̇)
    # the element-wise results straight into their blocks of `out` (a ufunc's output argument)
    td = out[n : 3 * n]
    np.multiply(diff, KDj, td)  # (τ, D_j r) = (K(θ − q), D_j(θ̇ − q̇))
    djr = td[n:]
    tau_j = out[3 * n : 4 * n]
    np.add(td[:n], djr, tau_j)  # τ_J = τ + D_j r
    np.subtract(cq + tau_j, g, out[4 * n : 5 * n])  # ṗ without W
    out[5 * n : 6 * n] = js[3 * n :]  # θ̇
    out[6 * n : 6 * n + 6] = Jr.dot(dq)
    if has_friction:
        dth = js[3 * n :]
        fric = Dm * dth
        out[6 * n + 6 :] = fric
        return float(diff[n:].dot(djr) + dth.dot(fric))
    return float(diff[n:].dot(djr))


@entry
def arm_rates(js, terms, Jr, u, has_friction, out):
    """``ẋ = (q̇, θ̇, ṗ₀ + J_RᵀW, τ_m − τ_J − D_mθ̇)`` (4n; docs/physics.md §2) into `out`.

    `js` the joint state, `terms` the buffer of :func:`arm_terms` at the same point, `Jr` J_R(q),
    `u` the input ``(τ_m, W)`` (n + 6), `out` (4n,) written in place.
    """
    n = Jr.shape[1]
    out[: 2 * n] = js[2 * n :]
    np.add(terms[4 * n : 5 * n], u[n:].dot(Jr), out[2 * n : 3 * n])
    if has_friction:
        np.subtract(u[:n] - terms[3 * n : 4 * n], terms[6 * n + 6 :], out[3 * n :])  # τ_m − τ_J − D_mθ̇
    else:
        np.subtract(u[:n], terms[3 * n : 4 * n], out[3 * n :])  # τ_m − τ_J


@entry
def arm_storage(x, js, q, dq, K, U):
    """``H = ½pᵀq̇ + ½p_θᵀθ̇ + ½(θ − q)ᵀK(θ − q) + U`` (J) of the state `x` with joint state `js`
    and gravitational potential `U` (docs/physics.md §2); `q` and `dq` (q̇) are ``js[:n]`` and
    ``js[2n:3n]``, passed as the arrays the caller has (no slices made here)."""
    n = K.shape[0]
    delta = js[n : 2 * n] - q
    return (
        0.5 * float(x[2 * n : 3 * n].dot(dq))
        + 0.5 * float(x[3 * n :].dot(js[3 * n :]))
        + 0.5 * float(delta.dot(K * delta))
        + U
    )
