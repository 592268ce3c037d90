"""The energy ledger closes to integrator accuracy and converges as rtol shrinks (PHYSICS.md §6).

Network: :class:`phmassage.simulate.toys.PressedMass` with the tangential-like store on, so that all
lines move: storages, spring-damper and Hunt–Crossley dissipation, the moving setpoint's time power,
and a reset (E_removed) at each of the ten makes.
"""

from __future__ import annotations

import numpy as np
import pytest

from phmassage.simulate import simulate
from phmassage.simulate.toys import Oscillator, PressedMass

RTOLS = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
#: Radau needs ~1e5 right-hand sides at 1e-10 on this non-stiff toy: stop one decade earlier.
RTOLS_OF = {"LSODA": RTOLS, "DOP853": RTOLS, "Radau": RTOLS[:-1]}


def _residual(method, rtol, **kw):
    net = PressedMass(k_t=200.0)
    res = simulate(net, (0.0, 10.0), net.initial_state(), method=method, rtol=rtol, atol=rtol * 1e-2, **kw)
    assert len(res.events) == 20
    return res.ledger


@pytest.mark.slow
@pytest.mark.parametrize("method", ["LSODA", "DOP853", "Radau"])
def test_ledger_residual_shrinks_with_rtol(method):
    """Oracle: the residual is integration error only, so log r vs log rtol has a positive slope
    and at rtol = 1e-10 the books close to 1e-8 of the energy dissipated."""
    rtols = RTOLS_OF[method]
    rel = np.array([_residual(method, r).residual_rel for r in rtols])
    slope = np.polyfit(np.log10(rtols), np.log10(rel), 1)[0]
    print(f"{method}: residual_rel {dict(zip(rtols, rel.tolist()))}, slope {slope:.2f}")
    assert rel[-1] < 1e-8
    assert slope > 0.5, f"slope {slope:.2f}; residuals {rel}"
    assert rel[0] > rel[-1] * 10


def test_ledger_lines_are_all_exercised():
    """Oracle: every kind of line moves in this scenario, and the dwell line stays exactly zero."""
    led = _residual("LSODA", 1e-9)
    s = led.summary()
    for name in ("dissipated.press", "dissipated.tissue", "time.press", "reset.tissue"):
        assert s[name]["final"] != 0.0, name
    assert s["dwell.tissue"]["final"] == 0.0
    assert led.energy_dissipated == pytest.approx(
        s["dissipated.press"]["final"] + s["dissipated.tissue"]["final"] + s["reset.tissue"]["final"]
    )
    led.check(rel=1e-7)


@pytest.mark.parametrize("jacobian", [None, "fd"])
def test_implicit_solver_with_jacobians_closes_the_books(jacobian):
    """Oracle: the analytic Jacobian (network.jacobian, used by default) and our forward-difference one
    change the solver's Newton iterations, not the solution: same events and a closed ledger."""
    led = _residual("Radau", 1e-8, jacobian=jacobian)
    assert led.residual_rel < 1e-8


def test_conservative_oscillator_keeps_its_energy():
    """Oracle: R = 0 and no sources, so H(t) = H(0); check() falls back to the energy moved."""
    net = Oscillator()
    res = simulate(net, (0.0, 20.0), net.initial_state(), method="DOP853", rtol=1e-10, atol=1e-12)
    H = res.ledger.storage["spring"]
    assert np.max(np.abs(H - H[0])) < 1e-8 * H[0]
    assert res.ledger.energy_dissipated == 0.0
    res.ledger.check(tol=1e-8)
