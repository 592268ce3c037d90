"""The rotation group SO(3): hat, vee, exponential, logarithm, Jacobians (docs/physics.md §1).

``ω̂ x = ω × x``. The exponential is Rodrigues' formula with Taylor series below a small angle;
the logarithm takes the angle from ``atan2(|sin θ u|, cos θ)`` and, near θ = π, the axis from
the symmetric part of R, so it stays accurate at both ends of [0, π].

Public functions validate their arguments (``ParameterError`` naming the argument); the
underscored twins (``_exp3`` …) skip the checks for inner loops and assume float arrays of
the right shape.
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import as_matrix, as_rotation, as_vector

__all__ = [
    "hat3",
    "vee3",
    "exp3",
    "log3",
    "left_jacobian3",
    "right_jacobian3",
    "right_jacobian3_inverse",
]

# Below this angle the coefficient functions use their Taylor series; the first omitted term
# is then below 1e-17 relative (θ⁶/362880 at θ = 1e-2).
_SMALL_ANGLE = 1e-2
# Above this angle (cos θ < −0.9) log3 takes the axis from the symmetric part of R.
_NEAR_PI_COS = -0.9


def hat3(omega):
    """The skew matrix ω̂ with ``ω̂ x = ω × x``.

    Parameters
    ----------
    omega : array_like, shape (3,)

    Returns
    -------
    ndarray, shape (3, 3)

    Examples
    --------
    >>> hat3([1.0, 2.0, 3.0]).tolist()
    [[0.0, -3.0, 2.0], [3.0, 0.0, -1.0], [-2.0, 1.0, 0.0]]
    """
    return _hat3(as_vector("omega", omega, 3))


def _hat3(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def vee3(omega_hat):
    """The vector ω of a skew matrix ω̂ (inverse of :func:`hat3`).

    Only the skew part ``(ω̂ − ω̂ᵀ)/2`` is read, so ``vee3(hat3(ω)) == ω`` exactly.

    Parameters
    ----------
    omega_hat : array_like, shape (3, 3)

    Returns
    -------
    ndarray, shape (3,)

    Examples
    --------
    >>> vee3([[0.0, -3.0, 2.0], [3.0, 0.0, -1.0], [-2.0, 1.0, 0.0]]).tolist()
    [1.0, 2.0, 3.0]
    """
    return _vee3(as_matrix("omega_hat", omega_hat, (3, 3)))


def _vee3(W):
    return np.array([0.5 * (W[2, 1] - W[1, 2]), 0.5 * (W[0, 2] - W[2, 0]), 0.5 * (W[1, 0] - W[0, 1])])


def _coefficients(theta):
    """A = sin θ/θ, B = (1 − cos θ)/θ², C = (θ − sin θ)/θ³, accurate for all θ ≥ 0."""
    if theta < _SMALL_ANGLE:
        t2 = theta * theta
        a = 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0))
        b = 0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0))
        c = 1.0 / 6.0 - t2 / 120.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0))
        return a, b, c
    s = math.sin(theta)
    h = math.sin(0.5 * theta)
    return s / theta, 2.0 * h * h / (theta * theta), (theta - s) / theta**3


def exp3(omega):
    """Rotation ``exp(ω̂)`` by Rodrigues' formula ``I + A ω̂ + B ω̂²`` (docs/physics.md §1).

    Parameters
    ----------
    omega : array_like, shape (3,)
        Rotation vector θu, rad.

    Returns
    -------
    R : ndarray, shape (3, 3)

    Notes
    -----
    ``A = sin θ/θ``, ``B = (1 − cos θ)/θ²``; below θ = 1e-2 both are Taylor series.

    Examples
    --------
    A quarter turn about z:

    >>> np.round(exp3([0.0, 0.0, np.pi / 2]), 12).tolist()
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    """
    return _exp3(as_vector("omega", omega, 3))


def _identity_plus(W, a, b):
    """``I + a Ŵ + b Ŵ²``: the closed form shared by exp3 and the SO(3) Jacobians."""
    return np.eye(3) + a * W + b * (W @ W)


def _exp3(w):
    a, b, _ = _coefficients(math.sqrt(float(w @ w)))
    return _identity_plus(_hat3(w), a, b)


def log3(R):
    """Rotation vector ω = θu with ``exp3(ω) = R`` and θ ∈ [0, π].

    Parameters
    ----------
    R : array_like, shape (3, 3)
        Rotation matrix (orthonormal to 1e-9, det +1).

    Returns
    -------
    omega : ndarray, shape (3,)
        At θ = π both ±πu are logarithms; the one returned is determined by the largest
        diagonal entry of R.

    Raises
    ------
    ParameterError
        If `R` is not a rotation matrix.

    Notes
    -----
    ``θ = atan2(|s|, c)`` with ``s = vee(R − Rᵀ)/2 = sin θ u`` and ``c = (tr R − 1)/2``. For
    ``c ≥ −0.9``: ``ω = (θ / sin θ) s`` (Taylor series for small θ). Otherwise the axis comes from
    ``uuᵀ = (R + Rᵀ − 2cI) / (2(1 − c))``, its sign from s.

    Examples
    --------
    >>> R = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    >>> np.round(log3(R) / np.pi, 12).tolist()
    [0.0, 0.0, 0.5]
    >>> np.round(log3(np.diag([1.0, -1.0, -1.0])) / np.pi, 12).tolist()
    [1.0, 0.0, 0.0]
    """
    return _log3(as_rotation("R", R))


def _log3(R):
    s = _vee3(R)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    c = min(1.0, max(-1.0, c))
    sin_theta = math.sqrt(float(s @ s))
    theta = math.atan2(sin_theta, c)
    if c >= _NEAR_PI_COS:
        if theta < _SMALL_ANGLE:
            t2 = theta * theta
            k = 1.0 + t2 / 6.0 * (1.0 + t2 * (7.0 / 60.0 + t2 * 31.0 / 2520.0))  # θ / sin θ
        else:
            k = theta / sin_theta
        return k * s
    B = (R + R.T) * 0.5
    B[0, 0] -= c
    B[1, 1] -= c
    B[2, 2] -= c
    B /= 1.0 - c  # = u uᵀ
    i = int(np.argmax(np.diag(B)))
    u = B[i] / math.sqrt(B[i, i])
    u /= math.sqrt(float(u @ u))
    if float(u @ s) < 0.0:
        u = -u
    return theta * u


def left_jacobian3(omega):
    """Left Jacobian ``J_l(ω) = I + B ω̂ + C ω̂²`` of SO(3).

    ``B = (1 − cos θ)/θ²``, ``C = (θ − sin θ)/θ³``. ``exp3(ω + δ) ≈ exp3(J_l(ω) δ) exp3(ω)``; it is
    also the translation factor of :func:`~phmassage.lie.se3.exp6`.

    Examples
    --------
    >>> np.round(left_jacobian3([0.0, 0.0, np.pi]) * np.pi, 12).tolist()
    [[0.0, -2.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 3.14159265359]]
    """
    return _left_jacobian3(as_vector("omega", omega, 3))


def _left_jacobian3(w):
    _, b, c = _coefficients(math.sqrt(float(w @ w)))
    return _identity_plus(_hat3(w), b, c)


def right_jacobian3(omega):
    """Right Jacobian ``J_r(ω) = J_l(−ω) = I − B ω̂ + C ω̂²`` of SO(3).

    ``exp3(ω + δ) ≈ exp3(ω) exp3(J_r(ω) δ)``: the body angular velocity is ``J_r(ω) ω̇``.

    Examples
    --------
    >>> np.round(right_jacobian3([0.0, 0.0, 0.0]), 12).tolist()
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    """
    return _left_jacobian3(-as_vector("omega", omega, 3))


def _inverse_coefficient(theta):
    """D = 1/θ² − (1 + cos θ)/(2θ sin θ) = 1/θ² − cot(θ/2)/(2θ); finite on [0, 2π)."""
    if theta < _SMALL_ANGLE:
        t2 = theta * theta
        return 1.0 / 12.0 + t2 * (1.0 / 720.0 + t2 * (1.0 / 30240.0 + t2 / 1209600.0))
    return 1.0 / (theta * theta) - 0.5 / (theta * math.tan(0.5 * theta))


def right_jacobian3_inverse(omega):
    """Inverse of the right Jacobian: ``J_r⁻¹(ω) = I + ½ω̂ + D ω̂²``, ``D = 1/θ² − (1 + cos θ)/(2θ sin θ)``.

    Defined for θ < 2π. ``ω̇ = J_r⁻¹(ω) ω_body`` for ``R = exp3(ω)``.

    Examples
    --------
    >>> w = np.array([0.3, -0.2, 0.5])
    >>> bool(np.allclose(right_jacobian3_inverse(w) @ right_jacobian3(w), np.eye(3), atol=1e-14))
    True
    """
    return _right_jacobian3_inverse(as_vector("omega", omega, 3))


def _right_jacobian3_inverse(w):
    return _identity_plus(_hat3(w), 0.5, _inverse_coefficient(math.sqrt(float(w @ w))))


def _left_jacobian3_inverse(w):
    return _right_jacobian3_inverse(-w)
