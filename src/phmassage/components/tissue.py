"""Normal soft-tissue contact laws: Hunt–Crossley and Kelvin–Voigt (docs/physics.md §4, §9.2).

The laws are functions of the penetration ``d`` (m, ``d = max(0, −Δ)``) and its rate ``ḋ``
(m/s). Both are clamped, ``f ≥ 0`` (no adhesion, erratum 8):

    Hunt–Crossley   f = max(0, k dⁿ + λ dⁿ ḋ),   U = k dⁿ⁺¹/(n + 1),
                    P = λ dⁿ ḋ² (unclamped)  or  −k dⁿ ḋ (clamp active)
    Kelvin–Voigt    f = max(0, k d + c ḋ),       U = ½ k d²,
                    P = c ḋ² (unclamped)     or  −k d ḋ (clamp active)

so that ``dU/dt = f ḋ − P`` with ``P ≥ 0`` in every case.

The law objects (:class:`HuntCrossleyContact`, :class:`KelvinVoigtContact`) serve twice:

* as plain force laws, ``force(d, d_dot)``, ``stored_energy(d)``, ``dissipated_power(d, d_dot)``,
  used by :class:`phmassage.components.interface.ContactInterface` with the *geometric* ``d``
  (no state), and
* as a one-state PH element (state ``d``, port ``normal``: velocity ``ḋ`` in, force ``f``
  out, docs/physics.md §4, after the Hunt–Crossley law), used by the impact tests.

Restitution (docs/physics.md §4): with ``χ = λ v_in / k`` the free 1-DOF impact returns with
``e_eff(χ)`` solving ``−χe − ln(1 − χe) = χ − ln(1 + χ)``; :func:`effective_restitution`,
:func:`max_penetration` and :func:`dissipated_energy` give the closed forms and
:meth:`HuntCrossleyParams.from_restitution` inverts them (or uses one of the classical tables).
"""

from __future__ import annotations

import math
from abc import abstractmethod
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.optimize import brentq

from .._validation import as_params, require_nonnegative, require_positive
from ..errors import ParameterError
from ..kernels import jitable
from ..ports import EFFORT_OUT, PortKind, PowerPort
from ..system import AbstractPHSystem, Context

__all__ = [
    "NormalForce",
    "NormalForcePartials",
    "NormalStorage",
    "hunt_crossley",
    "hunt_crossley_partials",
    "hunt_crossley_storage",
    "kelvin_voigt",
    "kelvin_voigt_partials",
    "kelvin_voigt_storage",
    "AbstractNormalLaw",
    "HuntCrossleyParams",
    "HuntCrossleyContact",
    "KelvinVoigtParams",
    "KelvinVoigtContact",
    "RESTITUTION_RELATIONS",
    "effective_restitution",
    "chi_from_restitution",
    "max_penetration",
    "dissipated_energy",
]

#: Names accepted by :meth:`HuntCrossleyParams.from_restitution` (docs/physics.md §4 table + exact).
RESTITUTION_RELATIONS = (
    "hunt-crossley",
    "marhefka-orin",
    "lankarani-nikravesh",
    "gonthier",
    "flores",
    "exact",
)


# ----------------------------------------------------------------------------- closed forms


def _chi_minus_log1p(chi: float) -> float:
    """``χ − ln(1 + χ)`` without cancellation for small χ (series below 1e-3)."""
    if abs(chi) < 1e-3:
        c = chi
        return c * c * (0.5 - c * (1.0 / 3.0 - c * (0.25 - c * (0.2 - c / 6.0))))
    return chi - math.log1p(chi)


def _s_plus_expm1(s: float) -> float:
    """``s + e^{−s} − 1`` (= ``−a − ln(1 − a)`` with ``a = 1 − e^{−s}``), series below 1e-3."""
    if s < 1e-3:
        return s * s * (0.5 - s * (1.0 / 6.0 - s * (1.0 / 24.0 - s * (1.0 / 120.0 - s / 720.0))))
    return s + math.expm1(-s)


