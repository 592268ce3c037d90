"""The tapping stroke and the free-impact prediction (tasks/tapping.py, tasks/tapping_report.py).

Oracles: the stroke's set points (top h, hold depth d, the crossing of the surface at v_in, the
period 1/rate), velocity = derivative of position (central differences) across its junctions;
the free impact against a direct integration of ``m d̈ = −k dⁿ(1 + (λ/k)ḋ)`` (solve_ivp, tight
tolerances) and the closed forms of PHYSICS.md §4 (e_eff, d_max, E_diss, impulse m v (1 + e)).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from phmassage.components.tissue import effective_restitution
from phmassage.errors import ParameterError
from phmassage.tasks.tapping import TappingParams, tapping_local
from phmassage.tasks.tapping_report import free_impact

R = 0.02


def test_stroke_set_points():
    """Top at h before and between strokes, −d while holding, −v_in at the surface, period 1/rate."""
    p = TappingParams()
    strike, hold, lift = p.durations()
    assert strike + hold + lift == pytest.approx(1.0 / p.rate, rel=1e-14)
    assert tapping_local(p, -0.1, R) == ((0.0, 0.0, R + p.height), (0.0, 0.0, 0.0))
    assert tapping_local(p, 1.0 / p.rate - 1e-12, R)[0][2] == pytest.approx(R + p.height, abs=1e-12)
    z, v = tapping_local(p, strike + 0.5 * hold, R)
    assert (z[2], v[2]) == (pytest.approx(R - p.depth, abs=1e-15), 0.0)
    t_c = brentq(lambda t: tapping_local(p, t, R)[0][2] - R, 0.0, strike, xtol=1e-15)
    assert tapping_local(p, t_c, R)[1][2] == pytest.approx(-p.impact_speed, rel=1e-9)
    p2 = TappingParams(height=0.02, depth=0.005, impact_speed=0.1, rate=2.0)
    s2 = p2.durations()[0]
    t_c = brentq(lambda t: tapping_local(p2, t, R)[0][2] - R, 0.0, s2, xtol=1e-15)
    assert tapping_local(p2, t_c, R)[1][2] == pytest.approx(-0.1, rel=1e-9)


def test_velocity_is_the_derivative_across_junctions():
    """Central differences of z(τ) at the strike/hold/lift junctions and the period boundary (C²)."""
    p = TappingParams()
    strike, hold, lift = p.durations()
    T = 1.0 / p.rate
    h = 1e-6
    for tau in [1e-3, 0.3 * strike, strike, strike + hold, strike + hold + 0.5 * lift, T, 2 * T + 0.01]:
        fd = (tapping_local(p, tau + h, R)[0][2] - tapping_local(p, tau - h, R)[0][2]) / (2 * h)
        assert tapping_local(p, tau, R)[1][2] == pytest.approx(fd, abs=1e-7), tau


def test_bad_parameters():
    with pytest.raises(ParameterError, match="`rate`"):
        TappingParams(rate=8.0)  # strike and lift do not fit in 125 ms
    with pytest.raises(ParameterError, match="`impact_speed`"):
        TappingParams(impact_speed=0.0)
    with pytest.raises(ParameterError, match="`height`"):
        TappingParams(height=-0.01)


def _integrated(m, v, k, n, lam):
    """A direct integration of the free impact: (peak force, duration, restitution, d_max)."""

    def rhs(t, y):
        d, dd = y
        return [dd, -max(0.0, k * max(d, 0.0) ** n * (1.0 + lam / k * dd)) / m]

    def out(t, y):
        return y[0] if t > 1e-9 else 1.0

    out.terminal, out.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 5.0), [0.0, v], events=out, rtol=1e-12, atol=1e-15, dense_output=True)
    T = float(sol.t_events[0][0])
    tt = np.linspace(0.0, T, 40001)
    d, dd = sol.sol(tt)
    f = k * np.maximum(d, 0.0) ** n * (1.0 + lam / k * dd)
    return float(f.max()), T, float(-sol.y_events[0][0][1] / v), float(d.max())


@pytest.mark.parametrize(
    "m, v, k, n, lam",
    [
        (1.4, 0.3, 5e3, 1.5, 1.5e4),
        (0.5, 0.1, 4e3, 1.5, 1.2e4),
        (2.0, 0.25, 6e3, 2.0, 3e3),
        (1.0, 0.2, 5e3, 1.5, 1e-6),  # nearly elastic
    ],
)
def test_free_impact_against_integration(m, v, k, n, lam):
    """Peak force, duration, restitution and d_max match a direct integration of the impact."""
    p = free_impact(m, v, k, n, lam)
    peak, T, e, d_max = _integrated(m, v, k, n, lam)
    assert p.peak_force == pytest.approx(peak, rel=1e-6)
    assert p.duration == pytest.approx(T, rel=1e-6)
    assert p.restitution == pytest.approx(e, rel=1e-6)
    assert p.max_penetration == pytest.approx(d_max, rel=1e-6)
    assert p.restitution == pytest.approx(effective_restitution(lam * v / k), rel=1e-14)
    assert p.impulse == pytest.approx(m * v * (1.0 + p.restitution), rel=1e-14)
    assert p.energy_lost == pytest.approx(0.5 * m * v * v * (1.0 - p.restitution**2), rel=1e-12)
