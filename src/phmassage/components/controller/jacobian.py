"""Local Jacobians of the controller: closed form for the outer loops ``u = … − D_θθ̇`` (A, B).

The blocks of :class:`~phmassage.linearization.LocalJacobian` of ``(ẋ, y) = ((ẋ_t, ṡ), −τ_m)``
with the shapes of :func:`~phmassage.linearization.fd_local_jacobian` (zero-size without a
tank).  Neither ẋ nor y depends on the port input θ̇ (it is read from the signal): ``fu = 0``,
``yu = 0``.  The signal block is the full ``∂(ẋ, y)/∂(q, θ, q̇, θ̇)`` (4n columns) times the
tangents of ``joint_state``.

* Inner loop (docs/physics.md §3.1): ``∂τ_m/∂(q, θ, q̇, θ̇) = BB_θ⁻¹∂u/∂(…) + (I − BB_θ⁻¹)(−K, K, −D_j,
  D_j) − BB_θ⁻¹D_sK(0, 0, −I, I)``; the motor-friction compensation changes the power books only.
* Static equivalent (§3.2): ``∂q̄/∂θ = (K + ∂l/∂q)⁻¹K`` at q̄ (the solver's
  :meth:`~.solvers.AbstractStaticSolver.sensitivity`, reused from its workspace when it was
  factorized at this q̄); with a tank also ``∂q̄/∂s``.
* Outer loop (§3.3): the θ block ``BB_θ⁻¹K ∂q̄/∂θ − diag`` of the variant
  (:meth:`theta_block` of A and B), ``∂u/∂θ̇ = −D_θ``.
* Tank (§3.4): :func:`~.tank.tank_jacobian` with the variant's
  :class:`~.tank.SetpointDerivatives`; the references give values and first derivatives only,
  so second s-derivatives inside ``∂²H_c/∂s²`` are central differences of the first ones
  (:func:`central_rate`), evaluated only while the setpoint moves (h > 0).
* Ledger powers ``P = (dissipated, time, nonpassive)``: ``∂/∂θ̇`` of ``g P_c`` is ``2gD_θθ̇``
  with ``g = 1 − σ(T)`` (tank) or 1; without a tank and with a moving setpoint or K_q(s), the
  θ gradient of the time power ∂H_c/∂s (the variant's :meth:`subtract_time_power_gradient`); the
  friction compensation and the torque-derivative term give ``∂/∂θ̇ = 2(F − D_sK)θ̇ + D_sKq̇``,
  ``∂/∂q̇ = D_sKθ̇``, ``F = (I − B_θB⁻¹)D_m``.  No power depends on s with a tank (nor on t as a
  variable without one), so no second s-derivative enters these rows.

Checked against central differences and :func:`~phmassage.linearization.fd_local_jacobian` in
``tests/unit/test_controller_jacobian.py``.

Variants C and cartesian are differenced (:func:`~phmassage.linearization.fd_local_jacobian`)
through :class:`PerturbedPointCaches`, which gives each perturbed point an evaluation cache of its
own, so that the controller's terms are computed once per point there too.
"""

from __future__ import annotations

import numpy as np

from ...linearization import LocalJacobian
from ...system import Context
from .tank import tank_jacobian

__all__ = ["ClosedFormJacobian", "PerturbedPointCaches", "central_rate"]

#: Central-difference step scale of the references' second s-derivatives.
_CBRT_EPS = float(np.finfo(float).eps) ** (1.0 / 3.0)


def central_rate(derivative, s: float):
    """``(f′(s + h) − f′(s − h))/(2h)``, ``h = ε^{1/3} max(1, |s|)``: the second derivative of a
    reference from its first derivative `derivative`.

    >>> round(central_rate(lambda s: 3.0 * s * s, 2.0), 6)  # (s³)'' at s = 2
    12.0
    """
    hs = _CBRT_EPS * max(1.0, abs(s))
    return (derivative(s + hs) - derivative(s - hs)) / (2.0 * hs)


