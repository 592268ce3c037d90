"""Local linearizations of components: the blocks a network composes into its Jacobian.

A component is the map ``(x, u, σ) ↦ (ẋ, y)`` of its state `x`, port inputs `u` (stacked in port
order) and input signals σ (by name, read from ``ctx.signals``).  Its :class:`LocalJacobian` holds

* ``fx = ∂ẋ/∂x`` (n, n), ``fu = ∂ẋ/∂u`` (n, m), ``yx = ∂y/∂x`` (m, n), ``yu = ∂y/∂u`` (m, m);
* for each input signal ``name``, ``fs[name] = (∂ẋ/∂σ) dσ`` (n, k) and ``ys[name] = (∂y/∂σ) dσ``
  (m, k): derivatives along the k *tangent directions* ``dσ`` (|σ|, k) the network passes in, the
  columns of the publisher's ``∂σ/∂x_pub``.  Directional derivatives keep signals that live on a
  manifold (poses) on it to first order, and cost k evaluations instead of |σ|;
* the same for the three ledger powers ``P = (dissipated_power, time_power, nonpassive_power)``:
  ``px`` (3, n), ``pu`` (3, m), ``ps[name]`` (3, k).  The ledger integrates them as quadrature
  states; an implicit solver needs their rows too, or its Newton iterations leave the energy
  lines one iteration behind the state (a ledger residual ten times larger in the kneading runs).
  ``None`` means "not given": the network then differences that component's powers.

A publisher's ``signal_jacobians(x, ctx)`` returns ``∂σ/∂x`` (|σ|, n) for each published signal.

:func:`fd_local_jacobian` and :func:`fd_signal_jacobians` are the defaults of
:class:`phmassage.system.AbstractPHSystem`: forward differences of the component's own
``state_derivative`` / ``outputs`` / ``signals`` only (component-local, so a network Jacobian costs
a few cheap component evaluations per column instead of a whole network evaluation).  Components
with closed forms override them (the arm from Pinocchio's analytical derivatives, the controller
from the static-equivalent sensitivity); ``tests/unit/test_local_jacobians.py`` checks each one
against these differences.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "LocalJacobian",
    "fd_local_jacobian",
    "fd_power_jacobian",
    "fd_signal_jacobians",
    "fd_step",
    "powers",
]

_SQRT_EPS = float(np.sqrt(np.finfo(float).eps))
_X, _U = ("state",), ("input",)  # block keys of the state and input columns


@dataclass(frozen=True, eq=False)
class LocalJacobian:
    """Derivatives of one component's ``(ẋ, y)`` at a point (see the module docstring).

    Attributes
    ----------
    fx, fu, yx, yu : ndarray
        ``∂ẋ/∂x`` (n, n), ``∂ẋ/∂u`` (n, m), ``∂y/∂x`` (m, n), ``∂y/∂u`` (m, m).
    fs, ys : dict[str, ndarray]
        Per input signal, ``(∂ẋ/∂σ) dσ`` (n, k) and ``(∂y/∂σ) dσ`` (m, k) along the tangent
        directions that were passed in.
    px, pu : ndarray or None
        ``∂P/∂x`` (3, n) and ``∂P/∂u`` (3, m) of the powers ``P = (dissipated, time, nonpassive)``.
    ps : dict[str, ndarray] or None
        Per input signal, ``(∂P/∂σ) dσ`` (3, k).
    """

    fx: np.ndarray
    fu: np.ndarray
    yx: np.ndarray
    yu: np.ndarray
    fs: dict = field(default_factory=dict)
    ys: dict = field(default_factory=dict)
    px: np.ndarray | None = None
    pu: np.ndarray | None = None
    ps: dict | None = None


def fd_step(value: float) -> float:
    """Forward-difference step for an entry of size `value`: ``√ε · max(1, |value|)``."""
    return _SQRT_EPS * max(1.0, abs(value))


def _with_signal(ctx, name, value):
    signals = dict(ctx.signals)
    signals[name] = value
    return dataclasses.replace(ctx, signals=signals, cache=None)


def _directions(x, u, ctx, signal_tangents):
    """Forward-difference columns: ``(block, j, x', u', ctx', h)`` for each entry of x and u, then
    for each signal tangent direction (zero directions are skipped).  The perturbed points are
    evaluated without the network's cache of the unperturbed one (``ctx.without_cache()``)."""
    pctx = None if ctx is None else ctx.without_cache()
    for j in range(x.size):
        xp = x.copy()
        xp[j] += fd_step(x[j])
        yield _X, j, xp, u, pctx, xp[j] - x[j]
    for j in range(u.size):
        up = u.copy()
        up[j] += fd_step(u[j])
        yield _U, j, x, up, pctx, up[j] - u[j]
    for name, tangents in (signal_tangents or {}).items():
        sigma = np.asarray(ctx.signals[name], dtype=float)
        flat = sigma.reshape(-1)
        dS = np.asarray(tangents, dtype=float).reshape(flat.size, -1)
        scale = max(1.0, float(np.max(np.abs(flat)))) if flat.size else 1.0
        for j in range(dS.shape[1]):
            d = dS[:, j]
            size = float(np.max(np.abs(d))) if d.size else 0.0
            if size == 0.0:
                continue
            h = _SQRT_EPS * scale / size
            yield ("signal", name), j, x, u, _with_signal(ctx, name, (flat + h * d).reshape(sigma.shape)), h


def _signal_columns(signal_tangents):
    """Number of tangent directions per signal, keyed ``("signal", name)``."""
    out = {}
    for name, T in (signal_tangents or {}).items():
        T = np.asarray(T)
        out[("signal", name)] = T.reshape(T.shape[0], -1).shape[1]
    return out


def fd_local_jacobian(component, x, u, ctx, signal_tangents=None) -> LocalJacobian:
    """:class:`LocalJacobian` of `component` at ``(x, u, ctx)`` by forward differences.

    Parameters
    ----------
    component : AbstractPHSystem
        Evaluated through its ``state_derivative(x, u, ctx)``, ``outputs(x, u, ctx)`` and the
        three power methods only.
    x : ndarray (n,)
        Own state.
    u : ndarray (m,)
        Port inputs.
    ctx : Context or None
        Time, mode and input-signal values.
    signal_tangents : dict[str, ndarray (|σ|, k)] or None
        Tangent directions per input signal; signals without an entry get no ``fs``/``ys`` block.
    """
    x = np.array(x, dtype=float)
    u = np.array(u, dtype=float)
    n, m = x.size, u.size

    def f(xx, uu, cc):
        xd = np.asarray(component.state_derivative(xx, uu, cc), dtype=float) if n else np.zeros(0)
        y = np.asarray(component.outputs(xx, uu, cc), dtype=float) if m else np.zeros(0)
        return xd, y, powers(component, xx, uu, cc)

    base = f(x, u, ctx)
    cols = {_X: n, _U: m, **_signal_columns(signal_tangents)}
    blocks = {b: (np.zeros((n, k)), np.zeros((m, k)), np.zeros((3, k))) for b, k in cols.items()}
    for block, j, xx, uu, cc, h in _directions(x, u, ctx, signal_tangents):
        for out, value, value0 in zip(blocks[block], f(xx, uu, cc), base):
            out[:, j] = (value - value0) / h
    (fx, yx, px), (fu, yu, pu) = blocks.pop(_X), blocks.pop(_U)
    fs = {key[1]: b[0] for key, b in blocks.items()}
    ys = {key[1]: b[1] for key, b in blocks.items()}
    ps = {key[1]: b[2] for key, b in blocks.items()}
    return LocalJacobian(fx, fu, yx, yu, fs, ys, px, pu, ps)


def powers(component, x, u, ctx) -> np.ndarray:
    """The ledger powers ``(dissipated_power, time_power, nonpassive_power)`` of `component`, W."""
    return np.array(
        [
            float(component.dissipated_power(x, u, ctx)),
            float(component.time_power(x, ctx)),
            float(component.nonpassive_power(x, u, ctx)),
        ]
    )


def fd_power_jacobian(component, x, u, ctx, signal_tangents=None):
    """``(px, pu, ps)`` of `component` by forward differences of :func:`powers` only."""
    x = np.array(x, dtype=float)
    u = np.array(u, dtype=float)
    p0 = powers(component, x, u, ctx)
    cols = {_X: x.size, _U: u.size, **_signal_columns(signal_tangents)}
    out = {b: np.zeros((3, k)) for b, k in cols.items()}
    for block, j, xx, uu, cc, h in _directions(x, u, ctx, signal_tangents):
        out[block][:, j] = (powers(component, xx, uu, cc) - p0) / h
    px, pu = out.pop(_X), out.pop(_U)
    return px, pu, {key[1]: b for key, b in out.items()}


def fd_signal_jacobians(component, x, ctx=None) -> dict[str, np.ndarray]:
    """``∂σ/∂x`` (|σ|, n) of every signal `component` publishes, by forward differences of ``signals``."""
    x = np.array(x, dtype=float)
    s0 = {k: np.asarray(v, dtype=float).reshape(-1).copy() for k, v in component.signals(x, ctx).items()}
    out = {k: np.zeros((v.size, x.size)) for k, v in s0.items()}
    pctx = None if ctx is None else ctx.without_cache()
    for j in range(x.size):
        xp = x.copy()
        xp[j] += fd_step(x[j])
        h = xp[j] - x[j]
        s = component.signals(xp, pctx)
        for k, v in s0.items():
            out[k][:, j] = (np.asarray(s[k], dtype=float).reshape(-1) - v) / h
    return out