_RTOL = 4 * float(np.finfo(float).eps)


def effective_restitution(chi: float) -> float:
    """Exact restitution of a free 1-DOF Hunt–Crossley impact (docs/physics.md §4).

    Parameters
    ----------
    chi : float
        ``χ = λ v_in / k = α v_in`` (dimensionless, ≥ 0).

    Returns
    -------
    e_eff : float
        The root in ``0 < χe < 1`` of ``−χe − ln(1 − χe) = χ − ln(1 + χ)``; 1 for χ = 0.
        It does not depend on the mass, the stiffness or the exponent.

    Raises
    ------
    ParameterError
        If `chi` is negative or not finite.

    Notes
    -----
    Solved for ``s = −ln(1 − χe) > 0``, where the equation reads ``s + e^{−s} − 1 = χ − ln(1 + χ)``
    (monotone in s), so that ``1 − χe`` keeps full relative precision for large χ.

    Examples
    --------
    >>> round(effective_restitution(0.3), 5)
    0.83287
    >>> effective_restitution(0.0)
    1.0
    """
    chi = float(require_nonnegative("chi", chi, scalar=True))
    if chi == 0.0:
        return 1.0
    if chi < 1e-7:  # series: e = 1 − 2χ/3 + 2χ²/9 + O(χ³)
        return 1.0 - 2.0 * chi / 3.0 + 2.0 * chi * chi / 9.0
    c = _chi_minus_log1p(chi)
    s = brentq(lambda s: _s_plus_expm1(s) - c, 0.0, c + 1.0, xtol=1e-300, rtol=_RTOL, maxiter=500)
    return -math.expm1(-s) / chi


def chi_from_restitution(restitution: float) -> float:
    """Inverse of :func:`effective_restitution`: the χ ≥ 0 with ``e_eff(χ) = e`` (docs/physics.md §4).

    One scalar root find of ``−χe − ln(1 − χe) = χ − ln(1 + χ)`` for χ in ``(0, 1/e)``
    (written in ``s = −ln(1 − χe)``, ``χ = (1 − e^{−s})/e``).

    Parameters
    ----------
    restitution : float
        ``e`` in (0, 1].

    Returns
    -------
    chi : float
        0 for e = 1.

    Raises
    ------
    ParameterError
        If `restitution` lies outside (0, 1].

    Examples
    --------
    >>> round(chi_from_restitution(0.83287), 4)
    0.3
    """
    e = _check_restitution(restitution)
    if e == 1.0:
        return 0.0
    if 1.0 - e < 1e-7:  # series inverse of e = 1 − 2χ/3 + 2χ²/9
        x = 1.0 - e
        return 1.5 * x + 0.75 * x * x
    chi_of = lambda s: -math.expm1(-s) / e
    h = lambda s: _s_plus_expm1(s) - _chi_minus_log1p(chi_of(s))
    lo, hi = 1e-12, 1.0
    while h(hi) <= 0.0:
        hi *= 2.0
    s = brentq(h, lo, hi, xtol=1e-300, rtol=_RTOL, maxiter=500)
    return chi_of(s)


def max_penetration(m: float, v_in: float, k: float, n: float, chi: float) -> float:
    """Maximum penetration of a free Hunt–Crossley impact (docs/physics.md §4).

    ``d_max = [(n+1) m v_in² (χ − ln(1 + χ)) / (k χ²)]^{1/(n+1)}``, and
    ``[(n+1) m v_in²/(2k)]^{1/(n+1)}`` for χ = 0.

    Parameters
    ----------
    m : float
        Mass, kg.
    v_in : float
        Impact speed, m/s (> 0).
    k : float
        Stiffness, N/mⁿ.
    n : float
        Exponent.
    chi : float
        ``λ v_in / k``.

    Returns
    -------
    d_max : float
        m.

    Examples
    --------
    >>> round(max_penetration(1.0, 0.1, 5e3, 1.5, 0.0) * 1e3, 4)  # mm
    5.7435
    """
    ratio = 0.5 if chi == 0.0 else _chi_minus_log1p(chi) / (chi * chi)
    return ((n + 1.0) * m * v_in * v_in * ratio / k) ** (1.0 / (n + 1.0))


