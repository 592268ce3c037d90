"""Test helpers shared by the test modules (no test module imports from another).

Assertions that print both operands, finite differences, the poses and surfaces of the contact
tests, the spring–mass chain of the network tests, and the impedance-controller set-up of the
controller tests: its gains, references, the friction arm and the closed-loop power balance.
Library imports that load Pinocchio happen inside the functions, on first use.
"""

from __future__ import annotations

import numpy as np

from phmassage.contact.surfaces import Ellipsoid, Plane, Sphere
from phmassage.system import Context


def assert_close(actual, expected, *, rtol: float = 0.0, atol: float = 0.0, what: str = "value"):
    """Assert |actual − expected| ≤ atol + rtol·|expected| elementwise, printing both on failure."""
    a = np.asarray(actual, dtype=float)
    e = np.asarray(expected, dtype=float)
    err = np.abs(a - e)
    bound = atol + rtol * np.abs(e)
    if not np.all(err <= bound):
        i = np.unravel_index(np.argmax(err - bound), err.shape) if err.ndim else ()
        raise AssertionError(
            f"{what}: max error {np.max(err):.3e} exceeds tolerance (rtol={rtol:g}, atol={atol:g}) "
            f"at index {i}\nactual:\n{a}\nexpected:\n{e}"
        )


def finite_difference_gradient(f, x, h: float = 1e-6) -> np.ndarray:
    """Central-difference gradient of a scalar function f at x."""
    x = np.asarray(x, dtype=float)
    g = np.zeros_like(x)
    for i in range(x.size):
        dx = np.zeros_like(x)
        dx[i] = h
        g[i] = (f(x + dx) - f(x - dx)) / (2 * h)
    return g


