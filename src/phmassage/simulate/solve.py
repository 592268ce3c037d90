"""simulate(): the stop–reset–restart loop around scipy's ``solve_ivp`` (STYLE.md §4).

The contact mode is discrete state carried beside ``x``.  Each *segment* integrates one mode
with terminal events on the network's switching functions (:mod:`.guards`); at an event the
loop stops, calls ``network.reset``, books the removed energy, switches the mode and restarts.

Ledger quadratures
------------------
The ODE state is ``y = (x, q)``: ``q`` holds ∫P for every ledger power line (dissipated, time,
non-passive per component, supplied per exported port), integrated by the solver with its own
error control, and is kept out of ``result.x``.  The right-hand side therefore needs ẋ *and*
the powers in one pass.  Fast path: if the network has ``rhs_with_powers(t, x, mode) ->
(xdot, powers)`` and ``power_labels`` (tuple of ``"<kind>.<name>"`` with kind in
``dissipated``, ``time``, ``nonpassive``, ``supplied``), it is used; so is
:meth:`phmassage.network.Network.rhs_and_powers` (fixed order: dissipated, time and non-passive
power per component, then supplied power per exported port); otherwise
``network.evaluate`` is called and its dictionaries are read in a fixed order (slower: it
builds dictionaries on every call).

Anti-chattering (dwell rule)
----------------------------
After a component switches at ``t_s``, its make/break guard is disabled until
``t_s + min_dwell``.  If at that time the sign of its switching function contradicts the mode
(a crossing was suppressed), the switch is made then: ``network.reset`` is called as usual
(its E_removed goes on ``reset.<c>``) and the energy that the late switch makes vanish beyond
that, ``ΣH_before − ΣH_after − E_removed``, is booked on its own line ``dwell.<c>``.  A switch at
the true crossing books nothing on that line (its mismatch is left in the residual, where a
bookkeeping error would show).
"""

from __future__ import annotations

import contextlib
import math
import sys
import time as _time

import numpy as np
from scipy.integrate import solve_ivp

from ..errors import ParameterError, SimulationError
from .guards import Guard, _mode_for, mode_label, network_guards
from .ledger import EnergyLedger
from .result import Event, SimulationResult, SimulationStats

__all__ = ["simulate", "METHODS", "check_jacobian"]

_JACOBIANS = ("network", "fd", "solver")

#: Solvers by name (scipy.integrate.solve_ivp); implicit ones use a Jacobian.
METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
_IMPLICIT = ("Radau", "BDF", "LSODA")
_POWER_KINDS = ("dissipated", "time", "nonpassive", "supplied")
_EVAL_FIELDS = {
    "dissipated": "dissipated",
    "time": "time_power",
    "nonpassive": "nonpassive",
    "supplied": "supplied",
}


class _NonFinite(Exception):
    def __init__(self, t, x, out):
        super().__init__("non-finite right-hand side")
        self.t, self.x, self.out = t, x, out


# ---------------------------------------------------------------------- network plumbing
def _entry_names(network, n):
    layout = getattr(network, "layout", None)
    if layout is not None and hasattr(layout, "entry_names"):
        names = list(layout.entry_names())
        if len(names) == n:
            return names
    return [f"x[{i}]" for i in range(n)]


def _layout_entries(network, n):
    layout = getattr(network, "layout", None)
    entries = getattr(layout, "entries", None)
    if entries is not None:
        return tuple((str(a), int(b)) for a, b in entries)
    return (("x", n),)


def _storage(ev) -> dict:
    return {k: float(v) for k, v in ev.storage.items()}


