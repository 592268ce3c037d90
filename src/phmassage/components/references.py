"""Setpoint references q_d(t) and x_d(t) for the impedance controller (docs/physics.md §3.3, §3.4).

A reference is a value ``r(t)`` of fixed size together with its time derivative ``ṙ(t)``: the
controller needs both, the value for its potential and the derivative for the setpoint power
``∂H_c/∂t`` (docs/physics.md §3.3, e.g. ``−(q̄ − q_d)ᵀK_q q̇_d`` for variant A).  Three concrete
references:

* :class:`ConstantReference` — a fixed setpoint, ``ṙ = 0``;
* :class:`FunctionReference` — a user callable ``r(t)`` with its derivative ``ṙ(t)``;
* :class:`SampledReference` — samples ``(t_k, r_k)`` interpolated by a cubic spline, whose
  derivative is the spline's derivative (exact for the interpolant).

:func:`as_reference` turns what a user passes (an array, a callable, a ``(value, derivative)``
pair or a reference) into one of these, checking the size.

References are parameters, constant for a run like a component's parameter record: immutable,
pure in ``t``, no state (so one reference can be shared between networks and threads).  The energy tank
(docs/physics.md §3.4) holds a setpoint by freezing the *reference time* at which it is evaluated,
not by changing the reference (see :class:`phmassage.components.controller.ImpedanceController`).
"""

from __future__ import annotations

import bisect
from abc import ABC, abstractmethod

import numpy as np

from .._validation import as_vector, require_choice, require_positive
from ..errors import ParameterError

__all__ = [
    "AbstractReference",
    "ConstantReference",
    "FunctionReference",
    "SampledReference",
    "as_reference",
]


