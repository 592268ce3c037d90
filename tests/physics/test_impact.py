"""Free 1-DOF impacts on a Hunt–Crossley / Kelvin–Voigt half-space (PHYSICS.md §4).

Oracle: the closed forms of PHYSICS.md §4 (exact effective restitution e_eff(χ), maximum
penetration d_max, dissipated energy E_diss = ½ m v_in² (1 − e_eff²)), obtained by integrating
``m v dv/dd = −k dⁿ (1 + (λ/k) v)`` over the contact loop; and, for Kelvin–Voigt, the damped
oscillator's half-period decay ``exp(−πζ/√(1 − ζ²))``.

A mass m hits the tissue at d = 0 with ḋ = v_in > 0 (no gravity during contact); the contact
ends when d returns to 0 (terminal event), ḋ = −v_out. The one-state PH element
(HuntCrossleyContact, state d, port ḋ in / f out) supplies the force and the dissipated power;
∫P dt is a quadrature state of the same solve_ivp run (DOP853, rtol 1e-12), so all four
numbers carry only integrator error, far below the 1e-6 relative tolerance asserted.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from tests.helpers import assert_close

from phmassage.components.tissue import (
    HuntCrossleyContact,
    HuntCrossleyParams,
    KelvinVoigtContact,
    KelvinVoigtParams,
    chi_from_restitution,
    dissipated_energy,
    effective_restitution,
    max_penetration,
)

MASS = 0.8  # kg, of the order of the massage head plus forearm share
RTOL_CLOSED_FORM = 1e-6  # acceptance tolerance of the issue; the runs reach ~1e-10


def _impact(element, mass, v_in, *, raw_force=None):
    """Integrate one contact loop; return (v_out, d_max, ∫P dt, energy drift)."""

    def rhs(t, s):
        d, v = s[0], s[1]
        x = s[:1]
        u = s[1:2]
        if raw_force is None:
            f = float(element.outputs(x, u)[0])
            p = element.dissipated_power(x, u)
        else:
            f, p = raw_force(d, v)
        return [v, -f / mass, p]

    def left(t, s):
        return s[0]

    left.terminal = True
    left.direction = -1.0

    def turn(t, s):
        return s[1]

    turn.direction = -1.0
    # Generous end time: the loop lasts a few d_max/v_in (elastic d_max, n ≤ 1.5, k ≥ 1e3).
    t_scale = 50.0 * (2.5 * mass * v_in**2 / (2 * element.params.stiffness)) ** 0.4 / v_in + 1.0
    sol = solve_ivp(
        rhs,
        (0.0, t_scale),
        [0.0, v_in, 0.0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-16,
        events=(left, turn),
        dense_output=False,
    )
    assert sol.status == 1, "the mass must leave the tissue"
    s_end = sol.y_events[0][-1]
    d_max = float(sol.y_events[1][0][0])
    v_out = -float(s_end[1])
    e_int = float(s_end[2])
    return v_out, d_max, e_int


@pytest.mark.parametrize("exponent", [1.0, 1.5])
@pytest.mark.parametrize("v_in", [0.02, 0.1, 0.5])
@pytest.mark.parametrize("alpha", [0.5, 3.0, 10.0])
def test_hunt_crossley_impact_matches_closed_forms(exponent, v_in, alpha):
    """Oracle: PHYSICS.md §4 closed forms of e_eff(χ), d_max, E_diss; ∫P dt = E_diss."""
    k = 5e3 if exponent == 1.5 else 1e3
    params = HuntCrossleyParams.from_alpha(stiffness=k, exponent=exponent, alpha=alpha)
    hc = HuntCrossleyContact(params)
    chi = alpha * v_in
    v_out, d_max, e_int = _impact(hc, MASS, v_in)

    e_num = v_out / v_in
    e_ref = effective_restitution(chi)
    assert_close(e_num, e_ref, rtol=RTOL_CLOSED_FORM, what="effective restitution")
    assert_close(d_max, max_penetration(MASS, v_in, k, exponent, chi), rtol=RTOL_CLOSED_FORM, what="d_max")
    e_diss = dissipated_energy(MASS, v_in, chi)
    assert_close(0.5 * MASS * (v_in**2 - v_out**2), e_diss, rtol=RTOL_CLOSED_FORM, what="E_diss (kinetic)")
    assert_close(e_int, e_diss, rtol=RTOL_CLOSED_FORM, what="∫P dt")


def test_hunt_crossley_impact_error_level_report():
    """Oracle: as above; records the error level actually reached (≪ 1e-6) at the §9.2 defaults."""
    params = HuntCrossleyParams()  # k = 5e3, n = 1.5, λ = 1.5e4
    hc = HuntCrossleyContact(params)
    v_in = 0.1
    chi = params.alpha * v_in
    v_out, d_max, e_int = _impact(hc, MASS, v_in)
    errs = (
        abs(v_out / v_in / effective_restitution(chi) - 1.0),
        abs(d_max / max_penetration(MASS, v_in, 5e3, 1.5, chi) - 1.0),
        abs(e_int / dissipated_energy(MASS, v_in, chi) - 1.0),
    )
    assert max(errs) < 1e-8, errs


def test_hunt_crossley_elastic_limit():
    """Oracle: λ = 0 ⇒ e = 1 and d_max = [(n+1) m v²/(2k)]^{1/(n+1)} (PHYSICS.md §4)."""
    hc = HuntCrossleyContact(HuntCrossleyParams(stiffness=5e3, exponent=1.5, damping=0.0))
    v_out, d_max, e_int = _impact(hc, MASS, 0.1)
    assert_close(v_out, 0.1, rtol=1e-9, what="elastic rebound")
    assert_close(d_max, (2.5 * MASS * 0.01 / (2 * 5e3)) ** (1 / 2.5), rtol=1e-9, what="d_max")
    assert e_int == 0.0


def test_hunt_crossley_free_impact_never_clamps():
    """Oracle: 1 − χ e_eff > 0 (PHYSICS.md §4), so the raw law never turns tensile in a free impact."""
    for chi in [0.01, 0.3, 1.0, 5.0, 10.0]:  # 1 − χe = e^{−s} underflows 1 beyond ~30
        assert 1.0 - chi * effective_restitution(chi) > 0.0


@pytest.mark.parametrize("zeta", [0.05, 0.2, 0.5])
def test_kelvin_voigt_unclamped_restitution(zeta):
    """Oracle: the damped oscillator's half period, e = exp(−πζ/√(1 − ζ²)) (PHYSICS.md §4)."""
    k = 1e3
    c = 2 * zeta * math.sqrt(k * MASS)
    kv = KelvinVoigtContact(KelvinVoigtParams(stiffness=k, damping=c))

    def raw(d, v):  # the unclamped law, tensile near the end of the loop
        return k * d + c * v, c * v * v

    e_ref = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert_close(kv.params.restitution(MASS), e_ref, rtol=1e-14, what="KelvinVoigtParams.restitution")
    for v_in in (0.05, 0.3):  # independent of v_in
        v_out, _, e_int = _impact(kv, MASS, v_in, raw_force=raw)
        assert_close(v_out / v_in, e_ref, rtol=1e-9, what="unclamped KV restitution")
        assert_close(e_int, 0.5 * MASS * (v_in**2 - v_out**2), rtol=1e-9, what="∫P dt (KV)")
    # Clamped (no adhesion): the force leaves zero earlier, less is dissipated, e is larger.
    v_out, _, e_int = _impact(kv, MASS, 0.3)
    assert v_out / 0.3 > e_ref
    assert_close(e_int, 0.5 * MASS * (0.3**2 - v_out**2), rtol=1e-9, what="∫P dt (KV clamped)")


