"""analyze() on a hand-built network: a UR5 pressing a sphere, components under names of its own.

Oracles: the files the run writes (report.json, report.md and the three figures, into a folder
that does not exist yet); the report's forces against the contact interface's own ContactState
at the same samples (its normal force), and the evidence of a passive, closed run.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from phmassage.components.arm import ArmParams, FlexibleJointArm
from phmassage.components.controller import ImpedanceController
from phmassage.components.human import HumanBody, HumanParams
from phmassage.components.interface import ContactInterface
from phmassage.contact.surfaces import Sphere
from phmassage.errors import ParameterError
from phmassage.network import NetworkBuilder
from phmassage.plotting import save_all
from phmassage.simulate import simulate
from phmassage.system import Context
from phmassage.tasks.ik import solve_head_position
from phmassage.tasks.report import analyze


@pytest.fixture(scope="module")
def ur5_run():
    pytest.importorskip("example_robot_data")
    params = ArmParams(
        stiffness=np.full(6, 2000.0),
        rotor_inertia=np.full(6, 0.5),
        joint_damping=np.full(6, 2.0),
        head_frame="tool0",
        head_radius=0.02,
    )
    arm = FlexibleJointArm.from_example_robot_data("ur5", params)
    q_home = np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0])
    tool = arm.head_pose(q_home)[:3, 3]
    ball = Sphere(0.1)
    support = np.eye(4)
    support[:3, 3] = tool - np.array([0.0, 0.0, 0.1 + 0.02 + 0.002])  # 2 mm gap below the head
    body = HumanBody(
        HumanParams(
            mass=20.0,
            stiffness=[4e3, 4e3, 1e4],
            damping=[200.0, 200.0, 300.0],
            support_pose=support,
            surface=ball,
        )
    )
    touch = ContactInterface(ball, head_radius=0.02)
    q_d = solve_head_position(arm, tool - np.array([0.0, 0.0, 0.015]), q_init=q_home).q
    ctrl = ImpedanceController(arm, "A", stiffness=np.full(6, 300.0), damping=np.full(6, 10.0), reference=q_d)
    b = NetworkBuilder()
    for name, comp in [("robot", arm), ("ctrl", ctrl), ("patient", body), ("touch", touch)]:
        b.add(name, comp)
    b.connect("ctrl.motor", "robot.motor")
    b.connect("robot.tool", "touch.head")
    b.connect("patient.surface", "touch.hum")
    b.connect("robot.joint_state", "ctrl.joint_state")
    b.connect("robot.head_pose", "touch.head_pose")
    b.connect("patient.surface_pose", "touch.surface_pose")
    net = b.build()
    x0 = net.initial_state()
    x0[net.component_slice("robot")] = arm.rest_state(q_home)
    res = simulate(net, (0.0, 0.6), x0, mode0=net.initial_mode(x0), rtol=1e-7, max_step=0.01, save_dt=0.01)
    return net, res


def test_analyze_writes_the_figures_and_the_report(ur5_run, tmp_path):
    net, res = ur5_run
    a = analyze(net, res, ramp_time=0.2)
    assert (a.task, a.scenario, a.controller) == ("custom", "network", "A")
    assert a.metrics["contact_fraction"] > 0.3 and a.metrics["peak_normal_force_N"] > 1.0
    folder = tmp_path / "new" / "run"  # does not exist yet
    files = save_all(a, folder) + a.write(folder)
    assert sorted(p.name for p in files) == [
        "contact.png",
        "energy.png",
        "forces.png",
        "report.json",
        "report.md",
    ]
    assert all(p.stat().st_size > 0 for p in files)
    report = json.loads((folder / "report.json").read_text())
    assert report["controller"] == "A" and report["evidence"]
    ev = {e["check"]: e for e in a.evidence}
    assert ev["ledger_residual_vs_energy_moved"]["passed"] and ev["min_dissipation_step_J"]["passed"]
    # the check's value is the margin's minimum over t (0 at t0 for a passive robot)
    margin = ev["robot_passivity_margin_J"]
    assert margin["passed"] and -1e-6 <= margin["value"] <= 0.0 and "minimum over t" in margin["criterion"]


def test_forces_match_the_interface_state(ur5_run):
    """f_n of the report equals the interface's own normal force at the samples in contact."""
    net, res = ur5_run
    a = analyze(net, res)
    touch, robot, patient = (net.components[n] for n in ("touch", "robot", "patient"))
    checked = 0
    for i in np.flatnonzero(a.in_contact)[::7]:
        x = res.x[i]
        sig = {
            "head_pose": robot.signal("head_pose", x[net.component_slice("robot")]),
            "surface_pose": patient.signals(x[net.component_slice("patient")])["surface_pose"],
        }
        ctx = Context(t=float(res.t[i]), mode=1, signals=sig)
        (u_head, _), (u_hum, _) = (
            net.port_values(res.t[i], x, (1,), (p,))[p] for p in ("touch.head", "touch.hum")
        )
        state = touch.contact_state(x[net.component_slice("touch")], np.concatenate([u_head, u_hum]), ctx)
        assert a.normal_force[i] == pytest.approx(state.normal_force, rel=1e-9, abs=1e-9)
        checked += 1
    assert checked >= 3


def test_a_network_without_a_contact_interface_is_refused(ur5_run):
    from phmassage.components.linear import Mass

    b = NetworkBuilder()
    b.add("m", Mass(1.0, ports=("a",)))
    b.export("m.a")
    net, res = ur5_run
    with pytest.raises(ParameterError, match="exactly one ContactInterface.*found 0"):
        analyze(b.build(), type("R", (), {"network": None})())
    with pytest.raises(ParameterError, match="`contact` must name a ContactInterface.*touch"):
        analyze(net, res, contact="robot")