def dissipated_energy(m: float, v_in: float, chi: float) -> float:
    """Energy dissipated by a free Hunt–Crossley impact, ``½ m v_in² (1 − e_eff(χ)²)`` (docs/physics.md §4).

    Examples
    --------
    >>> round(dissipated_energy(1.0, 0.1, 0.3), 8)
    0.00153164
    """
    e = effective_restitution(chi)
    return 0.5 * m * v_in * v_in * (1.0 - e * e)


def _check_restitution(restitution) -> float:
    try:
        e = float(restitution)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"`restitution` must be a number in (0, 1]; got {restitution!r}.") from exc
    if not (math.isfinite(e) and 0.0 < e <= 1.0):
        raise ParameterError(f"`restitution` must lie in (0, 1]; got {restitution!r}.")
    return e


# ----------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class HuntCrossleyParams:
    """Hunt–Crossley tissue parameters (docs/physics.md §4; defaults §9.2).

    The third field is the damping ``λ`` in N·s/m^{n+1} (docs/physics.md writes λ). The ratio
    ``α = λ/k`` (s/m, the "damping" α of Marhefka–Orin; docs/conventions.md, "Units") is the property
    :attr:`alpha`; :meth:`from_alpha` builds the record from it.

    Parameters
    ----------
    stiffness : float
        ``k``, N/mⁿ, > 0.
    exponent : float
        ``n``, dimensionless, > 0 (3/2 for a Hertzian sphere).
    damping : float
        ``λ``, N·s/m^{n+1}, ≥ 0.

    Raises
    ------
    ParameterError
        Naming the offending field.

    Examples
    --------
    >>> p = HuntCrossleyParams.from_alpha(stiffness=5e3, exponent=1.5, alpha=3.0)
    >>> p.damping, p.alpha
    (15000.0, 3.0)
    """

    stiffness: float = 5.0e3  # k, N/m^n (§9.2 default)
    exponent: float = 1.5  # n, dimensionless
    damping: float = 1.5e4  # λ, N·s/m^(n+1) (§9.2 default λ = 3k)

    def __post_init__(self):
        object.__setattr__(
            self, "stiffness", float(require_positive("stiffness", self.stiffness, scalar=True))
        )
        object.__setattr__(self, "exponent", float(require_positive("exponent", self.exponent, scalar=True)))
        object.__setattr__(self, "damping", float(require_nonnegative("damping", self.damping, scalar=True)))

    @property
    def alpha(self) -> float:
        """``α = λ/k``, s/m."""
        return self.damping / self.stiffness

    @classmethod
    def from_alpha(cls, *, stiffness: float, exponent: float, alpha: float) -> HuntCrossleyParams:
        """Build from ``α = λ/k`` (s/m) instead of λ."""
        stiffness = require_positive("stiffness", stiffness, scalar=True)
        alpha = require_nonnegative("alpha", alpha, scalar=True)
        return cls(stiffness=stiffness, exponent=exponent, damping=alpha * stiffness)

    @classmethod
    def from_restitution(
        cls,
        *,
        stiffness: float,
        exponent: float,
        restitution: float,
        impact_velocity: float,
        relation: str = "exact",
    ) -> HuntCrossleyParams:
        """Damping from a coefficient of restitution at a reference impact speed (docs/physics.md §4).

        Parameters
        ----------
        stiffness, exponent : float
            ``k`` (N/mⁿ) and ``n``.
        restitution : float
            ``e`` in (0, 1].
        impact_velocity : float
            ``v_in`` > 0, m/s (§9.2 suggests 0.1 m/s for massage).
        relation : str
            ``"exact"`` (default: χ from the exact inversion, one root find) or one of the
            classical relations ``"hunt-crossley"`` (χ = 1.5(1 − e)), ``"marhefka-orin"``
            (χ = 1.5(1 − e)), ``"lankarani-nikravesh"`` (χ = 0.75(1 − e²)), ``"gonthier"``
            (χ = (1 − e²)/e), ``"flores"`` (χ = 1.6(1 − e)/e). The table relations hold only as
            e → 1.

        Returns
        -------
        HuntCrossleyParams
            With ``λ = χ k / v_in``.

        Raises
        ------
        ParameterError
            `restitution` outside (0, 1], a non-positive `impact_velocity`, or an unknown
            `relation` (with close matches).

        Examples
        --------
        >>> p = HuntCrossleyParams.from_restitution(
        ...     stiffness=5e3, exponent=1.5, restitution=0.83287, impact_velocity=0.1)
        >>> round(p.alpha, 3)
        3.0
        """
        e = _check_restitution(restitution)
        v = require_positive("impact_velocity", impact_velocity, scalar=True)
        k = require_positive("stiffness", stiffness, scalar=True)
        if relation not in RESTITUTION_RELATIONS:
            import difflib

            close = difflib.get_close_matches(str(relation), RESTITUTION_RELATIONS, n=3, cutoff=0.4)
            hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
            raise ParameterError(
                f"`relation` must be one of {', '.join(repr(c) for c in RESTITUTION_RELATIONS)}; "
                f"got {relation!r}.{hint}"
            )
        if relation == "exact":
            chi = chi_from_restitution(e)
        elif relation in ("hunt-crossley", "marhefka-orin"):
            chi = 1.5 * (1.0 - e)
        elif relation == "lankarani-nikravesh":
            chi = 0.75 * (1.0 - e * e)
        elif relation == "gonthier":
            chi = (1.0 - e * e) / e
        else:  # flores
            chi = 1.6 * (1.0 - e) / e
        return cls(stiffness=k, exponent=exponent, damping=chi * k / v)