def test_kelvin_voigt_force_jumps_at_impact():
    """Oracle: PHYSICS.md §4, KV force is c v_in just after impact; HC starts from zero."""
    kv = KelvinVoigtContact(KelvinVoigtParams(stiffness=1e3, damping=20.0))
    hc = HuntCrossleyContact(HuntCrossleyParams())
    assert_close(kv.force(1e-12, 0.1), 2.0, rtol=1e-8)
    assert hc.force(1e-12, 0.1) < 1e-12


def test_table_relations_approach_exact_as_e_to_one():
    """Oracle: PHYSICS.md §4, the table relations are first-order expansions as e → 1.

    Hunt–Crossley, Marhefka–Orin and Lankarani–Nikravesh give χ = 1.5(1 − e) + O((1 − e)²),
    the exact expansion, so e_eff(χ_table(e)) − e = O((1 − e)²). Gonthier's (1 − e²)/e → 2(1 − e)
    and Flores' 1.6(1 − e)/e belong to differently derived models: in this Hunt–Crossley
    parameterization their e_eff still → e (absolute error → 0), but (1 − e_eff)/(1 − e) → 4/3
    and 16/15 respectively.
    """
    es = np.array([0.9, 0.99, 0.999, 0.9999])
    limits = {
        "hunt-crossley": 1.0,
        "marhefka-orin": 1.0,
        "lankarani-nikravesh": 1.0,
        "gonthier": 4.0 / 3.0,
        "flores": 16.0 / 15.0,
    }
    for relation, limit in limits.items():
        abs_err, ratio = [], []
        for e in es:
            p = HuntCrossleyParams.from_restitution(
                stiffness=5e3, exponent=1.5, restitution=e, impact_velocity=0.1, relation=relation
            )
            e_eff = effective_restitution(p.damping * 0.1 / 5e3)
            abs_err.append(abs(e_eff - e))
            ratio.append((1 - e_eff) / (1 - e))
        assert np.all(np.diff(abs_err) < 0), (relation, abs_err)
        assert abs(ratio[-1] - limit) < 2e-3 * limit, (relation, ratio)
        if limit == 1.0:
            assert abs_err[-1] < 3e-8, (relation, abs_err)  # second order in (1 − e)
    # The exact relation is exact at every e.
    for e in [0.3, 0.6, 0.8, 0.95]:
        p = HuntCrossleyParams.from_restitution(
            stiffness=5e3, exponent=1.5, restitution=e, impact_velocity=0.1, relation="exact"
        )
        assert_close(effective_restitution(p.damping * 0.1 / 5e3), e, rtol=1e-12, what="exact relation")


@pytest.mark.parametrize("e", [0.5, 0.7, 0.9])
def test_simulated_impact_returns_requested_restitution(e):
    """Oracle: from_restitution(relation="exact") then a simulated impact at v_ref gives back e."""
    v_ref = 0.1
    p = HuntCrossleyParams.from_restitution(stiffness=5e3, exponent=1.5, restitution=e, impact_velocity=v_ref)
    v_out, _, _ = _impact(HuntCrossleyContact(p), MASS, v_ref)
    assert_close(v_out / v_ref, e, rtol=1e-8, what="simulated restitution")
    assert_close(chi_from_restitution(e), p.alpha * v_ref, rtol=1e-14)
