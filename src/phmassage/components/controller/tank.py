"""The energy tank of the controller (docs/physics.md §3.4; Ferraguti et al. 2013, 2015).

With a tank the controller's state is ``(x_t, s)``: the tank ``x_t`` with ``T = ½x_t²`` and the
*reference time* s at which the setpoint (and a time-varying stiffness) is evaluated::

    ẋ_t = (σ(T)P_c − h(T)∂H_c/∂s)/x_t,      ṡ = h(T),

``σ = 1`` while ``T < T_max`` (the damping power P_c is stored, else dissipated) and ``h = 1``
while ``T > T_min`` (``h = 0`` holds the setpoint by freezing its time, so it resumes where it
stopped).  With ``transition > 0`` the gates ramp linearly over that energy band, which keeps the
right-hand side continuous.  The setpoint power ``Π = ∂H_c/∂s · ṡ`` is drawn from the tank; the
storage then has no explicit time dependence and the dissipation is ``(1 − σ)P_c``.

>>> p = TankParams(initial_energy=1.0, min_energy=0.05, max_energy=2.0)
>>> x = np.array([np.sqrt(2.0), 0.3])
>>> gates = tank_gates(p, x)
>>> gates
TankGates(T=1.0000000000000002, h=1.0, sigma=1.0)
>>> tank_state_derivative(x, gates, 0.5, 0.2)  # ((σP_c − h ∂H_c/∂s)/x_t, h)
array([0.21213203, 1.        ])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..._records import new_record
from ..._validation import as_vector, require_finite, require_nonnegative, require_positive
from ...errors import ParameterError
from .laws import tank_gate

__all__ = [
    "SetpointDerivatives",
    "TankEpisode",
    "TankGates",
    "TankParams",
    "tank_energy",
    "tank_episodes",
    "tank_gates",
    "tank_jacobian",
    "tank_state_derivative",
]


@dataclass(frozen=True)
class TankParams:
    """Energy tank of the controller (docs/physics.md §3.4; Ferraguti et al. 2013, 2015).

    Parameters
    ----------
    initial_energy : float
        T(0), J; ``min_energy ≤ initial_energy ≤ max_energy``.
    min_energy : float
        T_min > 0, J: below it the setpoint motion is held (the tank never empties, so
        ``x_t = √(2T)`` stays away from 0).
    max_energy : float
        T_max, J: above it the damping power is dissipated instead of stored (σ = 0).
    transition : float
        Width of the linear ramps of the gates σ(T) and h(T), J; 0 gives the hard switches of
        Ferraguti et al.  Must be below ``(max_energy − min_energy)/2``.

    Examples
    --------
    >>> TankParams(initial_energy=1.0, min_energy=0.05, max_energy=2.0).transition
    0.01
    """

    initial_energy: float = 1.0  # T(0), J
    min_energy: float = 0.05  # T_min, J
    max_energy: float = 2.0  # T_max, J
    transition: float = 0.01  # ramp width of σ and h, J

    def __post_init__(self):
        require_positive("min_energy", self.min_energy, scalar=True)
        require_positive("max_energy", self.max_energy, scalar=True)
        require_nonnegative("transition", self.transition, scalar=True)
        require_finite("initial_energy", self.initial_energy)
        if not self.min_energy < self.max_energy:
            raise ParameterError(
                f"`min_energy` must be below `max_energy`; got {self.min_energy!r} and {self.max_energy!r}."
            )
        if not self.min_energy <= self.initial_energy <= self.max_energy:
            raise ParameterError(
                f"`initial_energy` must lie in [min_energy, max_energy] = [{self.min_energy}, "
                f"{self.max_energy}]; got {self.initial_energy!r}."
            )
        if not self.transition < 0.5 * (self.max_energy - self.min_energy):
            raise ParameterError(
                f"`transition` must be below (max_energy − min_energy)/2 = "
                f"{0.5 * (self.max_energy - self.min_energy):g}; got {self.transition!r}."
            )

    def storage_gate(self, T: float) -> float:
        """σ(T) ∈ [0, 1]: share of the damping power stored in the tank (1 while T < T_max)."""
        return tank_gate(T, self.min_energy, self.max_energy, self.transition, False)

    def motion_gate(self, T: float) -> float:
        """h(T) ∈ [0, 1]: rate of the reference time (1 while T > T_min, 0 = setpoint held)."""
        return tank_gate(T, self.min_energy, self.max_energy, self.transition, True)


@dataclass(frozen=True)
class TankEpisode:
    """An interval during which the tank was full (σ < 1) or empty (setpoint held).

    Attributes
    ----------
    kind : {"full", "empty"}
        ``"full"``: T ≥ T_max − transition (damping power partly dissipated); ``"empty"``:
        T ≤ T_min + transition (setpoint motion slowed or held).
    t_start, t_end : float
        First and last sample time of the episode, s.
    """

    kind: str
    t_start: float
    t_end: float


class TankGates(NamedTuple):
    """The tank's energy and gates at a state: T = ½x_t² (J), h(T) and σ(T)."""

    T: float
    h: float
    sigma: float


