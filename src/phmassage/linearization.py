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
    return dataclasses.replace(ctx, signals=signals)


def fd_local_jacobian(component, x, u, ctx, signal_tangents=None) -> LocalJacobian:
    """:class:`LocalJacobian` of `component` at ``(x, u, ctx)`` by forward differences.

    Parameters
    ----------
    component : AbstractPHSystem
        Evaluated through its ``state_derivative(x, u, ctx)`` and ``outputs(x, u, ctx)`` only.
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

    xd0, y0, p0 = f(x, u, ctx)
    fx, yx, px = np.zeros((n, n)), np.zeros((m, n)), np.zeros((3, n))
    for j in range(n):
        xp = x.copy()
        xp[j] += fd_step(x[j])
        h = xp[j] - x[j]
        xd, y, p = f(xp, u, ctx)
        fx[:, j] = (xd - xd0) / h
        yx[:, j] = (y - y0) / h
        px[:, j] = (p - p0) / h
    fu, yu, pu = np.zeros((n, m)), np.zeros((m, m)), np.zeros((3, m))
    for j in range(m):
        up = u.copy()
        up[j] += fd_step(u[j])
        h = up[j] - u[j]
        xd, y, p = f(x, up, ctx)
        fu[:, j] = (xd - xd0) / h
        yu[:, j] = (y - y0) / h
        pu[:, j] = (p - p0) / h
    fs, ys, ps = {}, {}, {}
    for name, tangents in (signal_tangents or {}).items():
        sigma = np.asarray(ctx.signals[name], dtype=float)
        shape = sigma.shape
        flat = sigma.reshape(-1)
        dS = np.asarray(tangents, dtype=float).reshape(flat.size, -1)
        k = dS.shape[1]
        fs_k, ys_k, ps_k = np.zeros((n, k)), np.zeros((m, k)), np.zeros((3, k))
        scale = max(1.0, float(np.max(np.abs(flat)))) if flat.size else 1.0
        for j in range(k):
            d = dS[:, j]
            size = float(np.max(np.abs(d))) if d.size else 0.0
            if size == 0.0:
                continue
            h = _SQRT_EPS * scale / size
            xd, y, p = f(x, u, _with_signal(ctx, name, (flat + h * d).reshape(shape)))
            fs_k[:, j] = (xd - xd0) / h
            ys_k[:, j] = (y - y0) / h
            ps_k[:, j] = (p - p0) / h
        fs[name], ys[name], ps[name] = fs_k, ys_k, ps_k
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
    px = np.zeros((3, x.size))
    for j in range(x.size):
        xp = x.copy()
        xp[j] += fd_step(x[j])
        px[:, j] = (powers(component, xp, u, ctx) - p0) / (xp[j] - x[j])
    pu = np.zeros((3, u.size))
    for j in range(u.size):
        up = u.copy()
        up[j] += fd_step(u[j])
        pu[:, j] = (powers(component, x, up, ctx) - p0) / (up[j] - u[j])
    ps = {}
    for name, tangents in (signal_tangents or {}).items():
        flat = np.asarray(ctx.signals[name], dtype=float)
        shape = flat.shape
        flat = flat.reshape(-1)
        dS = np.asarray(tangents, dtype=float).reshape(flat.size, -1)
        ps[name] = np.zeros((3, dS.shape[1]))
        scale = max(1.0, float(np.max(np.abs(flat)))) if flat.size else 1.0
        for j in range(dS.shape[1]):
            size = float(np.max(np.abs(dS[:, j]))) if flat.size else 0.0
            if size == 0.0:
                continue
            h = _SQRT_EPS * scale / size
            p = powers(component, x, u, _with_signal(ctx, name, (flat + h * dS[:, j]).reshape(shape)))
            ps[name][:, j] = (p - p0) / h
    return px, pu, ps


def fd_signal_jacobians(component, x, ctx=None) -> dict[str, np.ndarray]:
    """``∂σ/∂x`` (|σ|, n) of every signal `component` publishes, by forward differences of ``signals``."""
    x = np.array(x, dtype=float)
    s0 = {k: np.asarray(v, dtype=float).reshape(-1).copy() for k, v in component.signals(x, ctx).items()}
    out = {k: np.zeros((v.size, x.size)) for k, v in s0.items()}
    for j in range(x.size):
        xp = x.copy()
        xp[j] += fd_step(x[j])
        h = xp[j] - x[j]
        s = component.signals(xp, ctx)
        for k, v in s0.items():
            out[k][:, j] = (np.asarray(s[k], dtype=float).reshape(-1) - v) / h
    return out
