"""Small hand-written networks that follow the Network API, for tests, examples and benchmarks.

They implement :class:`~phmassage.simulate.protocol.SimulableNetwork` in closed form (the
Jacobian without its power rows: ``jacobian_and_powers`` returns ``(J, None)``; no
``check_structures``), plus ``rhs``, ``jacobian`` (for
:func:`~phmassage.simulate.check_jacobian`) and ``describe``.

* :class:`PressedMass` — a 1-DOF head of mass m under gravity, pulled by a spring–damper towards a
  moving setpoint ``z_d(t)`` and pressing into a Hunt–Crossley tissue at z = 0 (Δ = z), with an
  optional tangential-like store that is reset at every make (docs/physics.md §4; §6 "Contact break", rule 1).
* :class:`Oscillator` — a conservative mass–spring (no switching).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..system import StateLayout

__all__ = ["ToyEvaluation", "PressedMass", "Oscillator"]


@dataclass
class ToyEvaluation:
    """The fields of a NetworkEvaluation that the simulator and the result read."""

    xdot: np.ndarray
    storage: dict
    dissipated: dict
    time_power: dict = field(default_factory=dict)
    nonpassive: dict = field(default_factory=dict)
    port_power: dict = field(default_factory=dict)
    supplied: dict = field(default_factory=dict)
    outputs: dict = field(default_factory=dict)


class _Component:
    def __init__(self, modes=(), is_contact=False):
        self.modes = tuple(modes)
        self.is_contact = is_contact  # the switching function is Δ (the penetration limit applies)

    def mode_for(self, value):
        return 0 if value > 0 else 1


class PressedMass:
    """A head pressed into Hunt–Crossley tissue by a spring to a moving setpoint (Δ = z).

    State ``(body.z, body.p, tissue.g)``; modes of ``tissue``: 0 separated (z > 0), 1 contact.
    ``H = p²/2m + m g z + ½k_s(z − z_d)² + U(d) + ½k_t g²``, ``d = max(0, −z)`` in contact (0 when
    separated), ``U = k dⁿ⁺¹/(n + 1)``.  In contact ``ġ = β v w(v)``, ``w = (1 − tanh(v/ε))/2``
    (the store loads while the head goes down) with the force ``−β k_t g w(v)`` on the head, a
    lossless exchange; at a make ``g ← 0`` and ``E_removed = ½k_t g²``.

    Parameters
    ----------
    mass, gravity, spring, damper : float
        m (kg), g (m/s²), k_s (N/m), c_s (N·s/m).
    stiffness, exponent, alpha : float
        Hunt–Crossley k (N/mⁿ), n, α = λ/k (s/m).
    z_top, amplitude, frequency : float
        Setpoint ``z_d = z_top − A(1 − cos 2πft)/2`` (m, m, Hz); A = 0 holds it still.
    k_t, beta : float
        Tangential-like store (N/m, dimensionless); ``k_t = 0`` disables it.
    z0, v0 : float
        Initial height (m) and velocity (m/s).
    nan_after : float or None
        Make the right-hand side return NaN for t > nan_after (to test error paths).
    """

    switched_components = ("tissue",)
    power_labels = ("dissipated.press", "dissipated.tissue", "time.press")
    check_structures = None  # not made of AbstractPHSystem components

    def __init__(
        self,
        *,
        mass=0.5,
        gravity=9.81,
        spring=500.0,
        damper=5.0,
        stiffness=5e3,
        exponent=1.5,
        alpha=3.0,
        z_top=0.02,
        amplitude=0.04,
        frequency=1.0,
        k_t=0.0,
        beta=0.5,
        eps_v=0.01,
        z0=None,
        v0=0.0,
        nan_after=None,
    ):
        self.m, self.grav, self.ks, self.cs = mass, gravity, spring, damper
        self.k, self.nexp, self.alpha = stiffness, exponent, alpha
        self.z_top, self.A, self.f = z_top, amplitude, frequency
        self.kt, self.beta, self.eps_v = k_t, beta, eps_v
        self.z0 = z_top - mass * gravity / spring if z0 is None else z0
        self.v0 = v0
        self.nan_after = nan_after
        self.layout = StateLayout([("body.z", 1), ("body.p", 1), ("tissue.g", 1)])
        self.n_states = 3
        self.components = {
            "body": _Component(),
            "press": _Component(),
            "tissue": _Component(("separated", "contact"), is_contact=True),
        }

    # -------------------------------------------------------------- API
    def initial_state(self):
        return np.array([self.z0, self.m * self.v0, 0.0])

    def initial_mode(self):
        return (0 if self.z0 > 0 else 1,)

    def setpoint(self, t):
        """z_d(t) and ż_d(t), m and m/s."""
        w = 2 * math.pi * self.f
        return self.z_top - self.A * (1 - math.cos(w * t)) / 2, -self.A * w * math.sin(w * t) / 2

    def _parts(self, t, x, mode):
        z, p, g = x
        v = p / self.m
        zd, vd = self.setpoint(t)
        f_spring = -self.ks * (z - zd) - self.cs * (v - vd)
        contact = mode[0] == 1
        d = -z if (contact and z < 0) else 0.0
        dn = d**self.nexp if d > 0 else 0.0
        ddot = -v
        f_raw = self.k * dn * (1 + self.alpha * ddot)
        f_hc = f_raw if f_raw > 0 else 0.0
        if d > 0:
            p_hc = self.k * self.alpha * dn * ddot * ddot if f_raw > 0 else -self.k * dn * ddot
        else:
            p_hc = 0.0
        if contact:
            w = 0.5 * (1 - math.tanh(v / self.eps_v))
            gdot = self.beta * v * w
            f_t = -self.beta * self.kt * g * w
        else:
            gdot, f_t = 0.0, 0.0
        pdot = -self.m * self.grav + f_spring + f_hc + f_t
        if self.nan_after is not None and t > self.nan_after:
            pdot = float("nan")
        xdot = np.array([v, pdot, gdot])
        p_press = self.cs * (v - vd) ** 2
        p_time = vd * (self.ks * (z - zd) + self.cs * (v - vd))  # ∂H/∂t and the anchor's damper work
        return xdot, p_press, p_hc, -p_time, (z, v, zd, d, f_hc, g)

    def rhs_and_powers(self, t, x, mode):
        """ẋ and the powers of :attr:`power_labels`, W."""
        xdot, p_press, p_hc, p_time, _ = self._parts(t, x, mode)
        return xdot, np.array([p_press, p_hc, p_time])

    def rhs_and_powers_stacked(self, t, x, mode):
        return np.concatenate(self.rhs_and_powers(t, x, mode))

    def rhs(self, t, x, mode):
        return self._parts(t, x, mode)[0]

    def jacobian_and_powers(self, t, x, mode):
        """:meth:`jacobian`, without the power rows (None)."""
        return self.jacobian(t, x, mode), None

    def jacobian(self, t, x, mode):
        """∂ẋ/∂x in closed form (3×3)."""
        z, p, g = x
        v = p / self.m
        J = np.zeros((3, 3))
        J[0, 1] = 1 / self.m
        dpdz = -self.ks
        dpdv = -self.cs
        contact = mode[0] == 1
        if contact and z < 0:
            d = -z
            raw = self.k * d**self.nexp * (1 - self.alpha * v)
            if raw > 0:
                # f = k dⁿ (1 − α v), ∂d/∂z = −1
                dpdz += -self.k * self.nexp * d ** (self.nexp - 1) * (1 - self.alpha * v)
                dpdv += -self.k * d**self.nexp * self.alpha
        if contact:
            th = math.tanh(v / self.eps_v)
            w = 0.5 * (1 - th)
            dw = -0.5 * (1 - th * th) / self.eps_v
            dpdv += -self.beta * self.kt * g * dw
            J[1, 2] = -self.beta * self.kt * w
            J[2, 1] = self.beta * (w + v * dw) / self.m
        J[1, 0] = dpdz
        J[1, 1] = dpdv / self.m
        return J

    def _storage(self, z, v, zd, d, g):
        return {
            "body": 0.5 * self.m * v * v + self.m * self.grav * z,
            "press": 0.5 * self.ks * (z - zd) ** 2,
            "tissue": self.k * d ** (self.nexp + 1) / (self.nexp + 1) + 0.5 * self.kt * g * g,
        }

    def storages(self, t, x, mode):
        """H of body, press and tissue, J."""
        z, p, g = x
        d = -z if (mode[0] == 1 and z < 0) else 0.0
        return np.array(list(self._storage(z, p / self.m, self.setpoint(t)[0], d, g).values()))

    def evaluate(self, t, x, mode):
        xdot, p_press, p_hc, p_time, (z, v, zd, d, f_hc, g) = self._parts(t, x, mode)
        return ToyEvaluation(
            xdot=xdot,
            storage=self._storage(z, v, zd, d, g),
            dissipated={"body": 0.0, "press": p_press, "tissue": p_hc},
            time_power={"press": p_time},
            outputs={"tissue.force": f_hc, "tissue.delta": z},
        )

    def switching_functions(self, t, x, mode):
        return np.array([x[0]])

    def reset(self, t, x, mode, new_mode):
        x = np.array(x, dtype=float)
        removed = 0.0
        if new_mode[0] == 1 and mode[0] == 0:  # make: a new contact is a new spring
            removed = 0.5 * self.kt * x[2] ** 2
            x[2] = 0.0
        return x, tuple(new_mode), {"tissue": removed}

    def describe(self):
        return "PressedMass: body (z, p) -- press spring to z_d(t) -- HC tissue at z = 0"


class Oscillator:
    """Conservative mass–spring ``H = p²/2m + ½kq²`` (no switching, no dissipation)."""

    switched_components = ()
    power_labels = ("dissipated.spring",)
    check_structures = None

    def __init__(self, mass=1.0, stiffness=4.0, q0=1.0):
        self.m, self.k, self.q0 = mass, stiffness, q0
        self.layout = StateLayout([("spring.q", 1), ("spring.p", 1)])
        self.n_states = 2
        self.components = {"spring": _Component()}

    def initial_state(self):
        return np.array([self.q0, 0.0])

    def initial_mode(self):
        return ()

    def rhs(self, t, x, mode):
        return np.array([x[1] / self.m, -self.k * x[0]])

    def rhs_and_powers(self, t, x, mode):
        return self.rhs(t, x, mode), np.zeros(1)

    def rhs_and_powers_stacked(self, t, x, mode):
        return np.concatenate(self.rhs_and_powers(t, x, mode))

    def jacobian(self, t, x, mode):
        return np.array([[0.0, 1 / self.m], [-self.k, 0.0]])

    def jacobian_and_powers(self, t, x, mode):
        return self.jacobian(t, x, mode), None

    def storages(self, t, x, mode):
        return np.array([0.5 * x[1] ** 2 / self.m + 0.5 * self.k * x[0] ** 2])

    def evaluate(self, t, x, mode):
        return ToyEvaluation(
            xdot=self.rhs(t, x, mode),
            storage={"spring": float(self.storages(t, x, mode)[0])},
            dissipated={"spring": 0.0},
        )

    def switching_functions(self, t, x, mode):
        return np.zeros(0)

    def reset(self, t, x, mode, new_mode):
        return np.array(x, dtype=float), tuple(new_mode), {}

    def describe(self):
        return "Oscillator: one conservative mass-spring"
