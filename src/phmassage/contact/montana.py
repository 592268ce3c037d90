"""Montana's contact equations at Δ = 0 in surface coordinates (docs/physics.md §5; MLS ch. 5).

Two bodies touch at one point and stay in contact (rolling, sliding and spinning). The contact
configuration is given by Montana's coordinates ``(α₁, α₂, ψ)``: the chart coordinates of the
contact point on each surface (:meth:`~phmassage.contact.surfaces.AbstractSurface.chart`) and the
angle ψ between the chart frames' x axes. :func:`montana_rates` returns their rates for a relative
twist of the bodies (Montana 1988; Murray, Li, Sastry 1994, ch. 5, "Kinematics of contact"), and
:func:`contact_pose` the relative pose ``T_12`` they describe. This is the Δ = 0 special case of
:func:`~phmassage.contact.kinematics.contact_velocities`, written in surface coordinates, for any
pair of charted surfaces (not only a spherical head).

Conventions (docs/physics.md §1, §5): body 1 is the massage head, body 2 the human; ``V = V^1_{2/1}``
is the twist of body 2 relative to body 1 resolved in frame 1, linear first, as in
:func:`~phmassage.contact.kinematics.contact_velocities`. Montana's twist ``(v_M, ω_M)`` is the
opposite relative motion, body 1 relative to body 2, resolved in the contact frame
``L₁ = (x₁, y₁, n₁)`` at p₁: ``(v_M, ω_M) = −Ad_{T_{L₁1}} V``.

:func:`montana_rates` and :func:`contact_pose` validate their arguments; ``_montana_rates`` and
``_contact_pose`` are the unchecked fast paths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import as_vector, require_finite
from ..errors import ParameterError
from ..lie.se3 import adjoint, inverse
from .kinematics import inverse_2x2
from .surfaces import AbstractSurface

__all__ = ["MontanaRates", "contact_pose", "montana_rates"]


@dataclass(frozen=True)
class MontanaRates:
    """Rates of Montana's contact coordinates (α₁, α₂, ψ) (docs/physics.md §5; MLS ch. 5)."""

    alpha_dot_1: np.ndarray  # α̇₁, (2,), chart units per second (rad/s for a sphere, m/s for a plane)
    alpha_dot_2: np.ndarray  # α̇₂, (2,), chart units per second
    psi_dot: float  # ψ̇, rad/s
    twist: np.ndarray  # (v_M, ω_M) = −Ad_{T_{L₁1}} V, (6,): body 1 relative to body 2, in L₁, linear first


def _check_surface(name: str, surface) -> None:
    if not isinstance(surface, AbstractSurface) or not surface.has_chart:
        raise ParameterError(
            f"`{name}` must be an AbstractSurface with a chart (Plane, Sphere, Ellipsoid, Capsule); "
            f"got {type(surface).__name__}."
        )


def _check_coordinates(surface_1, alpha_1, surface_2, alpha_2, psi):
    _check_surface("surface_1", surface_1)
    _check_surface("surface_2", surface_2)
    alpha_1 = surface_1._checked_alpha("alpha_1", alpha_1)
    alpha_2 = surface_2._checked_alpha("alpha_2", alpha_2)
    return alpha_1, alpha_2, require_finite("psi", psi)


def contact_pose(surface_1, alpha_1, surface_2, alpha_2, psi) -> np.ndarray:
    """The relative pose ``T_12`` described by Montana's coordinates (α₁, α₂, ψ) (docs/physics.md §5).

    Parameters
    ----------
    surface_1, surface_2 : AbstractSurface
        Charted surfaces of body 1 (head, frame 1) and body 2 (human, frame 2).
    alpha_1, alpha_2 : array_like, shape (2,)
        Chart coordinates of the contact point on each surface.
    psi : float
        ψ, rad: the angle of contact, ``x₂ = cos ψ x₁ − sin ψ y₁``, ``y₂ = −sin ψ x₁ − cos ψ y₁``.

    Returns
    -------
    ndarray, shape (4, 4)
        ``T_12`` (pose of frame 2 in frame 1) with ``T_12 f₂(α₂) = f₁(α₁)`` and
        ``R_12 [x₂ y₂ n₂] = [x₁ y₁ n₁] Q_ψ``, ``Q_ψ = [[cos ψ, −sin ψ, 0], [−sin ψ, −cos ψ, 0], [0, 0, −1]]``,
        so the outward normals are opposite, ``R_12 n₂ = −n₁``, and Δ = 0.

    Raises
    ------
    ParameterError
        If a surface has no chart, an α is not a 2-vector inside its chart or ψ is not finite.

    Examples
    --------
    A head of radius 0.1 m touching the floor at its chart origin, the floor at (0.2, 0.3):

    >>> from phmassage.contact import Plane, Sphere
    >>> T_12 = contact_pose(Sphere(0.1), [0.0, 0.0], Plane(), [0.2, 0.3], 0.0)
    >>> (np.round(T_12, 12) + 0.0).tolist()
    [[0.0, 0.0, -1.0, 0.1], [0.0, 1.0, 0.0, -0.3], [1.0, 0.0, 0.0, -0.2], [0.0, 0.0, 0.0, 1.0]]
    """
    alpha_1, alpha_2, psi = _check_coordinates(surface_1, alpha_1, surface_2, alpha_2, psi)
    return _contact_pose(surface_1, alpha_1, surface_2, alpha_2, psi)


