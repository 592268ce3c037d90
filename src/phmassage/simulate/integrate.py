"""One segment's integration: the solver behind :meth:`SimulationRun.step <.run.SimulationRun.step>`.

:func:`integrate_segment` integrates ``y' = fun(t, y)`` over one segment (one mode) with terminal
events, and returns scipy's ``OdeResult`` fields that the run reads: ``t``, ``y`` (accepted
steps), ``sol`` (dense output, called at the save points inside the segment), ``t_events``,
``y_events``, ``status`` (0 end reached, 1 an event fired, -1 failed), ``message``, ``nfev``,
``njev`` and ``nlu``.  Two drivers of scipy's solvers give the same results bit for bit
(:data:`~.policies.DRIVERS`): ``"lean"`` (default, :mod:`.driver`: dense output only where it is
read, the guards checked from one vector per step) and ``"solve_ivp"`` (scipy's ``solve_ivp``
with ``dense_output=True``, the path before the lean driver); ``method="CVODE"`` runs SUNDIALS
(:mod:`.cvode`, its own loop).
"""

from __future__ import annotations

from .cvode import integrate_cvode
from .driver import integrate_lean

__all__ = ["integrate_segment"]


def integrate_segment(fun, t_span, y0, *, method: str, events, options: dict, save=None, driver="lean"):
    """Integrate one segment from ``t_span[0]`` to ``t_span[1]`` (module docstring).

    Parameters
    ----------
    fun : callable ``fun(t, y) -> ndarray``
    t_span : (float, float)
        Start and end of the segment, s.
    y0 : ndarray
        State at the start.
    method : str
        Solver name (:data:`~.policies.METHODS`).
    events : SegmentEvents or None
        Terminal events (:class:`~.guards.SegmentEvents`: a sequence of event functions
        ``g(t, y)`` with ``terminal`` and ``direction`` attributes, and their values as one
        vector, ``events.values(t, y)``).
    options : dict
        Solver options (tolerances, ``max_step``, ``jac``, ...).
    save : ndarray or None
        The run's save points, s (those inside the segment are read from ``sol``); None: every
        accepted step is.
    driver : {"lean", "solve_ivp"}
        How scipy's solver is driven (module docstring); CVODE has its own loop.
    """
    if method == "CVODE":
        return integrate_cvode(fun, t_span, y0, events=events, options=options, save=save)
    if driver == "solve_ivp":
        from scipy.integrate import solve_ivp

        return solve_ivp(fun, t_span, y0, method=method, events=events, dense_output=True, **options)
    return integrate_lean(fun, t_span, y0, method=method, events=events, options=options, save=save)
