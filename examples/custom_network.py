"""Build a massage network by hand: another robot, another body surface, another tissue law.

A UR5 from example-robot-data (with added joint elasticity) presses its tool on an ellipsoidal
"shoulder" through Kelvin–Voigt tissue, under the joint impedance controller (variant A) whose
setpoint is placed 2 cm inside the surface by inverse kinematics. Units are SI.

    python examples/custom_network.py          # 3 s of simulated time
    PHMASSAGE_QUICK=1 python examples/custom_network.py
"""

from __future__ import annotations

import os

import numpy as np

from phmassage.components.arm import ArmParams, FlexibleJointArm
from phmassage.components.controller import ImpedanceController
from phmassage.components.human import HumanBody, HumanParams
from phmassage.components.interface import ContactInterface
from phmassage.components.tissue import KelvinVoigtParams
from phmassage.contact.surfaces import Ellipsoid
from phmassage.network import NetworkBuilder
from phmassage.simulate import simulate
from phmassage.tasks.ik import solve_head_position

DURATION = 0.5 if os.environ.get("PHMASSAGE_QUICK") else 3.0  # s

# 1. the robot: UR5 with series elasticity K (N·m/rad), reflected rotor inertia B (kg·m²)
params = ArmParams(
    stiffness=np.full(6, 2000.0),
    rotor_inertia=np.full(6, 0.5),
    joint_damping=np.full(6, 2.0),
    head_frame="tool0",
    head_radius=0.02,
)
arm = FlexibleJointArm.from_example_robot_data("ur5", params)

# 2. the body: a 20 kg mass on a spring-damper support carrying an ellipsoid (semi-axes in m)
q_home = np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0])
tool = arm.head_pose(q_home)[:3, 3]
shoulder = Ellipsoid((0.12, 0.10, 0.06))
support = np.eye(4)
support[:3, 3] = tool - np.array([0.0, 0.0, 0.06 + 0.02 + 0.003])  # 3 mm gap below the head
human = HumanBody(
    HumanParams(
        mass=20.0,
        stiffness=[4e3, 4e3, 1e4],
        damping=[200.0, 200.0, 300.0],
        support_pose=support,
        surface=shoulder,
    )
)

# 3. the tissue: Kelvin–Voigt normal law (k N/m, c N·s/m) and the default tangential element
contact = ContactInterface(shoulder, head_radius=0.02, normal=KelvinVoigtParams(stiffness=2e3, damping=20.0))

# 4. the controller: joint impedance A with a setpoint 2 cm into the shoulder (IK on Pinocchio)
target = tool - np.array([0.0, 0.0, 0.023])
q_d = solve_head_position(arm, target, q_init=q_home).q
controller = ImpedanceController(
    arm, "A", stiffness=np.full(6, 300.0), damping=np.full(6, 10.0), reference=q_d
)

# 5. wire it and simulate
b = NetworkBuilder()
for name, comp in [("arm", arm), ("controller", controller), ("human", human), ("contact", contact)]:
    b.add(name, comp)
b.connect("controller.motor", "arm.motor")
b.connect("arm.tool", "contact.head")
b.connect("human.surface", "contact.hum")
b.connect("arm.joint_state", "controller.joint_state")
b.connect("arm.head_pose", "contact.head_pose")
b.connect("human.surface_pose", "contact.surface_pose")
net = b.build()
print(net.describe())

x0 = net.initial_state()
x0[net.component_slice("arm")] = arm.rest_state(q_home)
result = simulate(
    net, (0.0, DURATION), x0, mode0=net.initial_mode(x0), method="LSODA", rtol=1e-7, max_step=0.01
)
led = result.ledger
print(f"events: {[(round(e.time, 4), e.guard) for e in result.events]}")
print(
    f"dissipated {led.energy_dissipated:.4f} J, ledger residual {led.residual_max:.2e} J "
    f"({led.residual_rel:.1e} of the dissipated)"
)
led.check()