@dataclass(frozen=True)
class KelvinVoigtParams:
    """Kelvin–Voigt (linear spring–damper) tissue parameters, for comparison (docs/physics.md §4).

    Parameters
    ----------
    stiffness : float
        ``k``, N/m, > 0.
    damping : float
        ``c``, N·s/m, ≥ 0.
    """

    stiffness: float = 1.0e3  # k, N/m
    damping: float = 10.0  # c, N·s/m

    def __post_init__(self):
        object.__setattr__(
            self, "stiffness", float(require_positive("stiffness", self.stiffness, scalar=True))
        )
        object.__setattr__(self, "damping", float(require_nonnegative("damping", self.damping, scalar=True)))

    def damping_ratio(self, mass: float) -> float:
        """``ζ = c/(2√(k m))`` for a mass `mass` (kg)."""
        return self.damping / (2.0 * math.sqrt(self.stiffness * require_positive("mass", mass, scalar=True)))

    def restitution(self, mass: float) -> float:
        """Unclamped free-impact restitution ``exp(−πζ/√(1 − ζ²))`` (docs/physics.md §4); 0 if ζ ≥ 1."""
        z = self.damping_ratio(mass)
        return 0.0 if z >= 1.0 else math.exp(-math.pi * z / math.sqrt(1.0 - z * z))


# ----------------------------------------------------------------------------- kernels


class NormalForce(NamedTuple):
    """Value of a normal tissue law at ``(d, ḋ)``: what the element and the interface need."""

    force: float  # f ≥ 0, N
    power: float  # dissipated power P ≥ 0, W


