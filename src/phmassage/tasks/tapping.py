"""Tapping (tapotement): the head lifted and driven down to strike the body (docs/physics.md, "Tapping").

The motion, in the tangent frame S of the massage site (z along the outward normal; the head
centre touches the undeformed surface at ``z = r``, heights below are ``z − r``): after the
scenario's ramp-in, which brings the head to the top of the stroke, ``h`` above the surface,
each period ``T = 1/rate`` is one stroke of three parts, each a quintic smoothstep
(:func:`~phmassage.tasks.references.smoothstep`) so that they join with zero velocity and
acceleration:

* **strike** from ``h`` down to the depth ``d`` below the surface, of the duration ``T_d`` at which
  it crosses the surface at the set impact speed ``v_in``: with ``s(σ_c) = h/(h + d)``,
  ``T_d = (h + d) s'(σ_c)/v_in``;
* **hold** at ``−d`` for ``T_h = T − T_d − T_a``: the head strikes, indents the tissue and rebounds
  while the reference stands still, so the controller's spring pushes the head in during the
  first half of the tap and back out during the second (``d`` is about half the free-impact
  indentation, docs/physics.md "Tapping"), and does little net work on it;
* **lift** back up to ``h``, of duration ``T_a``.

Before the strokes begin (the ramp time) the reference waits at the top.  ``v_in`` is the
*reference's* speed: what the head really does is up to the arm and its controller (the
compliant arm overshoots it, more so tap after tap near its own resonance, about 3 Hz), so the
run measures the impact speed at every make.  The per-tap figures and their closed-form
prediction are in :mod:`phmassage.tasks.tapping_report`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .._validation import require_positive
from ..errors import ParameterError

__all__ = ["TappingParams", "tapping_local"]


@dataclass(frozen=True)
class TappingParams:
    """Tapping: strokes normal to the surface that strike it at a set speed and rate (PHYSICS §12).

    Raises
    ------
    ParameterError
        A non-positive value, or a rate too high for the strike and the lift to fit in one
        period.

    Examples
    --------
    >>> p = TappingParams()
    >>> p.height, p.depth, p.impact_speed, p.rate, p.lift_time
    (0.012, 0.0075, 0.25, 3.0, 0.08)
    >>> [round(v, 4) for v in p.durations()]          # strike, hold, lift (s)
    [0.1418, 0.1116, 0.08]
    """

    height: float = 0.012  # h, m: lift of the head above the surface at the top of a stroke
    depth: float = 0.0075  # d, m: depth of the reference below the surface while it holds
    impact_speed: float = 0.25  # v_in, m/s: reference speed when it crosses the surface
    rate: float = 3.0  # taps per second, Hz
    lift_time: float = 0.08  # T_a, s: duration of the lift back to the top

    def __post_init__(self):
        for name in ("height", "depth", "impact_speed", "rate", "lift_time"):
            require_positive(name, getattr(self, name), scalar=True)
        object.__setattr__(self, "_durations", self._stroke_durations())  # derived, not a field
        strike, hold, lift = self.durations()
        if hold < 0.0:
            raise ParameterError(
                f"`rate` = {self.rate:g} taps/s leaves no time to hold: a stroke needs the strike "
                f"T_d = {strike:.4g} s and the lift {lift:.4g} s, more than the period "
                f"{1.0 / self.rate:.4g} s. Hint: lower `rate` or `lift_time`, or raise `impact_speed`."
            )

    def durations(self) -> tuple[float, float, float]:
        """``(T_d, T_h, T_a)``: strike, hold and lift durations of one stroke, s (module docstring)."""
        return self._durations

    def _stroke_durations(self) -> tuple[float, float, float]:
        from .references import smoothstep

        h, d = self.height, self.depth
        target, lo, hi = h / (h + d), 0.0, 1.0
        for _ in range(60):  # s(σ_c) = h/(h + d) by bisection (s is increasing)
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if smoothstep(mid)[0] < target else (lo, mid)
        strike = (h + d) * smoothstep(0.5 * (lo + hi))[1] / self.impact_speed
        return strike, 1.0 / self.rate - strike - self.lift_time, self.lift_time


def _segment(z0: float, z1: float, duration: float, s: float) -> tuple[float, float]:
    """Position and velocity at time `s` of a smoothstep from `z0` to `z1` over `duration`."""
    from .references import smoothstep

    a, da, _ = smoothstep(s / duration)
    return z0 + (z1 - z0) * a, (z1 - z0) * da / duration


def tapping_local(params: TappingParams, tau: float, head_radius: float):
    """Head-centre position and velocity in the tangent frame S, as float 3-tuples.

    Parameters
    ----------
    params : TappingParams
    tau : float
        Time since the strokes began, s (≤ 0: waiting at the top).
    head_radius : float
        r, m.

    Examples
    --------
    >>> p = TappingParams()
    >>> strike, hold, lift = p.durations()
    >>> z, v = tapping_local(p, strike + hold / 2, 0.02)      # holding at the depth
    >>> round(z[2] - 0.02, 6), v[2]
    (-0.0075, 0.0)
    >>> from scipy.optimize import brentq
    >>> t_c = brentq(lambda t: tapping_local(p, t, 0.02)[0][2] - 0.02, 0.0, strike)
    >>> round(tapping_local(p, t_c, 0.02)[1][2], 9)          # crossing the surface at −v_in
    -0.25
    """
    h, d = params.height, params.depth
    if tau <= 0.0:
        return (0.0, 0.0, head_radius + h), (0.0, 0.0, 0.0)
    strike, hold, lift = params.durations()
    s = math.fmod(tau, 1.0 / params.rate)
    if s < strike:
        z, v = _segment(h, -d, strike, s)
    elif s < strike + hold:
        z, v = -d, 0.0
    else:
        z, v = _segment(-d, h, lift, min(s - strike - hold, lift))
    return (0.0, 0.0, head_radius + z), (0.0, 0.0, v)
