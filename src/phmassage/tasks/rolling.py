"""Rolling: a ball head rolled along a line on the body at constant preload (docs/physics.md, "Rolling").

The motion, in the tangent frame S of the massage site (z along the outward normal): after the
scenario's ramp-in, which presses the ball to the preload depth d₀, the ball centre goes out and
back along the tangent x axis,

    x(τ) = (S/2)(1 − cos 2πfτ),   z = r − d₀,      τ = t − t₀ ≥ 0,

S the length of the stroke and t₀ the ramp time (before it the reference stays at x = 0).  The
ball is the head of the arm: a :class:`~phmassage.components.ball.BallContactInterface` takes
the place of the plain contact interface (the scenario's ``head`` section,
:class:`~phmassage.components.ball.BallParams`, with ``head.rolling`` ``"compliant"`` or
``"ideal"``).  The figures of a rolling run (slip ratio, spin against ``|v_t|/(r_b − δ)``, rolling
resistance, normal force) are in :mod:`phmassage.tasks.rolling_report`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .._validation import require_nonnegative, require_positive

__all__ = ["RollingParams", "rolling_local", "ball_contact", "finish_network"]


@dataclass(frozen=True)
class RollingParams:
    """Rolling: a stroke along the tangent x axis at constant preload (docs/physics.md, "Rolling").

    Examples
    --------
    >>> p = RollingParams()
    >>> p.preload, p.stroke, p.frequency
    (0.012, 0.06, 0.5)
    """

    preload: float = 0.012  # d₀, m: commanded depth (set from the target force by the scenario)
    stroke: float = 0.06  # S, m: length of the line rolled out and back
    frequency: float = 0.5  # f, Hz: out-and-back strokes per second

    def __post_init__(self):
        require_nonnegative("preload", self.preload, scalar=True)
        require_nonnegative("stroke", self.stroke, scalar=True)
        require_positive("frequency", self.frequency, scalar=True)


def rolling_local(params: RollingParams, tau: float, head_radius: float):
    """Ball-centre position and velocity in the tangent frame S, as float 3-tuples.

    Parameters
    ----------
    params : RollingParams
    tau : float
        Time since the roll began, s (≤ 0: at rest at x = 0).
    head_radius : float
        r_b, m.

    Examples
    --------
    >>> p = RollingParams()
    >>> x, v = rolling_local(p, 0.5 / p.frequency, 0.02)      # the far end of the stroke
    >>> round(x[0], 6), round(x[2], 6), abs(v[0]) < 1e-12
    (0.06, 0.008, True)
    """
    z = head_radius - params.preload
    if tau <= 0.0:
        return (0.0, 0.0, z), (0.0, 0.0, 0.0)
    w = 2.0 * math.pi * params.frequency
    half = 0.5 * params.stroke
    return (half * (1.0 - math.cos(w * tau)), 0.0, z), (half * w * math.sin(w * tau), 0.0, 0.0)


def ball_contact(surface, config):
    """The rolling task's :class:`~phmassage.components.ball.BallContactInterface` from `config`.

    The ball is the ``head`` section (:class:`~phmassage.components.ball.BallParams`), the tissue
    laws are the ``tissue`` and ``friction`` sections (the latter for the compliant model only).
    """
    from ..components.ball import BallContactInterface

    return BallContactInterface(
        surface, config["head"], normal=config["tissue"], tangential=config["friction"]
    )


def finish_network(builder, contact, *, kernels: str = "auto"):
    """Build the network of `builder`; for the ideal rolling model, export the constraint port.

    Returns the :class:`~phmassage.network.Network`, or for ``head.rolling = "ideal"`` the
    :class:`~phmassage.network.constraint.ConstrainedNetwork` around it (the port
    ``contact.constraint`` exported with its :class:`~phmassage.network.constraint.ConstraintInput`);
    `kernels` is passed to :meth:`~phmassage.network.NetworkBuilder.build`.
    """
    if not contact.is_ideal:
        return builder.build(kernels=kernels)
    from ..network.constraint import ConstrainedNetwork, ConstraintInput

    source = ConstraintInput(3)
    builder.export("contact.constraint", source)
    return ConstrainedNetwork(
        builder.build(kernels=kernels), "contact.constraint", source, rate=contact.ball.constraint_rate
    )