def finite_difference_jacobian(f, x, h: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of a vector function f at x, shape (m, n)."""
    x = np.asarray(x, dtype=float)
    cols = []
    for i in range(x.size):
        dx = np.zeros_like(x)
        dx[i] = h
        cols.append((np.asarray(f(x + dx)) - np.asarray(f(x - dx))) / (2 * h))
    return np.stack(cols, axis=-1)


#: The report.json keys the tasks issue names (public API; spelled here, not imported from the library).
REPORT_KEYS = (
    "task",
    "scenario",
    "controller",
    "duration_s",
    "peak_normal_force_N",
    "mean_normal_force_N",
    "contact_fraction",
    "energy_dissipated_J",
    "ledger_residual_max_J",
    "ledger_residual_rel",
    "wall_time_s",
    "coupled_stable",
    "evidence",
)


def pose(R, p) -> np.ndarray:
    """The homogeneous transform (4×4) of rotation `R` and translation `p`."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


#: one surface of each curvature kind, as the contact tests use them
SURFACES = {"plane": Plane(), "sphere": Sphere(0.15), "ellipsoid": Ellipsoid((0.25, 0.18, 0.12))}


def chain_builder():
    """A NetworkBuilder of s1 – m1 – d – m2 – s2 (springs, masses, a damper), ``s1.left`` exported."""
    from phmassage.components.linear import Damper, Mass, Spring
    from phmassage.network import NetworkBuilder

    b = NetworkBuilder()
    b.add("s1", Spring(100.0))
    b.add("m1", Mass(2.0))
    b.add("d", Damper(3.0))
    b.add("m2", Mass(1.0))
    b.add("s2", Spring(50.0))
    b.connect("s1.right", "m1.left")
    b.connect("m1.right", "d.left")
    b.connect("d.right", "m2.left")
    b.connect("m2.right", "s2.left")
    b.export("s1.left")
    return b


# ---------------------------------------------------------------------------------------------- controller

#: joint set point q_d, rad, near the bundled arm's working configuration
Q_D = np.array([0.2, 0.5, -0.3, 0.8])
#: joint stiffness K_q, N·m/rad, and motor damping D_θ, N·m·s/rad (PHYSICS.md §9.1)
KQ = np.array([150.0, 150.0, 80.0, 80.0])
D_THETA = np.array([8.0, 8.0, 3.0, 3.0])
#: a time-varying stiffness K_q(t) = KQ + KQ_AMP sin(KQ_W t): amplitude N·m/rad, pulsation rad/s
KQ_AMP = np.array([60.0, 40.0, 30.0, 25.0])
KQ_W = np.array([1.7, 2.3, 0.9, 3.1])
#: motor friction D_m of :func:`friction_arm`, N·m·s/rad
MOTOR_FRICTION = np.array([0.3, 0.3, 0.1, 0.1])


def friction_arm():
    """The bundled arm with :data:`MOTOR_FRICTION` on its motors."""
    from dataclasses import replace

    from phmassage.components.arm import ArmParams, FlexibleJointArm

    return FlexibleJointArm.bundled(replace(ArmParams.default(), motor_friction=MOTOR_FRICTION.copy()))


def moving_joint_reference():
    """q_d(t) = Q_D + a sin(w t) and its derivative: a joint set point that really moves."""
    from phmassage.components.references import FunctionReference

    w = np.array([1.3, 0.7, 2.1, 1.1])
    a = np.array([0.2, 0.15, 0.3, 0.25])
    return FunctionReference(lambda t: Q_D + a * np.sin(w * t), lambda t: a * w * np.cos(w * t))


def varying_stiffness():
    """K_q(t) = KQ + KQ_AMP sin(KQ_W t) and its derivative (within KQ ± KQ_AMP)."""
    from phmassage.components.references import FunctionReference

    return FunctionReference(
        lambda t: KQ + KQ_AMP * np.sin(KQ_W * t), lambda t: KQ_AMP * KQ_W * np.cos(KQ_W * t)
    )


def random_arm_state(arm, rng):
    """A random arm state near the static one: θ ≈ q + K⁻¹g(q), random velocities."""
    q = rng.uniform(-1.2, 1.2, 4)
    theta = q + arm.gravity(q) / arm.params.stiffness + rng.normal(0, 0.03, 4)
    return arm.state_from(q, theta, rng.normal(0, 1.0, 4), rng.normal(0, 1.0, 4))


def ctx_of(ctrl, x_arm, t):
    """The controller's Context at time `t` with the arm state `x_arm` as its joint_state signal."""
    return Context(t=t, signals={"joint_state": ctrl.joint_state_of(x_arm)})


def closed_loop_flow(arm, ctrl, x_arm, xc, t, wrench):
    """(ctx, τ_m, ẋ_arm, ẋ_c) of the arm driven by the controller and `wrench` on the tool."""
    ctx = ctx_of(ctrl, x_arm, t)
    tau_m = -ctrl.outputs(xc, None, ctx)  # the junction e_arm = −e_ctrl
    xdot = arm.state_derivative(x_arm, np.concatenate([tau_m, wrench]))
    xcdot = ctrl.state_derivative(xc, None, ctx)
    return ctx, tau_m, xdot, xcdot


def controller_storage_rate(arm, ctrl, x_arm, xc, t, xdot, xcdot, h=1e-4):
    """d/dε H_ctrl(θ + εθ̇, θ̇ + εθ̈, x_c + εẋ_c, t + ε) at 0, 4th-order central difference."""
    n = 4
    js = ctrl.joint_state_of(x_arm)
    dth = js[3 * n :]
    ddth = xdot[3 * n :] / arm.params.rotor_inertia

    def H(eps):
        j = js.copy()
        j[n : 2 * n] += eps * dth
        j[3 * n :] += eps * ddth
        return ctrl.hamiltonian(xc + eps * xcdot, Context(t=t + eps, signals={"joint_state": j}))

    return (-H(2 * h) + 8 * H(h) - 8 * H(-h) + H(-2 * h)) / (12 * h)


def balance(arm, ctrl, x_arm, xc, t, wrench):
    """Terms of dH_c/dt = −P_diss + P_port + P_time + P_nonpassive, all W."""
    ctx, tau_m, xdot, xcdot = closed_loop_flow(arm, ctrl, x_arm, xc, t, wrench)
    dH = float(arm.grad_hamiltonian(x_arm) @ xdot) + controller_storage_rate(
        arm, ctrl, x_arm, xc, t, xdot, xcdot
    )
    y_arm = arm.outputs(x_arm)
    tool = float(wrench @ y_arm[4:])
    motor = float(tau_m @ y_arm[:4]) + float(ctx.signals["joint_state"][12:] @ ctrl.outputs(xc, None, ctx))
    diss = arm.dissipated_power(x_arm) + ctrl.dissipated_power(xc, None, ctx)
    time = ctrl.time_power(xc, ctx)
    nonpassive = ctrl.nonpassive_power(xc, None, ctx)
    terms = dict(dH=dH, tool=tool, motor=motor, diss=diss, time=time, nonpassive=nonpassive)
    terms["residual"] = dH - tool - motor + diss - time - nonpassive
    terms["scale"] = abs(dH) + abs(tool) + diss + abs(time) + abs(nonpassive)
    return terms


# ---------------------------------------------------------------------------------------------- contract
#: The contract's defaults that a component may override for speed (phmassage.system).
CONTRACT_DEFAULTS = ("outputs", "state_derivative", "dissipated_power", "state_derivative_and_powers")


class _ByDefaults:
    """A component seen through the contract's defaults only: the reference of its overrides.

    ``state_derivative``, ``outputs`` and ``dissipated_power`` are the base-class defaults built
    from the five members (and ``feedthrough``); ``time_power`` and ``nonpassive_power`` are the
    component's own (they have no default to compare with).
    """

    def __init__(self, component):
        self.component = component

    def state_derivative(self, x, u, ctx=None):
        from phmassage.system import AbstractPHSystem

        return AbstractPHSystem.state_derivative(self.component, x, u, ctx)

    def outputs(self, x, u=None, ctx=None):
        from phmassage.system import AbstractPHSystem

        return AbstractPHSystem.outputs(self.component, x, u, ctx)

    def dissipated_power(self, x, u, ctx=None):
        from phmassage.system import AbstractPHSystem

        return AbstractPHSystem.dissipated_power(self.component, x, u, ctx)

    def time_power(self, x, ctx=None):
        return self.component.time_power(x, ctx)

    def nonpassive_power(self, x, u, ctx=None):
        return self.component.nonpassive_power(x, u, ctx)


def overridden_defaults(component) -> tuple[str, ...]:
    """The contract defaults (and ``local_jacobian``) that `component`'s class overrides."""
    from phmassage.system import AbstractPHSystem

    names = (*CONTRACT_DEFAULTS, "local_jacobian")
    return tuple(n for n in names if getattr(type(component), n) is not getattr(AbstractPHSystem, n))


def random_samples(component, rng, n: int = 5, *, x_scale=1.0, u_scale=1.0, ctx=None):
    """`n` samples ``(x, u, ctx)``: normal states and inputs of the given scales, one `ctx`."""
    return [
        (
            x_scale * rng.standard_normal(component.n_states),
            u_scale * rng.standard_normal(component.n_inputs),
            ctx,
        )
        for _ in range(n)
    ]


def assert_overrides_match_defaults(component, samples, *, rtol=1e-12, jacobian_rtol=1e-6) -> tuple:
    """Each contract default `component` overrides equals the default at every ``(x, u, ctx)``.

    The references are the base-class defaults built from the five members and ``feedthrough``
    (:class:`_ByDefaults`): ``outputs = gᵀ∂H + (S + P)u``, ``ẋ = (J − R)∂H + gu``,
    ``P_diss = ∂HᵀR∂H + uᵀPu``, ``state_derivative_and_powers`` as those with the component's
    time and non-passive powers, and ``local_jacobian`` as forward differences of the
    references (relative tolerance `jacobian_rtol` of the block's scale; other overrides to
    `rtol` of the value's scale, round-off).  Returns the names compared, so a test can say
    which overrides it covered.
    """
    from phmassage.linearization import fd_local_jacobian

    ref = _ByDefaults(component)
    names = overridden_defaults(component)
    n = component.n_states

    def close(actual, expected, tol, what):
        e = np.asarray(expected, dtype=float)
        atol = tol * max(1.0, float(np.max(np.abs(e)))) if e.size else 0.0
        assert_close(actual, e, rtol=tol, atol=atol, what=what)

    for k, (x, u, ctx) in enumerate(samples):
        x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
        at = f"{type(component).__name__} at sample {k}"
        if "outputs" in names:
            close(component.outputs(x, u, ctx), ref.outputs(x, u, ctx), rtol, f"outputs, {at}")
        if "state_derivative" in names and n:
            close(component.state_derivative(x, u, ctx), ref.state_derivative(x, u, ctx), rtol, f"ẋ, {at}")
        if "dissipated_power" in names:
            diss = component.dissipated_power(x, u, ctx)
            close(diss, ref.dissipated_power(x, u, ctx), rtol, f"P_diss, {at}")
        if "state_derivative_and_powers" in names:
            xdot, diss, tp, npow = component.state_derivative_and_powers(x, u, ctx)
            if n:
                close(xdot, ref.state_derivative(x, u, ctx), rtol, f"fused ẋ, {at}")
            close(
                [diss, tp, npow],
                [ref.dissipated_power(x, u, ctx), ref.time_power(x, ctx), ref.nonpassive_power(x, u, ctx)],
                rtol,
                f"fused powers, {at}",
            )
        if "local_jacobian" in names:
            L = component.local_jacobian(x, u, ctx, {})
            F = fd_local_jacobian(ref, x, u, ctx, {})
            for block in ("fx", "fu", "yx", "yu", "px", "pu"):
                got = getattr(L, block)
                if got is not None:
                    close(got, getattr(F, block), jacobian_rtol, f"local_jacobian.{block}, {at}")
    return names


def driven_chain():
    """Force source sin 3t → mass → damper (feed-through) → mass → spring → wall (built network)."""
    from phmassage.components.linear import Damper, Mass, Spring
    from phmassage.network import NetworkBuilder

    b = NetworkBuilder()
    b.add("m1", Mass(2.0))
    b.add("d", Damper(3.0))
    b.add("m2", Mass(1.5))
    b.add("k", Spring(40.0))
    b.connect("m1.right", "d.left")
    b.connect("d.right", "m2.left")
    b.connect("m2.right", "k.left")
    b.export("m1.left", lambda t: np.array([np.sin(3.0 * t)]))
    b.export("k.right")
    return b.build()


def signal_integrator():
    """A component without power ports that integrates its velocity signal ``v``: ż = v."""
    from phmassage.ports import SignalPort
    from phmassage.system import AbstractPHSystem

    class SignalIntegrator(AbstractPHSystem):
        signal_inputs = (SignalPort("v", 1),)
        state_layout = (("z", 1),)
        ports = ()

        def hamiltonian(self, x, ctx=None):
            return 0.0

        def grad_hamiltonian(self, x, ctx=None):
            return np.zeros(1)

        def structure(self, x, ctx=None):
            return np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 0))

        def state_derivative(self, x, u, ctx=None):
            return ctx.signals["v"].copy()

    return SignalIntegrator()


