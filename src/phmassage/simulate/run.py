"""One run of :func:`~phmassage.simulate.simulate`: the stop–reset–restart status machine.

A :class:`SimulationRun` owns the state of a run, as scipy's ``OdeSolver`` does: the time, the
state ``y = (x, q)`` (:mod:`.plant`), the discrete mode, the dwell clocks, the events, the
samples (:mod:`.assemble`) and the status.  :meth:`SimulationRun.step` integrates one *segment*
(one mode, terminal events on the guards of :mod:`.guards`, up to the end of ``t_span`` or the
next dwell expiry) and handles its end; at an event it calls ``network.reset``, books the
removed energy, switches the mode and restarts.  :meth:`SimulationRun.run` steps until the
status is set: 0 the end of ``t_span`` was reached, 1 a stop guard fired, -1 failed (solver
failure, a non-finite right-hand side or switching function, a callback of the network raising,
named by :mod:`.blame` with its exception chained, the penetration limit, chattering, a limit of
:class:`~.policies.LimitPolicy`: right-hand sides or wall time).

A run starts from a clean workspace: its construction calls ``network.reset_workspace()`` when
the network has it (:mod:`.protocol`), so that a run depends on its arguments only (the
controller's warm start left by earlier calls would move its q̄ within the solver's tolerance).

Restart rule
------------
A guard that is (nearly) zero at a restart, or belongs to the event that started the segment,
takes at the restart instant the sign of the side it is moving to (an explicit-Euler probe
along ẋ), so that the restart is not a crossing.

Anti-chattering (dwell rule)
----------------------------
After a component switches at ``t_s``, its make/break guard is disabled until
``t_s + min_dwell``.  If at that time the sign of its switching function contradicts the mode
(a crossing was suppressed), the switch is made then: ``network.reset`` is called as usual
(its E_removed goes on ``reset.<c>``) and the energy that the late switch makes vanish beyond
that, ``ΣH_before − ΣH_after − E_removed``, is booked on its own line ``dwell.<c>``.  A switch at
the true crossing books nothing on that line (its mismatch is left in the residual, where a
bookkeeping error would show).

Structure check (``check_structure=True``)
------------------------------------------
``network.check_structures`` is called at every accepted solver step of every segment (the
segment's start, i.e. ``x0`` and every post-reset state, included), in the segment's mode, once
the segment is integrated; a failure raises the :class:`~phmassage.errors.ParameterError` naming
the component, with the time and the mode appended.
"""

from __future__ import annotations

import math
import time as _time
from typing import NamedTuple, final

import numpy as np

from ..errors import ParameterError, PHMassageError, SimulationError
from ..network.blame import find_culprit, probe_sources
from .assemble import Samples, assemble_result
from .guards import (
    NAN_SWITCHING_HINT,
    Guard,
    NonFiniteSwitching,
    SegmentEvents,
    mode_for_value,
    mode_label,
    network_guards,
)
from .integrate import integrate_segment
from .plant import LimitReached, NonFiniteRHS, Plant, RaisedRHS, make_jacobian
from .policies import EventPolicy, LimitPolicy, SavePolicy, SolverPolicy
from .progress import Progress
from .result import Event, SimulationResult, SimulationStats

__all__ = ["SimulationRun", "Failure"]

#: Consecutive events at one instant before the run reports chattering.
MAX_ZERO_LENGTH = 50

_SCIPY_MESSAGES = {
    "Required step size is less than spacing between numbers.": "step size below float spacing",
}


class Failure(NamedTuple):
    """Why and where a run failed: time (s), state, mode, the message (with its hint) and the
    exception of a callback that caused it (chained to the error), if any."""

    t: float
    x: np.ndarray
    mode: tuple
    message: str
    cause: BaseException | None = None

    def error(self) -> SimulationError:
        """The :class:`SimulationError` for this failure (``__cause__``: :attr:`cause`)."""
        hint = self.message.split("Hint: ", 1)[-1] if "Hint: " in self.message else None
        err = SimulationError(self.message, t=self.t, x=np.asarray(self.x), mode=self.mode, hint=hint)
        err.__cause__ = self.cause
        return err