class NormalForcePartials(NamedTuple):
    """A :class:`NormalForce` and its partial derivatives on the branch ``(d, ḋ)`` belongs to.

    One-sided at the kinks (``d = 0`` and the no-adhesion clamp), as the law's own tests decide.
    """

    force: float  # f, N
    power: float  # P, W
    force_d: float  # ∂f/∂d, N/m
    force_d_dot: float  # ∂f/∂ḋ, N·s/m
    power_d: float  # ∂P/∂d, W/m
    power_d_dot: float  # ∂P/∂ḋ, W·s/m


class NormalStorage(NamedTuple):
    """The elastic part of a normal law at d: the stored energy and its gradient."""

    energy: float  # U(d), J
    elastic_force: float  # ∂U/∂d, N


@jitable
def hunt_crossley(d: float, d_dot: float, stiffness: float, exponent: float, damping: float) -> NormalForce:
    """The Hunt–Crossley law, clamped (no adhesion), on floats (docs/physics.md §4).

    Storage ``U = k dⁿ⁺¹/(n + 1)`` (:func:`hunt_crossley_storage`); for d > 0 (0 otherwise)

        f = max(0, dⁿ(k + λḋ)),    P = λ dⁿ ḋ²  (k + λḋ > 0)   or   −k dⁿ ḋ  (clamped),

    so that ``dU/dt = f ḋ − P`` with ``P ≥ 0`` on both branches.  The one implementation of
    the law: :class:`HuntCrossleyContact` (law and PH element) and the contact interface call it.

    Parameters
    ----------
    d, d_dot : float
        Penetration (m) and its rate (m/s).
    stiffness, exponent, damping : float
        ``k`` (N/mⁿ), ``n`` and ``λ`` (N·s/m^{n+1}) of :class:`HuntCrossleyParams`.

    Examples
    --------
    >>> hunt_crossley(0.01, 0.1, 5e3, 1.5, 1.5e4).force  # doctest: +ELLIPSIS
    6.5...
    """
    if d <= 0.0:
        return NormalForce(0.0, 0.0)
    dn = d**exponent
    s = stiffness + damping * d_dot
    if s > 0.0:
        f = dn * s
        return NormalForce(f if f > 0.0 else 0.0, damping * dn * d_dot * d_dot)
    return NormalForce(0.0, -stiffness * dn * d_dot)  # clamped: dⁿ s ≤ 0 (or NaN), so f = 0