def run_python(code: str) -> str:
    """Run `code` in a fresh interpreter with this tree's ``src`` first on the path; its stdout,
    stripped (a nonzero exit fails the calling test with the child's stderr)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    src = str(Path(__file__).resolve().parents[1] / "src")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=False)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def blowup_mass():
    """The toy pressed mass with ż = z² from z = 1: finite-time blow-up at t = 1 s, where a
    solver fails (step size below float spacing) before any switching crossing."""
    from phmassage.simulate.toys import PressedMass

    class BlowupMass(PressedMass):
        def rhs(self, t, x, mode):
            return np.array([x[0] ** 2, 0.0, 0.0])

        def rhs_and_powers(self, t, x, mode):
            return self.rhs(t, x, mode), np.zeros(3)

        def jacobian(self, t, x, mode):
            J = np.zeros((3, 3))
            J[0, 0] = 2 * x[0]
            return J

    return BlowupMass(z0=1.0)


def clutch_network(switching_function=lambda t, signals: 0.5 - t):
    """Mass (m = 1) → switched clutch → spring (k = 4): mode ``on`` (a unit transformer) while the
    switching function is positive, ``off`` (both ports at zero flow) once it is negative. State
    ``(m.p, s.x)``; the default switching function ``0.5 − t`` opens the clutch at t = 0.5 s."""
    from phmassage.components.linear import Mass, Spring
    from phmassage.dirac import KernelDirac, SwitchedDirac, transformer_dirac
    from phmassage.network import NetworkBuilder

    off = KernelDirac(np.diag([1.0, 0.0]), np.diag([0.0, 1.0]), port_dims=[1, 1])
    clutch = SwitchedDirac({"on": transformer_dirac(1.0), "off": off})
    b = NetworkBuilder()
    b.add("m", Mass(1.0, ports=("p",)))
    b.add("s", Spring(4.0, ports=("p",)))
    b.interconnect("clutch", clutch, switching_function=switching_function)
    b.connect("m.p", "clutch.0")
    b.connect("clutch.1", "s.p")
    return b.build()