class AbstractReference(ABC):
    """A setpoint ``r(t) ∈ ℝ^size`` with its time derivative (docs/physics.md §3.4).

    Subclasses define :attr:`size`, :meth:`value` and :meth:`derivative`; calling the
    reference is the same as :meth:`value`.
    """

    @property
    @abstractmethod
    def size(self) -> int:
        """Number of entries of ``r(t)``."""

    @abstractmethod
    def value(self, t: float) -> np.ndarray:
        """``r(t)``, shape (size,), in the unit of the setpoint (rad or m)."""

    @abstractmethod
    def derivative(self, t: float) -> np.ndarray:
        """``ṙ(t)``, shape (size,), unit per second."""

    @property
    def is_constant(self) -> bool:
        """True if ``ṙ ≡ 0`` (the controller then reports no setpoint power)."""
        return False

    def __call__(self, t: float) -> np.ndarray:
        return self.value(t)

    def value_and_derivative(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(r(t), ṙ(t))`` in one call (subclasses may share the work)."""
        return self.value(t), self.derivative(t)


class ConstantReference(AbstractReference):
    """A fixed setpoint.

    Parameters
    ----------
    value : array_like, shape (size,)
        The setpoint, rad (joint) or m (Cartesian head position).

    Examples
    --------
    >>> r = ConstantReference([0.1, -0.2])
    >>> r(3.0), r.derivative(3.0)
    (array([ 0.1, -0.2]), array([0., 0.]))
    """

    def __init__(self, value):
        self._value = as_vector("value", value)
        self._value.setflags(write=False)

    @property
    def size(self) -> int:
        return self._value.size

    @property
    def is_constant(self) -> bool:
        return True

    def value(self, t: float) -> np.ndarray:
        return self._value.copy()

    def derivative(self, t: float) -> np.ndarray:
        return np.zeros(self._value.size)

    def __repr__(self) -> str:
        return f"ConstantReference({self._value.tolist()})"


class FunctionReference(AbstractReference):
    """A setpoint given by a callable and its derivative.

    Parameters
    ----------
    value : callable
        ``value(t) -> array_like (size,)``.
    derivative : callable
        ``derivative(t) -> array_like (size,)``, the exact time derivative of `value`.  It is
        required: the setpoint power of docs/physics.md §3.3 is booked from it, and a numerical
        derivative would put its error straight into the energy ledger.
    size : int, optional
        Expected size; by default taken from ``value(0.0)``.

    Raises
    ------
    ParameterError
        If either callable is not callable, or `value` / `derivative` at ``t = 0`` do not have
        the size.

    Examples
    --------
    >>> import numpy as np
    >>> r = FunctionReference(lambda t: [np.sin(t)], lambda t: [np.cos(t)])
    >>> float(r(0.0)[0]), float(r.derivative(0.0)[0])
    (0.0, 1.0)
    """

    def __init__(self, value, derivative, *, size: int | None = None):
        if not callable(value):
            raise ParameterError(f"`value` must be callable t -> array; got {value!r}.")
        if not callable(derivative):
            raise ParameterError(
                f"`derivative` must be callable t -> array (the exact time derivative of `value`); "
                f"got {derivative!r}."
            )
        v0 = as_vector("value(0.0)", value(0.0), size)
        as_vector("derivative(0.0)", derivative(0.0), v0.size)
        self._f = value
        self._df = derivative
        self._size = v0.size

    @property
    def size(self) -> int:
        return self._size

    def value(self, t: float) -> np.ndarray:
        return np.asarray(self._f(t), dtype=float).reshape(self._size)

    def derivative(self, t: float) -> np.ndarray:
        return np.asarray(self._df(t), dtype=float).reshape(self._size)

    def __repr__(self) -> str:
        return f"FunctionReference(size={self._size})"


class SampledReference(AbstractReference):
    """A setpoint interpolated from samples by a cubic spline (scipy ``CubicSpline``).

    Parameters
    ----------
    t : array_like, shape (N,)
        Strictly increasing sample times, s (N ≥ 2).
    values : array_like, shape (N, size) or (N,)
        Samples, time-first: row k is ``r(t_k)`` (docs/conventions.md, "Arrays").
    bc_type : {"not-a-knot", "clamped", "natural", "periodic"}
        Spline end conditions; ``"clamped"`` gives zero velocity at both ends, so the held
        value outside the samples joins with a continuous derivative.
    extrapolate : {"hold", "spline"}
        Outside ``[t[0], t[-1]]``: ``"hold"`` (default) keeps the end value with zero
        derivative; ``"spline"`` continues the end polynomials.

    Notes
    -----
    The derivative is that of the interpolant, so ``value`` and ``derivative`` are exactly
    consistent and the setpoint power of docs/physics.md §3.3 integrates to the change of the
    potential.  With ``"hold"`` and a non-clamped spline the derivative jumps at the ends.

    Examples
    --------
    >>> r = SampledReference([0.0, 1.0, 2.0], [0.0, 1.0, 4.0])
    >>> float(r(1.5)[0]), float(r.derivative(1.5)[0])
    (2.25, 3.0)
    >>> float(r(5.0)[0]), float(r.derivative(5.0)[0])
    (4.0, 0.0)
    """

    def __init__(self, t, values, *, bc_type: str = "not-a-knot", extrapolate: str = "hold"):
        from scipy.interpolate import CubicSpline

        tt = as_vector("t", t)
        if tt.size < 2 or not np.all(np.diff(tt) > 0):
            raise ParameterError(f"`t` must hold at least 2 strictly increasing times; got {tt}.")
        vals = np.array(values, dtype=float)
        if vals.ndim == 1:
            vals = vals[:, None]
        if vals.ndim != 2 or vals.shape[0] != tt.size:
            raise ParameterError(
                f"`values` must have shape ({tt.size}, size) (time-first); got {vals.shape}."
            )
        if not np.all(np.isfinite(vals)):
            raise ParameterError("`values` must be finite.")
        require_choice("bc_type", bc_type, ("not-a-knot", "clamped", "natural", "periodic"))
        require_choice("extrapolate", extrapolate, ("hold", "spline"))
        if bc_type == "periodic" and not np.allclose(vals[0], vals[-1]):
            raise ParameterError("`values` must have equal first and last rows for bc_type='periodic'.")
        spline = CubicSpline(tt, vals, axis=0, bc_type=bc_type)
        # piecewise cubic in local form: v = ((c0 τ + c1) τ + c2) τ + c3 on [x_i, x_i+1), τ = t − x_i;
        # evaluated here directly (scipy's __call__ costs ~20 µs, too much for a right-hand side)
        self._breaks = np.asarray(spline.x, dtype=float)
        self._breaks_list = self._breaks.tolist()
        self._c = np.ascontiguousarray(np.moveaxis(np.asarray(spline.c, dtype=float), 1, 0))  # (N-1, 4, size)
        # value and derivative of piece i in one product (τ³, τ², τ, 1) · _cvd[i] (4, 2·size): the
        # value columns (c0, c1, c2, c3), the derivative columns (0, 3c0, 2c1, c2)
        c = self._c
        size = vals.shape[1]
        cvd = np.zeros((c.shape[0], 4, 2 * size))
        cvd[:, :, :size] = c
        cvd[:, 1, size:] = 3.0 * c[:, 0]
        cvd[:, 2, size:] = 2.0 * c[:, 1]
        cvd[:, 3, size:] = c[:, 2]
        cvd.setflags(write=False)
        self._cvd = list(cvd)  # per piece (4, 2·size); a list: indexing it makes no new view
        self._last_piece = c.shape[0] - 1
        self._t0, self._t1 = float(tt[0]), float(tt[-1])
        self._hold = extrapolate == "hold"
        self._size = size
        # the held end values (the pieces evaluated at the ends, as inside)
        self._ends = (self._evaluate(self._t0)[:size].copy(), self._evaluate(self._t1)[:size].copy())

    @property
    def size(self) -> int:
        return self._size

    @property
    def t_span(self) -> tuple[float, float]:
        """First and last sample time, s."""
        return self._t0, self._t1

    def value_range(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Exact elementwise ``(min, max)`` of ``r(t)`` over all t, or None unless held.

        With ``extrapolate="hold"`` the range is that of the cubic pieces on the sample span:
        their values at the breaks and at their interior stationary points (roots of
        ``3c₀τ² + 2c₁τ + c₂``).  A continued spline is unbounded: None.

        >>> r = SampledReference([0.0, 1.0, 2.0], [0.0, 1.0, 0.0], bc_type="clamped")
        >>> [float(v[0]) for v in r.value_range()]
        [0.0, 1.0]
        """
        if not self._hold:
            return None
        c, breaks = self._c, self._breaks
        h = np.diff(breaks)  # (N−1,)
        # stationary points of v = ((c0 τ + c1) τ + c2) τ + c3: 3c0τ² + 2c1τ + c2 = 0, per piece and entry
        a, b, cc = 3.0 * c[:, 0], 2.0 * c[:, 1], c[:, 2]
        disc = b * b - 4.0 * a * cc
        with np.errstate(divide="ignore", invalid="ignore"):
            sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
            roots = [(-b + sq) / (2 * a), (-b - sq) / (2 * a), np.where(b != 0, -cc / b, np.nan)]
        vals = [self.value(t) for t in breaks]
        lo, hi = np.min(vals, axis=0), np.max(vals, axis=0)
        for tau in roots:
            ok = np.isfinite(tau) & (tau > 0) & (tau < h[:, None])
            tau0 = np.where(ok, tau, 0.0)
            v = ((c[:, 0] * tau0 + c[:, 1]) * tau0 + c[:, 2]) * tau0 + c[:, 3]
            lo = np.minimum(lo, np.min(np.where(ok, v, np.inf), axis=0))
            hi = np.maximum(hi, np.max(np.where(ok, v, -np.inf), axis=0))
        return lo, hi

    def _evaluate(self, t: float) -> np.ndarray:
        """``(r(t), ṙ(t))`` of the spline's piece at `t` (not held), concatenated, shape (2·size,)."""
        b = self._breaks_list
        i = bisect.bisect_right(b, t) - 1  # = searchsorted(side="right") − 1, without numpy's call cost
        if i < 0:
            i = 0
        elif i > self._last_piece:
            i = self._last_piece
        tau = t - b[i]
        tau2 = tau * tau
        return np.array((tau2 * tau, tau2, tau, 1.0)).dot(self._cvd[i])

    def value_and_derivative(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(r(t), ṙ(t))`` with one piece lookup and one product (the arithmetic of :meth:`value`,
        :meth:`derivative`)."""
        t = float(t)
        if self._hold and (t < self._t0 or t > self._t1):
            return self._ends[0 if t < self._t0 else 1].copy(), np.zeros(self._size)
        vd = self._evaluate(t)
        n = self._size
        return vd[:n], vd[n:]

    def value(self, t: float) -> np.ndarray:
        t = float(t)
        if self._hold and (t < self._t0 or t > self._t1):
            return self._ends[0 if t < self._t0 else 1].copy()
        return self._evaluate(t)[: self._size]

    def derivative(self, t: float) -> np.ndarray:
        t = float(t)
        if self._hold and (t < self._t0 or t > self._t1):
            return np.zeros(self._size)
        return self._evaluate(t)[self._size :]

    def __repr__(self) -> str:
        return f"SampledReference(size={self._size}, t_span=({self._t0:g}, {self._t1:g}))"


def as_reference(name: str, value, size: int) -> AbstractReference:
    """Turn user input into a reference of `size` entries.

    Parameters
    ----------
    name : str
        Argument name for error messages (``"reference"``).
    value : AbstractReference, array_like, or (callable, callable)
        A reference; a constant vector; or a pair ``(value(t), derivative(t))``.
    size : int
        Required number of entries (n joints for q_d, 3 for x_d).

    Raises
    ------
    ParameterError
        If the size differs, or a bare callable is given without its derivative.

    Examples
    --------
    >>> as_reference("reference", [0.0, 0.5], 2)
    ConstantReference([0.0, 0.5])
    """
    require_positive("size", size, scalar=True)
    if isinstance(value, AbstractReference):
        ref = value
    elif callable(value):
        raise ParameterError(
            f"`{name}` is a bare callable; pass `({name}_function, derivative_function)` or a "
            f"FunctionReference, so that the setpoint power ∂H_c/∂t can be booked exactly."
        )
    elif isinstance(value, tuple) and len(value) == 2 and all(callable(v) for v in value):
        ref = FunctionReference(value[0], value[1])
    else:
        ref = ConstantReference(as_vector(name, value))
    if ref.size != size:
        raise ParameterError(f"`{name}` must have {size} entries; got {ref.size}.")
    return ref
