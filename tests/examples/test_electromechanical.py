"""examples/electromechanical.py in quick mode: the arm's motors as electric drives.

Oracle: the script's own checks (the ledger closes, ``led.check()``; copper losses booked on
their own line), and here: the drive's non-passive power is the electrical power ``V·i`` it
delivers, the copper line's rate is ``R i²`` per joint, and the winding holds the arm at rest
with the current ``g(q0)/K_t`` (zero flux rate at t = 0).
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "examples" / "electromechanical.py"


def _module():
    spec = importlib.util.spec_from_file_location("electromechanical", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_drive_books_its_power_and_the_copper_losses():
    em = _module()
    net, x0 = em.build()
    ev = net.evaluate(0.0, x0, net.initial_mode(x0))
    i = x0[net.layout.slice("robot.winding.flux")] / em.L_W
    drive = net.components["robot.drive"]
    assert "robot.copper" in ev.dissipated and "robot.drive" in ev.nonpassive
    assert ev.dissipated["robot.copper"] == pytest.approx(float(em.R_W @ (i * i)), rel=1e-12)
    assert ev.nonpassive["robot.drive"] == pytest.approx(
        float(ev.inputs["robot.drive.p"] @ -ev.outputs["robot.drive.p"])
    )
    np.testing.assert_allclose(ev.inputs["robot.drive.p"], i, rtol=1e-12)  # the loop's one current
    np.testing.assert_allclose(ev.xdot[net.layout.slice("robot.winding.flux")], 0.0, atol=1e-9)
    assert isinstance(drive, em.VoltageDrive)
    assert abs(ev.power_residual) < 1e-9


def test_script_runs_in_quick_mode():
    env = {**os.environ, "PHMASSAGE_QUICK": "1", "MPLBACKEND": "Agg"}
    p = subprocess.run([sys.executable, str(SCRIPT)], capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr[-4000:]
    assert "copper losses:" in p.stdout and "contact.make" in p.stdout