class _Plant:
    """ẋ and the ledger powers in one pass, with call counting and the NaN/Inf check."""

    def __init__(self, network, t0, x0, mode0):
        self.network = network
        self.n = int(network.n_states)
        self.calls = 0
        self.uses_network_powers = False  # powers in the order of Network.rhs_and_powers
        fast = getattr(network, "rhs_with_powers", None)
        labels = getattr(network, "power_labels", None)
        if fast is None and hasattr(network, "rhs_and_powers") and hasattr(network, "exported"):
            # phmassage.network.Network: per component (dissipated, time, nonpassive), then supplied
            comps = list(network.components)
            fast = network.rhs_and_powers
            labels = [f"{kind}.{c}" for kind in ("dissipated", "time", "nonpassive") for c in comps]
            labels += [f"supplied.{p}" for p in network.exported]
            self.uses_network_powers = True
        # Network's (ẋ, powers) already stacked in one array, for `f`; only while `rhs_and_powers`
        # is the one it stacks (not overridden by a subclass or replaced on the instance)
        flat = getattr(network, "_rhs_and_powers_flat", None) if self.uses_network_powers else None
        if flat is not None and getattr(fast, "__func__", None) is not getattr(flat, "stacks", False):
            flat = None
        self._flat = flat
        if fast is not None and labels is not None:
            self.labels = tuple(labels)
            self._fast = fast
            self._keys = None
        else:
            ev = network.evaluate(t0, x0, mode0)
            keys = []
            for kind in _POWER_KINDS:
                d = getattr(ev, _EVAL_FIELDS[kind], None) or {}
                keys += [(kind, k) for k in d]
            self._keys = keys
            self.labels = tuple(f"{kind}.{k}" for kind, k in keys)
            self._fast = None
        self.nq = len(self.labels)
        self.mode = mode0
        self.progress = None

    def powers(self, t, x, mode):
        self.calls += 1
        if self._fast is not None:
            xdot, p = self._fast(t, x, mode)
            return np.asarray(xdot, dtype=float), np.asarray(p, dtype=float)
        ev = self.network.evaluate(t, x, mode)
        fields = {kind: getattr(ev, _EVAL_FIELDS[kind], None) or {} for kind in _POWER_KINDS}
        p = np.array([float(fields[kind].get(k, 0.0)) for kind, k in self._keys])
        return np.asarray(ev.xdot, dtype=float), p

    def f(self, t, y):
        n = self.n
        x = y[:n]
        flat = self._flat
        if flat is not None:
            self.calls += 1
            out = flat(t, x, self.mode)
        else:
            xdot, p = self.powers(t, x, self.mode)
            out = np.empty(n + self.nq)
            out[:n] = xdot
            out[n:] = p
        # out·out is finite iff every entry is, unless it overflows (|entries| > 1e154): then look
        if not math.isfinite(out.dot(out)):
            if not np.all(np.isfinite(out)):
                raise _NonFinite(t, x.copy(), out)
        pr = self.progress
        if pr is not None and t > pr.next_t:
            pr.update(t)
        return out

    def storage_sum(self, t, x, mode) -> float:
        return sum(_storage(self.network.evaluate(t, x, mode)).values())


class _Progress:
    def __init__(self, enabled, t0, t1):
        self.bar = None
        self.next_t = math.inf
        if not enabled:
            return
        try:
            from tqdm import tqdm
        except ImportError:  # pragma: no cover - tqdm is optional
            return
        self.t0, self.t1 = t0, t1
        self.done = t0
        self.step = (t1 - t0) / 200.0
        self.bar = tqdm(total=t1 - t0, unit="s", desc="simulate", delay=0.5, leave=False, file=sys.stderr)
        self.next_t = t0 + self.step

    def update(self, t):
        if self.bar is None:
            return
        t = min(t, self.t1)
        if t > self.done:
            self.bar.update(t - self.done)
            self.done = t
        self.next_t = t + self.step

    def close(self):
        if self.bar is not None:
            self.bar.close()


# ---------------------------------------------------------------------- validation
def _check_t_span(t_span):
    try:
        t0, t1 = (float(v) for v in t_span)
    except (TypeError, ValueError):
        raise ParameterError(f"`t_span` must be a pair (t0, t1) of numbers, s; got {t_span!r}.") from None
    if not (math.isfinite(t0) and math.isfinite(t1)):
        raise ParameterError(f"`t_span` must be finite; got ({t0}, {t1}).")
    if not t1 > t0:
        raise ParameterError(f"`t_span` must satisfy t1 > t0; got ({t0}, {t1}).")
    return t0, t1


