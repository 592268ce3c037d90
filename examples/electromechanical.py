"""The massage arm driven by electric motors: windings, copper losses and a voltage law.

Each of the arm's four joints is driven by a DC motor (winding inductance L, resistance R,
torque constant K_t, referred to the joint side). The interconnection is written with the
network's elements (docs/tutorial-ports.md)::

    drive ─┐                                   (voltage source: the voltage law below)
    winding ├─ 1-junction "circuit" ─ gyrator "motors" (K_t) ─ arm.motor ... arm.tool ─ contact ─ body
    copper ─┘  (one current per joint)

The voltage law (a current-feed-forward motor-side PD): the torque the arm should get,
``τ* = g(q_d) + K_p(θ_d − θ) − D_θ θ̇`` with ``θ_d = q_d + K⁻¹g(q_d)`` (its static equilibrium,
the link-side gravity compensated), is turned into the voltage ``V = R τ*/K_t + K_t θ̇`` (the
copper drop of the current τ*/K_t and the back-EMF): the winding current follows τ*/K_t with its
time constant L/R. The setpoint q_d(t) moves the massage head from 5 mm above the lying body's
back to 3 cm into the tissue and back (a press of some 9 N: the arm's compliance takes most of
the setpoint's depth), from inverse kinematics.

The drive is an active element: the electrical energy it delivers is booked on its non-passive
line; the ledger shows where it goes, the copper losses R i² on their own line. Units are SI.

    python examples/electromechanical.py          # 3 s of simulated time
    PHMASSAGE_QUICK=1 python examples/electromechanical.py
"""

from __future__ import annotations

import os
from typing import final

import numpy as np

from phmassage.components.linear import LinearPHSystem
from phmassage.network import NetworkBuilder
from phmassage.ports import EFFORT_OUT, FLOW_OUT, PortKind, PowerPort, SignalPort
from phmassage.simulate import simulate
from phmassage.system import AbstractPHSystem
from phmassage.tasks.ik import solve_head_position
from phmassage.tasks.scenarios import body_network, build_scenario

DURATION = 0.6 if os.environ.get("PHMASSAGE_QUICK") else 3.0  # s

# the motors, referred to the joint side (gear included): per joint
K_T = np.array([6.0, 6.0, 3.0, 3.0])  # torque constant, N·m/A (and back-EMF, V·s/rad)
R_W = np.array([1.2, 1.2, 2.0, 2.0])  # winding resistance, Ω
L_W = np.array([4e-3, 4e-3, 3e-3, 3e-3])  # winding inductance, H
# the voltage law's motor-side gains (those of the impedance controller, docs/physics.md §9.1)
K_P = np.array([150.0, 150.0, 80.0, 80.0])  # N·m/rad
D_THETA = np.array([8.0, 8.0, 3.0, 3.0])  # N·m·s/rad


@final
class Resistor(AbstractPHSystem):
    """n winding resistances: current in, the voltage they need out, ``y = R i`` (dissipates Riᵀi)."""

    state_layout = ()
    has_constant_feedthrough = True  # a loop through it would be solved once, at build

    def __init__(self, resistance):
        self._R = np.diag(np.asarray(resistance, dtype=float))
        self._ports = (PowerPort("p", self._R.shape[0], EFFORT_OUT),)

    @property
    def ports(self):
        return self._ports

    def feedthrough(self, x, ctx=None):
        return np.zeros_like(self._R), self._R


@final
class VoltageDrive(AbstractPHSystem):
    """The voltage law of the module docstring, as a source: current in, ``−V`` out.

    It returns the voltage its port needs, ``−V`` (it supplies V); its balance ``0 = uᵀy + P_np``
    books the electrical power it delivers, ``V·i``, as non-passive power.
    """

    state_layout = ()

    def __init__(self, arm, setpoint):
        n = arm.n_joints
        self._arm, self._setpoint, self._n = arm, setpoint, n
        self._K = np.asarray(arm.params.stiffness, float)
        self._ports = (PowerPort("p", n, EFFORT_OUT),)
        self.signal_inputs = (SignalPort("joint_state", 4 * n, "q, θ, q̇, θ̇"),)

    @property
    def ports(self):
        return self._ports

    def voltage(self, ctx) -> np.ndarray:
        n = self._n
        s = ctx.signals["joint_state"]
        theta, dtheta = s[n : 2 * n], s[3 * n :]
        q_d = self._setpoint(ctx.t)
        g = self._arm.gravity(q_d)
        tau = g + K_P * (q_d + g / self._K - theta) - D_THETA * dtheta
        return R_W * tau / K_T + K_T * dtheta

    def outputs(self, x, u=None, ctx=None):
        return -self.voltage(ctx)

    def nonpassive_power(self, x, u, ctx=None) -> float:
        return float(u @ self.voltage(ctx))


