"""Turn user input into checked float arrays, with errors that name the argument.

Used at the boundary only (parameter records, builders, the start of ``simulate``);
inside the library inputs are assumed valid.

Numbers are strict: a bool (``True`` is not 1.0 N·m/rad), a string (``"400"``), bytes or an
object that is not a real number are refused wherever a number or an array of numbers is
expected, with the argument's name; text is parsed by the caller that knows what it expects
(:mod:`phmassage.tasks.config`). Booleans are strict the other way: :func:`require_bool` takes
``True``/``False`` only.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numpy as np

from .errors import ParameterError

__all__ = [
    "as_array",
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
    "require_bool",
    "as_params",
]


def _shape_text(shape) -> str:
    return "(" + ", ".join(str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"


def _describe(value) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _leaves(value):
    if isinstance(value, list | tuple):
        for v in value:
            yield from _leaves(v)
    else:
        yield value


def _holds_bool(value) -> bool:
    return any(isinstance(v, bool | np.bool_) for v in _leaves(value))


def as_array(name: str, value, what: str = "a number or an array of numbers") -> np.ndarray:
    """`value` as a new float64 array of any shape; refuse bools, text and non-real entries.

    The one conversion of user numbers to arrays (every helper here goes through it). `what`
    completes the message: "`name` must be {what}; got ...". Finiteness is not checked.

    >>> as_array("K", [400, 200.0])
    array([400., 200.])
    >>> as_array("K", "400")
    Traceback (most recent call last):
    ...
    phmassage.errors.ParameterError: `K` must be a number or an array of numbers; got '400'.
    """
    if isinstance(value, np.ndarray) and value.dtype.kind in "fiu":
        return value.astype(float)
    if isinstance(value, str | bytes | bool | np.bool_):
        raise ParameterError(f"`{name}` must be {what}; got {_describe(value)}.")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise ParameterError(f"`{name}` must be {what}; got {_describe(value)}.") from exc
    kind = raw.dtype.kind
    if kind == "O" or (kind in "fiu" and not isinstance(value, np.ndarray) and _holds_bool(value)):
        # numpy promotes True to 1.0 beside floats: look at the entries themselves
        flat = raw.reshape(-1) if kind == "O" else list(_leaves(value))
        if not all(isinstance(v, numbers.Real) and not isinstance(v, bool | np.bool_) for v in flat):
            raise ParameterError(f"`{name}` must be {what}; got {_describe(value)}.")
    elif kind not in "fiu":  # b (bool), U/S (text), c (complex), M/m (dates), V (records)
        raise ParameterError(f"`{name}` must be {what}; got {_describe(value)}.")
    try:
        return raw.astype(float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ParameterError(f"`{name}` must be {what}; got {_describe(value)}.") from exc


def as_vector(name: str, value, size: int | None = None) -> np.ndarray:
    """Return `value` as a finite 1-D float64 array, optionally of length `size`.

    >>> as_vector("gains", [1, 2.5])
    array([1. , 2.5])
    >>> as_vector("gains", [True, 2.0])
    Traceback (most recent call last):
    ...
    phmassage.errors.ParameterError: `gains` must be a vector of numbers; got [True, 2.0].
    """
    arr = as_array(name, value, "a vector of numbers")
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
    arr = as_array(name, value, "a matrix of numbers")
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
    arr = as_array(name, value, "a number, a vector of numbers or a diagonal matrix")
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
    """`value` as a finite float; a bool, a string or a non-real object is refused.

    >>> require_finite("mass", 3)
    3.0
    >>> require_finite("mass", "3")
    Traceback (most recent call last):
    ...
    phmassage.errors.ParameterError: `mass` must be a number; got '3'.
    """
    if (
        isinstance(value, bool | np.bool_)
        or not isinstance(value, numbers.Real | np.ndarray)
        or (isinstance(value, np.ndarray) and (value.dtype.kind not in "fiu" or value.ndim))
    ):
        raise ParameterError(f"`{name}` must be a number; got {_describe(value)}.")
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"`{name}` must be a number; got {_describe(value)}.") from exc
    if not math.isfinite(v):
        raise ParameterError(f"`{name}` must be finite; got {value!r}.")
    return v


def require_positive(name: str, value, *, scalar: bool = False) -> float | np.ndarray:
    """Scalar or array: every entry positive and finite; with `scalar`, one real number only.

    Pass ``scalar=True`` where a number is meant (a mass, a stiffness): an array, even of one
    entry, is refused there instead of flowing into the component's matrices.

    >>> require_positive("m", [2.0])
    array([2.])
    >>> require_positive("m", [2.0], scalar=True)
    Traceback (most recent call last):
    ...
    phmassage.errors.ParameterError: `m` must be a number; got [2.0].
    """
    if scalar or np.ndim(value) == 0:
        v = require_finite(name, value)
        if not v > 0:
            raise ParameterError(f"`{name}` must be positive and finite; got {value!r}.")
        return v
    arr = as_array(name, value, "positive numbers")
    if not (np.all(np.isfinite(arr)) and np.all(arr > 0)):
        raise ParameterError(f"`{name}` must be positive and finite in every entry; got {arr}.")
    return arr


def require_nonnegative(name: str, value, *, scalar: bool = False) -> float | np.ndarray:
    """Scalar or array: every entry non-negative and finite; with `scalar`, one real number only."""
    if scalar or np.ndim(value) == 0:
        v = require_finite(name, value)
        if not v >= 0:
            raise ParameterError(f"`{name}` must be non-negative and finite; got {value!r}.")
        return v
    arr = as_array(name, value, "non-negative numbers")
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


def _symmetric_spectrum(name: str, value, size: int | None):
    """``(A, eigenvalues ascending, scale)`` of a square matrix symmetric to 1e-12 relative."""
    A = as_matrix(name, value, (size, size) if size else (None, None))
    if A.shape[0] != A.shape[1]:
        raise ParameterError(f"`{name}` must be square; got {_shape_text(A.shape)}.")
    scale = max(1.0, float(np.max(np.abs(A))))
    if np.max(np.abs(A - A.T)) > 1e-12 * scale:
        raise ParameterError(f"`{name}` must be symmetric.")
    return A, np.linalg.eigvalsh(A), scale


def require_spd(name: str, value, size: int | None = None) -> np.ndarray:
    """Symmetric positive definite matrix (symmetry to 1e-12 relative)."""
    A, w, _ = _symmetric_spectrum(name, value, size)
    if not w[0] > 0:
        raise ParameterError(f"`{name}` must be positive definite; smallest eigenvalue {w[0]:.3e}.")
    return A


def require_psd(name: str, value, size: int | None = None) -> np.ndarray:
    """Symmetric positive semidefinite matrix (eigenvalues ≥ −1e-12 relative)."""
    A, w, scale = _symmetric_spectrum(name, value, size)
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


def require_bool(name: str, value) -> bool:
    """`value` if it is ``True`` or ``False`` (a numpy bool too); anything else, text included, is refused.

    >>> require_bool("compensate", "disabled")
    Traceback (most recent call last):
    ...
    phmassage.errors.ParameterError: `compensate` must be true or false; got 'disabled'.
    """
    if not isinstance(value, bool | np.bool_):
        raise ParameterError(f"`{name}` must be true or false; got {_describe(value)}.")
    return bool(value)


def as_params(name: str, value, cls, *, default: bool = False):
    """`value` if it is a `cls` record; ``cls()`` for None when `default`; else ParameterError."""
    if value is None and default:
        return cls()
    if not isinstance(value, cls):
        article = "an" if cls.__name__[0] in "AEIOU" else "a"
        raise ParameterError(f"`{name}` must be {article} {cls.__name__}; got {type(value).__name__}.")
    return value


def require_finite_entries(name: str, value, entry_names=()) -> np.ndarray:
    """`value` as a float array (a state, or rows of states) whose entries are all finite.

    The first non-finite entry is named by `entry_names` (the names along the last axis, e.g. a
    network's ``layout.entry_names()``), with its row for rows of states.

    >>> require_finite_entries("x0", [0.1, np.nan], ("m.q", "m.p"))
    Traceback (most recent call last):
    ...
    phmassage.errors.ParameterError: `x0` must be finite; entry `m.p` is nan.
    >>> require_finite_entries("x", [[0.0, 1.0], [np.inf, 0.0]])
    Traceback (most recent call last):
    ...
    phmassage.errors.ParameterError: `x` must be finite; row 1, entry 0 is inf.
    """
    arr = np.asarray(value, dtype=float)
    if np.all(np.isfinite(arr)):
        return arr
    index = np.unravel_index(int(np.flatnonzero(~np.isfinite(arr))[0]), arr.shape)
    col = int(index[-1]) if arr.ndim else 0
    names = list(entry_names)
    what = f"entry `{names[col]}`" if col < len(names) else f"entry {col}"
    if arr.ndim > 1:
        what = f"row {', '.join(str(int(i)) for i in index[:-1])}, {what}"
    raise ParameterError(f"`{name}` must be finite; {what} is {arr[index]}.")
