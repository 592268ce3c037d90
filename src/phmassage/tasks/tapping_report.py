"""The taps of a tapping run, each against the closed-form free impact (docs/physics.md, "Tapping").

**Measured**, per tap (a make event and the next break of the contact element): the impact speed
``ḋ`` at the make and the rebound speed ``−ḋ`` at the break (relative normal speeds), the peak
normal force, the contact duration, the impulse ``∫f dt``, the restitution (rebound over impact
speed), the deepest penetration and the energy the contact element dissipated in the tap, read
from the ledger (``dissipated.<contact>`` at the break less at the make: Hunt–Crossley damping,
and the slider's small share).

**Predicted** (docs/physics.md §12): during the tap the head carries the link-side operational-space
mass along the normal n, ``Λ_n = (nᵀJ_vM⁻¹J_vᵀn)⁻¹`` (J_v the linear rows of the head Jacobian at
the ball centre, M the link inertia, at the configuration of the make); with the human's mass m_h
the two bodies meet with ``m_eff = (1/Λ_n + 1/m_h)⁻¹``.  A free Hunt–Crossley impact of m_eff at
the measured impact speed v (:func:`free_impact`) gives the restitution ``e_eff(χ)``,
``χ = λv/k``, the deepest penetration, the energy lost ``½m_eff v²(1 − e_eff²)`` and the impulse
``m_eff v(1 + e_eff)`` in closed form (:mod:`phmassage.components.tissue`), and the peak force and
duration from the exact speed–penetration relation of the impact (one maximization and one
quadrature).  The controller, the joint springs, gravity and the support act during a tap, so
the simulation departs from the prediction: the departures are reported, not asserted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..components.tissue import dissipated_energy, effective_restitution, max_penetration
from .sections import TaskSection, check, contact_samples, partner_component

__all__ = ["FreeImpact", "free_impact", "Tap", "find_taps", "tapping_section", "DEPARTURE_LIMIT"]

#: the acceptance of the first tap's peak force and restitution against the prediction (a fraction)
DEPARTURE_LIMIT = 0.2

_FIELDS = (
    "impact_speed",
    "peak_force",
    "duration",
    "impulse",
    "restitution",
    "energy_lost",
    "max_penetration",
)
_UNITS = {
    "impact_speed": "m_s",
    "peak_force": "N",
    "duration": "s",
    "impulse": "N_s",
    "restitution": "",
    "energy_lost": "J",
    "max_penetration": "m",
}


class FreeImpact(NamedTuple):
    """A free Hunt–Crossley impact of one mass (:func:`free_impact`)."""

    effective_mass: float  # m, kg
    impact_speed: float  # v, m/s
    peak_force: float  # N
    duration: float  # s
    impulse: float  # m v (1 + e), N·s
    restitution: float  # e_eff(χ)
    energy_lost: float  # ½ m v² (1 − e²), J
    max_penetration: float  # d_max, m


def _work(eps: float, v: float, a: float) -> float:
    """``k d^{n+1}/((n + 1) m)`` at the relative speed ``u = v − eps`` of a free impact at speed v.

    ``m u du/dd = −k dⁿ(1 + a u)`` (a = λ/k ≥ 0) integrates with ``∫ u/(1 + a u) du = u/a −
    ln(1 + a u)/a²`` to ``eps/a + ln(1 − z)/a²``, ``z = a eps/(1 + a v)``, written without
    cancellation as ``eps v/(1 + a v) − R(z)/a²``, ``R(z) = −ln(1 − z) − z = z²/2 + z³/3 + …`` (a
    series for small z: the elastic limit ``a → 0`` is ``eps v − eps²/2``).
    """
    q = eps / (1.0 + a * v)
    z = a * q
    if z < 1e-3:
        r = q * q * (0.5 + z * (1.0 / 3.0 + z * (0.25 + z * (0.2 + z * (1.0 / 6.0 + z / 7.0)))))
    else:
        r = -(math.log1p(-z) + z) / (a * a)
    return eps * v / (1.0 + a * v) - r


def free_impact(
    mass: float, impact_speed: float, stiffness: float, exponent: float, damping: float
) -> FreeImpact:
    """The free impact of `mass` at `impact_speed` on Hunt–Crossley tissue (docs/physics.md §4, §12).

    Along the impact ``m u du/dd = −k dⁿ(1 + a u)`` (u = ḋ, a = λ/k) integrates to the penetration
    as a function of the speed,

        d(u)^{n+1} = (n + 1) m [(v − u)/a − ln((1 + a v)/(1 + a u))/a²] / k,

    from u = v (make) to u = −e v (break); the force is ``f(u) = k d(u)ⁿ(1 + a u)`` and the
    duration ``∫ m du / f(u)``, taken over each half with ``w = |u − u_end|^{1/(n+1)}`` (d ∝ w near
    either end, so the integrand is regular).  Restitution, deepest penetration and energy lost
    are the closed forms of :mod:`phmassage.components.tissue`.

    Parameters
    ----------
    mass : float
        m, kg.
    impact_speed : float
        v > 0, m/s.
    stiffness, exponent, damping : float
        Hunt–Crossley k (N/mⁿ), n and λ (N·s/m^{n+1}).

    Examples
    --------
    >>> p = free_impact(1.4, 0.3, 5e3, 1.5, 1.5e4)
    >>> round(p.restitution, 4), round(p.impulse, 4), round(p.peak_force, 3), round(p.duration, 4)
    (0.6197, 0.6803, 9.015, 0.1663)
    """
    from scipy.integrate import quad
    from scipy.optimize import brentq, minimize_scalar

    m, v, k, n, lam = float(mass), float(impact_speed), float(stiffness), float(exponent), float(damping)
    a = lam / k
    chi = a * v
    e = effective_restitution(chi)
    d_max = max_penetration(m, v, k, n, chi)
    energy = dissipated_energy(m, v, chi)

    def force(eps):  # at u = v − eps
        d = max((n + 1.0) * m * _work(eps, v, a) / k, 0.0) ** (1.0 / (n + 1.0))
        return k * d**n * (1.0 + a * (v - eps))

    # the break: the root of the work beyond d_max (eps = v), (1 + e) v up to round-off
    span = brentq(lambda s: _work(s, v, a), v, (1.0 + e) * v * (1.0 + 1e-9) + 1e-300, xtol=1e-15 * v)
    best = minimize_scalar(
        lambda s: -force(s), bounds=(0.0, span), method="bounded", options={"xatol": 1e-12 * v}
    )
    peak = max(force(float(best.x)), force(v))
    p = n + 1.0
    # the integrands tend to finite values at w = 0, where the work is lost in round-off: below
    # w⁽ⁿ⁺¹⁾ = 1e-7 v they are taken at that point (an error of second order, ~1e-10 relative)
    floor = (1e-7 * v) ** (1.0 / p)

    def compression(w):  # eps = w^(n+1), from the make to d_max (u = 0)
        w = max(w, floor)
        return m * p * w**n / force(w**p)

    def restitution(w):  # eps = span − w^(n+1), from the break back to d_max
        w = max(w, floor)
        return m * p * w**n / force(span - w**p)

    opts = {"limit": 200, "epsabs": 0.0, "epsrel": 1e-10}
    duration = (
        quad(compression, 0.0, v ** (1.0 / p), **opts)[0]
        + quad(restitution, 0.0, (span - v) ** (1.0 / p), **opts)[0]
    )
    return FreeImpact(m, v, peak, duration, m * v * (1.0 + e), e, energy, d_max)


@dataclass(frozen=True)
class Tap:
    """One tap of a run: what was measured and what the free impact predicts (module docstring)."""

    index: int
    make_time: float  # s
    break_time: float  # s
    impact_speed: float  # ḋ at the make, m/s
    rebound_speed: float  # −ḋ at the break, m/s
    peak_force: float  # N
    duration: float  # s
    impulse: float  # N·s
    restitution: float  # rebound / impact speed
    energy_lost: float  # contact dissipation in the tap (ledger), J
    max_penetration: float  # m
    operational_mass: float | None  # Λ_n, kg
    effective_mass: float | None  # m_eff, kg
    prediction: FreeImpact | None

    def departure(self, field: str) -> float | None:
        """``measured/predicted − 1`` of `field` (None without a prediction)."""
        if self.prediction is None:
            return None
        want = getattr(self.prediction, field)
        return getattr(self, field) / want - 1.0 if want else None

    def as_dict(self) -> dict:
        """The tap's ``report.json`` row: the measured fields, ``predicted_*`` and ``departure_*``."""
        out = {"index": self.index, "make_time_s": self.make_time, "break_time_s": self.break_time}
        for f in _FIELDS:
            unit = _UNITS[f]
            key = f"{f}_{unit}" if unit else f
            out[key] = getattr(self, f)
            out[f"predicted_{key}"] = None if self.prediction is None else getattr(self.prediction, f)
            out[f"departure_{f}"] = self.departure(f)
        out["rebound_speed_m_s"] = self.rebound_speed
        out["operational_mass_kg"] = self.operational_mass
        out["effective_mass_kg"] = self.effective_mass
        return out