def _contact_pose(surface_1, alpha_1, surface_2, alpha_2, psi) -> np.ndarray:
    f1, F1 = surface_1._chart_all(alpha_1)[:2]
    f2, F2 = surface_2._chart_all(alpha_2)[:2]
    c, s = math.cos(psi), math.sin(psi)
    Q = np.array([[c, -s, 0.0], [-s, -c, 0.0], [0.0, 0.0, -1.0]])
    T = np.eye(4)
    R = F1 @ Q @ F2.T
    T[:3, :3] = R
    T[:3, 3] = f1 - R @ f2
    return T


def montana_rates(
    surface_1, alpha_1, surface_2, alpha_2, psi, V, *, normal_tol: float = 1e-9
) -> MontanaRates:
    """Montana's contact equations at Δ = 0: the rates of (α₁, α₂, ψ) (docs/physics.md §5; MLS ch. 5).

    Parameters
    ----------
    surface_1 : AbstractSurface
        Body 1 (the massage head), a charted surface in frame 1.
    alpha_1 : array_like, shape (2,)
        α₁, chart coordinates of the contact point on surface 1.
    surface_2 : AbstractSurface
        Body 2 (the human), a charted surface in frame 2.
    alpha_2 : array_like, shape (2,)
        α₂, chart coordinates of the contact point on surface 2.
    psi : float
        ψ, rad: angle of contact between the chart frames (see :func:`contact_pose`).
    V : array_like, shape (6,)
        ``V = V^1_{2/1} = (v, ω)``: twist of body 2 relative to body 1 resolved in frame 1, linear
        first (as in :func:`~phmassage.contact.kinematics.contact_velocities`; see
        :func:`~phmassage.contact.kinematics.relative_twist`), m/s and rad/s.
    normal_tol : float, optional
        Largest admitted normal velocity ``|v_Mz|`` at the contact, m/s; ``math.inf`` skips the
        check (the rates do not depend on v_Mz). Pass ``math.inf`` in an ODE right-hand side that
        takes V from the bodies' motion: at an integrator's trial stages (α₁, α₂, ψ) are off the
        trajectory by the local error, and so is v_Mz.

    Returns
    -------
    MontanaRates
        ``α̇₁``, ``α̇₂``, ``ψ̇`` and Montana's twist ``(v_M, ω_M)``.

    Raises
    ------
    ParameterError
        If a surface has no chart; an α is not a 2-vector inside its chart; ψ, `V` or `normal_tol`
        are malformed; `V` separates or presses the bodies (``|v_Mz| > normal_tol``: use
        :func:`~phmassage.contact.kinematics.contact_velocities`, which holds for Δ̇ ≠ 0); or
        ``K₁ + K̃₂`` is singular (both surfaces flat at the contact: the rates are undetermined).

    Notes
    -----
    With ``T_{1L₁} = ([x₁ y₁ n₁], f₁(α₁))``, ``(v_M, ω_M) = −Ad_{T_{L₁1}} V`` (the twist of body 1
    relative to body 2 at the contact point, in L₁), ``R_ψ = [[cos ψ, −sin ψ], [−sin ψ, −cos ψ]]``,
    ``K̃₂ = R_ψ K₂ R_ψ`` and the chart forms ``(M_i, K_i, T_i)`` of
    :meth:`~phmassage.contact.surfaces.AbstractSurface.chart_forms`::

        α̇₁ = M₁⁻¹(K₁ + K̃₂)⁻¹([−ω_My; ω_Mx] − K̃₂[v_Mx; v_My])
        α̇₂ = M₂⁻¹R_ψ(K₁ + K̃₂)⁻¹([−ω_My; ω_Mx] + K₁[v_Mx; v_My])
        ψ̇ = ω_Mz + T₁M₁α̇₁ + T₂M₂α̇₂,      v_Mz = 0 (maintained contact; v_Mz = −Δ̇)

    They follow from differentiating the contact conditions ``f₁(α₁) = T_12 f₂(α₂)``,
    ``n₁ = −R_12 n₂`` and the definition of ψ; for the same motion at Δ = 0,
    ``[x₁ y₁]M₁α̇₁`` is :func:`~phmassage.contact.kinematics.contact_velocities`' ``ṗ₁`` and
    ``[x₂ y₂]M₂α̇₂`` its ``ṗ₂``.

    Examples
    --------
    A head of radius 0.1 m rolls without slipping on the floor, up its meridian at 1 rad/s: the
    contact point moves over the floor at 0.1 m/s and ψ stays constant.

    >>> from phmassage.contact import Plane, Sphere
    >>> V = [0.0, 0.0, -0.1, 0.0, -1.0, 0.0]   # the floor relative to the head, in frame 1
    >>> r = montana_rates(Sphere(0.1), [0.0, 0.0], Plane(), [0.2, 0.3], 0.0, V)
    >>> (np.round(r.alpha_dot_1, 12) + 0.0).tolist(), (np.round(r.alpha_dot_2, 12) + 0.0).tolist()
    ([1.0, 0.0], [0.1, 0.0])
    >>> round(r.psi_dot, 12) + 0.0, (np.round(r.twist, 12) + 0.0).tolist()
    (0.0, [0.0, 0.0, 0.0, 0.0, -1.0, 0.0])
    """
    alpha_1, alpha_2, psi = _check_coordinates(surface_1, alpha_1, surface_2, alpha_2, psi)
    V = as_vector("V", V, 6)
    try:
        normal_tol = float(normal_tol)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"`normal_tol` must be a number; got {normal_tol!r}.") from exc
    if not normal_tol >= 0.0:
        raise ParameterError(
            f"`normal_tol` must be non-negative (math.inf skips the check); got {normal_tol!r}."
        )
    rates = _montana_rates(surface_1, alpha_1, surface_2, alpha_2, psi, V)
    v_Mz = float(rates.twist[2])
    if not abs(v_Mz) <= normal_tol:
        raise ParameterError(
            f"`V` must keep the bodies in contact: its normal velocity at the contact is "
            f"v_Mz = {v_Mz:.3e} m/s (`normal_tol` = {normal_tol:g} m/s). Hint: project V onto the "
            "contact-preserving twists, or use contact_velocities, which holds for Δ̇ ≠ 0."
        )
    return rates