@jitable
def hunt_crossley_partials(
    d: float, d_dot: float, stiffness: float, exponent: float, damping: float
) -> NormalForcePartials:
    """:func:`hunt_crossley` and its partial derivatives (closed-form Jacobians).

    On the branch of :func:`hunt_crossley`: 0 for d ≤ 0; unclamped ``∂f = (n dⁿ⁻¹(k + λḋ), λdⁿ)``,
    ``∂P = (λ n dⁿ⁻¹ ḋ², 2λdⁿḋ)``; clamped ``∂f = 0``, ``∂P = (−k n dⁿ⁻¹ ḋ, −k dⁿ)``.
    """
    if d <= 0.0:
        return NormalForcePartials(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    f, p = hunt_crossley(d, d_dot, stiffness, exponent, damping)
    dn = d**exponent
    dn1 = exponent * dn / d  # n dⁿ⁻¹
    s = stiffness + damping * d_dot
    if s > 0.0:
        lam = damping
        return NormalForcePartials(f, p, dn1 * s, lam * dn, lam * dn1 * d_dot * d_dot, 2.0 * lam * dn * d_dot)
    k = stiffness
    return NormalForcePartials(f, p, 0.0, 0.0, -k * dn1 * d_dot, -k * dn)


@jitable
def hunt_crossley_storage(d: float, stiffness: float, exponent: float) -> NormalStorage:
    """``U = k dⁿ⁺¹/(n + 1)`` and ``∂U/∂d = k dⁿ`` for d > 0, zeros otherwise (docs/physics.md §4)."""
    if not d > 0.0:
        return NormalStorage(0.0, 0.0)
    return NormalStorage(stiffness * d ** (exponent + 1.0) / (exponent + 1.0), stiffness * d**exponent)


@jitable
def kelvin_voigt(d: float, d_dot: float, stiffness: float, damping: float) -> NormalForce:
    """The Kelvin–Voigt law, clamped (no adhesion), on floats (docs/physics.md §4).

    Storage ``U = ½ k d²`` (:func:`kelvin_voigt_storage`); for d > 0 (0 otherwise)

        f = max(0, k d + c ḋ),    P = c ḋ²  (k d + c ḋ > 0)   or   −k d ḋ  (clamped),

    so that ``dU/dt = f ḋ − P`` with ``P ≥ 0``.  The one implementation of the law, used by
    :class:`KelvinVoigtContact` and the contact interface.

    Examples
    --------
    >>> kelvin_voigt(0.01, 0.1, 1e3, 10.0)
    NormalForce(force=11.0, power=0.1)
    """
    if d <= 0.0:
        return NormalForce(0.0, 0.0)
    f = stiffness * d + damping * d_dot
    if f > 0.0:
        return NormalForce(f, damping * d_dot * d_dot)
    return NormalForce(0.0, -stiffness * d * d_dot)


@jitable
def kelvin_voigt_partials(d: float, d_dot: float, stiffness: float, damping: float) -> NormalForcePartials:
    """:func:`kelvin_voigt` and its partial derivatives (closed-form Jacobians).

    On the branch of :func:`kelvin_voigt`: 0 for d ≤ 0; unclamped ``∂f = (k, c)``,
    ``∂P = (0, 2cḋ)``; clamped ``∂f = 0``, ``∂P = (−kḋ, −kd)``.
    """
    if d <= 0.0:
        return NormalForcePartials(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    f, p = kelvin_voigt(d, d_dot, stiffness, damping)
    k, c = stiffness, damping
    if k * d + c * d_dot > 0.0:
        return NormalForcePartials(f, p, k, c, 0.0, 2.0 * c * d_dot)
    return NormalForcePartials(f, p, 0.0, 0.0, -k * d_dot, -k * d)


@jitable
def kelvin_voigt_storage(d: float, stiffness: float) -> NormalStorage:
    """``U = ½ k d²`` and ``∂U/∂d = k d`` for d > 0, zeros otherwise (docs/physics.md §4)."""
    if not d > 0.0:
        return NormalStorage(0.0, 0.0)
    return NormalStorage(0.5 * stiffness * d * d, stiffness * d)


def _elementwise(kernel, field: int, coefficients, *args):
    """``kernel(*args, *coefficients)[field]`` for broadcast arrays `args` (the laws' array path)."""
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in args))
    out = np.empty(arrays[0].shape)
    for idx in np.ndindex(out.shape):
        out[idx] = kernel(*(float(a[idx]) for a in arrays), *coefficients)[field]
    return out


# ----------------------------------------------------------------------------- PH elements


_NORMAL_PORT = PowerPort("normal", 1, EFFORT_OUT, PortKind.TRANSLATIONAL, "normal")