def _contact_intervals(result, name: str, switched) -> list[tuple[int, int]]:
    """Sample indices ``(make, break)`` of every complete contact of `name` (make then break)."""
    j = switched.index(name)
    t = np.asarray(result.t)
    out, start = [], None
    for ev in result.events:
        before, after = ev.mode_before[j], ev.mode_after[j]
        if before == after:
            continue
        at = np.flatnonzero(t == ev.time)
        if at.size == 0:
            continue
        if after == 1:
            start = int(at[-1])  # the sample after the reset (contact mode)
        elif start is not None:
            out.append((start, int(at[0])))  # the sample before the reset (still in contact)
            start = None
    return out


def _operational_mass(arm, q, normal) -> float | None:
    """``Λ_n = (nᵀJ_vM⁻¹J_vᵀn)⁻¹`` of an arm with ``mass_matrix`` and ``head_jacobian``, else None."""
    if not (hasattr(arm, "mass_matrix") and hasattr(arm, "head_jacobian")):
        return None
    Jn = normal @ arm.head_jacobian(q)[:3]
    return 1.0 / float(Jn @ np.linalg.solve(arm.mass_matrix(q), Jn))


def _normal_law(contact):
    """``(k, n, λ)`` of a Hunt–Crossley normal law, or None (no closed form for others)."""
    params = getattr(getattr(contact, "normal", None), "params", None)
    if params is None or not hasattr(params, "exponent"):
        return None
    return float(params.stiffness), float(params.exponent), float(params.damping)


