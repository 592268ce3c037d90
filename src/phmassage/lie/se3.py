"""The rigid-motion group SE(3), linear-first (docs/physics.md §1, docs/conventions.md).

Twists ``V = (v, ω)``, ``V̂ = [[ω̂, v], [0, 0]]``; wrenches ``W = (f, τ)``;
``Ad_T = [[R, p̂R], [0, R]]`` so that ``V_a = Ad_{T_ab} V_b`` and ``W_b = Ad_{T_ab}ᵀ W_a``.
These agree with Pinocchio: ``pin.exp6``, ``pin.log6``, ``pin.SE3(T).action``, ``pin.Motion(V).action``.

Public functions validate their arguments (``ParameterError`` naming the argument); the
underscored twins (``_exp6`` …) skip the checks for inner loops and assume float arrays of
the right shape (poses with an orthonormal rotation block).
"""

from __future__ import annotations

import numpy as np

from .._validation import as_matrix, as_pose, as_vector
from .so3 import _exp3, _hat3, _left_jacobian3, _left_jacobian3_inverse, _log3, _vee3

__all__ = ["hat6", "vee6", "exp6", "log6", "inverse", "adjoint", "coadjoint", "ad", "coad"]


def hat6(V):
    """The 4×4 matrix ``V̂ = [[ω̂, v], [0, 0]]`` of a twist ``V = (v, ω)``.

    Parameters
    ----------
    V : array_like, shape (6,)
        Twist, linear first: (m/s, rad/s).

    Returns
    -------
    ndarray, shape (4, 4)

    Examples
    --------
    >>> (hat6([1.0, 2.0, 3.0, 0.0, 0.0, 1.0]) + 0.0).tolist()
    [[0.0, -1.0, 0.0, 1.0], [1.0, 0.0, 0.0, 2.0], [0.0, 0.0, 0.0, 3.0], [0.0, 0.0, 0.0, 0.0]]
    """
    return _hat6(as_vector("V", V, 6))


def _hat6(V):
    X = np.zeros((4, 4))
    X[:3, :3] = _hat3(V[3:])
    X[:3, 3] = V[:3]
    return X


def vee6(V_hat):
    """The twist ``(v, ω)`` of a 4×4 matrix of se(3) (inverse of :func:`hat6`).

    Only the skew part of the upper-left block is read.

    Examples
    --------
    >>> vee6(hat6([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])).tolist()
    [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    """
    return _vee6(as_matrix("V_hat", V_hat, (4, 4)))


def _vee6(X):
    V = np.empty(6)
    V[:3] = X[:3, 3]
    V[3:] = _vee3(X)
    return V


def exp6(V):
    """The pose ``exp(V̂)`` of a twist ``V = (v, ω)`` (docs/physics.md §1).

    Parameters
    ----------
    V : array_like, shape (6,)

    Returns
    -------
    T : ndarray, shape (4, 4)
        ``[[exp3(ω), J_l(ω) v], [0, 1]]`` with the left Jacobian of SO(3).

    Notes
    -----
    ``J_l(ω) = I + (1 − cos θ)/θ² ω̂ + (θ − sin θ)/θ³ ω̂²``, Taylor series for small θ, so a
    pure translation gives ``[[I, v], [0, 1]]`` exactly.

    Examples
    --------
    A screw of pitch 1/π (one unit along z per half turn):

    >>> T = exp6([0.0, 0.0, 1.0, 0.0, 0.0, np.pi])
    >>> (np.round(T, 12) + 0.0).tolist()
    [[-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0], [0.0, 0.0, 0.0, 1.0]]

    A half turn about z applied to a body at x = 1 (velocity v = −ω × (1, 0, 0)):

    >>> T = exp6([0.0, -np.pi, 0.0, 0.0, 0.0, np.pi])
    >>> (np.round(T[:3, 3], 12) + 0.0).tolist()
    [2.0, 0.0, 0.0]
    """
    return _exp6(as_vector("V", V, 6))


def _exp6(V):
    w = V[3:]
    T = np.eye(4)
    T[:3, :3] = _exp3(w)
    T[:3, 3] = _left_jacobian3(w) @ V[:3]
    return T


def log6(T):
    """The twist ``V = (v, ω)`` with ``exp6(V) = T`` and rotation angle in [0, π].

    Parameters
    ----------
    T : array_like, shape (4, 4)
        Homogeneous transform.

    Returns
    -------
    V : ndarray, shape (6,)
        ``ω = log3(R)``, ``v = J_l(ω)⁻¹ p``.

    Raises
    ------
    ParameterError
        If `T` is not a homogeneous transform with a rotation block.

    Examples
    --------
    >>> T = [[1.0, 0.0, 0.0, 1.0], [0.0, 0.0, -1.0, 2.0], [0.0, 1.0, 0.0, 3.0], [0.0, 0.0, 0.0, 1.0]]
    >>> V = log6(T)
    >>> np.round(V[3:] / np.pi, 12).tolist()
    [0.5, 0.0, 0.0]
    >>> bool(np.allclose(exp6(V), T, atol=1e-14))
    True
    """
    return _log6(as_pose("T", T))


