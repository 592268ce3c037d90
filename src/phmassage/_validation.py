"""Turn user input into checked float arrays, with errors that name the argument.

Used at the boundary only (parameter records, builders, the start of ``simulate``);
inside the library inputs are assumed valid.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .errors import ParameterError

__all__ = [
    "as_vector",
    "as_matrix",
    "as_pose",
    "as_rotation",
    "as_diagonal",
    "require_positive",
    "require_nonnegative",
    "require_finite",
    "require_in_range",
    "require_spd",
    "require_psd",
    "require_choice",
]


def _shape_text(shape) -> str:
    return "(" + ", ".join(str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"


def as_vector(name: str, value, size: int | None = None) -> np.ndarray:
    """Return `value` as a finite 1-D float64 array, optionally of length `size`."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"`{name}` must be a vector of numbers; got {value!r}.") from exc
    if arr.ndim == 0 and size == 1:
        arr = arr.reshape(1)
    if arr.ndim != 1 or (size is not None and arr.shape[0] != size):
        want = f"shape ({size},)" if size is not None else "a 1-D shape"
        raise ParameterError(f"`{name}` must have {want}; got {_shape_text(arr.shape)}.")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"`{name}` must be finite; got {arr}.")
    return arr


def as_matrix(name: str, value, shape: tuple[int | None, int | None] | None = None) -> np.ndarray:
    """Return `value` as a finite 2-D float64 array, optionally of the given shape (None = any)."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"`{name}` must be a matrix of numbers; got {value!r}.") from exc
    ok = arr.ndim == 2
    if ok and shape is not None:
        ok = all(w is None or w == s for w, s in zip(shape, arr.shape))
    if not ok:
        want = _shape_text(tuple("n" if s is None else s for s in shape)) if shape else "a 2-D shape"
        raise ParameterError(f"`{name}` must have shape {want}; got {_shape_text(arr.shape)}.")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"`{name}` must be finite.")
    return arr


def as_diagonal(name: str, value, size: int) -> np.ndarray:
    """Accept a scalar, a length-`size` vector or a diagonal matrix; return the diagonal (size,)."""
    arr = np.array(value, dtype=float) if not isinstance(value, np.ndarray) else value.astype(float)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    elif arr.ndim == 2:
        arr = as_matrix(name, arr, (size, size))
        if np.any(np.abs(arr - np.diag(np.diag(arr))) > 0):
            raise ParameterError(f"`{name}` must be diagonal.")
        arr = np.diag(arr).copy()
    return as_vector(name, arr, size)


def as_rotation(name: str, value, tol: float = 1e-9) -> np.ndarray:
    """Return a 3x3 rotation matrix; refuse one that is not orthonormal with det +1."""
    R = as_matrix(name, value, (3, 3))
    err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if err > tol or np.linalg.det(R) < 0:
        raise ParameterError(
            f"`{name}` must be a rotation matrix (RᵀR = I, det R = +1); got max |RᵀR − I| = {err:.1e}, "
            f"det R = {np.linalg.det(R):.3f}."
        )
    return R


def as_pose(name: str, value, tol: float = 1e-9) -> np.ndarray:
    """Return a 4x4 homogeneous transform; check the rotation block and the last row."""
    T = as_matrix(name, value, (4, 4))
    R = T[:3, :3]
    err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if err > tol or np.linalg.det(R) < 0:
        raise ParameterError(
            f"`{name}` must be a homogeneous transform whose rotation block is orthonormal with det +1; "
            f"got max |RᵀR − I| = {err:.1e}, det R = {np.linalg.det(R):.3f}."
        )
    if np.max(np.abs(T[3] - np.array([0.0, 0.0, 0.0, 1.0]))) > tol:
        raise ParameterError(f"`{name}` must have last row (0, 0, 0, 1); got {T[3]}.")
    return T


def require_finite(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"`{name}` must be a number; got {value!r}.") from exc
    if not math.isfinite(v):
        raise ParameterError(f"`{name}` must be finite; got {value!r}.")
    return v


def require_positive(name: str, value) -> float | np.ndarray:
    """Scalar or array: every entry positive and finite."""
    if np.ndim(value) == 0:
        v = require_finite(name, value)
        if not v > 0:
            raise ParameterError(f"`{name}` must be positive and finite; got {value!r}.")
        return v
    arr = np.asarray(value, dtype=float)
    if not (np.all(np.isfinite(arr)) and np.all(arr > 0)):
        raise ParameterError(f"`{name}` must be positive and finite in every entry; got {arr}.")
    return arr


def require_nonnegative(name: str, value) -> float | np.ndarray:
    """Scalar or array: every entry non-negative and finite."""
    if np.ndim(value) == 0:
        v = require_finite(name, value)
        if not v >= 0:
            raise ParameterError(f"`{name}` must be non-negative and finite; got {value!r}.")
        return v
    arr = np.asarray(value, dtype=float)
    if not (np.all(np.isfinite(arr)) and np.all(arr >= 0)):
        raise ParameterError(f"`{name}` must be non-negative and finite in every entry; got {arr}.")
    return arr


def require_in_range(name: str, value, low: float, high: float, *, low_open=False, high_open=False) -> float:
    v = require_finite(name, value)
    ok_low = v > low if low_open else v >= low
    ok_high = v < high if high_open else v <= high
    if not (ok_low and ok_high):
        lb = "(" if low_open else "["
        hb = ")" if high_open else "]"
        raise ParameterError(f"`{name}` must lie in {lb}{low}, {high}{hb}; got {value!r}.")
    return v


def require_spd(name: str, value, size: int | None = None) -> np.ndarray:
    """Symmetric positive definite matrix (symmetry to 1e-12 relative)."""
    A = as_matrix(name, value, (size, size) if size else (None, None))
    if A.shape[0] != A.shape[1]:
        raise ParameterError(f"`{name}` must be square; got {_shape_text(A.shape)}.")
    scale = max(1.0, float(np.max(np.abs(A))))
    if np.max(np.abs(A - A.T)) > 1e-12 * scale:
        raise ParameterError(f"`{name}` must be symmetric.")
    w = np.linalg.eigvalsh(A)
    if not w[0] > 0:
        raise ParameterError(f"`{name}` must be positive definite; smallest eigenvalue {w[0]:.3e}.")
    return A


def require_psd(name: str, value, size: int | None = None) -> np.ndarray:
    """Symmetric positive semidefinite matrix."""
    A = as_matrix(name, value, (size, size) if size else (None, None))
    if A.shape[0] != A.shape[1]:
        raise ParameterError(f"`{name}` must be square; got {_shape_text(A.shape)}.")
    scale = max(1.0, float(np.max(np.abs(A))))
    if np.max(np.abs(A - A.T)) > 1e-12 * scale:
        raise ParameterError(f"`{name}` must be symmetric.")
    w = np.linalg.eigvalsh(A)
    if w[0] < -1e-12 * scale:
        raise ParameterError(f"`{name}` must be positive semidefinite; smallest eigenvalue {w[0]:.3e}.")
    return A


def require_choice(name: str, value, choices: Sequence[str]) -> str:
    if value not in choices:
        import difflib

        close = difflib.get_close_matches(str(value), list(choices), n=3)
        hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        raise ParameterError(
            f"`{name}` must be one of {', '.join(repr(c) for c in choices)}; got {value!r}.{hint}"
        )
    return value


def as_params(name: str, value, cls, *, default: bool = False):
    """`value` if it is a `cls` record; ``cls()`` for None when `default`; else ParameterError."""
    if value is None and default:
        return cls()
    if not isinstance(value, cls):
        article = "an" if cls.__name__[0] in "AEIOU" else "a"
        raise ParameterError(f"`{name}` must be {article} {cls.__name__}; got {type(value).__name__}.")
    return value
