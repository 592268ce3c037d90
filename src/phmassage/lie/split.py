"""The contact splitting se(3) = R_xy ⊕ (se(2) × ℝ_z) and the group SE(2) × ℝ (docs/physics.md §1, §6).

Twists are linear first, ``V = (v, ω)`` (docs/conventions.md). The contact sub-algebra keeps
``ξ = P V = (v_x, v_y, v_z, ω_z)``, the rolling part ``r = (ω_x, ω_y)``. Its group SE(2) × ℝ_z
carries the coordinates ``g = (x, y, z, φ)`` with the matrix

    G = [[cos φ, −sin φ, 0, x],
         [sin φ,  cos φ, 0, y],
         [0,      0,     1, z],
         [0,      0,     0, 1]].

Public functions validate their arguments (``ParameterError`` naming the argument); the
underscored twins (``_se2r_matrix`` …) skip the checks for inner loops and assume float arrays
of the right shape.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .._validation import as_pose, as_vector
from ..errors import ParameterError

__all__ = [
    "TangentBasis",
    "tangent_basis",
    "CONTACT_PROJECTION",
    "ROLLING_PROJECTION",
    "split",
    "lift",
    "contact_frame",
    "se2r_matrix",
    "se2r_coordinates",
    "se2r_hat",
    "se2r_adjoint",
    "se2r_right_rate",
    "se2r_left_rate",
    "se2r_body_velocity",
    "se2r_left_fields",
    "se2r_right_fields",
]

_CONTACT_ROWS = (0, 1, 2, 5)
_ROLLING_ROWS = (3, 4)

CONTACT_PROJECTION = np.eye(6)[list(_CONTACT_ROWS)]
"""P (4×6): rows 1, 2, 3, 6 of I₆; ``P @ V = (v_x, v_y, v_z, ω_z)`` (docs/physics.md §1, §6)."""
CONTACT_PROJECTION.setflags(write=False)

ROLLING_PROJECTION = np.eye(6)[list(_ROLLING_ROWS)]
"""(2×6): rows 4, 5 of I₆; ``ROLLING_PROJECTION @ V = (ω_x, ω_y)``, the R_xy part (docs/physics.md §6)."""
ROLLING_PROJECTION.setflags(write=False)


# ----------------------------------------------------------------------------- splitting


def split(V):
    """Split a twist into its contact part ξ ∈ se(2)×ℝ and its rolling part r ∈ R_xy.

    Parameters
    ----------
    V : array_like, shape (6,)
        Twist ``(v, ω)`` (linear first), or a wrench ``(f, τ)``.

    Returns
    -------
    xi : ndarray, shape (4,)
        ``(v_x, v_y, v_z, ω_z) = P V`` (docs/physics.md §6).
    r : ndarray, shape (2,)
        ``(ω_x, ω_y)``.

    Raises
    ------
    ParameterError
        If `V` is not a finite 6-vector.

    Examples
    --------
    >>> xi, r = split([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    >>> xi.tolist(), r.tolist()
    ([1.0, 2.0, 3.0, 6.0], [4.0, 5.0])
    """
    V = as_vector("V", V, 6)
    return _split(V)


def _split(V):
    return V[[0, 1, 2, 5]], V[[3, 4]]


def lift(xi, r=None):
    """Reassemble a twist from its contact part ξ and rolling part r (inverse of :func:`split`).

    Parameters
    ----------
    xi : array_like, shape (4,)
        ``(v_x, v_y, v_z, ω_z)``.
    r : array_like, shape (2,), optional
        ``(ω_x, ω_y)``; zero if omitted, so that ``lift(xi) = Pᵀ ξ``.

    Returns
    -------
    V : ndarray, shape (6,)
        ``(v_x, v_y, v_z, ω_x, ω_y, ω_z)``.

    Examples
    --------
    >>> lift([1.0, 2.0, 3.0, 6.0], [4.0, 5.0]).tolist()
    [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    >>> lift([0.0, 0.0, 1.0, 0.5]).tolist()
    [0.0, 0.0, 1.0, 0.0, 0.0, 0.5]
    """
    xi = as_vector("xi", xi, 4)
    r = np.zeros(2) if r is None else as_vector("r", r, 2)
    return _lift(xi, r)


def _lift(xi, r):
    V = np.empty(6)
    V[0:3] = xi[0:3]
    V[3:5] = r
    V[5] = xi[3]
    return V


# ----------------------------------------------------------------------------- contact frame


def contact_frame(point, normal, tangent=None):
    """Contact frame ``T_wc``: origin at `point`, z axis along `normal` (docs/physics.md §6).

    Parameters
    ----------
    point : array_like, shape (3,)
        Origin of the frame (the contact point on the human surface), m.
    normal : array_like, shape (3,)
        Direction of z_c (the human's outward normal); normalized here; must be nonzero.
    tangent : array_like, shape (3,), optional
        Direction for x_c; its component orthogonal to `normal` is used. If omitted, a
        deterministic basis is chosen (Duff et al. 2017, "Building an orthonormal basis,
        revisited"), smooth in `normal` for ``n_z > −1/2`` and equal to the axes of the
        world when ``normal = (0, 0, 1)``.

    Returns
    -------
    T_wc : ndarray, shape (4, 4)
        Pose of the contact frame in the frame of `point` and `normal`.

    Raises
    ------
    ParameterError
        If `normal` is zero, or `tangent` is (nearly) parallel to `normal`, or shapes are wrong.

    Examples
    --------
    >>> T = contact_frame([1.0, 2.0, 0.0], [0.0, 0.0, 2.0])
    >>> (T + 0.0).tolist()
    [[1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 2.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    >>> T = contact_frame([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], tangent=[0.5, 2.0, 0.0])
    >>> np.round(T[:3, :3], 12).tolist()
    [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    """
    point = as_vector("point", point, 3)
    normal = as_vector("normal", normal, 3)
    norm = math.sqrt(float(normal @ normal))
    if not norm > 1e-300:
        raise ParameterError(f"`normal` must be a nonzero vector; got {normal}.")
    n = normal / norm
    if tangent is None:
        return _contact_frame(point, n)
    tangent = as_vector("tangent", tangent, 3)
    x = tangent - (tangent @ n) * n
    nx = math.sqrt(float(x @ x))
    if not nx > 1e-12 * max(1.0, math.sqrt(float(tangent @ tangent))):
        raise ParameterError(
            f"`tangent` must not be parallel to `normal`; got tangent {tangent}, normal {n}."
        )
    x = x / nx
    T = np.eye(4)
    T[:3, 0] = x
    T[:3, 1] = np.cross(n, x)
    T[:3, 2] = n
    T[:3, 3] = point
    return T


class TangentBasis(NamedTuple):
    """The tangent axes ``(x_c, y_c)`` of the contact frame of a unit normal, as float 3-tuples."""

    x: tuple[float, float, float]  # x_c
    y: tuple[float, float, float]  # y_c = z_c × x_c


def tangent_basis(nx: float, ny: float, nz: float) -> TangentBasis:
    """The deterministic tangent basis of the unit normal ``(nx, ny, nz)`` (floats, unchecked).

    Duff et al. 2017 ("Building an orthonormal basis, revisited"): with ``σ = 1`` for
    ``n_z > −1/2`` (else −1) and ``a = −1/(σ + n_z)``,

        x_c = (1 + σ n_x² a, σ n_x n_y a, −σ n_x),    y_c = (n_x n_y a, σ + n_y² a, −n_y),

    so that ``(x_c, y_c, n)`` is right-handed and orthonormal, smooth in n on each branch, and
    the world axes for ``n = (0, 0, 1)``.  The one implementation of the basis: used by
    :func:`contact_frame` and by the contact kinematics (:mod:`phmassage.contact.kinematics`).

    >>> b = tangent_basis(0.0, 1.0, 0.0)
    >>> [c + 0.0 for c in b.x], [c + 0.0 for c in b.y]
    ([1.0, 0.0, 0.0], [0.0, 0.0, -1.0])
    """
    sign = 1.0 if nz > -0.5 else -1.0
    a = -1.0 / (sign + nz)
    b = nx * ny * a
    # the constructor (not tuple.__new__): numba compiles it in the contact interface's kernel
    return TangentBasis((1.0 + sign * nx * nx * a, sign * b, -sign * nx), (b, sign + ny * ny * a, -ny))


def _contact_frame(point, n, out=None):
    """Unchecked: `n` a unit 3-vector. Writes into `out` (4×4) when given."""
    T = np.eye(4) if out is None else out
    nx, ny, nz = float(n[0]), float(n[1]), float(n[2])
    (T[0, 0], T[1, 0], T[2, 0]), (T[0, 1], T[1, 1], T[2, 1]) = tangent_basis(nx, ny, nz)
    T[0, 2], T[1, 2], T[2, 2] = nx, ny, nz
    T[0, 3], T[1, 3], T[2, 3] = point[0], point[1], point[2]
    if out is not None:
        T[3, :3] = 0.0
        T[3, 3] = 1.0
    return T


# ----------------------------------------------------------------------------- SE(2) × ℝ


def se2r_matrix(g):
    """The 4×4 matrix of ``g = (x, y, z, φ) ∈ SE(2)×ℝ`` (docs/physics.md §6).

    Parameters
    ----------
    g : array_like, shape (4,)
        Coordinates ``(x, y, z, φ)``: m, m, m, rad.

    Returns
    -------
    G : ndarray, shape (4, 4)

    Examples
    --------
    >>> np.round(se2r_matrix([1.0, 2.0, 3.0, np.pi / 2]), 12).tolist()
    [[0.0, -1.0, 0.0, 1.0], [1.0, 0.0, 0.0, 2.0], [0.0, 0.0, 1.0, 3.0], [0.0, 0.0, 0.0, 1.0]]
    """
    return _se2r_matrix(as_vector("g", g, 4))


def _se2r_matrix(g):
    c, s = math.cos(g[3]), math.sin(g[3])
    return np.array([[c, -s, 0.0, g[0]], [s, c, 0.0, g[1]], [0.0, 0.0, 1.0, g[2]], [0.0, 0.0, 0.0, 1.0]])


def se2r_coordinates(G, tol: float = 1e-9):
    """Coordinates ``(x, y, z, φ)`` of a matrix of SE(2)×ℝ, φ in (−π, π] (inverse of :func:`se2r_matrix`).

    Parameters
    ----------
    G : array_like, shape (4, 4)
        A homogeneous transform whose rotation is about z.
    tol : float
        Tolerance of the structure checks.

    Raises
    ------
    ParameterError
        If `G` is not a pose or its rotation is not about the z axis.

    Examples
    --------
    >>> G = se2r_matrix([1.0, 2.0, 3.0, 0.5])
    >>> np.round(se2r_coordinates(G), 12).tolist()
    [1.0, 2.0, 3.0, 0.5]
    """
    G = as_pose("G", G, tol)
    if max(abs(G[2, 0]), abs(G[2, 1]), abs(G[0, 2]), abs(G[1, 2]), abs(G[2, 2] - 1.0)) > tol:
        raise ParameterError(
            f"`G` must be an element of SE(2)×ℝ (rotation about z only); got rotation\n{G[:3, :3]}."
        )
    return _se2r_coordinates(G)


def _se2r_coordinates(G):
    return np.array([G[0, 3], G[1, 3], G[2, 3], math.atan2(G[1, 0], G[0, 0])])


def se2r_hat(xi):
    """The 4×4 matrix ξ̂ of ``ξ = (v_x, v_y, v_z, ω_z)`` (the se(3) hat restricted to se(2)×ℝ).

    Examples
    --------
    >>> se2r_hat([1.0, 2.0, 3.0, 4.0]).tolist()
    [[0.0, -4.0, 0.0, 1.0], [4.0, 0.0, 0.0, 2.0], [0.0, 0.0, 0.0, 3.0], [0.0, 0.0, 0.0, 0.0]]
    """
    xi = as_vector("xi", xi, 4)
    return _se2r_hat(xi)


def _se2r_hat(xi):
    return np.array(
        [[0.0, -xi[3], 0.0, xi[0]], [xi[3], 0.0, 0.0, xi[1]], [0.0, 0.0, 0.0, xi[2]], [0.0, 0.0, 0.0, 0.0]]
    )


def se2r_adjoint(g):
    """Adjoint ``Ad_g`` of SE(2)×ℝ on ``ξ = (v_x, v_y, v_z, ω_z)`` (docs/physics.md §6).

    ``(Ad_g ξ)^ = G ξ̂ G⁻¹``; it is ``P Ad_G Pᵀ`` of the SE(3) adjoint.

    Parameters
    ----------
    g : array_like, shape (4,)
        Coordinates ``(x, y, z, φ)``.

    Returns
    -------
    Ad : ndarray, shape (4, 4)
        ``[[cos φ, −sin φ, 0, y], [sin φ, cos φ, 0, −x], [0, 0, 1, 0], [0, 0, 0, 1]]``, i.e. the
        block form ``[[R(φ), 0, (y, −x)ᵀ], [0, 1, 0], [0, 0, 1]]``.

    Examples
    --------
    >>> (se2r_adjoint([1.0, 2.0, 3.0, 0.0]) + 0.0).tolist()
    [[1.0, 0.0, 0.0, 2.0], [0.0, 1.0, 0.0, -1.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    """
    return _se2r_adjoint(as_vector("g", g, 4))


def _se2r_adjoint(g):
    c, s = math.cos(g[3]), math.sin(g[3])
    return np.array([[c, -s, 0.0, g[1]], [s, c, 0.0, -g[0]], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def se2r_right_rate(g, xi):
    """Coordinate rate ġ for the right-invariant kinematics ``Ġ = ξ̂ G`` (docs/physics.md §6).

    Parameters
    ----------
    g : array_like, shape (4,)
        ``(x, y, z, φ)``.
    xi : array_like, shape (4,)
        ``(v_x, v_y, v_z, ω_z)``, resolved in the contact frame (human side).

    Returns
    -------
    g_dot : ndarray, shape (4,)
        ``(v_x − ω_z y, v_y + ω_z x, v_z, ω_z)``.

    Examples
    --------
    >>> se2r_right_rate([1.0, 2.0, 0.0, 0.3], [0.1, 0.2, 0.3, 1.0]).tolist()
    [-1.9, 1.2, 0.3, 1.0]
    """
    return _se2r_right_rate(as_vector("g", g, 4), as_vector("xi", xi, 4))


def _se2r_right_rate(g, xi):
    return np.array([xi[0] - xi[3] * g[1], xi[1] + xi[3] * g[0], xi[2], xi[3]])


def se2r_left_rate(g, xi_b):
    """Coordinate rate ġ for the left-invariant kinematics ``Ġ = G ξ̂_b`` (docs/physics.md §6).

    Examples
    --------
    >>> np.round(se2r_left_rate([1.0, 2.0, 0.0, np.pi / 2], [1.0, 0.0, 0.5, 2.0]), 12).tolist()
    [0.0, 1.0, 0.5, 2.0]
    """
    return _se2r_left_fields(as_vector("g", g, 4)) @ as_vector("xi_b", xi_b, 4)


def se2r_body_velocity(g, xi):
    """Body velocity ``ξ_b = Ad_g⁻¹ ξ``, so that ``ξ̂ G = G ξ̂_b`` (docs/physics.md §6).

    Examples
    --------
    >>> np.round(se2r_body_velocity([1.0, 2.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]), 12).tolist()
    [-2.0, 1.0, 0.0, 1.0]
    """
    return _se2r_body_velocity(as_vector("g", g, 4), as_vector("xi", xi, 4))


def _se2r_body_velocity(g, xi):
    # Ad_g⁻¹ = Ad_{g⁻¹}: v_b = Rᵀ(v − ω (y, −x)), ω_b = ω.
    c, s = math.cos(g[3]), math.sin(g[3])
    ax = xi[0] - xi[3] * g[1]
    ay = xi[1] + xi[3] * g[0]
    return np.array([c * ax + s * ay, -s * ax + c * ay, xi[2], xi[3]])


def se2r_right_fields(g):
    """The right-invariant fields R̂_x, R̂_y, R̂_z, R̂_φ as columns, in coordinates (x, y, z, φ).

    ``ġ = se2r_right_fields(g) @ ξ`` for ``Ġ = ξ̂ G``; a spring's right wrench is
    ``w_R = se2r_right_fields(g).T @ dP`` (docs/physics.md §6).

    Examples
    --------
    >>> se2r_right_fields([1.0, 2.0, 3.0, 0.5]).tolist()
    [[1.0, 0.0, 0.0, -2.0], [0.0, 1.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    """
    return _se2r_right_fields(as_vector("g", g, 4))


def _se2r_right_fields(g):
    return np.array(
        [[1.0, 0.0, 0.0, -g[1]], [0.0, 1.0, 0.0, g[0]], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    )


def se2r_left_fields(g):
    """The left-invariant fields L̂_x, L̂_y, L̂_z, L̂_φ as columns, in coordinates (x, y, z, φ).

    ``ġ = se2r_left_fields(g) @ ξ_b`` for ``Ġ = G ξ̂_b``; ``left = right @ Ad_g``, hence
    ``w_L = Ad_gᵀ w_R`` (docs/physics.md §6).

    Examples
    --------
    >>> np.round(se2r_left_fields([1.0, 2.0, 3.0, np.pi / 2]), 12).tolist()
    [[0.0, -1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    """
    return _se2r_left_fields(as_vector("g", g, 4))


def _se2r_left_fields(g):
    c, s = math.cos(g[3]), math.sin(g[3])
    return np.array([[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
