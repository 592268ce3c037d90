"""Energy tank (PHYSICS.md §3.4): passivity at the interaction port with a moving setpoint.

Oracle: with the tank, the robot (arm + controller, storage H_c + T) is passive with respect to
the interaction port alone: H_c(t) + T(t) ≤ H_c(0) + T(0) + ∫₀ᵗ V_headᵀW dt. The port work is
integrated independently of the ledger, from the sampled port power (1 ms samples, trapezoid).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from phmassage.tasks.run import simulate_scenario
from phmassage.tasks.scenarios import build_scenario


@pytest.mark.slow
def test_tank_keeps_the_robot_passive_over_10_s_of_pressing():
    sc = build_scenario("lying", "pressing", duration=10.0, overrides=[("tank.enabled", True)])
    result = simulate_scenario(sc, save_dt=0.001, rtol=1e-8, atol=1e-10)
    assert result.status == 0
    ev = result.evaluate()
    t = np.asarray(ev["t"])
    H_robot = np.asarray(ev["storage.arm"]) + np.asarray(ev["storage.controller"])
    work = cumulative_trapezoid(np.asarray(ev["port_power.arm.tool"]), t, initial=0.0)
    excess = H_robot - H_robot[0] - work
    assert np.max(excess) <= 1e-6, f"H_c + T exceeded its bound by {np.max(excess):.3e} J"
    # the setpoint did move (the test is not vacuous) and drew energy from the tank
    ctrl = sc.network.components["controller"]
    T = ctrl.tank_energy(result.x[:, sc.network.component_slice("controller")])
    assert T[-1] < T[0] - 0.1
    assert result.state("controller.reference_time")[-1, 0] == pytest.approx(10.0, abs=1e-6)
    # without the tank the same motion injects setpoint energy: H_c can exceed the port work
    plain = build_scenario("lying", "pressing", duration=3.0)
    res2 = simulate_scenario(plain, save_dt=0.001)
    ev2 = res2.evaluate()
    H2 = np.asarray(ev2["storage.arm"]) + np.asarray(ev2["storage.controller"])
    w2 = cumulative_trapezoid(np.asarray(ev2["port_power.arm.tool"]), np.asarray(ev2["t"]), initial=0.0)
    assert np.max(H2 - H2[0] - w2) > 0.1