class AbstractNormalLaw(AbstractPHSystem):
    """A normal tissue law, as plain force law and as one-state PH element (docs/physics.md §4).

    A final law sets three kernels (class attributes: :attr:`kernel` ``(d, ḋ, *c) ->``
    :class:`NormalForce`, :attr:`partials_kernel` and :attr:`storage_kernel` ``(d, *c_e) ->``
    :class:`NormalStorage`) and, per instance, their float coefficients :attr:`coefficients`
    and :attr:`storage_coefficients`; every method here calls them.

    As a PH element: state ``d``, port ``normal`` (ḋ in, f out); ``ḋ = u``, ``H = U(d)``,
    ``y = f(d, u)`` with the resistive feed-through declared by :meth:`feedthrough` (the
    incremental ``∂f/∂ḋ`` at ḋ = 0); dU/dt = f ḋ − P (docs/physics.md §4).
    """

    state_layout = (("d", 1),)
    ports = (_NORMAL_PORT,)
    coefficients: tuple  # the floats after (d, ḋ) of `kernel` and `partials_kernel`
    storage_coefficients: tuple  # the floats after d of `storage_kernel`

    @property
    @abstractmethod
    def kernel(self):
        """``(d, ḋ, *coefficients) ->`` :class:`NormalForce` (a final class sets a function)."""

    @property
    @abstractmethod
    def partials_kernel(self):
        """``(d, ḋ, *coefficients) ->`` :class:`NormalForcePartials`."""

    @property
    @abstractmethod
    def storage_kernel(self):
        """``(d, *storage_coefficients) ->`` :class:`NormalStorage`."""

    # -- laws (docs/physics.md §4) -------------------------------------------------------------
    def force_and_power(self, d: float, d_dot: float) -> NormalForce:
        """The :class:`NormalForce` ``(f, P)`` at ``(d, ḋ)`` (floats)."""
        return self.kernel(d, d_dot, *self.coefficients)

    def force_and_power_partials(self, d: float, d_dot: float) -> NormalForcePartials:
        """:meth:`force_and_power` with its partial derivatives (floats; closed-form Jacobians)."""
        return self.partials_kernel(d, d_dot, *self.coefficients)

    def force(self, d, d_dot):
        """Contact force f ≥ 0 (N) for floats or arrays (broadcast)."""
        if isinstance(d, np.ndarray) or isinstance(d_dot, np.ndarray):
            return _elementwise(self.kernel, 0, self.coefficients, d, d_dot)
        return self.kernel(d, d_dot, *self.coefficients)[0]

    def dissipated_power(self, d, d_dot, ctx=None):
        """Dissipated power P ≥ 0 (W) for floats or arrays (broadcast).

        Called with the state vector and input of the PH element (``x``, ``u`` arrays of
        length 1) it returns the element's dissipated power, as the PH interface requires.
        """
        if isinstance(d, np.ndarray) and d.shape == (1,) and isinstance(d_dot, np.ndarray):
            d, d_dot = float(d[0]), float(d_dot[0])
        elif isinstance(d, np.ndarray) or isinstance(d_dot, np.ndarray):
            return _elementwise(self.kernel, 1, self.coefficients, d, d_dot)
        return self.kernel(d, d_dot, *self.coefficients)[1]

    def elastic_force(self, d):
        """``f_e = ∂U/∂d`` (N), 0 for d ≤ 0; floats or arrays."""
        if isinstance(d, np.ndarray):
            return _elementwise(self.storage_kernel, 1, self.storage_coefficients, d)
        return self.storage_kernel(d, *self.storage_coefficients)[1]

    def stored_energy(self, d):
        """``U(d)`` (J), 0 for d ≤ 0; floats or arrays."""
        if isinstance(d, np.ndarray):
            return _elementwise(self.storage_kernel, 0, self.storage_coefficients, d)
        return self.storage_kernel(d, *self.storage_coefficients)[0]

    # -- PH element -------------------------------------------------------------------------
    def hamiltonian(self, x, ctx: Context | None = None) -> float:
        return float(self.stored_energy(float(x[0])))

    def grad_hamiltonian(self, x, ctx: Context | None = None):
        return np.array([float(self.elastic_force(float(x[0])))])

    def structure(self, x, ctx: Context | None = None):
        # The elastic part only: ḋ = u, y_e = ∂U/∂d; the damping is the resistive feed-through.
        return np.zeros((1, 1)), np.zeros((1, 1)), np.ones((1, 1))

    def feedthrough(self, x, ctx: Context | None = None):
        """``(S, P) = (0, ∂f/∂ḋ at ḋ = 0)``: λdⁿ (Hunt–Crossley) or c (Kelvin–Voigt) for d > 0, else 0.

        The incremental feed-through of the nonlinear law (``y ≈ k dⁿ + P u`` near u = 0);
        :meth:`outputs` and :meth:`dissipated_power` keep the law itself.
        """
        P = self.partials_kernel(float(x[0]), 0.0, *self.coefficients).force_d_dot
        return np.zeros((1, 1)), np.array([[P]])

    def outputs(self, x, u=None, ctx: Context | None = None):
        d_dot = 0.0 if u is None else float(u[0])
        return np.array([self.kernel(float(x[0]), d_dot, *self.coefficients)[0]])

    def state_derivative(self, x, u, ctx: Context | None = None):
        return np.array([float(u[0])])