def press(arm, q0, q1, duration):
    """q_d(t): q0 → q1 → q0 along a smooth cosine, one press over `duration`."""

    def q_d(t):
        s = 0.5 * (1.0 - np.cos(2.0 * np.pi * min(max(t / duration, 0.0), 1.0)))
        return q0 + s * (q1 - q0)

    return q_d


def build():
    """The network (robot with electric drives, the body, the contact) and its initial state."""
    sc = build_scenario("lying", "pressing")  # the bundled arm, the lying body, the tissue
    arm, human, contact = (sc.network.components[n] for n in ("arm", "human", "contact"))
    n = arm.n_joints
    q0 = sc.x0[sc.network.component_slice("arm")][:n]
    T = sc.site_pose
    inside = T[:3, 3] + T[:3, 2] * (arm.head_radius - 0.03)  # 3 cm into the tissue
    q1 = solve_head_position(arm, inside, q_init=q0, posture=q0).q

    robot = NetworkBuilder()
    robot.add("arm", arm)
    robot.add("winding", LinearPHSystem(  # flux λ = L i per joint: ẋ = v, i = λ/L
        np.zeros((n, n)), np.zeros((n, n)), np.eye(n), np.diag(1.0 / L_W),
        ports=(PowerPort("p", n, FLOW_OUT, PortKind.GENERIC),), state_names=(("flux", n),),
    ))  # fmt: skip
    robot.add("copper", Resistor(R_W))
    robot.add("drive", VoltageDrive(arm, press(arm, q0, q1, DURATION)))
    robot.one_junction("circuit", 4, dim=n, signs=(1, 1, 1, -1))  # one current per joint
    robot.gyrator("motors", np.diag(K_T))  # τ = K_t i, back-EMF K_t θ̇
    robot.connect("winding.p", "circuit.0")
    robot.connect("copper.p", "circuit.1")
    robot.connect("drive.p", "circuit.2")
    robot.connect("circuit.3", "motors.0")
    robot.connect("motors.1", "arm.motor")
    robot.connect("arm.joint_state", "drive.joint_state")
    robot.export("arm.tool")
    robot.export("arm.head_pose")

    b = NetworkBuilder()
    b.add("robot", robot.build())
    b.add("body", body_network(human))
    b.add("contact", contact)
    b.connect("robot.arm.tool", "contact.head")
    b.connect("body.human.surface", "contact.hum")
    b.connect("robot.arm.head_pose", "contact.head_pose")
    b.connect("body.human.surface_pose", "contact.surface_pose")
    net = b.build()
    x0 = net.initial_state()
    x0[net.component_slice("robot.arm")] = arm.rest_state(q0)
    # the winding starts with the current that holds the arm: i = g(q0)/K_t
    x0[net.layout.slice("robot.winding.flux")] = L_W * arm.gravity(q0) / K_T
    return net, x0


def main() -> None:
    net, x0 = build()
    print(net.describe().split("causality:")[1].rstrip())
    res = simulate(net, (0.0, DURATION), x0, rtol=1e-8, atol=1e-10)
    led = res.ledger
    delivered = led.line("nonpassive.robot.drive")[-1]
    copper = led.line("dissipated.robot.copper")[-1]
    arm_losses = led.line("dissipated.robot.arm")[-1]
    tissue = led.line("dissipated.contact")[-1]
    body = led.line("dissipated.body.human")[-1]
    stored = sum(v[-1] - v[0] for v in led.storage.values())
    peak = np.max(np.abs(res.state("robot.winding.flux") / L_W), axis=0)
    wrench = [net.port_values(t, x, tuple(m), ("robot.arm.tool",))["robot.arm.tool"][0] for t, x, m in
              zip(res.t, res.x, res.mode)]  # fmt: skip
    print(f"events: {[e.guard for e in res.events]}; peak contact force "
          f"{max(np.linalg.norm(w[:3]) for w in wrench):.1f} N")  # fmt: skip
    print(f"peak winding currents: {np.array2string(peak, precision=2)} A")
    print(
        f"energy delivered by the drives {delivered:.3f} J = stored {stored:+.3f} J "
        f"+ copper {copper:.3f} J + arm friction {arm_losses:.3f} J + tissue {tissue:.3f} J "
        f"+ body support {body:.3f} J (ledger residual {led.residual_max:.2e} J)"
    )
    print(f"copper losses: {100 * copper / delivered:.1f} % of the electrical energy")
    led.check()
    assert copper > 0.0 and res.status == 0


if __name__ == "__main__":
    main()