def _check_x0(network, x0):
    n = int(network.n_states)
    arr = np.asarray(x0, dtype=float) if x0 is not None else None
    if arr is None or arr.shape != (n,):
        entries = _layout_entries(network, n)
        sizes: dict[str, int] = {}
        for name, size in entries:
            comp = name.split(".", 1)[0]
            sizes[comp] = sizes.get(comp, 0) + size
        parts = ", ".join(f"{c} {s}" for c, s in sizes.items())
        if arr is None:
            got = "None"
        else:
            got = "(" + ", ".join(str(s) for s in arr.shape) + ("," if arr.ndim == 1 else "") + ")"
        raise ParameterError(f"`x0` must have shape ({n},) for this network ({parts}); got {got}.")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ParameterError(f"`x0` must be finite; entry `{_entry_names(network, n)[bad]}` is {arr[bad]}.")
    return arr.copy()


def _positive(name, value, allow_inf=False):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` must be a positive number; got {value!r}.") from None
    if not (v > 0 and (allow_inf or math.isfinite(v))):
        raise ParameterError(f"`{name}` must be positive{'' if allow_inf else ' and finite'}; got {value!r}.")
    return v


def _save_grid(t0, t1, t_eval, n_points, save_dt):
    options = (("t_eval", t_eval), ("n_points", n_points), ("save_dt", save_dt))
    given = [a for a, v in options if v is not None]
    if len(given) > 1:
        raise ParameterError(f"give at most one of `t_eval`, `n_points`, `save_dt`; got {', '.join(given)}.")
    if t_eval is not None:
        grid = np.asarray(t_eval, dtype=float)
        if grid.ndim != 1 or grid.size == 0 or not np.all(np.isfinite(grid)):
            raise ParameterError("`t_eval` must be a non-empty 1-D array of finite times, s.")
        if np.any(np.diff(grid) <= 0):
            raise ParameterError("`t_eval` must be strictly increasing.")
        if grid[0] < t0 or grid[-1] > t1:
            raise ParameterError(
                f"`t_eval` must lie within `t_span` = ({t0}, {t1}); got [{grid[0]}, {grid[-1]}]."
            )
        return grid
    if n_points is not None:
        if isinstance(n_points, bool) or int(n_points) != n_points or n_points < 2:
            raise ParameterError(f"`n_points` must be an integer ≥ 2; got {n_points!r}.")
        return np.linspace(t0, t1, int(n_points))
    if save_dt is not None:
        dt = _positive("save_dt", save_dt)
        k = int(math.floor((t1 - t0) / dt + 1e-9))
        return t0 + dt * np.arange(k + 1)
    return None


# ---------------------------------------------------------------------- Jacobians
def _fd_jacobian(plant, t, y, mode):
    """Forward differences over the physical state only: n evaluations, rows for ẋ and the powers."""
    n, nq = plant.n, plant.nq
    x = y[:n]
    xdot0, p0 = plant.powers(t, x, mode)
    f0 = np.concatenate([xdot0, p0])
    J = np.zeros((n + nq, n + nq))
    eps = np.sqrt(np.finfo(float).eps)
    for j in range(n):
        h = eps * max(1.0, abs(x[j]))
        xp = x.copy()
        xp[j] += h
        h = xp[j] - x[j]
        xd, p = plant.powers(t, xp, mode)
        J[:n, j] = (xd - xdot0) / h
        J[n:, j] = (p - p0) / h
    del f0
    return J


def _make_jac(jacobian, network, plant, method, stats):
    n, nq = plant.n, plant.nq
    if method not in _IMPLICIT or jacobian == "solver":
        return None
    if jacobian is None or jacobian == "network":
        source = getattr(network, "jacobian", None)
        if source is None:
            if jacobian == "network":
                raise ParameterError("`jacobian='network'`: the network has no `jacobian(t, x, mode)`.")
            return None
        with_powers = getattr(network, "jacobian_and_powers", None)
        if with_powers is not None and plant.uses_network_powers:

            def jac(t, y):
                # the power rows too: without them each Newton iteration leaves the quadratures
                # one iteration behind the state (docs/developer.md, "Jacobians")
                stats.jac_calls += 1
                Jx, JP = with_powers(t, y[:n], plant.mode)
                J = np.zeros((n + nq, n + nq))
                J[:n, :n] = Jx
                J[n:, :n] = JP
                return J

            return jac
    elif jacobian == "fd":

        def jac(t, y):
            stats.jac_calls += 1
            return _fd_jacobian(plant, t, y, plant.mode)

        return jac
    else:
        source = jacobian

    def jac(t, y):
        # a user's Jacobian of ẋ only: the quadrature rows are left zero (they do not feed back)
        stats.jac_calls += 1
        Jx = np.asarray(source(t, y[:n], plant.mode), dtype=float)
        J = np.zeros((n + nq, n + nq))
        J[:n, :n] = Jx
        return J

    return jac


def check_jacobian(network, t, x, mode, jacobian=None, *, h: float = 1e-6) -> float:
    """Largest relative error of a Jacobian of ``network.rhs`` against central differences.

    Parameters
    ----------
    network : Network
    t : float
    x : ndarray, shape (n,)
    mode : tuple of int
    jacobian : callable, optional
        ``jacobian(t, x, mode) -> (n, n)``; default ``network.jacobian``.
    h : float
        Difference step.

    Returns
    -------
    float
        ``max |J − J_fd| / max(1, max |J_fd|)``.
    """
    jac = jacobian if jacobian is not None else network.jacobian
    x = np.asarray(x, dtype=float)
    J = np.asarray(jac(t, x, mode), dtype=float)
    cols = []
    for j in range(x.size):
        d = np.zeros_like(x)
        d[j] = h
        fp = np.asarray(network.rhs(t, x + d, mode))
        fm = np.asarray(network.rhs(t, x - d, mode))
        cols.append((fp - fm) / (2 * h))
    Jfd = np.stack(cols, axis=1)
    return float(np.max(np.abs(J - Jfd)) / max(1.0, float(np.max(np.abs(Jfd)))))


#: Consecutive events at one instant before the loop reports chattering.
_MAX_ZERO_LENGTH = 50


def _initial_sign(plant, guard, t, y, mode) -> float:
    """Sign of the guard just after ``t``, from an explicit-Euler probe along ẋ (restart rule)."""
    x = y[: plant.n]
    xdot, _ = plant.powers(t, x, mode)
    h = 1e-7 * max(1.0, abs(t))
    g = guard.fn(t + h, x + h * xdot, mode)
    if g > 0:
        return 1.0
    if g < 0:
        return -1.0
    return float(guard.direction) if guard.direction != 0 else 1.0


# ---------------------------------------------------------------------- messages
_SCIPY_MESSAGES = {
    "Required step size is less than spacing between numbers.": "step size below float spacing",
}


def _failure_message(network, method, t, x, mode, reason, hint):
    names = _entry_names(network, x.size)
    k = int(np.argmax(np.abs(np.where(np.isfinite(x), x, np.inf))))
    return (
        f"integration failed at t = {t:.6g} s in mode '{mode_label(network, mode)}' ({method}: {reason}); "
        f"largest state entry `{names[k]}` = {x[k]:.2g}. Hint: {hint}"
    )


# ---------------------------------------------------------------------- the loop
def simulate(
    network,
    t_span,
    x0=None,
    *,
    mode0=None,
    method: str = "LSODA",
    rtol: float = 1e-6,
    atol: float = 1e-9,
    max_step: float = math.inf,
    t_eval=None,
    n_points: int | None = None,
    save_dt: float | None = None,
    min_dwell: float = 1e-4,
    max_penetration: float | None = 0.1,
    guards=(),
    jacobian=None,
    energy_atol: float | None = None,
    progress: bool | None = None,
    throw: bool = True,
) -> SimulationResult:
    """Integrate a network over ``t_span``, switching modes at guard crossings, with an energy ledger.

    Parameters
    ----------
    network : Network
        See ``docs/developer.md`` (the Network API).
    t_span : (float, float)
        Start and end time, s.
    x0 : ndarray, shape (n,), optional
        Initial state; default ``network.initial_state()``.
    mode0 : tuple of int, optional
        Initial mode; default ``network.initial_mode()``.
    method : {"LSODA", "RK45", "RK23", "DOP853", "Radau", "BDF"}
        scipy solver (LSODA by default: fastest on the pressing benchmark, see
        ``benchmarks/bench_simulate.py``).
    rtol, atol : float
        Solver tolerances of the state; ``atol`` may be an array of shape (n,).  The ledger
        quadratures use ``rtol`` and `energy_atol`.
    max_step : float
        Largest step, s.
    t_eval : array_like, optional
        Save points, s (events are always located from the solver's dense output and added).
    n_points : int, optional
        Number of equally spaced save points over ``t_span`` (instead of ``t_eval``).
    save_dt : float, optional
        Spacing of save points, s (instead of ``t_eval``). Without any of the three, every solver
        step is saved.
    min_dwell : float
        Anti-chattering dwell time, s: a component's next switch is suppressed for this long after
        a switch (module docstring; booked on ``dwell.<c>``). 0 disables the rule.
    max_penetration : float or None
        Depth −Δ, m, beyond which the run stops with an error instead of integrating through.
    guards : sequence of Guard
        Extra user guards (stop conditions, or switches with a ``reset``).
    jacobian : None, "network", "fd", "solver" or callable
        For implicit solvers: ``"network"`` is ``network.jacobian(t, x, mode)`` (for a
        :class:`~phmassage.network.Network`, composed from the components' closed-form or
        component-local Jacobians); None is ``"network"`` if the network has one, else
        ``"solver"``; ``"fd"`` forward differences of the whole network over the physical state;
        ``"solver"`` the solver's own differences (over all states, quadratures included); a
        callable ``(t, x, mode) -> (n, n)``.
    energy_atol : float or None
        Absolute tolerance of the ledger's energy quadratures (dissipated, supplied, … energies),
        J; default ``rtol × 1 J``: an energy line needs no tighter control than the balance it is
        checked against.  With the state's ``atol`` instead (1e-9 in the scenarios) the
        quadratures, zero at the start, set the first steps' size for nothing (a third of the
        right-hand sides of 4 s of lying pressing), while the residual stays ~1e-7 of the
        dissipated energy either way.
    progress : bool or None
        Progress bar (tqdm); None shows it only when stderr is a terminal.
    throw : bool
        Raise :class:`~phmassage.errors.SimulationError` on failure (default); with False a
        failed result (``status = -1``, ``message``) is returned.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ParameterError
        Bad ``t_span``, ``x0``, ``method`` or option (before anything is allocated).
    SimulationError
        Solver failure, a non-finite right-hand side, or a penetration beyond
        ``max_penetration`` (with ``throw=True``).
    TypeError
        An unknown keyword argument.

    Notes
    -----
    Ledger identity (PHYSICS.md §6): see :mod:`phmassage.simulate.ledger`.
    """
    # ------------------------------------------------------------ validation (nothing allocated yet)
    t0, t1 = _check_t_span(t_span)
    if not isinstance(method, str) or method not in METHODS:
        raise ParameterError(f"`method` must be one of {', '.join(METHODS)}; got {method!r}.")
    if x0 is None:
        x0 = network.initial_state()
    x0 = _check_x0(network, x0)
    rtol = _positive("rtol", rtol)
    atol_arr = np.asarray(atol, dtype=float)
    n = x0.size
    if atol_arr.ndim == 0:
        _positive("atol", float(atol_arr))
    elif atol_arr.shape != (n,) or not np.all(atol_arr > 0):
        raise ParameterError(f"`atol` must be a positive number or an array of shape ({n},).")
    max_step = _positive("max_step", max_step, allow_inf=True)
    energy_atol = rtol * 1.0 if energy_atol is None else _positive("energy_atol", energy_atol)
    min_dwell = float(min_dwell)
    if not (min_dwell >= 0 and math.isfinite(min_dwell)):
        raise ParameterError(f"`min_dwell` must be non-negative and finite, s; got {min_dwell!r}.")
    if max_penetration is not None:
        max_penetration = _positive("max_penetration", max_penetration)
    grid = _save_grid(t0, t1, t_eval, n_points, save_dt)
    guards = tuple(guards)
    for g in guards:
        if not isinstance(g, Guard):
            raise ParameterError(f"`guards` must contain Guard objects; got {g!r}.")
    if jacobian is not None and not (callable(jacobian) or jacobian in _JACOBIANS):
        choices = ", ".join(map(repr, _JACOBIANS))
        raise ParameterError(f"`jacobian` must be None, one of {choices} or a callable; got {jacobian!r}.")
    if jacobian is not None and method not in _IMPLICIT:
        raise ParameterError(
            f"`jacobian` has no effect with method '{method}'; use one of {', '.join(_IMPLICIT)}."
        )
    switched = tuple(getattr(network, "switched_components", ()))
    mode = tuple(int(m) for m in (network.initial_mode() if mode0 is None else mode0))
    if len(mode) != len(switched):
        raise ParameterError(
            f"`mode0` must have {len(switched)} entries (one per switched component); got {mode!r}."
        )
    if switched:
        s0 = np.atleast_1d(network.switching_functions(t0, x0, mode))
        for i, name in enumerate(switched):
            if _mode_for(network, name, float(s0[i]), mode[i]) != mode[i]:
                raise ParameterError(
                    f"`mode0` is inconsistent with `x0`: component `{name}` is in mode "
                    f"'{mode_label(network, mode)}' but its switching function is {s0[i]:.3e}."
                )

    # ------------------------------------------------------------ set-up
    wall0 = _time.perf_counter()
    stats = SimulationStats()
    plant = _Plant(network, t0, x0, mode)
    nq = plant.nq
    atol_full = np.concatenate([np.broadcast_to(atol_arr, (n,)), np.full(nq, energy_atol)])
    jac = _make_jac(jacobian, network, plant, method, stats)
    show = progress if progress is not None else bool(getattr(sys.stderr, "isatty", lambda: False)())
    bar = _Progress(show, t0, t1)
    plant.progress = bar if bar.bar is not None else None

    names_comp = list(getattr(network, "components", {}))
    reset_lines = {c: 0.0 for c in switched}
    dwell_lines = {c: 0.0 for c in switched}
    samples_t, samples_y, samples_mode, samples_reset, samples_dwell = [], [], [], [], []

    def record(t, y, m):
        samples_t.append(float(t))
        samples_y.append(np.array(y, dtype=float))
        samples_mode.append(tuple(m))
        samples_reset.append(dict(reset_lines))
        samples_dwell.append(dict(dwell_lines))

    events: list[Event] = []
    dwell_until = {c: -math.inf for c in switched}
    status, message = 0, "the end of `t_span` was reached"
    last_fired = None  # (guard name, component) of the event that started the current segment
    n_zero_length = 0
    failure = None
    t = t0
    y = np.concatenate([x0, np.zeros(nq)])
    record(t, y, mode)

    def do_switch(t_e, y_e, m_old, m_new, guard_name, delayed, component):
        nonlocal mode
        x_e = y_e[:n]
        h_before = plant.storage_sum(t_e, x_e, m_old)
        x_new, m_after, removed = network.reset(t_e, x_e, m_old, m_new)
        x_new = np.asarray(x_new, dtype=float)
        m_after = tuple(int(v) for v in m_after)
        removed = {str(k): float(v) for k, v in (removed or {}).items()}
        h_after = plant.storage_sum(t_e, x_new, m_after)
        for c, e in removed.items():
            reset_lines[c] = reset_lines.get(c, 0.0) + e
        ev = Event(t_e, guard_name, m_old, m_after, removed, h_before, h_after, delayed)
        if delayed:
            dwell_lines[component] = dwell_lines.get(component, 0.0) + ev.mismatch
        events.append(ev)
        y_new = np.concatenate([x_new, y_e[n:]])
        mode = m_after
        plant.mode = mode
        for i, c in enumerate(switched):
            if m_after[i] != m_old[i]:
                dwell_until[c] = t_e + min_dwell
        record(t_e, y_new, mode)
        return y_new

    try:
        while t < t1:
            seg_guards = [
                g
                for g in network_guards(network, mode, max_penetration=max_penetration)
                if not (g.kind == "switch" and dwell_until.get(g.component, -math.inf) > t)
            ] + list(guards)
            pending = [d for d in dwell_until.values() if d > t]
            t_stop = min([t1] + pending)
            plant.mode = mode
            ev_fns = []
            for g in seg_guards:
                armed_sign = None
                if last_fired is not None:
                    g0 = g.fn(t, y[:n], mode)
                    related = g.name == last_fired[0] or (
                        g.component is not None and g.component == last_fired[1]
                    )
                    if g0 == 0.0 or related:
                        armed_sign = _initial_sign(plant, g, t, y, mode)
                if armed_sign is None:

                    def fn(tt, yy, _g=g):
                        return _g.fn(tt, yy[:n], plant.mode)

                else:
                    # restart rule: at the restart instant the guard takes the sign of the side it is
                    # moving to, so a value of (nearly) zero there is not a crossing
                    def fn(tt, yy, _g=g, _t0=t, _s=armed_sign):
                        if tt == _t0:
                            return _s * 1e-300
                        return _g.fn(tt, yy[:n], plant.mode)

                fn.terminal = True
                fn.direction = g.direction
                ev_fns.append(fn)
            options = dict(rtol=rtol, atol=atol_full, max_step=max_step)
            if jac is not None:
                options["jac"] = jac
            sol = solve_ivp(
                plant.f, (t, t_stop), y, method=method, events=ev_fns or None, dense_output=True, **options
            )
            stats.segments += 1
            stats.nfev += int(sol.nfev)
            stats.njev += int(sol.njev)
            stats.nlu += int(sol.nlu)
            t_end = float(sol.t[-1])
            # save points strictly inside the segment, from dense output
            if grid is None:
                inner = sol.t[1:-1]
            else:
                inner = grid[(grid > t) & (grid < t_end)]
            if inner.size and sol.sol is not None:
                ys = sol.sol(inner)
                for k, tk in enumerate(inner):
                    record(tk, ys[:, k], mode)
            if sol.status == -1:
                reason = _SCIPY_MESSAGES.get(sol.message, sol.message)
                x_bad = sol.y[:n, -1]
                failure = (
                    t_end,
                    x_bad,
                    mode,
                    _failure_message(
                        network,
                        method,
                        t_end,
                        x_bad,
                        mode,
                        reason,
                        "lower `max_step` or the tissue stiffness"
                        + (
                            ", or try an implicit method (method='Radau')."
                            if method not in _IMPLICIT
                            else "."
                        ),
                    ),
                )
                record(t_end, sol.y[:, -1], mode)
                break
            y_end = sol.y[:, -1].copy()
            fired = None
            if sol.status == 1:
                for i, te in enumerate(sol.t_events):
                    if len(te):
                        fired = i
                        t_end = float(te[-1])
                        y_end = np.array(sol.y_events[i][-1], dtype=float)
            # a stop at a dwell expiry is not a save point of a user grid (unless a switch follows)
            quiet_stop = fired is None and t_end < t1 and grid is not None
            if not quiet_stop:
                record(t_end, y_end, mode)
            t = t_end
            y = y_end
            if fired is not None:
                g = seg_guards[fired]
                if g.kind == "limit":
                    i = switched.index(g.component)
                    delta = float(np.atleast_1d(network.switching_functions(t, y[:n], mode))[i])
                    failure = (
                        t,
                        y[:n],
                        mode,
                        f"penetration of `{g.component}` reached `max_penetration` = {max_penetration:g} m "
                        f"at t = {t:.6g} s in mode '{mode_label(network, mode)}' (Δ = {delta:.4g} m); "
                        "the run was stopped rather than integrated through. Hint: check the "
                        "reference depth, the tissue stiffness, or raise `max_penetration`.",
                    )
                    break
                if g.kind == "stop" or g.reset is None:
                    status, message = 1, f"stopped by guard `{g.name}` at t = {t:.6g} s"
                    break
                n_zero_length = n_zero_length + 1 if events and events[-1].time == t else 0
                if n_zero_length >= _MAX_ZERO_LENGTH:
                    failure = (
                        t,
                        y[:n],
                        mode,
                        f"guard `{g.name}` fired {n_zero_length} times at t = {t:.6g} s without time "
                        f"advancing (mode '{mode_label(network, mode)}'): chattering. Hint: raise "
                        "`min_dwell`, or give the guard a reset that leaves its zero set.",
                    )
                    break
                new_mode = tuple(g.reset(t, y[:n], mode))
                y = do_switch(t, y, mode, new_mode, g.name, False, g.component)
                last_fired = (g.name, g.component)
                continue
            last_fired = None
            # dwell expiry: make any switch the dwell rule suppressed
            for i, c in enumerate(switched):
                if dwell_until[c] <= t and dwell_until[c] > -math.inf:
                    dwell_until[c] = -math.inf
                    value = float(np.atleast_1d(network.switching_functions(t, y[:n], mode))[i])
                    target = _mode_for(network, c, value, mode[i])
                    if target != mode[i]:
                        new_mode = list(mode)
                        new_mode[i] = target
                        if quiet_stop and samples_t[-1] != t:
                            record(t, y, mode)
                        y = do_switch(t, y, mode, tuple(new_mode), f"{c}.dwell", True, c)
                        last_fired = (f"{c}.dwell", c)
            if bar.bar is not None:
                bar.update(t)
    except _NonFinite as exc:
        bad = int(np.flatnonzero(~np.isfinite(exc.out))[0])
        names = _entry_names(network, n) + list(plant.labels)
        what = names[bad] if bad < len(names) else f"entry {bad}"
        failure = (
            float(exc.t),
            exc.x,
            mode,
            _failure_message(
                network,
                method,
                float(exc.t),
                exc.x,
                mode,
                f"the right-hand side returned {exc.out[bad]} in `{what}`",
                "check the parameters (masses, stiffnesses) and the initial state; "
                "a NaN is caught at the first evaluation that produces it.",
            ),
        )
    finally:
        bar.close()

    if failure is not None:
        status, message = -1, failure[3]
    stats.rhs_calls = plant.calls
    stats.n_events = len(events)

    # ------------------------------------------------------------ assemble result and ledger
    T = np.array(samples_t)
    Y = np.array(samples_y)
    X = Y[:, :n]
    Q = Y[:, n:]
    M = np.array(samples_mode, dtype=int).reshape(T.size, len(switched))
    storage = {c: np.zeros(T.size) for c in names_comp}
    with np.errstate(all="ignore") if failure is not None else contextlib.nullcontext():
        fast_storage = getattr(network, "storages", None)  # Network.storages: components order
        if fast_storage is not None and T.size:
            S = np.array([fast_storage(T[k], X[k], samples_mode[k]) for k in range(T.size)], dtype=float)
            for j, c in enumerate(names_comp[: S.shape[1]]):
                storage[c] = S[:, j].copy()
        else:
            for k in range(T.size):
                st = _storage(network.evaluate(T[k], X[k], samples_mode[k]))
                for c, v in st.items():
                    storage.setdefault(c, np.zeros(T.size))[k] = v
    lines = {f"storage.{c}": v for c, v in storage.items()}
    for j, label in enumerate(plant.labels):
        lines[label] = Q[:, j]
    for c in switched:
        lines[f"reset.{c}"] = np.array([s.get(c, 0.0) for s in samples_reset])
        lines[f"dwell.{c}"] = np.array([s.get(c, 0.0) for s in samples_dwell])
    extra = {c for s in samples_reset for c in s} - set(switched)
    for c in sorted(extra):  # resets booked by components that are not switched (unusual)
        lines[f"reset.{c}"] = np.array([r.get(c, 0.0) for r in samples_reset])
    ledger = EnergyLedger(T, lines, events)
    stats.wall_time = _time.perf_counter() - wall0
    result = SimulationResult(
        t=T,
        x=X,
        mode=M,
        events=events,
        stats=stats,
        status=status,
        message=message,
        ledger=ledger,
        layout=_layout_entries(network, n),
        switched_components=switched,
        mode_names={
            c: tuple(getattr(network.components[c], "modes", ()) or ("separated", "contact"))
            for c in switched
        },
        method=method,
        network=network,
    )
    if failure is not None and throw:
        hint = failure[3].split("Hint: ", 1)[-1] if "Hint: " in failure[3] else None
        err = SimulationError(failure[3], t=failure[0], x=np.asarray(failure[1]), mode=failure[2], hint=hint)
        err.result = result
        raise err
    return result