def _montana_rates(surface_1, alpha_1, surface_2, alpha_2, psi, V) -> MontanaRates:
    """Unchecked Montana rates; raises ParameterError only if K₁ + K̃₂ is singular."""
    f1, F1, M1, K1, T1 = surface_1._chart_all(alpha_1)
    _, _, M2, K2, T2 = surface_2._chart_all(alpha_2)
    T_1L = np.eye(4)
    T_1L[:3, :3] = F1
    T_1L[:3, 3] = f1
    twist = -(adjoint(inverse(T_1L)) @ V)  # (v_M, ω_M), docs/physics.md §5
    v_t = twist[:2]
    w = twist[3:]
    c, s = math.cos(psi), math.sin(psi)
    R_psi = np.array([[c, -s], [-s, -c]])
    K2t = R_psi @ K2 @ R_psi
    A_inv = inverse_2x2(
        K1 + K2t,
        "Montana's rates are undetermined: K₁ + K̃₂ is singular (`surface_1` and `surface_2` are "
        "both flat at the contact).",
    )
    rot = np.array([-w[1], w[0]])
    a1 = A_inv @ (rot - K2t @ v_t)  # M₁α̇₁
    a2 = R_psi @ (A_inv @ (rot + K1 @ v_t))  # M₂α̇₂
    alpha_dot_1 = _solve_upper(M1, a1)
    alpha_dot_2 = _solve_upper(M2, a2)
    psi_dot = float(w[2] + T1 @ a1 + T2 @ a2)
    return MontanaRates(alpha_dot_1=alpha_dot_1, alpha_dot_2=alpha_dot_2, psi_dot=psi_dot, twist=twist)


def _solve_upper(M, b):
    """M⁻¹b for the upper-triangular 2×2 metric M."""
    y = b[1] / M[1, 1]
    return np.array([(b[0] - M[0, 1] * y) / M[0, 0], y])