def find_taps(network, contact: str, result, analysis) -> list[Tap]:
    """Every complete tap (make … break) of the run, measured and predicted (module docstring)."""
    comp = network.components[contact]
    arm_side = partner_component(network, f"{contact}.head")
    human_side = partner_component(network, f"{contact}.hum")
    human_mass = getattr(getattr(human_side[1], "params", None), "mass", None) if human_side else None
    law = _normal_law(comp)
    t, fn, delta = analysis.t, analysis.normal_force, analysis.delta
    dissipated = result.ledger.line(f"dissipated.{contact}")
    taps = []
    for k, (i0, i1) in enumerate(_contact_intervals(result, contact, network.switched_components)):
        s_make, s_break = (c.state for c in contact_samples(network, contact, result, (i0, i1)))
        v_in, v_out = s_make.d_dot, -s_break.d_dot
        window = slice(i0, i1 + 1)
        lam_n = m_eff = prediction = None
        if arm_side is not None:
            arm_name, arm = arm_side
            q = result.x[i0][network.component_slice(arm_name)][: getattr(arm, "n_joints", 0)]
            lam_n = _operational_mass(arm, q, s_make.frame[:3, 2]) if q.size else None
        if lam_n is not None:
            m_eff = 1.0 / (1.0 / lam_n + (1.0 / human_mass if human_mass else 0.0))
            if law is not None and v_in > 0.0:
                prediction = free_impact(m_eff, v_in, *law)
        taps.append(
            Tap(
                index=k + 1,
                make_time=float(t[i0]),
                break_time=float(t[i1]),
                impact_speed=float(v_in),
                rebound_speed=float(v_out),
                peak_force=float(np.max(fn[window])),
                duration=float(t[i1] - t[i0]),
                impulse=float(np.trapezoid(fn[window], t[window])),
                restitution=float(v_out / v_in) if v_in > 0.0 else float("nan"),
                energy_lost=float(dissipated[i1] - dissipated[i0]),
                max_penetration=float(max(0.0, -np.min(delta[window]))),
                operational_mass=lam_n,
                effective_mass=m_eff,
                prediction=prediction,
            )
        )
    return taps


