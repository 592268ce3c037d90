"""Assertions for testing port-Hamiltonian components and networks with pytest (docs/howto-testing.md).

Each assertion raises :class:`AssertionError` with a message that says by how much and where: the
state entry, the port, the component, the Jacobian entry or the ledger line.  The oracles are
independent of the code under test: central differences of the component's own ``hamiltonian``
(never its ``grad_hamiltonian``), of its ``state_derivative`` and ``outputs``, and the kernel
matrices of a Dirac structure.

* :func:`assert_power_balance` — ``∂H/∂x`` against differences of H, then pointwise
  ``dH/dt = Σ uᵀy − P_diss + P_time + P_nonpassive`` with dH/dt differenced along the flow
  (docs/physics.md §1); on a network, per component with every port power by name.
* :func:`assert_passive` — reported dissipation ≥ 0, ``dH/dt ≤ uᵀy`` (plus the declared setpoint
  and non-passive powers), and a storage that does not grow without input.
* :func:`assert_local_jacobian` — every block of ``local_jacobian`` (or of ``Network.jacobian``)
  against central differences.
* :func:`assert_dirac` — ``EFᵀ + FEᵀ = 0``, ``rank [F|E] = n`` and zero power on members.
* :func:`assert_ledger_closes` — the energy ledger of a run (docs/physics.md §6, ledger identity).

Hypothesis strategies for states, inputs and parameter records are in
:mod:`phmassage.testing.strategies` (importing this module does not need hypothesis).

Examples
--------
>>> from phmassage.components.linear import Mass
>>> assert_power_balance(Mass(2.0))
>>> assert_passive(Mass(2.0))
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .._validation import require_finite_entries, require_nonnegative
from ..errors import EnergyBalanceError, ParameterError
from ..linearization import powers
from ..system import StateLayout

__all__ = [
    "assert_power_balance",
    "assert_passive",
    "assert_local_jacobian",
    "assert_dirac",
    "assert_ledger_closes",
    "central_difference",
]

_EPS = float(np.finfo(float).eps)
_H5 = _EPS ** (1.0 / 5.0)  # step of the 4th-order differences (≈ 7e-4 relative)
_H3 = _EPS ** (1.0 / 3.0)  # step of the 2nd-order differences (≈ 6e-6 relative)
_FLOOR = 1e-3  # steps are h · max(|x_j|, _FLOOR): relative, with an absolute floor near zero
_POWER_NAMES = ("dissipated", "time", "nonpassive")


def central_difference(f, x, direction=None, h=None):
    """4th-order central difference of ``f`` at `x` (along `direction`, default every unit vector).

    Parameters
    ----------
    f : callable
        ``f(x) -> float or ndarray``.
    x : ndarray (n,)
    direction : ndarray (n,), optional
        One direction: returns the directional derivative ``f'(x)·d``; None: the Jacobian
        (columns ``∂f/∂x_j``, steps ``h · max(|x_j|, 1e-3)``).
    h : float, optional
        Step, default ``ε^(1/5) ≈ 7e-4`` (relative).

    Examples
    --------
    >>> round(float(central_difference(lambda x: x[0] ** 3, np.array([2.0]))[0]), 9)
    12.0
    """
    x = np.asarray(x, dtype=float)
    h = _H5 if h is None else float(h)

    def along(d, step):
        a, b = np.asarray(f(x + step * d), float), np.asarray(f(x - step * d), float)
        c, e = np.asarray(f(x + 2 * step * d), float), np.asarray(f(x - 2 * step * d), float)
        return (8.0 * (a - b) - (c - e)) / (12.0 * step)

    if direction is not None:
        return along(np.asarray(direction, float), h)
    cols = []
    for j in range(x.size):
        d = np.zeros(x.size)
        d[j] = 1.0
        cols.append(along(d, h * max(abs(x[j]), _FLOOR)))
    return np.stack(cols, axis=-1) if cols else np.zeros((np.size(f(x)), 0))


# ------------------------------------------------------------------------------------------ samples
def _is_network(system) -> bool:
    return hasattr(system, "storages") and hasattr(system, "evaluate") and hasattr(system, "layout")


def _port_entry_names(ports) -> list[str]:
    out = []
    for p in ports:
        out.extend([p.name] if p.dim == 1 else [f"{p.name}[{k}]" for k in range(p.dim)])
    return out


def _rows(value, size: int, count: int | None, name: str, entries=()) -> list[np.ndarray]:
    arr = np.asarray(value, dtype=float)
    arr = arr.reshape(1, -1) if arr.ndim <= 1 else arr
    if arr.shape[1] != size:
        raise ParameterError(f"`{name}` must have {size} entries (or rows of {size}); got shape {arr.shape}.")
    require_finite_entries(name, arr, entries)  # a balance at NaN fails for no fault of the system
    if count is not None and arr.shape[0] == 1:
        arr = np.repeat(arr, count, axis=0)
    return [row.copy() for row in arr]


def _component_points(component, x, u, ctx, n_samples, seed, scale):
    """The (x, u) samples: given rows, or seeded normal draws around ``default_state()``."""
    if component.signal_inputs and (ctx is None or not ctx.signals):
        names = ", ".join(f"`{s.name}`" for s in component.signal_inputs)
        raise ParameterError(
            f"{type(component).__name__} reads the signals {names}: pass `ctx` with their values, or "
            "check the component inside a network (its balance holds along network trajectories)."
        )
    rng = np.random.default_rng(seed)
    n, m = component.n_states, component.n_inputs
    if x is None:
        xs = [component.default_state() + scale * rng.standard_normal(n) for _ in range(n_samples)]
    else:
        xs = _rows(x, n, None, "x", component.layout.entry_names())
    us = (
        [scale * rng.standard_normal(m) for _ in xs]
        if u is None
        else _rows(u, m, len(xs), "u", _port_entry_names(component.ports))
    )
    if len(us) != len(xs):
        raise ParameterError(f"`u` must have one row per state of `x` ({len(xs)}); got {len(us)}.")
    return list(zip(xs, us))


def _at_time(ctx, t):
    from ..system import Context

    if ctx is None:
        return Context(t=t)
    return dataclasses.replace(ctx, t=t, cache=None)


def _fmt_point(layout: StateLayout, x) -> str:
    parts = []
    for name, size in layout.entries:
        v = x[layout.slice(name)]
        parts.append(f"{name} = {v[0]:.6g}" if size == 1 else f"{name} = {np.round(v, 6).tolist()}")
    return ", ".join(parts) or "(no states)"


# ------------------------------------------------------------------------------------------ balance
@dataclasses.dataclass(frozen=True)
class _Balance:
    """The terms of one pointwise power balance (W) and the difference error estimate."""

    rate: float  # dH/dt differenced along the flow (time included)
    ports: dict  # name -> uᵀy
    dissipated: float
    time: float
    nonpassive: float
    fd_error: float

    @property
    def residual(self) -> float:
        return self.rate - sum(self.ports.values()) + self.dissipated - self.time - self.nonpassive

    def tolerance(self, rtol: float, atol: float) -> float:
        terms = [self.rate, self.dissipated, self.time, self.nonpassive, *self.ports.values()]
        return atol + rtol * max(abs(v) for v in terms) + self.fd_error

    def describe(self) -> str:
        ports = ", ".join(f"`{k}` {v:+.6g} W" for k, v in self.ports.items()) or "none"
        return (
            f"dH/dt = {self.rate:.6g} W (differences of the storage along the flow); port powers uᵀy: "
            f"{ports}; dissipated {self.dissipated:.6g} W, time {self.time:.6g} W, "
            f"nonpassive {self.nonpassive:.6g} W"
        )


def _hint(residual: float) -> str:
    if residual < 0:
        return (
            "the storage falls faster than the books say: unreported dissipation, or a port power "
            "with the wrong sign"
        )
    return "the storage grows faster than the books say: an unreported source, or a wrong gradient sign"


def _flow_rate(storage, x, xdot, t):
    """``d/ds storage(x + s ẋ, t + s)`` at s = 0 (4th-order differences) and its round-off estimate."""
    size_x = float(np.max(np.abs(x), initial=_FLOOR))
    speed = float(np.max(np.abs(xdot), initial=0.0))
    h = _H5  # s; smaller when the state moves fast, so that the state step is ε^(1/5)·|x|
    if speed * h > _H5 * size_x:
        h = _H5 * size_x / speed
    vals = [storage(x + k * h * xdot, t + k * h) for k in (1, -1, 2, -2)]
    rate = (8.0 * (vals[0] - vals[1]) - (vals[2] - vals[3])) / (12.0 * h)
    size = max(float(np.max(np.abs(v), initial=0.0)) for v in vals)
    return rate, 4.0 * _EPS * size / h


def _check_gradient(component, x, ctx, rtol, atol, label):
    def H(xx):
        return component.hamiltonian(xx, ctx)

    fd = central_difference(H, x)
    grad = np.asarray(component.grad_hamiltonian(x, ctx), dtype=float)
    if grad.shape != (x.size,):
        raise AssertionError(f"{label}: `grad_hamiltonian` has shape {grad.shape}, expected ({x.size},).")
    h = _H5 * np.maximum(np.abs(x), _FLOOR)
    err_fd = 4.0 * _EPS * abs(H(x)) / h
    err = np.abs(grad - fd)
    scale = max(float(np.max(np.abs(grad), initial=0.0)), float(np.max(np.abs(fd), initial=0.0)))
    bound = atol + rtol * scale + err_fd
    bad = np.flatnonzero(err > bound)
    if bad.size:
        i = int(bad[np.argmax(err[bad] - bound[bad])])
        name = component.layout.entry_names()[i]
        raise AssertionError(
            f"{label}: `grad_hamiltonian` disagrees with central differences of `hamiltonian` at state "
            f"entry `{name}`: ∂H/∂x = {grad[i]:.9g}, differences give {fd[i]:.9g} (error {err[i]:.3e} > "
            f"tolerance {bound[i]:.3e}) at {_fmt_point(component.layout, x)}."
        )


def _component_balance(component, x, u, ctx, t) -> _Balance:
    c0 = _at_time(ctx, t)
    xdot = np.asarray(component.state_derivative(x, u, c0), dtype=float) if x.size else np.zeros(0)
    rate, err = _flow_rate(lambda xx, tt: component.hamiltonian(xx, _at_time(ctx, tt)), x, xdot, t)
    y = np.asarray(component.outputs(x, u, c0), dtype=float)
    ports = {}
    for p in component.ports:
        sl = component.port_slice(p.name)
        ports[p.name] = float(u[sl] @ y[sl])
    d, tp, npw = powers(component, x, u, c0)
    return _Balance(float(rate), ports, float(d), float(tp), float(npw), float(err))


def _network_mode(network, x, t, mode) -> tuple:
    """`mode` as a tuple of ints; None: ``network.initial_mode(x, t)``."""
    return network.initial_mode(x, t) if mode is None else tuple(int(k) for k in mode)


def _network_points(network, x, t, mode):
    xs = (
        [network.initial_state()]
        if x is None
        else _rows(x, network.n_states, None, "x", network.layout.entry_names())
    )
    return [(xi, _network_mode(network, xi, t, mode)) for xi in xs]


def _network_balances(network, x, t, mode) -> dict:
    """Per component (and ``"network"`` in total) the :class:`_Balance` at one state."""
    ev = network.evaluate(t, x, mode)
    names = list(network.components)
    rates, errs = _flow_rate(lambda xx, tt: network.storages(tt, xx, mode), x, ev.xdot, t)
    out = {}
    for k, c in enumerate(names):
        ports = {p: v for p, v in ev.port_power.items() if p.rpartition(".")[0] == c}
        out[c] = _Balance(
            float(rates[k]), ports, ev.dissipated[c], ev.time_power[c], ev.nonpassive[c], float(errs)
        )
    out["network"] = _Balance(
        float(np.sum(rates)),
        dict(ev.supplied),
        ev.total_dissipated,
        float(sum(ev.time_power.values())),
        float(sum(ev.nonpassive.values())),
        float(errs) * len(names),
    )
    return out


def _assert_network_balance(network, x, t, mode, rtol, atol) -> None:
    for name, bal in _network_balances(network, x, t, mode).items():
        r, tol = bal.residual, bal.tolerance(rtol, atol)
        if not abs(r) <= tol:
            where = "the network (exported ports)" if name == "network" else f"component `{name}`"
            raise AssertionError(
                f"power balance of {where} fails by {r:.3e} W (tolerance {tol:.3e} W) at t = {t:g} s, "
                f"mode {mode}: {bal.describe()}; {_hint(r)}. State: {_fmt_point(network.layout, x)}."
            )


def assert_power_balance(
    system,
    x=None,
    u=None,
    ctx=None,
    *,
    t: float = 0.0,
    mode=None,
    n_samples: int = 8,
    seed: int = 0,
    scale: float = 1.0,
    rtol: float = 1e-6,
    atol: float = 1e-9,
) -> None:
    """Assert ``dH/dt = Σ uᵀy − P_diss + P_time + P_nonpassive`` pointwise (docs/physics.md §1).

    Parameters
    ----------
    system : AbstractPHSystem or Network
        A component: first ``grad_hamiltonian`` is compared with 4th-order central differences
        of ``hamiltonian`` (the message names the state entry), then the balance with dH/dt
        differenced along ``(ẋ, t)`` (the message lists every port power).  A network: the
        balance of every component along the network flow (components whose storage depends
        on signals, such as the controller and the contact interface, are checked this way) and
        of the whole network with the powers supplied through its exported ports.
    x : ndarray (n,) or (k, n), optional
        States; default `n_samples` seeded draws ``default_state() + scale · N(0, 1)`` for a
        component, ``initial_state()`` for a network.
    u : ndarray (m,) or (k, m), optional
        Port inputs of a component (one row for all states, or one per state); default
        ``scale · N(0, 1)``.
    ctx : Context, optional
        Time, mode and input signals of a component (required when it reads signals); its time
        is replaced by `t`.
    t : float
        Time, s.
    mode : tuple of int, optional
        Network mode; default ``network.initial_mode(x, t)``.
    n_samples, seed, scale
        The default samples.
    rtol, atol : float
        Tolerance ``atol + rtol · (largest term)``, plus the estimated round-off of the differences.

    Raises
    ------
    ParameterError
        `x` or `u` of the wrong shape, or not finite (the entry named: no balance holds at NaN).
    AssertionError
        Saying by how much the balance fails, at which state, and the port powers (or the
        gradient entry that disagrees).
    """
    if _is_network(system):
        for xi, md in _network_points(system, x, t, mode):
            _assert_network_balance(system, xi, t, md, rtol, atol)
        return
    label = type(system).__name__
    for k, (xi, ui) in enumerate(_component_points(system, x, u, ctx, n_samples, seed, scale)):
        c0 = _at_time(ctx, t)
        if xi.size:
            _check_gradient(system, xi, c0, rtol, atol, f"{label} (sample {k})")
        bal = _component_balance(system, xi, ui, ctx, t)
        r, tol = bal.residual, bal.tolerance(rtol, atol)
        if not abs(r) <= tol:
            raise AssertionError(
                f"power balance of {label} fails by {r:.3e} W (tolerance {tol:.3e} W) at sample {k}: "
                f"{bal.describe()}; {_hint(r)}. State: {_fmt_point(system.layout, xi)}; inputs "
                f"{dict(zip(_port_entry_names(system.ports), np.round(ui, 6).tolist()))}."
            )


def assert_passive(
    system,
    x=None,
    u=None,
    ctx=None,
    *,
    t: float = 0.0,
    mode=None,
    allow=("time", "nonpassive"),
    n_samples: int = 8,
    seed: int = 0,
    scale: float = 1.0,
    rtol: float = 1e-6,
    atol: float = 1e-9,
) -> None:
    """Assert passivity pointwise: ``P_diss ≥ 0``, ``dH/dt ≤ uᵀy`` and, without input, ``dH/dt ≤ 0``.

    dH/dt is differenced along the flow (not taken from the component's own books); the powers
    named in `allow` (``"time"``: setpoint power ∂H/∂t, ``"nonpassive"``) are added to the
    allowance, as the ledger books them on their own lines.  Arguments as for
    :func:`assert_power_balance`; for a network the supply is the power of its exported ports
    (their sources are what they are: the "without input" check needs a network built with
    zero sources).

    Raises
    ------
    AssertionError
        Naming the sample, the port powers and the excess of dH/dt over the supply.
    """
    unknown = set(allow) - {"time", "nonpassive"}
    if unknown:
        raise ParameterError(f"`allow` may name 'time' and 'nonpassive'; got {sorted(unknown)}.")

    def check(bal: _Balance, where: str, state: str) -> None:
        if bal.dissipated < -atol:
            raise AssertionError(
                f"{where} reports negative dissipation {bal.dissipated:.6g} W (generation booked as "
                f"dissipation). State: {state}."
            )
        extra = (bal.time if "time" in allow else 0.0) + (bal.nonpassive if "nonpassive" in allow else 0.0)
        supply = sum(bal.ports.values()) + extra
        excess = bal.rate - supply
        tol = bal.tolerance(rtol, atol)
        if excess > tol:
            raise AssertionError(
                f"{where} is not passive: dH/dt exceeds the supplied power by {excess:.3e} W (tolerance "
                f"{tol:.3e} W): {bal.describe()}. State: {state}."
            )

    if _is_network(system):
        for xi, md in _network_points(system, x, t, mode):
            bal = _network_balances(system, xi, t, md)["network"]
            check(bal, f"the network (mode {md}, t = {t:g} s)", _fmt_point(system.layout, xi))
        return
    label = type(system).__name__
    points = _component_points(system, x, u, ctx, n_samples, seed, scale)
    for k, (xi, ui) in enumerate(points):
        state = _fmt_point(system.layout, xi)
        check(_component_balance(system, xi, ui, ctx, t), f"{label} (sample {k})", state)
        check(
            _component_balance(system, xi, np.zeros_like(ui), ctx, t),
            f"{label} without input (sample {k})",
            state,
        )


# ------------------------------------------------------------------------------------------ Jacobians
def _compare_block(what, got, want, rows, cols, rtol, atol):
    got = np.asarray(got, dtype=float)
    if got.shape != want.shape:
        raise AssertionError(f"`{what}` has shape {got.shape}, expected {want.shape}.")
    if not want.size:
        return
    scale = max(1.0, float(np.max(np.abs(want))))
    err = np.abs(got - want)
    bound = atol + rtol * scale
    if np.all(err <= bound):
        return
    i, j = np.unravel_index(int(np.argmax(err)), err.shape)
    raise AssertionError(
        f"`{what}`[{i}, {j}] (∂ `{rows[i]}` / ∂ `{cols[j]}`) = {got[i, j]:.9g}, central differences give "
        f"{want[i, j]:.9g} (error {err[i, j]:.3e} > tolerance {bound:.3e}; block scale {scale:.3g})."
    )


def _central_blocks(component, x, u, ctx, tangents):
    """Central differences (2nd order, steps ε^(1/3)·max(|·|, 1e-3)) of ``(ẋ, y, P)``.

    Returns ``{"x": [dẋ, dy, dP], "u": [...], <signal>: [...]}`` with one column per state entry,
    input entry or signal tangent direction.
    """
    n, m = x.size, u.size

    def f(point):
        xx, uu, cc = point
        xd = np.asarray(component.state_derivative(xx, uu, cc), float) if n else np.zeros(0)
        return xd, np.asarray(component.outputs(xx, uu, cc), float), powers(component, xx, uu, cc)

    def columns(pairs):
        """``pairs``: (point +, point −, step) per column."""
        out = [np.zeros((n, len(pairs))), np.zeros((m, len(pairs))), np.zeros((3, len(pairs)))]
        for j, (plus, minus, h) in enumerate(pairs):
            for blk, a, b in zip(out, f(plus), f(minus)):
                blk[:, j] = (a - b) / (2.0 * h)
        return out

    def shifted(v, j):
        h = _H3 * max(abs(v[j]), _FLOOR)
        d = np.zeros(v.size)
        d[j] = h
        return v + d, v - d, h

    pairs_x = [((p, u, ctx), (q, u, ctx), h) for p, q, h in (shifted(x, j) for j in range(n))]
    pairs_u = [((x, p, ctx), (x, q, ctx), h) for p, q, h in (shifted(u, j) for j in range(m))]
    blocks = {"x": columns(pairs_x), "u": columns(pairs_u)}
    for name, T in (tangents or {}).items():
        sig = np.asarray(ctx.signals[name], dtype=float)
        flat = sig.reshape(-1)
        T = np.asarray(T, dtype=float).reshape(flat.size, -1)
        h = _H3 * max(1.0, float(np.max(np.abs(flat))))
        pairs = []
        for j in range(T.shape[1]):
            cp = dataclasses.replace(
                ctx, signals={**ctx.signals, name: (flat + h * T[:, j]).reshape(sig.shape)}
            )
            cm = dataclasses.replace(
                ctx, signals={**ctx.signals, name: (flat - h * T[:, j]).reshape(sig.shape)}
            )
            pairs.append(((x, u, cp), (x, u, cm), h))
        blocks[name] = columns(pairs)
    return blocks


def assert_local_jacobian(
    system,
    x,
    u=None,
    ctx=None,
    signal_tangents=None,
    *,
    t: float = 0.0,
    mode=None,
    rtol: float = 1e-6,
    atol: float = 1e-8,
) -> None:
    """Assert that a component's ``local_jacobian`` (or a network's ``jacobian``) matches central differences.

    Parameters
    ----------
    system : AbstractPHSystem or Network
        A component: every block ``fx, fu, yx, yu`` (and ``fs, ys`` along `signal_tangents`, and
        the power rows ``px, pu, ps`` when given) against central differences of its own
        ``state_derivative``, ``outputs`` and powers.  A network: ``jacobian_and_powers(t, x,
        mode)`` against central differences of ``rhs_and_powers``.
    x : ndarray (n,)
    u : ndarray (m,), optional
        Port inputs of a component (default zero).
    ctx, signal_tangents
        As for ``local_jacobian``.
    t, mode
        Time and mode of a network (default ``initial_mode(x, t)``).
    rtol, atol : float
        Per block: ``|error| ≤ atol + rtol · max(1, max |block|)``.

    Raises
    ------
    AssertionError
        Naming the block and the entry (row and column by state entry, port entry or power line).
    """
    x = np.asarray(x, dtype=float)
    if _is_network(system):
        md = _network_mode(system, x, t, mode)
        J, JP = system.jacobian_and_powers(t, x, md)
        rows = system.layout.entry_names()
        fd = central_difference(lambda xx: system.rhs(t, xx, md), x, h=_H3)
        _compare_block("jacobian", J, fd, rows, rows, rtol, atol)
        fdp = central_difference(lambda xx: system.rhs_and_powers(t, xx, md)[1], x, h=_H3)
        _compare_block("power rows", JP, fdp, list(system.power_labels), rows, rtol, atol)
        return
    u = np.zeros(system.n_inputs) if u is None else np.asarray(u, dtype=float)
    L = system.local_jacobian(x, u, ctx, signal_tangents)
    ref = _central_blocks(system, x, u, ctx, signal_tangents)
    states = system.layout.entry_names()
    ports = _port_entry_names(system.ports)
    label = type(system).__name__
    for key in ("fx", "fu", "yx", "yu"):
        rows, (cols, col_key) = (
            (states if key[0] == "f" else ports),
            ((states, "x") if key[1] == "x" else (ports, "u")),
        )
        want = ref[col_key][0 if key[0] == "f" else 1]
        _compare_block(f"{label}.{key}", getattr(L, key), want, rows, cols, rtol, atol)
    if L.px is not None:
        _compare_block(f"{label}.px", L.px, ref["x"][2], _POWER_NAMES, states, rtol, atol)
    if L.pu is not None:
        _compare_block(f"{label}.pu", L.pu, ref["u"][2], _POWER_NAMES, ports, rtol, atol)
    for name in signal_tangents or {}:
        k = ref[name][0].shape[1]
        cols = [f"{name} direction {j}" for j in range(k)]
        _compare_block(f"{label}.fs[{name}]", L.fs.get(name), ref[name][0], states, cols, rtol, atol)
        _compare_block(f"{label}.ys[{name}]", L.ys.get(name), ref[name][1], ports, cols, rtol, atol)
        if L.ps is not None:
            _compare_block(
                f"{label}.ps[{name}]", L.ps.get(name), ref[name][2], _POWER_NAMES, cols, rtol, atol
            )


# ------------------------------------------------------------------------------------------ Dirac
def _dirac_items(d):
    """``[(label, E, F, port_dims)]`` of a KernelDirac, SwitchedDirac, network or ``(E, F[, port_dims])``."""
    if _is_network(d):
        d = d.interconnection_dirac()
    if hasattr(d, "modes") and hasattr(d, "__getitem__") and hasattr(d, "reduce"):
        return [(f"mode `{name}`", d[i].E, d[i].F, d[i].ports) for i, name in enumerate(d.modes)]
    if hasattr(d, "E") and hasattr(d, "F"):
        return [("the structure", d.E, d.F, getattr(d, "ports", None))]
    if isinstance(d, tuple | list) and len(d) in (2, 3):
        E, F = np.asarray(d[0], dtype=float), np.asarray(d[1], dtype=float)
        return [("the structure", E, F, d[2] if len(d) == 3 else None)]
    raise ParameterError(
        "`d` must be a KernelDirac, a SwitchedDirac, a network or a pair (E, F[, port_dims]); "
        f"got {type(d).__name__}."
    )


def assert_dirac(d, *, tol: float | None = None, n_samples: int = 8, seed: int = 0) -> None:
    """Assert that `d` is a Dirac structure: ``EFᵀ + FEᵀ = 0``, ``rank [F|E] = n``, members carry no power.

    Parameters
    ----------
    d : KernelDirac, SwitchedDirac (every mode), Network (its interconnection) or (E, F[, port_dims])
    tol : float, optional
        Tolerance of ``max |EFᵀ + FEᵀ|``; default :func:`phmassage.dirac.kernel.default_tolerance`.
    n_samples, seed
        Random members ``(f, e)`` of the null space of ``[F|E]`` whose total power ``eᵀf`` must
        vanish (to ``1e-12 (‖f‖² + ‖e‖²)``); the message lists the power per port.

    Raises
    ------
    AssertionError
        Naming the entry of ``EFᵀ + FEᵀ``, the rank deficit, or the port powers of a member.
    """
    from scipy.linalg import null_space

    from ..dirac.kernel import default_tolerance

    rng = np.random.default_rng(seed)
    for label, E, F, ports in _dirac_items(d):
        E, F = np.asarray(E, dtype=float), np.asarray(F, dtype=float)
        if E.shape != F.shape or E.ndim != 2:
            raise AssertionError(f"{label}: E {E.shape} and F {F.shape} must be matrices of one shape.")
        n = E.shape[1]
        names = list(ports) if ports else ["0"]
        dims = list(ports.values()) if ports else [n]
        S = E @ F.T + F @ E.T
        bound = default_tolerance(E, F) if tol is None else float(tol)
        if S.size and np.max(np.abs(S)) > bound:
            i, j = np.unravel_index(int(np.argmax(np.abs(S))), S.shape)
            raise AssertionError(
                f"{label} is not Dirac: (EFᵀ + FEᵀ)[{i}, {j}] = {S[i, j]:.3e} (tolerance {bound:.2e}); "
                f"max |EFᵀ + FEᵀ| = {np.max(np.abs(S)):.3e}."
            )
        N = null_space(np.hstack([F, E]))
        if N.shape[1] != n:
            raise AssertionError(
                f"{label} is not Dirac: dim {{(f, e): Ff + Ee = 0}} = {N.shape[1]}, expected {n} "
                f"(rank [F|E] = {2 * n - N.shape[1]})."
            )
        for _ in range(n_samples):
            c = N @ rng.standard_normal(N.shape[1])
            f, e = c[:n], c[n:]
            total = float(e @ f)
            # relative to ‖(f, e)‖², the scale of the bilinear form (‖e‖‖f‖ fails when e is rounding)
            if abs(total) > 1e-12 * float(f @ f + e @ e):
                offs = np.cumsum([0, *dims])
                per = ", ".join(
                    f"`{p}` {float(e[a:b] @ f[a:b]):+.3e}" for p, a, b in zip(names, offs[:-1], offs[1:])
                )
                raise AssertionError(
                    f"{label}: a member carries the power eᵀf = {total:.3e} W; per port: {per}."
                )


# ------------------------------------------------------------------------------------------ ledger
def assert_ledger_closes(result, rtol: float = 1e-6, atol: float = 0.0) -> None:
    """Assert that the energy ledger of a run closes (docs/physics.md §6, ledger identity).

    Parameters
    ----------
    result : SimulationResult or EnergyLedger
    rtol : float
        Relative to the energy dissipated (or, when nothing was dissipated, to the energy moved
        by the largest line).
    atol : float
        Added to the tolerance, J.

    Raises
    ------
    ParameterError
        `result` neither a SimulationResult nor an EnergyLedger; a negative or non-finite
        `rtol` or `atol`.
    AssertionError
        With the worst residual, its time, and the ledger line that moved most where the
        residual grew fastest.
    """
    ledger = getattr(result, "ledger", result)
    if not all(hasattr(ledger, m) for m in ("check", "energy_dissipated", "energy_moved")):
        raise ParameterError(
            f"`result` must be a SimulationResult or an EnergyLedger; got {type(result).__name__}."
        )
    rtol = require_nonnegative("rtol", rtol, scalar=True)
    atol = require_nonnegative("atol", atol, scalar=True)
    scale = ledger.energy_dissipated
    if scale <= 0:
        scale = ledger.energy_moved
    bound = atol + rtol * scale
    try:
        ledger.check(tol=bound)
    except EnergyBalanceError as exc:
        raise AssertionError(str(exc)) from None
