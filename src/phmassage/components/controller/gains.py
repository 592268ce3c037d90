"""Controller gains from user input: joint diagonals, cartesian matrices, K_q(s) (docs/physics.md §3.3, §3.4).

:class:`JointStiffness` is the link stiffness K_q of the joint variants: a constant diagonal, or
a reference ``K_q(s)`` (evaluated at the same time s as the setpoint) whose range is known
exactly (a held :class:`~phmassage.components.references.SampledReference`) or given as
``stiffness_bounds``; the contraction bound of docs/physics.md §3.2 is checked with its upper bound.

>>> JointStiffness.parse([150, 150, 80, 80], None, 4, "A").at(0.3)[0]  # constant: K_q at any s
array([150., 150.,  80.,  80.])
"""

from __future__ import annotations

import numpy as np

from ..._validation import as_diagonal, as_matrix, as_vector, require_positive, require_psd, require_spd
from ...errors import ParameterError, SimulationError
from ..references import AbstractReference, ConstantReference, SampledReference, as_reference

__all__ = ["JointStiffness", "cartesian_matrix", "param_diagonal", "vector_pair"]


def param_diagonal(value, n: int | None = None) -> np.ndarray:
    """The diagonal (n,) of an arm parameter given as a scalar, a vector or a diagonal matrix."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 2:
        arr = np.diag(arr).copy()
    elif arr.ndim == 0:
        arr = np.full(n if n is not None else 1, float(arr))
    return arr


def vector_pair(name: str, value, n: int, what: str = "(lo, hi)") -> tuple[np.ndarray, np.ndarray]:
    """Two vectors (n,) from a pair of scalars or vectors (`what` describes it in the error).

    >>> vector_pair("joint_range", (-1.0, [1.0, 2.0]), 2)
    (array([-1., -1.]), array([1., 2.]))
    """
    try:
        lo_raw, hi_raw = value
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"`{name}` must be a pair {what}; got {value!r}.") from exc
    lo = as_vector(f"{name}[0]", np.broadcast_to(np.asarray(lo_raw, dtype=float), (n,)), n)
    hi = as_vector(f"{name}[1]", np.broadcast_to(np.asarray(hi_raw, dtype=float), (n,)), n)
    return lo, hi


def cartesian_matrix(name: str, value, *, definite: bool) -> np.ndarray:
    """A (3, 3) gain from a scalar, a diagonal (3,) or a matrix: SPD (`definite`) or PSD."""
    arr = np.asarray(value, dtype=float) if not isinstance(value, np.ndarray) else value.astype(float)
    if arr.ndim == 0:
        arr = np.eye(3) * float(arr)
    elif arr.ndim == 1:
        arr = np.diag(as_vector(name, arr, 3))
    arr = as_matrix(name, arr, (3, 3))
    return require_spd(name, arr) if definite else require_psd(name, arr)


def _is_reference(stiffness) -> bool:
    return (
        isinstance(stiffness, AbstractReference)
        or callable(stiffness)
        or (isinstance(stiffness, tuple) and len(stiffness) == 2 and all(callable(v) for v in stiffness))
    )


def _read_only(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


class JointStiffness:
    """The link stiffness K_q (diagonal) of a joint variant: constant or a reference K_q(s).

    Attributes
    ----------
    constant : ndarray (n,)
        K_q, or K_q(0) of a reference (the constant of the public q̄ helpers), N·m/rad.
    reference : AbstractReference or None
        K_q(s) when time-varying.
    bounds : (ndarray, ndarray) or None
        ``(lo, hi)`` of a time-varying K_q: exact for a held SampledReference, else the
        `stiffness_bounds` given, checked at run time.
    upper : ndarray (n,)
        Elementwise upper bound of K_q (the contraction check).
    """

    def __init__(self, constant, reference=None, bounds=None):
        self.constant = _read_only(constant)
        self.reference = reference
        self.bounds = bounds
        self.upper = self.constant if bounds is None else bounds[1]

    @property
    def is_varying(self) -> bool:
        return self.reference is not None

    @classmethod
    def parse(cls, stiffness, bounds, n: int, variant: str, *, varying: bool = True) -> JointStiffness:
        """From the `stiffness` and `stiffness_bounds` arguments of the controller.

        A reference (an AbstractReference or a ``(value, derivative)`` pair) gives a
        time-varying diagonal K_q(s) when the outer loop accepts one (`varying`; `variant` names
        it in the error); a ConstantReference is the constant path.  Its range is that of a held
        SampledReference (exact) or `bounds`; it must be positive.
        """
        if not _is_reference(stiffness) or (isinstance(stiffness, ConstantReference) and bounds is None):
            if bounds is not None:
                raise ParameterError(
                    "`stiffness_bounds` applies only to a time-varying `stiffness` K_q(t) (a reference)."
                )
            if isinstance(stiffness, AbstractReference):  # a ConstantReference
                stiffness = stiffness.value(0.0)
            return cls(require_positive("stiffness", as_diagonal("stiffness", stiffness, n)))
        if not varying:
            raise ParameterError(
                f"`stiffness` as a time-varying reference K_q(t) is supported by variants 'A' and 'B' only; "
                f"got variant {variant!r} (variant C is not passive, the cartesian one has K_x)."
            )
        ref = as_reference("stiffness", stiffness, n)
        lo, hi = cls._range(ref, bounds, n)
        if not np.all(lo > 0):
            raise ParameterError(
                f"`stiffness` reference K_q(t) must be positive; its minimum is "
                f"{np.asarray(lo).tolist()} N·m/rad."
            )
        return cls(ref.value(0.0), ref, (_read_only(lo), _read_only(hi)))

    @staticmethod
    def _range(ref, bounds, n):
        exact = ref.value_range() if isinstance(ref, SampledReference) else None
        if bounds is None:
            if exact is None:
                raise ParameterError(
                    "`stiffness` is a time-varying reference whose range is not known: pass "
                    "`stiffness_bounds=(lo, hi)` (N·m/rad), checked at run time, or a SampledReference with "
                    "extrapolate='hold' (its range is computed exactly)."
                )
            return exact
        lo, hi = vector_pair("stiffness_bounds", bounds, n)
        if not (np.all(lo > 0) and np.all(lo <= hi)):
            raise ParameterError(
                f"`stiffness_bounds` of the `stiffness` reference must satisfy 0 < lo ≤ hi; "
                f"got {lo} and {hi}."
            )
        if exact is None:
            checks = [(ref.value(0.0), "K_q(0)")]
        else:
            checks = [(exact[0], "min K_q"), (exact[1], "max K_q")]
        for v, what in checks:
            if not (np.all(v >= lo) and np.all(v <= hi)):
                raise ParameterError(
                    f"`stiffness` reference leaves its `stiffness_bounds` [{lo.tolist()}, {hi.tolist()}]: "
                    f"{what} = {np.asarray(v).tolist()} N·m/rad."
                )
        return lo, hi

    def at(self, s: float):
        """``(K_q(s), dK_q/ds)``; ``(K_q, None)`` when constant.

        Raises
        ------
        SimulationError
            If a time-varying K_q(s) leaves its bounds (by more than 1e-12 relative).
        """
        if self.reference is None:
            return self.constant, None
        kq, kq_s = self.reference.value_and_derivative(s)
        kq = np.asarray(kq, dtype=float)
        kq_s = np.asarray(kq_s, dtype=float)
        lo, hi = self.bounds
        slack = 1e-12 * hi
        if not (np.all(kq >= lo - slack) and np.all(kq <= hi + slack)):
            raise SimulationError(
                f"`stiffness` reference K_q(s = {s:g}) = {kq.tolist()} N·m/rad left its bounds "
                f"[{lo.tolist()}, {hi.tolist()}] (the contraction bound of docs/physics.md §3.2 was checked "
                f"on them).",
                hint="widen `stiffness_bounds`, or keep the stiffness reference inside them.",
            )
        return kq, kq_s
