"""Springs, dampers and friction: linear spatial elements, the tangential tissue element (docs/physics.md §6).

* :class:`SpatialSpring` — linear 6-D spring ``H = ½ δᵀKδ`` on a small deflection δ (state),
  port twist in / wrench out; :class:`SpatialDamper` — ``W = D V``, dissipation ``VᵀDV``.
  For the human support (docs/physics.md §9.3) or generic use.
* :class:`KineticFriction` — regularized kinetic Coulomb friction in the contact frame
  (the slider law of docs/physics.md §6 "Slider", erratum 18): ``f_t = μ f_n v_t/√(|v_t|² + ε_v²)``,
  ``τ_z = μ r_c f_n ω_z/√(ω_z² + ε_ω²)`` (the efforts the element presents; the wrench on the
  head is their negative), dissipation ≥ 0.
* :class:`TangentialSpringSlider` — the recommended tangential tissue element (docs/physics.md §6):
  the SE(2)×ℝ spring ``P = ½k_t(x² + y²) + ½k_φφ²`` **in series** with a regularized kinetic
  Coulomb slider (elasto-plastic, Dahl type), continuous in the state (no clips in the ODE).

Sign convention (docs/conventions.md): every port is effort_out (flow in, effort out) and its
``eᵀf`` is the power **into** the element.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._validation import (
    as_matrix,
    as_params,
    require_nonnegative,
    require_positive,
    require_psd,
    require_spd,
)
from ..errors import ParameterError
from ..kernels import jitable
from ..ports import EFFORT_OUT, PortKind, PowerPort, SignalPort
from ..system import AbstractPHSystem, Context

_sqrt, _cos, _sin = math.sqrt, math.cos, math.sin


__all__ = [
    "FrictionEffort",
    "kinetic_friction",
    "SliderCoefficients",
    "SliderRates",
    "SliderPartials",
    "SliderEvaluation",
    "spring_slider",
    "spring_slider_partials",
    "SpatialSpring",
    "SpatialDamper",
    "KineticFrictionParams",
    "KineticFriction",
    "TangentialTissueParams",
    "TangentialSpringSlider",
]


def _set(obj, name: str, check) -> None:
    """Replace field `name` of a frozen dataclass by ``float(check(name, value))``."""
    object.__setattr__(obj, name, float(check(name, getattr(obj, name), scalar=True)))


def _as_6x6(name: str, value, *, definite: bool) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.eye(6) * float(arr)
    elif arr.ndim == 1:
        if arr.shape != (6,):
            raise ParameterError(
                f"`{name}` must be a scalar, a 6-vector or a 6×6 matrix; got shape {arr.shape}."
            )
        arr = np.diag(arr)
    arr = as_matrix(name, arr, (6, 6))
    return require_spd(name, arr, 6) if definite else require_psd(name, arr, 6)


# ----------------------------------------------------------------------------- spatial spring / damper


class SpatialSpring(AbstractPHSystem):
    """Linear spatial spring on a small 6-D deflection (docs/physics.md §9.3, human support).

    State ``δ = (δp, δθ)`` (m, rad; linear first), ``δ̇ = V``; ``H = ½ δᵀKδ``; port ``port``
    (6, spatial, effort_out): twist V in, wrench ``W = Kδ`` out (the wrench the body applies on
    the spring; the body receives ``−W``). Valid for small rotations (δθ is not a rotation
    vector on SO(3)).  The five members of the contract; outputs, ẋ and powers are its defaults.

    Parameters
    ----------
    stiffness : float, (6,) or (6, 6)
        K, symmetric positive definite (N/m on the linear, N·m/rad on the angular block).
    frame : str
        Frame of the port, for documentation ("world").

    Examples
    --------
    >>> s = SpatialSpring([1e3, 1e3, 2e3, 10.0, 10.0, 10.0])
    >>> x = np.array([0.01, 0, 0, 0, 0, 0.1])
    >>> s.hamiltonian(x), s.outputs(x)[[0, 5]].tolist()
    (0.1, [10.0, 1.0])
    """

    state_layout = (("deflection", 6),)

    def __init__(self, stiffness, *, frame: str = "world"):
        self.stiffness = _as_6x6("stiffness", stiffness, definite=True)
        self.ports = (PowerPort("port", 6, EFFORT_OUT, PortKind.SPATIAL, frame),)
        self._g = np.eye(6)
        self._zero = np.zeros((6, 6))

    def hamiltonian(self, x, ctx: Context | None = None) -> float:
        return 0.5 * float(x @ self.stiffness @ x)

    def grad_hamiltonian(self, x, ctx: Context | None = None):
        return self.stiffness @ x

    def structure(self, x, ctx: Context | None = None):
        return self._zero, self._zero, self._g


class SpatialDamper(AbstractPHSystem):
    """Linear spatial damper, state-less, a feed-through (docs/physics.md §1): ``W = D V``, loss ``VᵀDV``.

    Port ``port`` (6, spatial, effort_out): twist V in, wrench ``W = D V`` out.  Declared by its
    feed-through ``(S, P) = (0, D)`` alone; outputs and dissipated power are the contract's
    defaults (``y = P u``, ``uᵀPu``).

    Parameters
    ----------
    damping : float, (6,) or (6, 6)
        D, symmetric positive semidefinite (N·s/m, N·m·s/rad).

    Examples
    --------
    >>> d = SpatialDamper(2.0)
    >>> V = np.array([1.0, 0, 0, 0, 0, 0.5])
    >>> d.outputs(np.zeros(0), V).tolist(), d.dissipated_power(np.zeros(0), V)
    ([2.0, 0.0, 0.0, 0.0, 0.0, 1.0], 2.5)
    """

    state_layout = ()

    def __init__(self, damping, *, frame: str = "world"):
        self.damping = _as_6x6("damping", damping, definite=False)
        self.ports = (PowerPort("port", 6, EFFORT_OUT, PortKind.SPATIAL, frame),)
        self._skew = np.zeros((6, 6))

    def feedthrough(self, x, ctx: Context | None = None):
        """``(S, P) = (0, D)``: exact, the damper is linear."""
        return self._skew, self.damping


# ----------------------------------------------------------------------------- kinetic friction


@dataclass(frozen=True)
class KineticFrictionParams:
    """Regularized kinetic Coulomb friction (docs/physics.md §6; defaults §9.4).

    Parameters
    ----------
    friction_coefficient : float
        μ ≥ 0 (0.4 dry skin, 0.1 oiled).
    contact_radius : float
        r_c > 0, m (torsional friction arm).
    velocity_regularization : float
        ε_v > 0, m/s.
    angular_regularization : float or None
        ε_ω > 0, rad/s; ``ε_v / r_c`` if None.
    """

    friction_coefficient: float = 0.4  # μ
    contact_radius: float = 0.01  # r_c, m
    velocity_regularization: float = 1e-3  # ε_v, m/s
    angular_regularization: float | None = None  # ε_ω, rad/s (default ε_v / r_c)

    def __post_init__(self):
        s = object.__setattr__
        _set(self, "friction_coefficient", require_nonnegative)
        _set(self, "contact_radius", require_positive)
        _set(self, "velocity_regularization", require_positive)
        if self.angular_regularization is None:
            s(self, "angular_regularization", self.velocity_regularization / self.contact_radius)
        _set(self, "angular_regularization", require_positive)


_TANGENT_PORT = PowerPort("contact", 3, EFFORT_OUT, PortKind.GENERIC, "contact")
_NORMAL_FORCE = SignalPort("normal_force", 1, "normal contact force f_n ≥ 0, N")


def _normal_force(ctx) -> float:
    """The ``normal_force`` input signal of `ctx` (0 without a context)."""
    return float(ctx.signals["normal_force"][0]) if ctx is not None else 0.0


class FrictionEffort(NamedTuple):
    """Value of the regularized kinetic friction law (:func:`kinetic_friction`)."""

    force_x: float  # w_x = a v_x, N
    force_y: float  # w_y = a v_y, N
    torque: float  # τ_z = b ω_z, N·m
    power: float  # dissipated power wᵀ(v_t, ω_z) ≥ 0, W
    translational: float  # a = μ f_n/√(|v_t|² + ε_v²) ≥ 0, N·s/m
    torsional: float  # b = μ r_c f_n/√(ω_z² + ε_ω²) ≥ 0, N·m·s/rad


@jitable
def kinetic_friction(
    vx: float,
    vy: float,
    wz: float,
    normal_force: float,
    friction_coefficient: float,
    contact_radius: float,
    velocity_regularization_2: float,
    angular_regularization_2: float,
) -> FrictionEffort:
    """Regularized kinetic Coulomb friction on floats (docs/physics.md §6 "Slider", erratum 18).

    No storage; for the slip ``(v_x, v_y, ω_z)`` and ``f_n`` (negative values read as 0)

        w = (a v_x, a v_y, b ω_z),   a = μ f_n/√(|v_t|² + ε_v²),   b = μ r_c f_n/√(ω_z² + ε_ω²),

    a resistive law ``w = C(slip) slip`` with ``C = diag(a, a, b) ⪰ 0``, dissipating
    ``P = wᵀ slip ≥ 0``.  The regularizations enter squared (``ε_v²``, ``ε_ω²``).

    Examples
    --------
    >>> e = kinetic_friction(1.0, 0.0, 0.0, 10.0, 0.5, 0.01, 1e-6, 0.01)
    >>> round(e.force_x, 4), e.power > 0
    (5.0, True)
    """
    fn = normal_force if normal_force > 0.0 else 0.0
    a = friction_coefficient * fn / _sqrt(vx * vx + vy * vy + velocity_regularization_2)
    b = friction_coefficient * contact_radius * fn / _sqrt(wz * wz + angular_regularization_2)
    fx, fy, tz = a * vx, a * vy, b * wz
    return FrictionEffort(fx, fy, tz, fx * vx + fy * vy + tz * wz, a, b)


class KineticFriction(AbstractPHSystem):
    """Regularized kinetic Coulomb friction in the contact frame (docs/physics.md §6, erratum 18).

    Law (kernel :func:`kinetic_friction`): for the tangential slip ``(v_x, v_y, ω_z)`` of the
    head relative to the human (contact frame) and the normal force ``f_n ≥ 0``, the element
    presents the effort

        w = (μ f_n v_t/√(|v_t|² + ε_v²),  μ r_c f_n ω_z/√(ω_z² + ε_ω²)),

    (the friction wrench on the head is ``−w``) and dissipates ``wᵀ(v_t, ω_z) ≥ 0``.
    As a state-less PH element: port ``contact`` (3, effort_out: slip in, w out), signal input
    ``normal_force`` (1); its feed-through is the incremental ``∂w/∂slip`` at zero slip.

    Examples
    --------
    >>> fr = KineticFriction(KineticFrictionParams(friction_coefficient=0.5))
    >>> w = fr.wrench(np.array([1.0, 0.0, 0.0]), 10.0)
    >>> round(float(w[0]), 4), fr.dissipated_power_of(np.array([1.0, 0.0, 0.0]), 10.0) > 0
    (5.0, True)
    """

    state_layout = ()
    ports = (_TANGENT_PORT,)
    signal_inputs = (_NORMAL_FORCE,)

    def __init__(self, params: KineticFrictionParams | None = None):
        params = as_params("params", params, KineticFrictionParams, default=True)
        self.params = params
        #: the floats after (v_x, v_y, ω_z, f_n) of :func:`kinetic_friction`
        self.coefficients = (
            params.friction_coefficient,
            params.contact_radius,
            params.velocity_regularization**2,
            params.angular_regularization**2,
        )

    def effort(self, slip, normal_force: float) -> FrictionEffort:
        """The :class:`FrictionEffort` at the slip ``(v_x, v_y, ω_z)`` and normal force ``f_n`` (N)."""
        return kinetic_friction(
            float(slip[0]), float(slip[1]), float(slip[2]), normal_force, *self.coefficients
        )

    def wrench(self, slip, normal_force: float) -> np.ndarray:
        """Effort ``(f_x, f_y, τ_z)`` for the slip ``(v_x, v_y, ω_z)`` and normal force ``f_n`` (N)."""
        return np.array(self.effort(slip, normal_force)[:3])

    def dissipated_power_of(self, slip, normal_force: float) -> float:
        """``μ f_n |v_t|²/√(|v_t|² + ε_v²) + μ r_c f_n ω_z²/√(ω_z² + ε_ω²) ≥ 0`` (W)."""
        return self.effort(slip, normal_force).power

    def feedthrough(self, x, ctx: Context | None = None):
        """``(S, P) = (0, diag(a, a, b))`` at zero slip: ``a = μ f_n/ε_v``, ``b = μ r_c f_n/ε_ω``.

        The incremental ``∂w/∂slip`` at slip 0 (the law is ``w = C(slip) slip``); :meth:`outputs`
        and :meth:`dissipated_power` keep the law itself.
        """
        e = kinetic_friction(0.0, 0.0, 0.0, _normal_force(ctx), *self.coefficients)
        return np.zeros((3, 3)), np.diag([e.translational, e.translational, e.torsional])

    def outputs(self, x, u=None, ctx: Context | None = None):
        return np.zeros(3) if u is None else self.wrench(u, _normal_force(ctx))

    def dissipated_power(self, x, u, ctx: Context | None = None) -> float:
        return self.dissipated_power_of(u, _normal_force(ctx))


# ----------------------------------------------------------------------------- tangential tissue element


@dataclass(frozen=True)
class TangentialTissueParams:
    """Series spring–slider tangential tissue element on SE(2)×ℝ (docs/physics.md §6; defaults §9.4).

    Parameters
    ----------
    tangential_stiffness : float
        k_t > 0, N/m (pre-sliding stiffness, 1e3 est.).
    torsional_stiffness : float or None
        k_φ > 0, N·m/rad; ``k_t r_c²`` if None.
    friction_coefficient : float
        μ ≥ 0.
    contact_radius : float
        r_c > 0, m.
    velocity_regularization : float
        ε_v > 0, m/s: the slider obeys ``f = μ f_n v_s/√(|v_s|² + ε_v²)`` (docs/physics.md §6).
    angular_regularization : float or None
        ε_ω > 0, rad/s; ``ε_v / r_c`` if None.
    force_regularization : float
        ε_f > 0, N: width of the smooth yield surface; it keeps the slip rate finite when the
        spring force reaches or exceeds μ f_n (also at f_n = 0). It leaves a residual force
        where μ f_n is small: sliding at v, the force tends to ``ε_f √(v/(2ε_v))`` as
        μ f_n → 0 (0.25 N at 0.05 m/s with the defaults, also with μ = 0); where μ f_n ≫ ε_f
        the force is the Coulomb value to ~1e-5 N (:class:`TangentialSpringSlider`, "Bounds").
    torque_regularization : float or None
        ε_τ > 0, N·m; ``ε_f r_c`` if None.
    """

    tangential_stiffness: float = 1.0e3  # k_t, N/m
    torsional_stiffness: float | None = None  # k_φ, N·m/rad (default k_t r_c²)
    friction_coefficient: float = 0.4  # μ
    contact_radius: float = 0.01  # r_c, m
    velocity_regularization: float = 1e-3  # ε_v, m/s
    angular_regularization: float | None = None  # ε_ω, rad/s (default ε_v / r_c)
    force_regularization: float = 0.05  # ε_f, N
    torque_regularization: float | None = None  # ε_τ, N·m (default ε_f r_c)

    def __post_init__(self):
        s = object.__setattr__
        _set(self, "tangential_stiffness", require_positive)
        _set(self, "friction_coefficient", require_nonnegative)
        _set(self, "contact_radius", require_positive)
        _set(self, "velocity_regularization", require_positive)
        _set(self, "force_regularization", require_positive)
        rc = self.contact_radius
        if self.torsional_stiffness is None:
            s(self, "torsional_stiffness", self.tangential_stiffness * rc * rc)
        _set(self, "torsional_stiffness", require_positive)
        if self.angular_regularization is None:
            s(self, "angular_regularization", self.velocity_regularization / rc)
        _set(self, "angular_regularization", require_positive)
        if self.torque_regularization is None:
            s(self, "torque_regularization", self.force_regularization * rc)
        _set(self, "torque_regularization", require_positive)


class SliderCoefficients(NamedTuple):
    """The float coefficients of the spring–slider kernels, from :class:`TangentialTissueParams`."""

    tangential_stiffness: float  # k_t, N/m
    torsional_stiffness: float  # k_φ, N·m/rad
    friction_coefficient: float  # μ
    contact_radius: float  # r_c, m
    velocity_regularization: float  # ε_v, m/s
    angular_regularization: float  # ε_ω, rad/s
    force_regularization_4: float  # ε_f⁴, N⁴
    half_force_regularization_4: float  # ½ε_f⁴
    torque_regularization_4: float  # ε_τ⁴, (N·m)⁴
    half_torque_regularization_4: float  # ½ε_τ⁴

    @classmethod
    def of(cls, params: TangentialTissueParams) -> SliderCoefficients:
        ef2, et2 = params.force_regularization**2, params.torque_regularization**2
        return cls(
            params.tangential_stiffness,
            params.torsional_stiffness,
            params.friction_coefficient,
            params.contact_radius,
            params.velocity_regularization,
            params.angular_regularization,
            ef2 * ef2,
            0.5 * ef2 * ef2,
            et2 * et2,
            0.5 * et2 * et2,
        )


class SliderRates(NamedTuple):
    """Value of the spring–slider law (:func:`spring_slider`) at ``(q, ξ, f_n)``."""

    w_x: float  # w_R = (k_t x, k_t y, k_φφ): the effort paired with ξ, N, N, N·m
    w_y: float
    tau: float
    qd_x: float  # q̇ = R_f ξ − L_f η
    qd_y: float
    qd_phi: float
    eta_x: float  # slip η (left basis), m/s, m/s, rad/s
    eta_y: float
    eta_phi: float
    power: float  # slider dissipation P_slip = w_Lᵀη ≥ 0, W
    compliance_t: float  # c_t = ε_v/√D_t, m/(N·s)
    compliance_phi: float  # c_φ = ε_ω/√D_φ, rad/(N·m·s)


class SliderPartials(NamedTuple):
    """Partial derivatives of :func:`spring_slider` (:func:`spring_slider_partials`)."""

    w_q: tuple  # ∂w_R/∂q, diagonal: (k_t, k_t, k_φ)
    qd_q: tuple  # ∂q̇/∂(x, y, φ), rows (3 × 3)
    qd_xi: tuple  # ∂q̇/∂(v_x, v_y, ω_z), rows (q̇ is affine in ξ)
    qd_f: tuple  # ∂q̇/∂f_n (3)
    p_q: tuple  # ∂P_slip/∂(x, y, φ) (3)
    p_f: float  # ∂P_slip/∂f_n


@jitable
def _smooth_gap(gap: float, eps4: float, half_eps4: float) -> tuple[float, float]:
    """``(D, r)``: ``D = ½(gap + r)`` > 0 with ``r = √(gap² + ε⁴)``, without cancellation.

    The smooth max of gap and 0 (width ε²); ``dD/dgap = D/r``.  `half_eps4` is ``½ε⁴``.
    """
    r = _sqrt(gap * gap + eps4)
    return (0.5 * (gap + r) if gap >= 0.0 else half_eps4 / (r - gap)), r


@jitable
def spring_slider(
    x: float, y: float, phi: float, vx: float, vy: float, wz: float, normal_force: float, coefficients
) -> SliderRates:
    """The series spring–slider on SE(2)×ℝ, on floats (docs/physics.md §6).

    Storage ``P = ½k_t(x² + y²) + ½k_φφ²`` with the right wrench ``w_R = (k_t x, k_t y, k_φφ)``
    and the left one ``w_L = Ad_gᵀ w_R``; the slider's slip (left basis) is the inverse
    regularized Coulomb law, ``Y = μ max(0, f_n)``,

        η_t = c_t w_L,t,  c_t = ε_v/√D_t,  D_t = smoothmax(Y² − |w_L,t|², 0; ε_f²)
        η_φ = c_φ τ,      c_φ = ε_ω/√D_φ,  D_φ = smoothmax((r_c Y)² − τ², 0; ε_τ²)

    and the state equation and dissipation are

        q̇ = (v_x − ω_z y, v_y + ω_z x, ω_z) − L_f η,    P_slip = w_Lᵀη = c_t|w_L,t|² + c_φτ² ≥ 0,

    so that ``Ṗ = w_Rᵀξ − P_slip``.  The one implementation of the law:
    :class:`TangentialSpringSlider` and the contact interface call it.

    Parameters
    ----------
    x, y, phi : float
        The deformation ``q = (x, y, φ)``, m, m, rad.
    vx, vy, wz : float
        ``ξ = (v_x, v_y, ω_z)`` of the head relative to the human, in C.
    normal_force : float
        f_n, N (negative values are treated as 0).
    coefficients : SliderCoefficients

    Examples
    --------
    >>> c = SliderCoefficients.of(TangentialTissueParams())
    >>> r = spring_slider(0.002, 0.0, 0.0, 0.0, 0.0, 0.0, 20.0, c)
    >>> r.w_x, r.power > 0.0
    (2.0, True)
    """
    kt, kp, mu, rc, ev, ew, ef4, ef4h, et4, et4h = coefficients
    c, s = _cos(phi), _sin(phi)
    wx, wy = kt * x, kt * y
    lx, ly = wx * c + wy * s, -wx * s + wy * c  # w_L (translation)
    tau = kp * phi
    fn = normal_force if normal_force > 0.0 else 0.0
    Y = mu * fn
    Yp = Y * rc
    a2 = lx * lx + ly * ly
    ct = ev / _sqrt(_smooth_gap(Y * Y - a2, ef4, ef4h)[0])
    cp = ew / _sqrt(_smooth_gap(Yp * Yp - tau * tau, et4, et4h)[0])
    ex, ey, ep = ct * lx, ct * ly, cp * tau  # η (left basis)
    return SliderRates(
        wx,
        wy,
        tau,
        vx - wz * y - (c * ex - s * ey),
        vy + wz * x - (s * ex + c * ey),
        wz - ep,
        ex,
        ey,
        ep,
        ct * a2 + cp * tau * tau,
        ct,
        cp,
    )


@jitable
def spring_slider_partials(
    x: float, y: float, phi: float, wz: float, normal_force: float, coefficients
) -> SliderPartials:
    """Partial derivatives of :func:`spring_slider`, closed form, on floats (Jacobians).

    With ``|w_L,t| = |w_R,t|`` (a rotation) the outputs read

        q̇ = (v_x − ω_z y − c_t k_t x,  v_y + ω_z x − c_t k_t y,  ω_z − c_φ k_φφ),
        P_slip = c_t k_t²(x² + y²) + c_φ k_φ²φ²,

    and the smooth max ``D = ½(g + r)``, ``r = √(g² + ε⁴)`` has ``dD/dg = D/r``, so
    ``dc/dg = −c/(2r)``.  ``Y = μ max(0, f_n)``: the f_n-derivatives are those of the branch
    taken (0 for f_n ≤ 0).  See :class:`SliderPartials` for the fields.
    """
    kt, kp, mu, rc, ev, ew, ef4, ef4h, et4, et4h = coefficients
    wx, wy, tau = kt * x, kt * y, kp * phi
    a2 = wx * wx + wy * wy
    t2 = tau * tau
    fn = normal_force if normal_force > 0.0 else 0.0
    Y = mu * fn
    Yp = Y * rc
    D_t, r_t = _smooth_gap(Y * Y - a2, ef4, ef4h)
    D_p, r_p = _smooth_gap(Yp * Yp - t2, et4, et4h)
    ct = ev / _sqrt(D_t)
    cp = ew / _sqrt(D_p)
    ct_g, cp_g = -0.5 * ct / r_t, -0.5 * cp / r_p  # dc/dgap
    # ∂g_t/∂(x, y) = −2k_t (w_x, w_y), ∂g_φ/∂φ = −2k_φτ, ∂g_t/∂f_n = 2Yμ, ∂g_φ/∂f_n = 2Yμ r_c²
    gf_t = 2.0 * Y * mu if normal_force > 0.0 else 0.0
    gf_p = gf_t * rc * rc
    e = 2.0 * kt * ct_g  # ∂c_t/∂(x, y) = −e (w_x, w_y)
    exy = e * wx * wy
    qd_q = (
        (-kt * ct + e * wx * wx, -wz + exy, 0.0),
        (wz + exy, -kt * ct + e * wy * wy, 0.0),
        (0.0, 0.0, -kp * cp + 2.0 * kp * cp_g * t2),
    )
    qd_xi = ((1.0, 0.0, -y), (0.0, 1.0, x), (0.0, 0.0, 1.0))
    qd_f = (-wx * ct_g * gf_t, -wy * ct_g * gf_t, -tau * cp_g * gf_p)
    s_t = 2.0 * kt * (ct - a2 * ct_g)
    p_q = (s_t * wx, s_t * wy, 2.0 * kp * (cp - t2 * cp_g) * tau)
    p_f = a2 * ct_g * gf_t + t2 * cp_g * gf_p
    return SliderPartials((kt, kt, kp), qd_q, qd_xi, qd_f, p_q, p_f)


class SliderEvaluation(NamedTuple):
    """:meth:`TangentialSpringSlider.evaluate` as arrays."""

    wrench: np.ndarray  # w_R (3,), the effort paired with ξ
    q_dot: np.ndarray  # (3,)
    slip: np.ndarray  # η (3,), left basis
    power: float  # P_slip ≥ 0, W


class TangentialSpringSlider(AbstractPHSystem):
    """Tangential tissue element: SE(2)×ℝ spring in series with a Coulomb slider (docs/physics.md §6).

    **State** ``q = (x, y, φ)``: the spring's deformation ``g ∈ SE(2)×ℝ`` (the z coordinate is
    not needed: the normal part is the Hunt–Crossley ``U(d)`` of the geometric d). ``g = I`` at
    contact make.

    **Spring** ``P = ½k_t(x² + y²) + ½k_φφ²``, left-invariant form (docs/physics.md §6): the wrench
    in the left basis is ``w_L = (k_t(x cosφ + y sinφ), k_t(−x sinφ + y cosφ), k_φφ)``, in the
    right basis (paired with ξ resolved in the contact frame C) ``w_R = (k_t x, k_t y, k_φφ)``,
    ``w_L = Ad_gᵀ w_R``.

    **Series slider.** The relative motion ``ξ = (v_x, v_y, ω_z)`` (head relative to human, in C)
    is shared by the spring and the slider: ``Ġ = G(ξ̂_b − η̂)`` with ``ξ_b = Ad_g⁻¹ξ`` and the
    slip ``η`` (left/body basis). The slider carries the spring's force and follows a
    regularized Coulomb law, ``w_L = μ f_n η/√(|η|² + ε_v²)`` (translation; torsion with
    ``μ r_c f_n`` and ε_ω), so its slip rate is the inverse law

        η_t = ε_v w_t / √D_t,   D_t = smoothmax(Y² − |w_t|², 0; ε_f²),   Y = μ f_n
        η_φ = ε_ω τ / √D_φ,     D_φ = smoothmax(Y_φ² − τ², 0; ε_τ²),     Y_φ = μ r_c f_n

    with ``smoothmax(a, 0; ε²) = ½(a + √(a² + ε⁴))``: exactly the inverse of the regularized
    Coulomb law inside the yield surface (``Y² − |w|² ≫ ε_f²``), finite and smooth everywhere,
    and a fast (viscoplastic) unloading outside it — in particular when ``f_n → 0`` before
    contact break (docs/physics.md §6 "Contact break", rule 2), with no singularity.

    In coordinates this is a PH system with state-dependent dissipation (no clips, no events):

        q̇ = R_f(q) ξ − L_f(q) C(q, f_n) L_f(q)ᵀ ∂P,     y = R_f(q)ᵀ ∂P = w_R,

    with ``R_f``, ``L_f`` the right/left-invariant fields (``phmassage.lie.split``) and
    ``C = diag(ε_v/√D_t, ε_v/√D_t, ε_ω/√D_φ) ≻ 0``; hence ``Ṗ = w_Rᵀξ − P_slip`` with the
    explicit slider dissipation ``P_slip = w_Lᵀη = (ε_v|w_t|²/√D_t + ε_ω τ²/√D_φ) ≥ 0``.

    **Bounds.** Sliding steadily at speed v, the force settles at the root of ``v = ε_v|w_t|/√D_t``::

        |w_t|² = ½ r (Y² + √(Y⁴ + ε_f⁴ (v² + ε_v²)/ε_v²)),    r = v²/(v² + ε_v²).

    For ``Y ≫ ε_f`` that is the Coulomb value ``Y v/√(v² + ε_v²) < Y`` (it exceeds it by about
    ``(v ε_f²/2ε_v)²/(2Y³)``: 2e-5 N at Y = 8 N and 0.11 m/s with the defaults), so
    ``k_t|(x, y)| ≤ μ f_n`` and ``P ≤ (μ f_n)²/(2k_t) + (μ r_c f_n)²/(2k_φ)`` up to that excess (and
    while f_n drops faster than the slider can unload).  As ``Y → 0`` (light contact, unloading,
    or μ = 0) it tends to the viscoplastic residual ``ε_f √(v/(2ε_v))``: 0.25 N at 0.05 m/s with
    the defaults, so a contact with μ = 0 is not frictionless; the residual scales with
    ``force_regularization`` ε_f (a smaller one makes the slider stiffer to integrate).

    As a PH element: port ``contact`` (3, effort_out: ξ = (v_x, v_y, ω_z) in, w_R out), signal
    input ``normal_force`` (1, N). The contact interface calls the kernel :func:`spring_slider`.

    Examples
    --------
    >>> el = TangentialSpringSlider(TangentialTissueParams(tangential_stiffness=1e3))
    >>> q = np.array([0.002, 0.0, 0.0])
    >>> el.stored_energy(q), el.wrench_right(q).tolist()
    (0.002, [2.0, 0.0, 0.0])
    """

    state_layout = (("deformation", 3),)
    ports = (_TANGENT_PORT,)
    signal_inputs = (_NORMAL_FORCE,)

    def __init__(self, params: TangentialTissueParams | None = None):
        params = as_params("params", params, TangentialTissueParams, default=True)
        self.params = params
        #: the coefficients of :func:`spring_slider` and :func:`spring_slider_partials`
        self.coefficients = SliderCoefficients.of(params)

    def __repr__(self) -> str:
        return f"TangentialSpringSlider({self.params!r})"

    # -- energy and wrenches ----------------------------------------------------------------
    def stored_energy(self, q) -> float:
        """``P(g) = ½k_t(x² + y²) + ½k_φφ²`` (J) (docs/physics.md §6)."""
        if type(q) is np.ndarray and q.shape == (3,):
            x, y, p = q.tolist()
        else:
            x, y, p = float(q[0]), float(q[1]), float(q[2])
        kt, kp = self.coefficients[:2]
        return 0.5 * kt * (x * x + y * y) + 0.5 * kp * p * p

    def wrench_right(self, q) -> np.ndarray:
        """``w_R = (k_t x, k_t y, k_φφ)``, paired with ξ in the contact frame (docs/physics.md §6)."""
        kt, kp = self.coefficients[:2]
        return np.array([kt * q[0], kt * q[1], kp * q[2]], dtype=float)

    def wrench_left(self, q) -> np.ndarray:
        """``w_L = (k_t(x cosφ + y sinφ), k_t(−x sinφ + y cosφ), k_φφ) = Ad_gᵀ w_R`` (docs/physics.md §6)."""
        kt, kp = self.coefficients[:2]
        c, s = math.cos(q[2]), math.sin(q[2])
        return np.array([kt * (q[0] * c + q[1] * s), kt * (-q[0] * s + q[1] * c), kp * q[2]], dtype=float)

    def yield_force(self, normal_force: float) -> tuple[float, float]:
        """``(μ f_n, μ r_c f_n)``: the slider's force and torque capacities (N, N·m)."""
        fn = normal_force if normal_force > 0.0 else 0.0
        mu = self.params.friction_coefficient
        return mu * fn, mu * self.params.contact_radius * fn

    def slip_rate(self, q, normal_force: float) -> np.ndarray:
        """Slip ``η`` (left basis; m/s, m/s, rad/s) of the slider under the spring's force."""
        return self.evaluate(q, (0.0, 0.0, 0.0), normal_force).slip

    def rates(self, q, xi, normal_force: float) -> SliderRates:
        """The kernel :func:`spring_slider` at ``q``, ``ξ`` and ``f_n`` (floats)."""
        return spring_slider(
            float(q[0]), float(q[1]), float(q[2]), float(xi[0]), float(xi[1]), float(xi[2]), normal_force,
            self.coefficients,
        )  # fmt: skip

    def evaluate(self, q, xi, normal_force: float) -> SliderEvaluation:
        """:meth:`rates` as arrays: ``(w_R, q̇, η, P_slip)`` (see :class:`SliderEvaluation`).

        Parameters
        ----------
        q : array_like, shape (3,)
            ``(x, y, φ)``.
        xi : array_like, shape (3,)
            ``(v_x, v_y, ω_z)`` of the head relative to the human, in C.
        normal_force : float
            f_n, N (negative values are treated as 0).
        """
        r = self.rates(q, xi, normal_force)
        return SliderEvaluation(np.array(r[0:3]), np.array(r[3:6]), np.array(r[6:9]), r.power)

    # -- PH element -------------------------------------------------------------------------
    def hamiltonian(self, x, ctx: Context | None = None) -> float:
        return self.stored_energy(x)

    def grad_hamiltonian(self, x, ctx: Context | None = None):
        return self.wrench_right(x)  # ∂P/∂(x, y, φ) = (k_t x, k_t y, k_φ φ)

    def structure(self, x, ctx: Context | None = None):
        """``(J, R, g) = (0, L_f C L_fᵀ, R_f)`` restricted to (x, y, φ) (see class docstring)."""
        from ..lie.split import se2r_left_fields, se2r_right_fields

        g4 = np.array([x[0], x[1], 0.0, x[2]], dtype=float)
        idx = [0, 1, 3]
        Rf = se2r_right_fields(g4)[np.ix_(idx, idx)]
        Lf = se2r_left_fields(g4)[np.ix_(idx, idx)]
        r = self.rates(x, (0.0, 0.0, 0.0), _normal_force(ctx))
        C = np.diag([r.compliance_t, r.compliance_t, r.compliance_phi])
        return np.zeros((3, 3)), Lf @ C @ Lf.T, Rf

    def outputs(self, x, u=None, ctx: Context | None = None):
        return self.wrench_right(x)

    def state_derivative(self, x, u, ctx: Context | None = None):
        return np.array(self.rates(x, u, _normal_force(ctx))[3:6])

    def dissipated_power(self, x, u, ctx: Context | None = None) -> float:
        return self.rates(x, u, _normal_force(ctx)).power