@final
class SimulationRun:
    """The status machine of one run (module docstring); built from checked arguments only.

    Parameters
    ----------
    network : SimulableNetwork
    t_span : (float, float)
        Checked start and end time, s.
    x0 : ndarray (n,)
        Checked initial state (owned by the run).
    mode0 : tuple of int
        Checked initial mode.
    solver, save, events : SolverPolicy, SavePolicy, EventPolicy
    limits : LimitPolicy
        Budget of right-hand sides and wall time (the clock starts at construction).
    progress : bool
        Show a progress bar.
    check_structure : bool
        Call ``network.check_structures`` at every accepted step (module docstring).

    Attributes
    ----------
    status : int or None
        None while running; then 0, 1 or -1 (:mod:`.result`).
    message : str
    failure : Failure or None
    t, y, mode
        The current time, ODE state ``(x, q)`` and mode.
    events : list of Event
    samples : Samples
    stats : SimulationStats
    """

    def __init__(
        self,
        network,
        t_span,
        x0,
        mode0,
        *,
        solver: SolverPolicy,
        save: SavePolicy,
        events: EventPolicy,
        limits: LimitPolicy = LimitPolicy(),  # noqa: B008 (frozen, immutable)
        progress: bool = False,
        check_structure: bool = False,
    ):
        self._wall0 = _time.perf_counter()
        self.network = network
        reset_workspace = getattr(network, "reset_workspace", None)  # optional (.protocol)
        if reset_workspace is not None:
            reset_workspace()  # the run depends on its arguments only, not on earlier calls
        self.t0, self.t1 = t_span
        self.solver, self.event_policy = solver, events
        self.grid = save.times(self.t0, self.t1)
        self.check_structure = check_structure
        self.switched = tuple(network.switched_components)
        self.stats = SimulationStats()
        self.plant = plant = Plant(network, mode0)
        self.limits = limits
        # an unlimited run integrates the plain right-hand side: the limits cost it nothing
        self._fun = plant.limited(limits) if limits.is_limited else plant.f
        self.n, self.nq = plant.n, plant.nq
        jac = make_jacobian(solver, network, plant, self.stats)
        self._options = solver.options(solver.solver_atol(self.n, self.nq), jac)
        self.bar = Progress(progress, self.t0, self.t1)
        plant.progress = self.bar if self.bar.bar is not None else None
        self.samples = Samples(self.switched)
        self.events: list[Event] = []
        self.dwell_until = {c: -math.inf for c in self.switched}
        self.status: int | None = None
        self.message = ""
        self.failure: Failure | None = None
        self._last_fired = None  # (guard name, component) of the event that started the segment
        self._n_zero_length = 0
        self.t = self.t0
        self.y = np.concatenate([x0, np.zeros(self.nq)])
        self.mode = mode0
        self.samples.record(self.t, self.y, self.mode)

    # ------------------------------------------------------------------ driving
    def run(self) -> SimulationRun:
        """Step until the status is set; returns ``self``."""
        try:
            while self.status is None:
                if self.t < self.t1:
                    self.step()
                else:
                    self.status, self.message = 0, "the end of `t_span` was reached"
        except RaisedRHS as exc:
            self._fail_raised(exc.error, exc.t, exc.x)
        except NonFiniteRHS as exc:
            self._fail_non_finite(exc)
        except NonFiniteSwitching as exc:
            self._fail_nan_switching(exc)
        except LimitReached as exc:
            self._fail_limit(exc)
        except PHMassageError:
            raise  # the library's own errors (check_structure's), as they are
        except Exception as exc:  # a callback outside the right-hand side (a switching function)
            if not self._fail_raised(exc, None, None):
                raise
        finally:
            self.bar.close()
        return self

    def step(self) -> None:
        """Integrate one segment from :attr:`t` and handle how it ended."""
        t, mode = self.t, self.mode
        guards = self._segment_guards()
        t_stop = min([self.t1] + [d for d in self.dwell_until.values() if d > t])
        self.plant.mode = mode
        sol = integrate_segment(
            self._fun,
            (t, t_stop),
            self.y,
            method=self.solver.method,
            events=self._segment_events(guards) or None,
            options=self._options,
            save=self.grid,
            driver=self.solver.driver,
        )
        self._count(sol)
        if self.check_structure:
            self._check_structures(sol)
        self._save_inner(sol)
        if sol.status == -1:
            self._fail_solver(sol)
            return
        t_end, y_end, fired = self._segment_end(sol)
        # a stop at a dwell expiry is not a save point of a user grid (unless a switch follows)
        quiet_stop = fired is None and t_end < self.t1 and self.grid is not None
        if not quiet_stop:
            self.samples.record(t_end, y_end, mode)
        self.t, self.y = t_end, y_end
        if fired is not None:
            self._on_guard(guards[fired])
            return
        self._last_fired = None
        self._expire_dwell(quiet_stop)
        if self.bar.bar is not None:
            self.bar.update(self.t)

    def result(self, *, throw: bool = True) -> SimulationResult:
        """The result of the finished run; with `throw`, a failure raises its SimulationError.

        The error carries the failed result as ``err.result``.
        """
        self.stats.rhs_calls = self.plant.calls
        self.stats.n_events = len(self.events)
        result = assemble_result(
            self.network,
            self.samples,
            self.events,
            self.plant.labels,
            stats=self.stats,
            status=self.status,
            message=self.message,
            method=self.solver.method,
            failed=self.failure is not None,
        )
        self.stats.wall_time = _time.perf_counter() - self._wall0
        if self.failure is not None and throw:
            err = self.failure.error()
            err.result = result
            raise err
        return result

    # ------------------------------------------------------------------ a segment
    def _segment_guards(self) -> list[Guard]:
        """The network's guards for the mode (less those in a dwell window), then the user's."""
        t, dwell_until = self.t, self.dwell_until
        own = network_guards(self.network, self.mode, max_penetration=self.event_policy.max_penetration)
        active = [g for g in own if not (g.kind == "switch" and dwell_until.get(g.component, -math.inf) > t)]
        return active + list(self.event_policy.guards)

    def _segment_events(self, guards: list[Guard]) -> SegmentEvents:
        """The guards as terminal events on ``y``, armed by the restart rule where it applies.

        After an event, a guard that is zero at the restart instant, or belongs to the event
        (same guard or same component), takes there the sign of the side it is moving to, so that
        the restart is not a crossing (module docstring).
        """
        n, t, y, mode, last = self.n, self.t, self.y, self.mode, self._last_fired
        armed = [None] * len(guards)
        if last is not None:
            values = SegmentEvents(guards, self.network, mode, n, t, armed).values(t, y)
            xdot = None
            for k, g in enumerate(guards):
                related = g.name == last[0] or (g.component is not None and g.component == last[1])
                if values[k] == 0.0 or related:
                    if xdot is None:
                        xdot, _ = self.plant.powers(t, y[:n], mode)
                    armed[k] = self._initial_sign(g, xdot)
        return SegmentEvents(guards, self.network, mode, n, t, armed)

    def _initial_sign(self, guard: Guard, xdot: np.ndarray) -> float:
        """Sign of the guard just after :attr:`t`, from an explicit-Euler probe along ``xdot``."""
        t, mode = self.t, self.mode
        x = self.y[: self.n]
        h = 1e-7 * max(1.0, abs(t))
        g = guard.fn(t + h, x + h * xdot, mode)
        if g > 0:
            return 1.0
        if g < 0:
            return -1.0
        return float(guard.direction) if guard.direction != 0 else 1.0

    def _count(self, sol) -> None:
        stats = self.stats
        stats.segments += 1
        stats.nfev += int(sol.nfev)
        stats.njev += int(sol.njev)
        stats.nlu += int(sol.nlu)

    def _check_structures(self, sol) -> None:
        check, n, mode = self.network.check_structures, self.n, self.mode
        for k in range(sol.t.size):
            try:
                check(float(sol.t[k]), sol.y[:n, k], mode)
            except ParameterError as exc:
                where = f"t = {sol.t[k]:.6g} s, mode '{mode_label(self.network, mode)}'"
                raise ParameterError(f"{str(exc).rstrip('.')}: {where} (`check_structure=True`).") from exc

    def _save_inner(self, sol) -> None:
        """Save points strictly inside the segment, from dense output."""
        t, t_end = self.t, float(sol.t[-1])
        inner = sol.t[1:-1] if self.grid is None else self.grid[(self.grid > t) & (self.grid < t_end)]
        if inner.size and sol.sol is not None:
            ys = sol.sol(inner)
            for k, tk in enumerate(inner):
                self.samples.record(tk, ys[:, k], self.mode)

    @staticmethod
    def _segment_end(sol):
        """``(t_end, y_end, index of the guard that fired or None)`` of a segment."""
        t_end = float(sol.t[-1])
        y_end = sol.y[:, -1].copy()
        fired = None
        if sol.status == 1:
            for i, te in enumerate(sol.t_events):
                if len(te):
                    fired = i
                    t_end = float(te[-1])
                    y_end = np.array(sol.y_events[i][-1], dtype=float)
        return t_end, y_end, fired

    # ------------------------------------------------------------------ events
    def _on_guard(self, g: Guard) -> None:
        """A guard fired at :attr:`t`: the penetration limit, a stop, or a switch."""
        t, x, mode = self.t, self.y[: self.n], self.mode
        if g.kind == "limit":
            self._fail_penetration(g)
            return
        if g.kind == "stop" or g.reset is None:
            self.status, self.message = 1, f"stopped by guard `{g.name}` at t = {t:.6g} s"
            return
        self._n_zero_length = self._n_zero_length + 1 if self.events and self.events[-1].time == t else 0
        if self._n_zero_length >= MAX_ZERO_LENGTH:
            self._fail(
                f"guard `{g.name}` fired {self._n_zero_length} times at t = {t:.6g} s without time "
                f"advancing (mode '{mode_label(self.network, mode)}'): chattering. Hint: raise "
                "`min_dwell`, or give the guard a reset that leaves its zero set.",
            )
            return
        new_mode = tuple(g.reset(t, x, mode))
        self._switch(new_mode, g.name, False, g.component)
        self._last_fired = (g.name, g.component)

    def _expire_dwell(self, quiet_stop: bool) -> None:
        """At a dwell expiry, make any switch the dwell rule suppressed."""
        t, network = self.t, self.network
        for i, c in enumerate(self.switched):
            if self.dwell_until[c] <= t and self.dwell_until[c] > -math.inf:
                self.dwell_until[c] = -math.inf
                value = float(np.atleast_1d(network.switching_functions(t, self.y[: self.n], self.mode))[i])
                target = mode_for_value(network, c, value)
                if target != self.mode[i]:
                    new_mode = list(self.mode)
                    new_mode[i] = target
                    if quiet_stop and self.samples.t[-1] != t:
                        self.samples.record(t, self.y, self.mode)
                    self._switch(tuple(new_mode), f"{c}.dwell", True, c)
                    self._last_fired = (f"{c}.dwell", c)

    def _switch(self, m_new, guard_name: str, delayed: bool, component) -> None:
        """Reset the network into `m_new` at :attr:`t`, book it, and record the new sample."""
        network, t_e, y_e, m_old = self.network, self.t, self.y, self.mode
        x_e = y_e[: self.n]
        h_before = sum(network.storages(t_e, x_e, m_old))
        x_new, m_after, removed = network.reset(t_e, x_e, m_old, m_new)
        x_new = np.asarray(x_new, dtype=float)
        m_after = tuple(int(v) for v in m_after)
        removed = {str(k): float(v) for k, v in (removed or {}).items()}
        h_after = sum(network.storages(t_e, x_new, m_after))
        self.samples.book_reset(removed)
        ev = Event(t_e, guard_name, m_old, m_after, removed, h_before, h_after, delayed)
        if delayed:
            self.samples.book_dwell(component, ev.mismatch)
        self.events.append(ev)
        self.y = np.concatenate([x_new, y_e[self.n :]])
        self.mode = self.plant.mode = m_after
        for i, c in enumerate(self.switched):
            if m_after[i] != m_old[i]:
                self.dwell_until[c] = t_e + self.event_policy.min_dwell
        self.samples.record(t_e, self.y, self.mode)

    # ------------------------------------------------------------------ failures
    def _fail(self, message: str, t=None, x=None, cause=None) -> None:
        t = self.t if t is None else t
        x = self.y[: self.n] if x is None else x
        self.failure = Failure(t, x, self.mode, message, cause)
        self.status, self.message = -1, message

    def _failure_message(self, t, x, reason: str, hint: str) -> str:
        names = list(self.network.layout.entry_names())
        k = int(np.argmax(np.abs(np.where(np.isfinite(x), x, np.inf))))
        return (
            f"integration failed at t = {t:.6g} s in mode '{mode_label(self.network, self.mode)}' "
            f"({self.solver.method}: {reason}); largest state entry `{names[k]}` = {x[k]:.2g}. Hint: {hint}"
        )

    def _fail_solver(self, sol) -> None:
        t_end = float(sol.t[-1])
        x_bad = sol.y[: self.n, -1]
        reason = _SCIPY_MESSAGES.get(sol.message, sol.message)
        hint = "lower `max_step` or the tissue stiffness" + (
            "." if self.solver.is_implicit else ", or try an implicit method (method='Radau')."
        )
        self._fail(self._failure_message(t_end, x_bad, reason, hint), t_end, x_bad)
        self.samples.record(t_end, sol.y[:, -1], self.mode)

    def _fail_penetration(self, g: Guard) -> None:
        t, x, mode = self.t, self.y[: self.n], self.mode
        i = self.switched.index(g.component)
        delta = float(np.atleast_1d(self.network.switching_functions(t, x, mode))[i])
        self._fail(
            f"penetration of `{g.component}` reached `max_penetration` = "
            f"{self.event_policy.max_penetration:g} m at t = {t:.6g} s in mode "
            f"'{mode_label(self.network, mode)}' (Δ = {delta:.4g} m); the run was stopped rather "
            "than integrated through. Hint: check the reference depth, the tissue stiffness, or "
            "raise `max_penetration`.",
        )

    def _fail_raised(self, error: Exception, t, x) -> bool:
        """A call into the network raised `error` (at `t`, `x` when known): fail naming the callback.

        Returns False, leaving the run as it is, when the error is not a callback's (no user code
        in its traceback, no source failing when called again) and not an ArithmeticError: a
        failure of the library itself, to be raised as it is.
        """
        culprit = find_culprit(self.network, error, self.event_policy.guards)
        if t is None:
            t, x = (culprit.t, culprit.x) if culprit is not None and culprit.t is not None else (None, None)
        t = self.t if t is None else float(t)
        x = self.y[: self.n].copy() if x is None else x
        raised = f"raised {type(error).__name__} ({error})"
        if culprit is not None:
            reason = f"{culprit.what} {raised}"
        else:
            reason = probe_sources(self.network, t)
            if reason is None and not isinstance(error, ArithmeticError):
                return False
            reason = reason or f"the network {raised}: a value out of float range"
        out_of_range = culprit is None and "float range" in reason
        if out_of_range or isinstance(error, OverflowError | FloatingPointError):
            hint = (
                "the state grew out of range: lower `max_step` or `rtol`, try an implicit method "
                "(method='Radau'), or check the stiffnesses."
            )
        else:
            hint = "fix that callback at that time and state (its exception is chained to this error)."
        self._fail(self._failure_message(t, x, reason, hint), t, x, cause=error)
        return True

    def _fail_non_finite(self, exc: NonFiniteRHS) -> None:
        t = float(exc.t)
        bad = int(np.flatnonzero(~np.isfinite(exc.out))[0])
        names = list(self.network.layout.entry_names()) + list(self.plant.labels)
        what = names[bad] if bad < len(names) else f"entry {bad}"
        reason = f"the right-hand side returned {exc.out[bad]} in `{what}`"
        hint = (
            "check the parameters (masses, stiffnesses) and the initial state; "
            "a NaN is caught at the first evaluation that produces it."
        )
        source = probe_sources(self.network, t)  # a source returning None or NaN shows as a NaN
        if source is not None:
            reason, hint = f"{source}, so {reason}", "fix that source."
        self._fail(self._failure_message(t, exc.x, reason, hint), t, exc.x)

    def _fail_nan_switching(self, exc: NonFiniteSwitching) -> None:
        name = self.switched[exc.index]
        reason = f"the switching function of `{name}` returned nan"
        hint = NAN_SWITCHING_HINT
        self._fail(self._failure_message(float(exc.t), exc.x, reason, hint), float(exc.t), exc.x)

    def _fail_limit(self, exc: LimitReached) -> None:
        t = float(exc.t)
        elapsed = _time.perf_counter() - self._wall0
        done = (t - self.t0) / (self.t1 - self.t0)
        if exc.which == "max_rhs_calls":
            reason = (
                f"stopped by `max_rhs_calls` = {self.limits.max_rhs_calls} after {elapsed:.3g} s of "
                f"computing, at {100 * done:.3g} % of `t_span`"
            )
            hint = (
                "the solver is taking tiny steps: a stiff or badly scaled problem (check the "
                "stiffnesses and the size of the state; try an implicit method or a looser `rtol`), "
                "or raise `max_rhs_calls`."
            )
        else:
            reason = (
                f"stopped by `timeout_s` = {self.limits.timeout_s:g} s after {self.plant.calls} right-hand "
                f"sides, at {100 * done:.3g} % of `t_span`"
            )
            hint = (
                "raise `timeout_s` or shorten the run; a run this slow may be taking tiny steps "
                "(check `max_step`, the stiffnesses, `rtol`)."
            )
        self._fail(self._failure_message(t, exc.x, reason, hint), t, exc.x)
