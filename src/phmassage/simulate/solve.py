"""simulate(): the stop–reset–restart loop around scipy's event-aware solvers.

The design and its modules: docs/developer.md, section "phmassage.simulate".

The contact mode is discrete state carried beside ``x``.  Each *segment* integrates one mode
with terminal events on the network's switching functions (:mod:`.guards`); at an event the
loop stops, calls ``network.reset``, books the removed energy, switches the mode and restarts.

Layout of the package, one idea per module (after diffrax's ``diffeqsolve`` over ``SaveAt`` and
``Event``, and scipy's ``OdeSolver``):

* this module: the entry point :func:`simulate`, whose keyword arguments build the policies,
  and its boundary checks of the network-dependent arguments (``x0``, ``mode0``, the network
  itself), all before anything is allocated; :func:`check_jacobian`;
* :mod:`.protocol`: :class:`~.protocol.SimulableNetwork`, what simulate reads from a network;
* :mod:`.policies`: :class:`~.policies.SolverPolicy`, :class:`~.policies.SavePolicy`,
  :class:`~.policies.EventPolicy`, frozen and validated;
* :mod:`.run`: :class:`~.run.SimulationRun`, the status machine (segments, events, restart and
  dwell rules, failures);
* :mod:`.integrate`: one segment, by the lean driver of :mod:`.driver` (default) or
  ``solve_ivp``;
* :mod:`.plant`: the ODE ``y = (x, q)`` with the ledger's energy quadratures ``q``, and the
  Jacobians given to implicit solvers;
* :mod:`.blame`: which callback of the network (a source, a component, a switching function)
  made a run fail, worked out once after the failure;
* :mod:`.assemble`: the samples of a run and the result and ledger built from them.
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import require_finite_entries
from ..errors import ParameterError, PHMassageError, SimulationError
from ..network.blame import find_culprit
from .guards import NAN_SWITCHING_HINT, mode_for_value, mode_label, mode_names
from .policies import METHODS, EventPolicy, LimitPolicy, SavePolicy, SolverPolicy
from .progress import Progress
from .protocol import missing_members
from .result import SimulationResult
from .run import SimulationRun

__all__ = ["simulate", "METHODS", "check_jacobian"]


# ---------------------------------------------------------------------- boundary checks
def _check_t_span(t_span) -> tuple[float, float]:
    try:
        t0, t1 = (float(v) for v in t_span)
    except (TypeError, ValueError):
        raise ParameterError(f"`t_span` must be a pair (t0, t1) of numbers, s; got {t_span!r}.") from None
    if not (math.isfinite(t0) and math.isfinite(t1)):
        raise ParameterError(f"`t_span` must be finite; got ({t0}, {t1}).")
    if not t1 > t0:
        raise ParameterError(f"`t_span` must satisfy t1 > t0; got ({t0}, {t1}).")
    return t0, t1


def _check_network(network, solver: SolverPolicy, check_structure: bool) -> None:
    missing = missing_members(network)
    if missing:
        raise ParameterError(
            f"`network` must have the members of phmassage.simulate.SimulableNetwork; "
            f"{type(network).__name__} lacks {', '.join(f'`{m}`' for m in missing)}."
        )
    if solver.jacobian == "network" and network.jacobian_and_powers is None:
        raise ParameterError("`jacobian='network'`: the network has no `jacobian_and_powers`.")
    if check_structure and network.check_structures is None:
        raise ParameterError("`check_structure=True`: the network has no `check_structures`.")


def _check_x0(network, x0) -> np.ndarray:
    n = int(network.n_states)
    arr = np.asarray(x0, dtype=float) if x0 is not None else None
    if arr is None or arr.shape != (n,):
        sizes: dict[str, int] = {}
        for name, size in network.layout.entries:
            comp = name.split(".", 1)[0]
            sizes[comp] = sizes.get(comp, 0) + int(size)
        parts = ", ".join(f"{c} {s}" for c, s in sizes.items())
        if arr is None:
            got = "None"
        else:
            got = "(" + ", ".join(str(s) for s in arr.shape) + ("," if arr.ndim == 1 else "") + ")"
        raise ParameterError(f"`x0` must have shape ({n},) for this network ({parts}); got {got}.")
    require_finite_entries("x0", arr, network.layout.entry_names())
    if arr.size and float(np.max(np.abs(arr))) > X0_LIMIT:
        bad = int(np.argmax(np.abs(arr)))
        name = network.layout.entry_names()[bad]
        raise ParameterError(
            f"`x0` entry `{name}` = {arr[bad]:.3g} is beyond {X0_LIMIT:.0e} in SI units: no physical "
            "state is that large, and the solver would take ever smaller steps for hours (squares of "
            "such numbers overflow). Hint: check the units of `x0`."
        )
    return arr.copy()


#: largest |entry| of a state `simulate` accepts (the same bound as the scenarios' parameters)
X0_LIMIT = 1e30


def _check_mode0(network, t0: float, x0: np.ndarray, mode0) -> tuple[int, ...]:
    """The initial mode: `mode0` (indices or names, checked against `x0`), or the mode of `x0`."""
    switched = tuple(network.switched_components)
    if mode0 is None:  # the mode each switching function gives at (t0, x0)
        if not switched:
            return ()
        s0 = _switching_at_start(network, t0, x0, tuple(0 for _ in switched))
        return tuple(mode_for_value(network, name, float(s0[i])) for i, name in enumerate(switched))
    mode = _mode_indices(network, switched, mode0)
    if switched:
        s0 = _switching_at_start(network, t0, x0, mode)
        for i, name in enumerate(switched):
            if mode_for_value(network, name, float(s0[i])) != mode[i]:
                raise ParameterError(
                    f"`mode0` is inconsistent with `x0`: component `{name}` is in mode "
                    f"'{mode_label(network, mode)}' but its switching function is {s0[i]:.3e}."
                )
    return mode


def _switching_at_start(network, t0: float, x0: np.ndarray, mode: tuple) -> np.ndarray:
    """The switching functions at the start; a callback raising there, or a NaN, is a
    SimulationError naming it (raised whatever `throw`: there is no run yet)."""
    where = f"at t = {t0:g} s (the start of `t_span`)"
    try:
        s0 = np.atleast_1d(network.switching_functions(t0, x0, mode))
    except PHMassageError:
        raise
    except Exception as exc:
        culprit = find_culprit(network, exc)
        if culprit is None:
            raise
        hint = "fix that callback (its exception is chained to this error)."
        raise SimulationError(
            f"{culprit.what} raised {type(exc).__name__} ({exc}) {where}. Hint: {hint}",
            t=t0, x=x0.copy(), mode=mode, hint=hint,
        ) from exc  # fmt: skip
    for i, name in enumerate(network.switched_components):
        if s0[i] != s0[i]:
            hint = NAN_SWITCHING_HINT
            raise SimulationError(
                f"the switching function of `{name}` returned nan {where}. Hint: {hint}",
                t=t0, x=x0.copy(), mode=mode, hint=hint,
            )  # fmt: skip
    return s0


def _mode_indices(network, switched: tuple, mode0) -> tuple[int, ...]:
    """`mode0` as mode indices: an index or a mode name per switched component (a bare name when
    there is one)."""
    names = [mode_names(network, c) for c in switched]
    valid = ", ".join(f"`{c}` ({', '.join(repr(m) for m in ms)})" for c, ms in zip(switched, names))
    entries = (mode0,) if isinstance(mode0, str) else mode0
    try:
        entries = tuple(entries)
    except TypeError:
        entries = None
    if entries is None or len(entries) != len(switched):
        raise ParameterError(
            f"`mode0` must have {len(switched)} entries (one per switched component: "
            f"{valid or 'none'}); got {mode0!r}."
        )
    mode = []
    for c, modes, m in zip(switched, names, entries):
        listed = ", ".join(map(repr, modes))
        if isinstance(m, str):
            if m not in modes:
                raise ParameterError(f"`mode0`: `{c}` has no mode {m!r}; its modes are {listed}.")
            mode.append(modes.index(m))
        elif isinstance(m, int | np.integer) and not isinstance(m, bool) and 0 <= m < len(modes):
            mode.append(int(m))
        else:
            raise ParameterError(
                f"`mode0`: the entry of `{c}` must be a mode index 0…{len(modes) - 1} or one of the "
                f"names {listed}; got {m!r}."
            )
    return tuple(mode)


# ---------------------------------------------------------------------- the entry point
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
    driver: str = "lean",
    progress: bool | None = None,
    throw: bool = True,
    check_structure: bool = False,
    max_rhs_calls: int | None = None,
    timeout_s: float | None = None,
) -> SimulationResult:
    """Integrate a network over ``t_span``, switching modes at guard crossings, with an energy ledger.

    Parameters
    ----------
    network : SimulableNetwork
        A :class:`~phmassage.network.Network`, or anything with the members of
        :class:`~phmassage.simulate.protocol.SimulableNetwork`.
    t_span : (float, float)
        Start and end time, s.
    x0 : ndarray, shape (n,), optional
        Initial state; default ``network.initial_state()``.
    mode0 : tuple of int or str, optional
        Initial mode, an index or a name per switched component (``("contact",)``), checked
        against `x0`; default the mode the switching functions give at ``(t_span[0], x0)``.
    method : {"LSODA", "RK45", "RK23", "DOP853", "Radau", "BDF", "CVODE"}
        scipy solver (LSODA by default: fastest on the pressing benchmark, see
        ``benchmarks/bench_simulate.py``), or SUNDIALS CVODE (BDF, :mod:`.cvode`; needs
        ``pip install phmassage[cvode]``).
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
        Depth −Δ, m, of a contact (``is_contact = True``: its switching function is Δ) beyond
        which the run stops with an error instead of integrating through.
    guards : sequence of Guard
        Extra user guards (stop conditions, or switches with a ``reset``).
    jacobian : None, "network", "fd", "solver" or callable
        For implicit solvers: ``"network"`` is ``network.jacobian_and_powers(t, x, mode)`` (for
        a :class:`~phmassage.network.Network`, composed from the components' closed-form or
        component-local Jacobians, with the rows of the ledger powers); None is ``"network"``
        if the network has one (not None), else ``"solver"``; ``"fd"`` forward differences of
        the whole network over the physical state; ``"solver"`` the solver's own differences
        (over all states, quadratures included); a callable ``(t, x, mode) -> (n, n)`` (another
        shape is a ParameterError).
    energy_atol : float or None
        Absolute tolerance of the ledger's energy quadratures (dissipated, supplied, … energies),
        J; default ``rtol × 1 J``: an energy line needs no tighter control than the balance it is
        checked against.  With the state's ``atol`` (1e-9 in the scenarios) the quadratures, zero
        at the start, would set the first steps' size for nothing (a third of the right-hand
        sides of 4 s of lying pressing); the residual stays ~1e-7 of the dissipated energy.
    driver : {"lean", "solve_ivp"}
        How scipy's solver is driven (bit-identical results): ``"lean"`` (:mod:`.driver`) builds
        dense output only where read and checks the network's guards from one call per step;
        ``"solve_ivp"`` is scipy's ``solve_ivp(..., dense_output=True)``.
    progress : bool or None
        Progress bar (tqdm); None shows it only when stderr is a terminal.
    throw : bool
        Raise :class:`~phmassage.errors.SimulationError` on failure (default); with False a
        failed result (``status = -1``, ``message``) is returned.
    check_structure : bool
        Debug check: call ``network.check_structures(t, x, mode)``
        (:func:`phmassage.system.check_structure` on every component: J and S skew, R and P
        ⪰ 0) at every accepted solver step, segment starts included; the first failure raises
        its :class:`~phmassage.errors.ParameterError` (naming the component, the time and the
        mode), whatever `throw`.  Off by default: it costs an eigenvalue per matrix and step.
    max_rhs_calls : int or None
        Stop the run after this many right-hand-side evaluations (a failure: SimulationError
        with the time reached, the mode, the largest state entry and a hint). None: no limit.
    timeout_s : float or None
        Stop the run after this many wall-clock seconds (likewise). None: no limit.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ParameterError
        Bad ``t_span``, ``x0``, ``method``, ``driver`` or option, or a network lacking a member of
        :class:`~phmassage.simulate.protocol.SimulableNetwork` (before anything is allocated);
        with `check_structure`, a component whose structure fails the check; a `jacobian`
        callable that raises or returns another shape than (n, n) (at its first such call).
    SimulationError
        Solver failure, NaN in the right-hand side or a switching function, a callback raising
        (named; its exception is ``__cause__``), a penetration beyond ``max_penetration``, a limit
        reached (with ``throw=True``; whatever `throw` at ``t_span[0]``, in the mode check).
    TypeError
        An unknown keyword argument.

    Notes
    -----
    The keyword arguments build a :class:`~.policies.SolverPolicy`, a
    :class:`~.policies.SavePolicy`, an :class:`~.policies.EventPolicy` and a
    :class:`~.policies.LimitPolicy` (each validates its own fields); a
    :class:`~.run.SimulationRun` integrates, and the result is assembled from its samples
    (:mod:`.assemble`).  Ledger identity (docs/physics.md §6): see
    :mod:`phmassage.simulate.ledger`.
    """
    # validation (nothing allocated yet): the policies check their own fields
    t_span = _check_t_span(t_span)
    solver = SolverPolicy(method, rtol, atol, max_step, jacobian, energy_atol, driver)
    events = EventPolicy(min_dwell, max_penetration, guards)
    save = SavePolicy(t_eval, n_points, save_dt)
    limits = LimitPolicy(max_rhs_calls, timeout_s)
    save.times(*t_span)  # t_eval within t_span
    _check_network(network, solver, bool(check_structure))
    x0 = _check_x0(network, network.initial_state() if x0 is None else x0)
    solver.state_atol(x0.size)
    mode = _check_mode0(network, t_span[0], x0, mode0)

    run = SimulationRun(
        network,
        t_span,
        x0,
        mode,
        solver=solver,
        save=save,
        events=events,
        limits=limits,
        progress=Progress.wanted(progress),
        check_structure=bool(check_structure),
    )
    return run.run().result(throw=throw)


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