class SetpointDerivatives(NamedTuple):
    """What the tank's Jacobian needs from an outer loop (docs/physics.md §3.4), ``' = d/ds``.

    Attributes
    ----------
    theta_gradient : ndarray (n,)
        ``∂(∂H_c/∂s)/∂θ``.
    input_rate : ndarray (n,)
        ``∂u/∂s``.
    second : float
        ``∂²H_c/∂s²`` (0 while the setpoint is held, h = 0).
    """

    theta_gradient: np.ndarray
    input_rate: np.ndarray
    second: float


def tank_gates(params: TankParams, x) -> TankGates:
    """T, h(T) and σ(T) of the controller state ``x = (x_t, s)``."""
    xt = float(x[0])
    T = 0.5 * xt * xt
    return new_record(TankGates, (T, params.motion_gate(T), params.storage_gate(T)))


def tank_state_derivative(x, gates: TankGates, damping: float, dH_ds: float) -> np.ndarray:
    """``(ẋ_t, ṡ) = ((σP_c − h ∂H_c/∂s)/x_t, h)`` at ``x = (x_t, s)`` (P_c: `damping`)."""
    return np.array([(gates.sigma * damping - gates.h * dH_ds) / float(x[0]), gates.h])


def tank_jacobian(
    params: TankParams, x, gates: TankGates, damping, dH_ds, sd: SetpointDerivatives, ratio, d, dth
):
    """``(fx (2, 2), yx (n, 2), ∂ẋ/∂(q, θ, q̇, θ̇) (2, 4n), px (3, 2))`` of the tank (docs/physics.md §3.4).

    ``ẋ_t = (σ(T)P_c − h(T)∂H_c/∂s)/x_t``, ``ṡ = h(T)``, ``T = ½x_t²``, with ``P_c = θ̇ᵀD_θθ̇``
    (`d` = D_θ): the gates' slopes are the right derivatives at their kinks (the side forward
    differences see); ``y = −τ_m`` depends on s through ``BB_θ⁻¹ ∂u/∂s`` (`ratio` = BB_θ⁻¹); of
    the powers only the dissipated ``(1 − σ(T))P_c`` depends on the own state.
    """
    n = dth.size
    xt_ = float(x[0])
    T, hg, sig = gates
    Pc, dH = damping, dH_ds
    tr = params.transition
    dsig = dh = 0.0  # dσ/dT, dh/dT: right derivatives of the linear ramps
    if tr > 0.0:
        if params.max_energy - tr <= T < params.max_energy:
            dsig = -1.0 / tr
        if params.min_energy <= T < params.min_energy + tr:
            dh = 1.0 / tr
    xtdot = (sig * Pc - hg * dH) / xt_
    fx = np.array([[dsig * Pc - dh * dH - xtdot / xt_, -hg * sd.second / xt_], [dh * xt_, 0.0]])
    yx = np.zeros((n, 2))
    yx[:, 1] = -ratio * sd.input_rate
    jf = np.zeros((2, 4 * n))
    jf[0, n : 2 * n] = (-hg / xt_) * sd.theta_gradient
    jf[0, 3 * n :] = (2.0 * sig / xt_) * (d * dth)
    px = np.zeros((3, 2))
    px[0, 0] = -dsig * xt_ * Pc
    return fx, yx, jf, px


def tank_energy(x) -> np.ndarray | float:
    """T = ½x_t², J, of a controller state (2,) or time-first states (N, 2)."""
    arr = np.asarray(x, dtype=float)
    xt_ = arr[..., 0]
    return 0.5 * xt_ * xt_


def tank_episodes(params: TankParams, t, x) -> tuple[TankEpisode, ...]:
    """Intervals of a trajectory during which the tank was full or empty (docs/physics.md §3.4).

    Parameters
    ----------
    params : TankParams
    t : array_like, shape (N,)
        Sample times, s.
    x : array_like, shape (N, 2)
        Controller states (x_t, s), time-first.

    Returns
    -------
    tuple of TankEpisode
        In time order; ``"full"`` where T ≥ T_max − max(transition, 1e-9·T_max) (σ < 1),
        ``"empty"`` where T ≤ T_min + max(transition, 1e-9·T_min) (setpoint slowed or held).
    """
    tt = as_vector("t", t)
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 2 or arr.shape != (tt.size, 2):
        raise ParameterError(f"`x` must have shape ({tt.size}, 2) (time-first); got {arr.shape}.")
    T = tank_energy(arr)
    p = params
    full = T >= p.max_energy - max(p.transition, 1e-9 * p.max_energy)
    empty = T <= p.min_energy + max(p.transition, 1e-9 * p.min_energy)
    episodes = []
    for kind, mask in (("full", full), ("empty", empty)):
        i = 0
        while i < tt.size:
            if mask[i]:
                j = i
                while j + 1 < tt.size and mask[j + 1]:
                    j += 1
                episodes.append(TankEpisode(kind, float(tt[i]), float(tt[j])))
                i = j + 1
            else:
                i += 1
    return tuple(sorted(episodes, key=lambda e: e.t_start))