class HuntCrossleyContact(AbstractNormalLaw):
    """Hunt–Crossley normal contact, clamped (no adhesion) (docs/physics.md §4).

    As a law: :meth:`force`, :meth:`stored_energy`, :meth:`dissipated_power` of ``(d, ḋ)``
    (kernel :func:`hunt_crossley`).  As a one-state PH element: state ``d`` (m), port
    ``normal`` (1, effort_out: ḋ in, f out); ``power_balance`` closes with ``dU/dt = f ḋ − P``.

    Parameters
    ----------
    params : HuntCrossleyParams

    Examples
    --------
    >>> hc = HuntCrossleyContact(HuntCrossleyParams(stiffness=5e3, exponent=1.5, damping=1.5e4))
    >>> round(hc.force(0.01, 0.0), 6), round(hc.force(0.01, 0.1), 6)
    (5.0, 6.5)
    >>> hc.force(0.01, -1.0)  # retracting faster than k/λ: clamped, no adhesion
    0.0
    """

    kernel = staticmethod(hunt_crossley)
    partials_kernel = staticmethod(hunt_crossley_partials)
    storage_kernel = staticmethod(hunt_crossley_storage)

    def __init__(self, params: HuntCrossleyParams | None = None):
        params = as_params("params", params, HuntCrossleyParams, default=True)
        self.params = params
        self.coefficients = (params.stiffness, params.exponent, params.damping)
        self.storage_coefficients = (params.stiffness, params.exponent)

    def __repr__(self) -> str:
        return f"HuntCrossleyContact({self.params!r})"

    def is_clamped(self, d, d_dot) -> bool:
        """True if the no-adhesion clamp is active (d > 0 and ḋ ≤ −k/λ)."""
        return d > 0.0 and self.params.stiffness + self.params.damping * d_dot <= 0.0


class KelvinVoigtContact(AbstractNormalLaw):
    """Kelvin–Voigt normal contact, clamped (docs/physics.md §4), for comparison with Hunt–Crossley.

    ``f = max(0, k d + c ḋ)`` for d > 0, ``U = ½ k d²``, ``P = c ḋ²`` or ``−k d ḋ`` (clamped)
    (kernel :func:`kelvin_voigt`).  Same PH-element interface as :class:`HuntCrossleyContact`.

    Examples
    --------
    >>> kv = KelvinVoigtContact(KelvinVoigtParams(stiffness=1e3, damping=10.0))
    >>> kv.force(0.01, 0.1), kv.force(0.0, 0.1)
    (11.0, 0.0)
    """

    kernel = staticmethod(kelvin_voigt)
    partials_kernel = staticmethod(kelvin_voigt_partials)
    storage_kernel = staticmethod(kelvin_voigt_storage)

    def __init__(self, params: KelvinVoigtParams | None = None):
        params = as_params("params", params, KelvinVoigtParams, default=True)
        self.params = params
        self.coefficients = (params.stiffness, params.damping)
        self.storage_coefficients = (params.stiffness,)

    def __repr__(self) -> str:
        return f"KelvinVoigtContact({self.params!r})"
