"""The options of :func:`~phmassage.simulate.simulate` as small frozen policy records.

The keyword arguments of ``simulate`` build them, and each validates its own fields when it is
built (before anything is allocated), after diffrax's ``SaveAt`` and ``Event``:

* :class:`SolverPolicy`: how a segment is integrated (scipy's solver by name, tolerances of
  the state and of the ledger's energy quadratures, the largest step, the Jacobian source);
* :class:`SavePolicy`: where the result is sampled (``t_eval``, ``n_points``, ``save_dt`` or
  every solver step);
* :class:`EventPolicy`: how mode switches are handled (the anti-chattering dwell time, the
  penetration limit, extra user guards);
* :class:`LimitPolicy`: when a run is stopped however it goes (right-hand sides, wall time).

Arrays given as options are kept as tuples of floats, so that the records are immutable,
comparable and hashable.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import final

import numpy as np

from ..errors import ParameterError
from .cvode import require_sksundae
from .guards import Guard

__all__ = [
    "SolverPolicy",
    "SavePolicy",
    "EventPolicy",
    "LimitPolicy",
    "METHODS",
    "IMPLICIT",
    "JACOBIANS",
    "DRIVERS",
    "check_method_options",
]

#: Solvers by name (scipy.integrate.solve_ivp; "CVODE": SUNDIALS, :mod:`.cvode`); implicit ones
#: use a Jacobian.
METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA", "CVODE")
#: The implicit solvers of :data:`METHODS`.
IMPLICIT = ("Radau", "BDF", "LSODA", "CVODE")
#: The Jacobian sources an implicit solver can be given by name (or a callable).
JACOBIANS = ("network", "fd", "solver")
#: How scipy's solvers are driven over a segment (:mod:`.integrate`): the lean driver (default) or
#: ``solve_ivp``; both give the same results bit for bit.
DRIVERS = ("lean", "solve_ivp")


def check_method_options(method: str, jacobian, driver: str, *, prefix: str = "") -> None:
    """ParameterError for an option `method` would ignore: a `jacobian` with an explicit method,
    `driver` ``"solve_ivp"`` with ``"CVODE"`` (SUNDIALS has its own loop). The one rule of
    :class:`SolverPolicy` and of a scenario's ``sim`` overrides; `prefix` (``"sim."``) names them.

    >>> check_method_options("RK45", "fd", "lean", prefix="sim.")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    phmassage.errors.ParameterError: `sim.jacobian` has no effect with `sim.method` = 'RK45'; ...
    """
    if jacobian is not None and method not in IMPLICIT:
        raise ParameterError(
            f"`{prefix}jacobian` has no effect with `{prefix}method` = '{method}'; "
            f"use one of {', '.join(IMPLICIT)}."
        )
    if driver == "solve_ivp" and method == "CVODE":
        raise ParameterError(
            f"`{prefix}driver` = 'solve_ivp' has no effect with `{prefix}method` = 'CVODE' "
            "(SUNDIALS runs its own loop); drive a scipy method, or leave the driver out."
        )


def positive(name: str, value, *, allow_inf: bool = False) -> float:
    """``float(value)`` if it is positive (and finite unless `allow_inf`), else ParameterError.

    >>> positive("rtol", 1e-6)
    1e-06
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` must be a positive number; got {value!r}.") from None
    if not (v > 0 and (allow_inf or math.isfinite(v))):
        raise ParameterError(f"`{name}` must be positive{'' if allow_inf else ' and finite'}; got {value!r}.")
    return v


@final
@dataclass(frozen=True)
class SolverPolicy:
    """How each segment is integrated.

    Parameters
    ----------
    method : {"LSODA", "RK45", "RK23", "DOP853", "Radau", "BDF", "CVODE"}
        scipy solver, or SUNDIALS CVODE (:mod:`.cvode`; scikit-sundae must be installed).
    rtol : float
        Relative tolerance (state and energy quadratures).
    atol : float or tuple of float
        Absolute tolerance of the state; a sequence gives one per entry (its length is checked
        against the network by :meth:`state_atol`).
    max_step : float
        Largest step, s (``inf``: no limit).
    jacobian : None, "network", "fd", "solver" or callable
        The Jacobian source of an implicit solver (see :func:`~phmassage.simulate.simulate`).
    energy_atol : float or None
        Absolute tolerance of the energy quadratures, J; ``None`` is ``rtol × 1 J`` (kept as
        that number once built).
    driver : {"lean", "solve_ivp"}
        How the scipy solver is driven (:data:`DRIVERS`, :mod:`.driver`): ``"lean"`` steps the
        solver class and builds dense output only where it is read; ``"solve_ivp"`` calls
        scipy's ``solve_ivp``.  The results are bit-identical.

    Raises
    ------
    ParameterError
        An unknown method or driver ("CVODE" without scikit-sundae included), a non-positive
        tolerance or step, or a Jacobian option that an explicit method would ignore
        (:func:`check_method_options`; also driver ``"solve_ivp"`` with ``"CVODE"``).

    Examples
    --------
    >>> SolverPolicy(method="Radau", rtol=1e-8).energy_atol
    1e-08
    """

    method: str = "LSODA"
    rtol: float = 1e-6
    atol: float | tuple[float, ...] = 1e-9
    max_step: float = math.inf
    jacobian: str | Callable | None = None
    energy_atol: float | None = None
    driver: str = "lean"

    def __post_init__(self):
        method = self.method
        if not isinstance(method, str) or method not in METHODS:
            raise ParameterError(f"`method` must be one of {', '.join(METHODS)}; got {method!r}.")
        if method == "CVODE":
            require_sksundae()
        if not isinstance(self.driver, str) or self.driver not in DRIVERS:
            raise ParameterError(f"`driver` must be one of {', '.join(DRIVERS)}; got {self.driver!r}.")
        rtol = positive("rtol", self.rtol)
        object.__setattr__(self, "rtol", rtol)
        object.__setattr__(self, "atol", _atol(self.atol))
        object.__setattr__(self, "max_step", positive("max_step", self.max_step, allow_inf=True))
        energy_atol = rtol * 1.0 if self.energy_atol is None else positive("energy_atol", self.energy_atol)
        object.__setattr__(self, "energy_atol", energy_atol)
        jacobian = self.jacobian
        if jacobian is not None and not (callable(jacobian) or jacobian in JACOBIANS):
            choices = ", ".join(map(repr, JACOBIANS))
            raise ParameterError(
                f"`jacobian` must be None, one of {choices} or a callable; got {jacobian!r}."
            )
        check_method_options(method, jacobian, self.driver)

    @property
    def is_implicit(self) -> bool:
        """True for the solvers that use a Jacobian."""
        return self.method in IMPLICIT

    def state_atol(self, n: int) -> np.ndarray:
        """The absolute tolerance of each of the `n` state entries.

        Raises
        ------
        ParameterError
            A sequence `atol` whose length is not `n`.
        """
        if isinstance(self.atol, tuple) and len(self.atol) != n:
            raise ParameterError(f"`atol` must be a positive number or an array of shape ({n},).")
        return np.broadcast_to(np.asarray(self.atol, dtype=float), (n,))

    def solver_atol(self, n: int, n_powers: int) -> np.ndarray:
        """The absolute tolerance of ``y = (x, q)``: :meth:`state_atol`, then `energy_atol`."""
        return np.concatenate([self.state_atol(n), np.full(n_powers, self.energy_atol)])

    def options(self, atol: np.ndarray, jac) -> dict:
        """The keyword arguments of ``solve_ivp`` for a segment (``jac`` only when not None)."""
        options = dict(rtol=self.rtol, atol=atol, max_step=self.max_step)
        if jac is not None:
            options["jac"] = jac
        return options


def _atol(atol):
    try:
        arr = np.asarray(atol, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"`atol` must be a positive number or an array; got {atol!r}.") from None
    if arr.ndim == 0:
        return positive("atol", float(arr))
    if arr.ndim != 1 or not np.all(arr > 0):
        raise ParameterError(
            f"`atol` must be a positive number or a 1-D array of positive numbers; got {atol!r}."
        )
    return tuple(float(v) for v in arr)


@final
@dataclass(frozen=True)
class SavePolicy:
    """Where the result is sampled: at most one of `t_eval`, `n_points` and `save_dt`.

    Parameters
    ----------
    t_eval : tuple of float or None
        Save points, s, strictly increasing (within ``t_span``: checked by :meth:`times`).
    n_points : int or None
        Number of equally spaced save points over ``t_span`` (≥ 2).
    save_dt : float or None
        Spacing of save points from ``t0``, s.

    Notes
    -----
    Without any of the three, every solver step is saved.  Save points never locate events:
    they are interpolated from the solver's dense output, and every event adds its two samples
    (before and after the reset).

    Examples
    --------
    >>> SavePolicy(n_points=3).times(0.0, 1.0)
    array([0. , 0.5, 1. ])
    >>> SavePolicy().times(0.0, 1.0) is None
    True
    """

    t_eval: tuple[float, ...] | None = None
    n_points: int | None = None
    save_dt: float | None = None

    def __post_init__(self):
        options = (("t_eval", self.t_eval), ("n_points", self.n_points), ("save_dt", self.save_dt))
        given = [a for a, v in options if v is not None]
        if len(given) > 1:
            raise ParameterError(
                f"give at most one of `t_eval`, `n_points`, `save_dt`; got {', '.join(given)}."
            )
        if self.t_eval is not None:
            try:
                grid = np.asarray(self.t_eval, dtype=float)
            except (TypeError, ValueError):
                grid = np.zeros((0, 0))
            if grid.ndim != 1 or grid.size == 0 or not np.all(np.isfinite(grid)):
                raise ParameterError("`t_eval` must be a non-empty 1-D array of finite times, s.")
            if np.any(np.diff(grid) <= 0):
                raise ParameterError("`t_eval` must be strictly increasing.")
            object.__setattr__(self, "t_eval", tuple(float(v) for v in grid))
        n_points = self.n_points
        if n_points is not None:
            try:
                bad = isinstance(n_points, bool) or int(n_points) != n_points or n_points < 2
            except (TypeError, ValueError):
                bad = True
            if bad:
                raise ParameterError(f"`n_points` must be an integer ≥ 2; got {n_points!r}.")
            object.__setattr__(self, "n_points", int(n_points))
        if self.save_dt is not None:
            object.__setattr__(self, "save_dt", positive("save_dt", self.save_dt))

    def times(self, t0: float, t1: float) -> np.ndarray | None:
        """The save points over ``(t0, t1)``, s, or None for every solver step.

        Raises
        ------
        ParameterError
            `t_eval` reaching outside ``(t0, t1)``.
        """
        if self.t_eval is not None:
            grid = np.asarray(self.t_eval, dtype=float)
            if grid[0] < t0 or grid[-1] > t1:
                raise ParameterError(
                    f"`t_eval` must lie within `t_span` = ({t0}, {t1}); got [{grid[0]}, {grid[-1]}]."
                )
            return grid
        if self.n_points is not None:
            return np.linspace(t0, t1, self.n_points)
        if self.save_dt is not None:
            dt = self.save_dt
            k = int(math.floor((t1 - t0) / dt + 1e-9))
            return t0 + dt * np.arange(k + 1)
        return None


@final
@dataclass(frozen=True)
class EventPolicy:
    """How the discrete events of a run are handled.

    Parameters
    ----------
    min_dwell : float
        Anti-chattering dwell time, s (≥ 0; 0 disables the rule): a component's next switch is
        suppressed for this long after a switch (:mod:`phmassage.simulate.run`).
    max_penetration : float or None
        Depth −Δ, m, beyond which the run stops with an error; None: no limit.
    guards : tuple of Guard
        Extra user guards (stop conditions, or switches with a ``reset``).

    Examples
    --------
    >>> EventPolicy(min_dwell=0.0, max_penetration=None).guards
    ()
    """

    min_dwell: float = 1e-4
    max_penetration: float | None = 0.1
    guards: tuple[Guard, ...] = ()

    def __post_init__(self):
        try:
            min_dwell = float(self.min_dwell)
        except (TypeError, ValueError):
            min_dwell = self.min_dwell
        if not (isinstance(min_dwell, float) and min_dwell >= 0 and math.isfinite(min_dwell)):
            raise ParameterError(f"`min_dwell` must be non-negative and finite, s; got {min_dwell!r}.")
        object.__setattr__(self, "min_dwell", min_dwell)
        if self.max_penetration is not None:
            object.__setattr__(self, "max_penetration", positive("max_penetration", self.max_penetration))
        try:
            guards = tuple(self.guards)
        except TypeError:
            raise ParameterError(
                f"`guards` must be a sequence of Guard objects; got {self.guards!r}."
            ) from None
        for g in guards:
            if not isinstance(g, Guard):
                raise ParameterError(f"`guards` must contain Guard objects; got {g!r}.")
        object.__setattr__(self, "guards", guards)


@final
@dataclass(frozen=True)
class LimitPolicy:
    """When a run is stopped, whatever the solver does: a budget of work and of wall time.

    A run that reaches a limit fails like a solver failure: a
    :class:`~phmassage.errors.SimulationError` (with ``throw=True``) giving the time reached, the
    mode, the largest state entry and a hint; ``result.status = -1`` otherwise.

    Parameters
    ----------
    max_rhs_calls : int or None
        Most right-hand-side evaluations (finite-difference Jacobians included); None: no limit.
    timeout_s : float or None
        Most wall-clock seconds of integration; None: no limit.

    Examples
    --------
    >>> LimitPolicy(max_rhs_calls=10_000).is_limited
    True
    >>> LimitPolicy().is_limited
    False
    """

    max_rhs_calls: int | None = None
    timeout_s: float | None = None

    def __post_init__(self):
        n = self.max_rhs_calls
        if n is not None:
            if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
                raise ParameterError(f"`max_rhs_calls` must be a positive integer or None; got {n!r}.")
            object.__setattr__(self, "max_rhs_calls", int(n))
        if self.timeout_s is not None:
            if isinstance(self.timeout_s, bool):
                raise ParameterError(
                    f"`timeout_s` must be a positive number of seconds; got {self.timeout_s!r}."
                )
            object.__setattr__(self, "timeout_s", positive("timeout_s", self.timeout_s))

    @property
    def is_limited(self) -> bool:
        """True if any limit is set (the right-hand side then checks them)."""
        return self.max_rhs_calls is not None or self.timeout_s is not None
