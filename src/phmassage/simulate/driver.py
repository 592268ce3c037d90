"""The lean segment driver: scipy's event-aware solvers stepped directly, with ``solve_ivp``'s results.

:func:`integrate_lean` integrates one segment of a run as ``scipy.integrate.solve_ivp(fun,
t_span, y0, method=method, events=events, dense_output=True, **options)`` does, over the same
public solver classes (``LSODA``, ``BDF``, ``Radau``, ``RK45``, ``RK23``, ``DOP853``) and their
``step()`` / ``dense_output()``, and returns the same fields, bit for bit: the accepted steps
``t, y``, the events ``t_events, y_events``, ``status``, ``message``, ``nfev, njev, nlu``, and a
dense output ``sol`` that gives at every save point of the segment the value ``solve_ivp``'s
``OdeSolution`` gives.  It saves what ``solve_ivp`` computes for nothing:

* **Dense output only where it is read.**  ``solve_ivp`` builds an interpolant at every accepted
  step; here a step's interpolant is built only if an event is active in it, or if a save point
  of the segment falls on it (by ``OdeSolution``'s own choice of interpolant: on a step boundary
  the step that starts there for LSODA and BDF, ``alt_segment``, the one that ends there for the
  others).  ``sol`` is scipy's public ``OdeSolution`` over all the steps, the interpolants not
  built being placeholders that raise if called.
* **Events from one vector.**  The guards are checked at each accepted step by one call of
  ``events.values(t, y)`` (:class:`~.guards.SegmentEvents`: one ``network.switching_functions``
  call for all the network's own guards) instead of one call per guard.

What stays exactly as in ``solve_ivp``: the sign-change test restricted by direction
(scipy's ``find_active_events``: ``up = g <= 0 <= g_new``, ``down = g >= 0 >= g_new``), the
root of each active event by ``brentq(lambda t: event(t, sol(t)), t_old, t, xtol=4 EPS,
rtol=4 EPS)`` on that step's interpolant, the first root in time among several terminal events,
the state at an event from the interpolant, the rule that a terminal root on the previous
step's end adds no step, and scipy's messages.  All guards of a run are terminal.

A test (``tests/unit/test_driver.py``) compares every field with ``solve_ivp``'s (``driver=
"solve_ivp"``) with ``np.array_equal`` on whole runs.
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from typing import NamedTuple, final

import numpy as np

__all__ = ["integrate_lean", "find_active_events", "SegmentResult", "MESSAGES"]

#: Solvers whose ``OdeSolution`` picks, at a step boundary, the step that starts there.
_ALT_SEGMENT = ("BDF", "LSODA")
#: ``solve_ivp``'s messages for the statuses 0 and 1 (a failure keeps the solver's message).
MESSAGES = {
    0: "The solver successfully reached the end of the integration interval.",
    1: "A termination event occurred.",
}
_EPS = np.finfo(float).eps


class SegmentResult(NamedTuple):
    """One segment, with the fields of ``solve_ivp``'s ``OdeResult`` that the run reads."""

    t: np.ndarray  # (m,) accepted step times (the event time last after an event), s
    y: np.ndarray  # (n, m) states at `t`
    sol: object  # scipy's OdeSolution: the dense output at the segment's save points
    t_events: list | None  # per guard, array of event times
    y_events: list | None  # per guard, array (k, n) of states at the events
    status: int  # 0 end reached, 1 an event fired, -1 failed
    message: str
    nfev: int
    njev: int
    nlu: int
    n_dense: int  # interpolants built


@final
class _NotBuilt:
    """Stands for the interpolant of a step that no save point reads (calling it is a bug)."""

    def __init__(self, k: int):
        self.k = k

    def __call__(self, t):
        raise RuntimeError(f"the lean driver built no dense output for step {self.k}: a save point missed")


def find_active_events(g, g_new, direction) -> np.ndarray:
    """Indices of the events whose sign changes over a step, in their direction (scipy's rule).

    ``up = g <= 0 <= g_new``, ``down = g >= 0 >= g_new``; an event with direction > 0 counts
    ``up``, < 0 ``down``, 0 either (scipy's ``find_active_events``, on scalars: the guards of a
    segment are a handful, for which a loop is cheaper than numpy's array operations).

    Examples
    --------
    >>> find_active_events([1.0, -1.0, 1.0], [-1.0, 1.0, 2.0], [-1.0, -1.0, 0.0])
    array([0])
    """
    active = []
    for k, (a, b, d) in enumerate(zip(g, g_new, direction)):
        up = a <= 0 and b >= 0
        down = a >= 0 and b <= 0
        if (up and d > 0) or (down and d < 0) or ((up or down) and d == 0):
            active.append(k)
    return np.array(active, dtype=np.intp)