def _fmt(value, spec: str) -> str:
    return "–" if value is None else format(value, spec)


_HEADER = (
    "| tap | make (s) | impact speed (m/s) | peak force (N) | duration (ms) | impulse (N·s) | "
    "restitution | energy lost (mJ) | m_eff (kg) |\n|---|---|---|---|---|---|---|---|---|"
)


def _markdown(taps: list[Tap], makes: int, breaks: int) -> str:
    rows = []
    for tp in taps:
        p = tp.prediction
        rows.append(
            f"| {tp.index} | {tp.make_time:.4f} | {tp.impact_speed:.3f} | "
            f"{tp.peak_force:.2f} ({_fmt(p and p.peak_force, '.2f')}) | "
            f"{1e3 * tp.duration:.1f} ({_fmt(p and 1e3 * p.duration, '.1f')}) | "
            f"{tp.impulse:.4f} ({_fmt(p and p.impulse, '.4f')}) | "
            f"{tp.restitution:.3f} ({_fmt(p and p.restitution, '.3f')}) | "
            f"{1e3 * tp.energy_lost:.2f} ({_fmt(p and 1e3 * p.energy_lost, '.2f')}) | "
            f"{_fmt(tp.effective_mass, '.3f')} |"
        )
    first = taps[0] if taps else None
    dep = ""
    if first is not None and first.prediction is not None:
        pct = {f: 100.0 * first.departure(f) for f in ("peak_force", "restitution", "duration", "impulse")}
        dep = (
            f"\nFirst tap against the free impact: peak force {pct['peak_force']:+.1f} %, restitution "
            f"{pct['restitution']:+.1f} %, duration {pct['duration']:+.1f} %, "
            f"impulse {pct['impulse']:+.1f} %.\n"
        )
    return f"""## Taps

{makes} makes and {breaks} breaks located; {len(taps)} complete taps. Each row: measured
(predicted by the free impact of m_eff = (1/Λ_n + 1/m_h)⁻¹ at the measured impact speed).

{_HEADER}
{chr(10).join(rows)}
{dep}"""


def tapping_section(network, contact: str, result, analysis) -> TaskSection:
    """The ``taps`` section of a tapping run's report (module docstring)."""
    taps = find_taps(network, contact, result, analysis)
    j = network.switched_components.index(contact)
    makes = sum(1 for e in result.events if e.mode_before[j] == 0 and e.mode_after[j] == 1)
    breaks = sum(1 for e in result.events if e.mode_before[j] == 1 and e.mode_after[j] == 0)
    evidence = [
        check(
            "taps_located",
            len(taps),
            len(taps) >= 1 and makes - len(taps) <= 1 and breaks == len(taps),
            "every make has its break (the last may be cut by the end of the run)",
            stability=False,
        )
    ]
    summary = f"  taps: {len(taps)} complete ({makes} makes, {breaks} breaks)"
    first = taps[0] if taps else None
    if first is not None and first.prediction is not None:
        for field in ("peak_force", "restitution"):
            dep = first.departure(field)
            evidence.append(
                check(
                    f"first_tap_{field}_departure",
                    dep,
                    abs(dep) <= DEPARTURE_LIMIT,
                    f"|measured/predicted − 1| ≤ {DEPARTURE_LIMIT:g} (free impact, docs/physics.md)",
                    stability=False,
                )
            )
        summary += (
            f"; first tap at {first.impact_speed:.3f} m/s: peak {first.peak_force:.2f} N "
            f"(predicted {first.prediction.peak_force:.2f}), restitution {first.restitution:.3f} "
            f"(predicted {first.prediction.restitution:.3f})"
        )
    return TaskSection(
        "taps",
        [tp.as_dict() for tp in taps],
        _markdown(taps, makes, breaks),
        summary,
        evidence,
        ("positive_force_fraction", "peak_normal_force_N"),
    )