def _log6(T):
    w = _log3(T[:3, :3])
    V = np.empty(6)
    V[:3] = _left_jacobian3_inverse(w) @ T[:3, 3]
    V[3:] = w
    return V


def inverse(T):
    """The inverse pose ``T⁻¹ = [[Rᵀ, −Rᵀp], [0, 1]]`` (``T_ba`` from ``T_ab``).

    Examples
    --------
    >>> T = [[0.0, -1.0, 0.0, 1.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    >>> (inverse(T) + 0.0).tolist()
    [[0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    """
    return _inverse(as_pose("T", T))


def _inverse(T):
    Ti = np.eye(4)
    Rt = T[:3, :3].T
    Ti[:3, :3] = Rt
    Ti[:3, 3] = -(Rt @ T[:3, 3])
    return Ti


def adjoint(T):
    """The adjoint ``Ad_T = [[R, p̂R], [0, R]]`` (6×6): ``V_a = adjoint(T_ab) @ V_b`` (docs/physics.md §1).

    Parameters
    ----------
    T : array_like, shape (4, 4)
        ``T_ab``, the pose of frame b in frame a.

    Returns
    -------
    ndarray, shape (6, 6)
        Acts on twists ``(v, ω)``; its transpose maps wrenches back, ``W_b = Ad_{T_ab}ᵀ W_a``.
        Equals ``pin.SE3(T).action``.

    Raises
    ------
    ParameterError
        If `T` is not a homogeneous transform with a rotation block.

    Examples
    --------
    Frame b one metre along x of a: a pure rotation about z_b seen from a adds the velocity
    ``p × ω = (0, −1, 0)`` of a's origin:

    >>> T_ab = np.eye(4); T_ab[0, 3] = 1.0
    >>> (adjoint(T_ab) @ [0.0, 0.0, 0.0, 0.0, 0.0, 1.0] + 0.0).tolist()
    [0.0, -1.0, 0.0, 0.0, 0.0, 1.0]
    """
    return _adjoint(as_pose("T", T))


def _adjoint(T, out=None):
    A = np.zeros((6, 6)) if out is None else out
    R = T[:3, :3]
    A[:3, :3] = R
    A[3:, 3:] = R
    A[:3, 3:] = _hat3(T[:3, 3]) @ R
    if out is not None:
        A[3:, :3] = 0.0
    return A


def coadjoint(T):
    """The transpose ``Ad_Tᵀ``: wrenches ``W_b = coadjoint(T_ab) @ W_a`` (docs/physics.md §1).

    With it the power is frame independent: ``(coadjoint(T_ab) @ W_a) · V_b = W_a · (adjoint(T_ab) @ V_b)``.

    Examples
    --------
    A force (0, 1, 0) at a's origin, seen from b one metre along x of a, with the moment about b:

    >>> T_ab = np.eye(4); T_ab[0, 3] = 1.0
    >>> (coadjoint(T_ab) @ [0.0, 1.0, 0.0, 0.0, 0.0, 0.0] + 0.0).tolist()
    [0.0, 1.0, 0.0, 0.0, 0.0, -1.0]
    """
    return _adjoint(as_pose("T", T)).T


def ad(V):
    """The small adjoint ``ad_V = [[ω̂, v̂], [0, ω̂]]`` (6×6): ``ad_V V' = [V, V']`` (Lie bracket).

    Equals ``pin.Motion(V).action``; ``ad_V V' = V × V'`` (Pinocchio's ``Motion.cross``).

    Examples
    --------
    >>> (ad([1.0, 0.0, 0.0, 0.0, 0.0, 1.0]) @ [0.0, 1.0, 0.0, 0.0, 0.0, 0.0] + 0.0).tolist()
    [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    """
    return _ad(as_vector("V", V, 6))


def _ad(V):
    A = np.zeros((6, 6))
    W = _hat3(V[3:])
    A[:3, :3] = W
    A[3:, 3:] = W
    A[:3, 3:] = _hat3(V[:3])
    return A


def coad(V):
    """``ad_Vᵀ``, the dual action on wrenches (``−ad_Vᵀ W`` is Pinocchio's ``Motion.cross(Force)``).

    Examples
    --------
    >>> (coad([0.0, 0.0, 0.0, 0.0, 0.0, 1.0]) @ [1.0, 0.0, 0.0, 0.0, 0.0, 0.0] + 0.0).tolist()
    [0.0, -1.0, 0.0, 0.0, 0.0, 0.0]
    """
    return _ad(as_vector("V", V, 6)).T