class _StepWindow(NamedTuple):
    """Which steps' interpolants the save points read, as ``OdeSolution`` chooses them."""

    grid: list | None  # save points after the segment's start, s (sorted); None: every step
    starts: bool  # True: a point on a step boundary is read from the step that starts there

    def needs(self, k: int, a: float, b: float, is_last: bool) -> bool:
        """Does a save point fall on step `k`, from `a` to `b` (the event time if it ended one)?"""
        if self.grid is None:  # every step: the inner step ends ts[1:-1]
            return k >= 1 if self.starts else not is_last
        grid = self.grid
        if self.starts:  # a <= s < b
            i = bisect_left(grid, a)
            return i < len(grid) and grid[i] < b
        i = bisect_right(grid, a)  # a < s <= b, and s < b on the last step
        return i < len(grid) and (grid[i] < b or (grid[i] == b and not is_last))


def integrate_lean(fun, t_span, y0, *, method: str, events, options: dict, save) -> SegmentResult:
    """Integrate one segment as ``solve_ivp(..., dense_output=True)`` would (module docstring).

    The parameters are those of :func:`~.integrate.integrate_segment`; here `method` names a
    scipy solver class (scipy is imported at the call), `events` is a
    :class:`~.guards.SegmentEvents` (``values(t, y)``, ``value(k, t, y)``, ``direction``) and
    `save` is required (None: every accepted step inside the segment is read from ``sol``).
    """
    import scipy.integrate

    t0, tf = map(float, t_span)
    solver = getattr(scipy.integrate, method)(fun, t0, y0, tf, vectorized=False, **options)
    if save is not None:
        save = np.asarray(save, dtype=float)
        save = save[save > t0].tolist()
    window = _StepWindow(save, method in _ALT_SEGMENT)
    ts, ys, interpolants = [t0], [y0], []
    n_dense = 0
    if events is not None:
        direction = events.direction.tolist()
        g = events.values(t0, y0)
        t_events = [[] for _ in range(len(direction))]
        y_events = [[] for _ in range(len(direction))]
    else:
        t_events = y_events = None
    status = None
    while status is None:
        message = solver.step()
        if solver.status == "finished":
            status = 0
        elif solver.status == "failed":
            status = -1
            break
        t_old, t, y = solver.t_old, solver.t, solver.y
        sol = None
        if events is not None:
            g_new = events.values(t, y)
            active = find_active_events(g, g_new, direction)
            if active.size > 0:
                sol = solver.dense_output()
                n_dense += 1
                e, te = _first_root(events, sol, active, t_old, t)
                t_events[e].append(te)
                y_events[e].append(sol(te))
                status = 1
                t = te
                y = sol(t)
            g = g_new
        if len(ts) > 1 and ts[-1] == t:  # a terminal root on the previous step's end: no step
            continue
        k = len(interpolants)
        if window.needs(k, ts[-1], t, status is not None):
            if sol is None:
                sol = solver.dense_output()
                n_dense += 1
            interpolants.append(sol)
        else:
            interpolants.append(_NotBuilt(k))
        ts.append(t)
        ys.append(y)
    message = MESSAGES.get(status, message)
    if t_events is not None:
        t_events = [np.asarray(te) for te in t_events]
        y_events = [np.asarray(ye) for ye in y_events]
    sol = scipy.integrate.OdeSolution(ts, interpolants, alt_segment=window.starts)
    return SegmentResult(
        np.array(ts), np.vstack(ys).T, sol, t_events, y_events, status, message,
        solver.nfev, solver.njev, solver.nlu, n_dense,
    )  # fmt: skip


def _first_root(events, sol, active, t_old, t):
    """``(event index, time)`` of the first root among the active terminal events of a step."""
    from scipy.optimize import brentq

    roots = np.asarray(
        [
            brentq(lambda tt, _k=k: events.value(_k, tt, sol(tt)), t_old, t, xtol=4 * _EPS, rtol=4 * _EPS)
            for k in active
        ]
    )
    order = np.argsort(roots) if t > t_old else np.argsort(-roots)
    return int(active[order][0]), roots[order][0]