class ClosedFormJacobian:
    """The local Jacobian of a controller whose outer loop is A or B (see the module docstring).

    Parameters
    ----------
    loop : CombinedImpedance or JointImpedance
        Provides ``theta_block(outer_terms)``, ``subtract_time_power_gradient(row, terms, MK)``
        and ``setpoint_derivatives(terms, s, MK, MKq, kq)``.
    inner : InnerLoop
    """

    def __init__(self, loop, inner):
        d = loop.damping
        self._loop = loop
        self._inner = inner
        self._d = d
        self._jy_template = inner.output_jacobian_template(d)
        self._power_velocity_map = inner.power_velocity_map(d)
        n = inner.n
        self._diag_rows = np.arange(n)
        self._diag_theta = n + np.arange(n)

    def local_jacobian(self, x, ctx, terms, tank, signal_tangents) -> LocalJacobian:
        """The blocks at the controller's `terms` (:class:`~.impedance.ControllerTerms`)."""
        n = self._inner.n
        loop = self._loop
        outer = terms.outer
        MK, MKq, kq, diag_theta = loop.theta_block(outer)
        # ∂y/∂(q, θ, q̇, θ̇) = −∂τ_m/∂(…): constant blocks, θ block −K + BB_θ⁻¹K ∂q̄/∂θ (A)
        # or −(K − BB_θ⁻¹K_θ) + BB_θ⁻¹K ∂q̄_g/∂θ (B)
        jy = self._jy_template.copy()
        jy[:, n : 2 * n] = self._inner.ratio_k[:, None] * MK
        jy[self._diag_rows, self._diag_theta] -= diag_theta
        js = terms.joint_state
        if tank is None:
            nx, fx, yx, jf = 0, np.zeros((0, 0)), np.zeros((n, 0)), None
            px = np.zeros((3, 0))
        else:
            nx = 2
            sd = loop.setpoint_derivatives(terms, float(x[1]), MK, MKq, kq)
            fx, yx, jf, px = tank_jacobian(
                tank, x, terms.gates, terms.damping, outer.dH_ds, sd, self._inner.ratio, self._d, js[3 * n :]
            )
        fs, ys, ps = {}, {}, {}
        if signal_tangents:
            for name, tangents in signal_tangents.items():
                if name == "joint_state":
                    dS = np.asarray(tangents, dtype=float).reshape(4 * n, -1)
                    ys[name] = jy @ dS
                    fs[name] = jf @ dS if jf is not None else np.zeros((0, dS.shape[1]))
                    ps[name] = self._power_rows(terms, tank, MK) @ dS
                else:  # a signal the controller does not read
                    size = np.asarray(ctx.signals[name]).size
                    kk = np.asarray(tangents).reshape(size, -1).shape[1]
                    fs[name], ys[name], ps[name] = np.zeros((nx, kk)), np.zeros((n, kk)), np.zeros((3, kk))
        return LocalJacobian(fx, np.zeros((nx, n)), yx, np.zeros((n, n)), fs, ys, px, np.zeros((3, n)), ps)

    def _power_rows(self, terms, tank, MK):
        """``∂P/∂(q, θ, q̇, θ̇)`` (3, 4n) of ``P = (dissipated, time, nonpassive)``."""
        n = self._inner.n
        js = terms.joint_state
        # dissipated g θ̇ᵀD_θθ̇ (g = 1 − σ(T) with a tank), nonpassive θ̇ᵀFθ̇ − θ̇ᵀD_sK(θ̇ − q̇)
        jp = (self._power_velocity_map @ js[2 * n :]).reshape(3, 4 * n)
        if tank is not None:
            g = 1.0 - terms.gates.sigma
            if g != 1.0:
                jp[0] *= g
            return jp  # the time power is 0 with a tank (the setpoint power is drawn from it)
        if not self._loop.is_time_varying:
            return jp
        # θ gradient of the time power ∂H_c/∂s at s = t (h = 1: setpoint_rate = dq_d/ds); row 1 is 0
        self._loop.subtract_time_power_gradient(jp[1, n : 2 * n], terms, MK)
        return jp


class PerturbedPointCaches:
    """A controller as :func:`~phmassage.linearization.fd_local_jacobian` sees it: one cache per point.

    The forward differences evaluate the unperturbed point and each perturbed one through
    ``state_derivative``, ``outputs`` and the three powers; a perturbed point comes with a context
    without cache (one context object per perturbed signal direction; the state and input
    directions share one, with their own x and u).  This adapter hands the controller, for each
    such point — the context object and the bytes of x (the controller does not read u) — a
    context with a fresh cache of its own, kept until the next point: the controller's terms are
    computed once per perturbed point, as the network's cache does for the points it evaluates.
    The input directions (the same signals, t, mode and x) are the unperturbed point: its context.
    The adapter lives for one Jacobian (workspace of that call) and holds the context it keys on,
    so an identity cannot be reused by another object meanwhile.

    Parameters
    ----------
    component : ImpedanceController
    x : ndarray
        The unperturbed state.
    ctx : Context
        The unperturbed context (given a cache of its own when it has none).
    """

    def __init__(self, component, x, ctx):
        self._component = component
        if ctx is not None and ctx.cache is None:
            ctx = Context(ctx.t, ctx.mode, ctx.signals, {})
        self._base = ctx
        self._base_x = np.asarray(x, dtype=float).tobytes()
        self._point = None  # (context, x bytes) of the current perturbed point
        self._ctx = None  # its context with a cache

    def _with_cache(self, x, ctx):
        if ctx is None or ctx.cache is not None:
            return ctx
        xb = np.asarray(x, dtype=float).tobytes()
        base = self._base
        if (
            base is not None
            and ctx.signals is base.signals
            and xb == self._base_x
            and ctx.t == base.t
            and ctx.mode == base.mode
        ):
            return base
        point = self._point
        if point is None or point[0] is not ctx or point[1] != xb:
            self._point = (ctx, xb)
            self._ctx = Context(ctx.t, ctx.mode, ctx.signals, {})
        return self._ctx

    def state_derivative(self, x, u, ctx):
        return self._component.state_derivative(x, u, self._with_cache(x, ctx))

    def outputs(self, x, u=None, ctx=None):
        return self._component.outputs(x, u, self._with_cache(x, ctx))

    def dissipated_power(self, x, u, ctx):
        return self._component.dissipated_power(x, u, self._with_cache(x, ctx))

    def time_power(self, x, ctx):
        return self._component.time_power(x, self._with_cache(x, ctx))

    def nonpassive_power(self, x, u, ctx):
        return self._component.nonpassive_power(x, u, self._with_cache(x, ctx))
