"""Ready-made massage scenarios: the bundled arm, a human preset, tissue contact, a controller.

``build_scenario("lying", "pressing")`` returns a :class:`Scenario` holding a built
:class:`~phmassage.network.Network`, its initial state and mode, the reference motion and the
configuration it was made from. Every parameter is overridable by dotted name
(``tissue.stiffness``, ``human.mass``, ``controller.stiffness``, ``motion.preload``, …; see
:func:`scenario_config` and :func:`phmassage.tasks.config.parameter_names`).

Wiring (docs/physics.md §2, §3, §7): two subnetworks, the robot (:func:`robot_network`) and the
body (:func:`body_network`), joined by the contact interface::

    controller.motor ── arm.motor          (motor torque / rotor velocity; inside the robot)
    arm.tool ───────── contact.head        (wrench / twist of the head, world axes)
    human.surface ──── contact.hum         (wrench / twist of the body, world axes)
    arm.joint_state ─▶ controller          arm.head_pose ─▶ contact ◀─ human.surface_pose

``build_scenario(..., nested=True)`` keeps the subnetworks' names (``"robot.arm.q"``).

Controllers: ``"A"``, ``"B"``, ``"C"`` are the joint impedances of docs/physics.md §3.3 following a
joint reference q_d(t) obtained from the head reference by damped-least-squares inverse
kinematics (sampled and splined); ``"cartesian"`` is the Cartesian version of variant A
following the head reference x_d(t) directly.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .._validation import (
    as_vector,
    require_bool,
    require_choice,
    require_finite,
    require_nonnegative,
    require_positive,
)
from ..components.arm import BUNDLED_URDF, ArmParams, FlexibleJointArm
from ..components.arm.model import bundled_model
from ..components.controller import ImpedanceController, TankParams
from ..components.controller.contraction import sample_gravity
from ..components.human import HumanBody, HumanParams, human_body
from ..components.interface import ContactInterface
from ..components.references import SampledReference
from ..components.springs import TangentialTissueParams
from ..components.tissue import HuntCrossleyParams
from ..errors import ParameterError
from ..kernels import KINDS
from ..network import NetworkBuilder
from . import build_cache
from .config import apply_overrides, naming_overrides, override_items
from .ik import solve_head_path, solve_head_position
from .names import CONTROLLERS, SCENARIOS, TASKS
from .plausibility import check_plausibility, enforce
from .references import CompensatedMotion, MassageMotion, default_motion_params
from .rolling import ball_contact, finish_network

__all__ = [
    "SCENARIOS",
    "CONTROLLERS",
    "ControllerParams",
    "TankOption",
    "SiteParams",
    "SimulationParams",
    "Scenario",
    "scenario_config",
    "configure",
    "build_scenario",
    "robot_network",
    "body_network",
    "ElasticLaw",
    "REFERENCE_TOL",
    "GRAVITY_SAMPLES",
]


@dataclass(frozen=True)
class ControllerParams:
    """Impedance-controller gains (docs/physics.md §9.1 defaults)."""

    stiffness: np.ndarray = dataclasses.field(default_factory=lambda: np.array([150.0, 150.0, 80.0, 80.0]))
    # K_q, N·m/rad (joint variants)
    damping: np.ndarray = dataclasses.field(default_factory=lambda: np.array([8.0, 8.0, 3.0, 3.0]))
    # D_θ, N·m·s/rad (A, B) or D_q (C)
    inertia_ratio: float = 5.0  # B / B_θ, dimensionless (> 1)
    cartesian_stiffness: float = 300.0  # K_x, N/m (cartesian variant; convexity needs K_x ≲ λ_min(K)/reach²)
    cartesian_damping: float = 30.0  # D_x, N·s/m (cartesian variant)
    posture_stiffness: float = 5.0  # K_n, N·m/rad (cartesian variant)

    def __post_init__(self):
        object.__setattr__(self, "stiffness", np.array(require_positive("stiffness", self.stiffness), float))
        object.__setattr__(self, "damping", np.array(require_nonnegative("damping", self.damping), float))
        if not require_finite("inertia_ratio", self.inertia_ratio) > 1.0:
            raise ParameterError(f"`inertia_ratio` B/B_θ must be > 1; got {self.inertia_ratio!r}.")
        require_positive("cartesian_stiffness", self.cartesian_stiffness, scalar=True)
        require_nonnegative("cartesian_damping", self.cartesian_damping, scalar=True)
        require_nonnegative("posture_stiffness", self.posture_stiffness, scalar=True)


@dataclass(frozen=True)
class TankOption:
    """Energy tank of the controller (docs/physics.md §3.4), off by default."""

    enabled: bool = False
    initial_energy: float = 4.0  # T(0), J (a pressing cycle draws ~2 J of setpoint energy)
    min_energy: float = 0.05  # T_min, J
    max_energy: float = 8.0  # T_max, J
    transition: float = 0.01  # ramp width of the gates, J

    def __post_init__(self):
        object.__setattr__(self, "enabled", require_bool("enabled", self.enabled))
        self.params()  # validates the numbers

    def params(self) -> TankParams:
        return TankParams(
            initial_energy=self.initial_energy,
            min_energy=self.min_energy,
            max_energy=self.max_energy,
            transition=self.transition,
        )


@dataclass(frozen=True)
class SiteParams:
    """Where and how the massage starts on the body surface."""

    offset_x: float = 0.0  # tangent-frame x of the massage site from the surface-frame origin, m
    offset_y: float = 0.0  # tangent-frame y, m
    start_gap: float = 0.005  # gap between head and surface at t = 0 (arm at rest), m
    target_force: float = 20.0  # normal force at the motion's mean indentation, N (sets the preload)
    compensate: bool = True  # add the static compliance feed-forward to the command
    ramp_time: float = 1.0  # duration of the smooth blend into the motion, s
    reference_rate: float = 200.0  # samples per second of the IK'd joint reference, Hz

    def __post_init__(self):
        require_finite("offset_x", self.offset_x)
        require_finite("offset_y", self.offset_y)
        object.__setattr__(self, "compensate", require_bool("compensate", self.compensate))
        require_nonnegative("start_gap", self.start_gap, scalar=True)
        require_positive("target_force", self.target_force, scalar=True)
        require_positive("ramp_time", self.ramp_time, scalar=True)
        require_positive("reference_rate", self.reference_rate, scalar=True)


@dataclass(frozen=True)
class SimulationParams:
    """Integration settings of a scenario run."""

    duration: float = 10.0  # simulated time, s
    method: str = "LSODA"  # a scipy solver, or "CVODE" (SUNDIALS; `pip install phmassage[cvode]`)
    rtol: float = 1e-7
    atol: float = 1e-9
    max_step: float = 0.01  # s
    # "network": composed from the components' closed-form / local Jacobians (Network.jacobian);
    # "fd": whole-network finite differences over the physical states; "solver": the solver's own
    jacobian: str = "network"
    save_dt: float = 0.01  # spacing of the saved samples, s
    # how scipy's solver is driven: "lean" (default) or "solve_ivp" (bit-identical results)
    driver: str = "lean"
    # let implausible settings run: limits become warnings, range warnings are silenced
    # (phmassage.tasks.plausibility); the errors stay
    allow_implausible: bool = False
    # how the components' law kernels run (phmassage.kernels): "auto" (the kind $PHMASSAGE_KERNELS
    # names, else "python"), "numba", or "python" (the plain functions; the same results to round-off)
    kernels: str = "auto"

    def __post_init__(self):
        require_positive("duration", self.duration, scalar=True)
        require_choice("method", self.method, ("RK45", "DOP853", "Radau", "BDF", "LSODA", "CVODE"))
        if self.method == "CVODE":  # SUNDIALS (scikit-sundae): refused here if not installed
            from ..simulate.cvode import require_sksundae

            require_sksundae()
        require_positive("rtol", self.rtol, scalar=True)
        require_positive("atol", self.atol, scalar=True)
        require_positive("max_step", self.max_step, scalar=True)
        require_choice("jacobian", self.jacobian, ("network", "fd", "solver"))
        require_positive("save_dt", self.save_dt, scalar=True)
        require_choice("kernels", self.kernels, KINDS)
        require_choice("driver", self.driver, ("lean", "solve_ivp"))
        object.__setattr__(
            self, "allow_implausible", require_bool("allow_implausible", self.allow_implausible)
        )

    def check_overrides(self, given: set[str], section: str = "sim") -> None:
        """ParameterError if an override in `given` has no effect with this method (simulate's
        rule, :func:`~phmassage.simulate.policies.check_method_options`): a ``jacobian`` given
        with an explicit method, a ``driver`` ``"solve_ivp"`` given with ``"CVODE"``. The
        defaults (jacobian ``"network"``, driver ``"lean"``) go with every method."""
        from ..simulate.policies import check_method_options

        check_method_options(
            self.method,
            self.jacobian if "jacobian" in given else None,
            self.driver if "driver" in given else "lean",
            prefix=f"{section}.",
        )


def scenario_config(scenario: str, task: str) -> dict[str, object]:
    """Default configuration sections of a scenario and task (each a frozen parameter record)."""
    require_choice("scenario", scenario, SCENARIOS)
    require_choice("task", task, TASKS)
    human = HumanParams.lying() if scenario == "lying" else HumanParams.sitting()
    tissue = HuntCrossleyParams() if scenario == "lying" else HuntCrossleyParams(stiffness=4.0e3)
    return {
        "arm": ArmParams.default(),
        "human": human,
        "tissue": tissue,
        "friction": TangentialTissueParams(),
        "controller": ControllerParams(),
        "tank": TankOption(),
        "motion": default_motion_params(task),
        "site": SiteParams(),
        "sim": SimulationParams(),
    } | _task_sections(task)


def _task_sections(task: str) -> dict[str, object]:
    """The sections tapping and rolling change or add (docs/physics.md, "Tapping", "Rolling").

    Tighter tolerances (the ledger within 1e-7 of the dissipated energy; 1 ms samples resolve
    each tap's peak force); rolling adds the ball head (``head.rolling``: compliant or ideal)
    and presses with 10 N, so that the indentation stays well inside the ball (r_b − δ ≈ 15 mm).
    """
    if task == "tapping":
        return {"sim": SimulationParams(rtol=1e-10, atol=1e-12, save_dt=1e-3)}
    if task == "rolling":
        from ..components.ball import BallParams

        return {
            "sim": SimulationParams(rtol=1e-9, atol=1e-11),
            "site": SiteParams(target_force=10.0),
            "head": BallParams(),
        }
    return {}


@dataclass(frozen=True)
class Scenario:
    """A built scenario: the network, where it starts, and what it was made from."""

    name: str
    task: str
    controller_variant: str
    network: object  # phmassage.network.Network
    x0: np.ndarray
    config: dict
    motion: MassageMotion
    command: CompensatedMotion
    t_span: tuple[float, float]
    site_pose: np.ndarray  # T_ws of the massage site (tangent frame), 4x4

    @property
    def sim(self) -> SimulationParams:
        return self.config["sim"]


def _site_pose(human: HumanBody, site: SiteParams) -> np.ndarray:
    T = human.params.support_pose.copy()
    T[:3, 3] = T[:3, 3] + T[:3, :3] @ np.array([site.offset_x, site.offset_y, 0.0])
    return T


def configure(
    scenario: str = "lying",
    task: str = "pressing",
    *,
    controller: str = "A",
    overrides=(),
    duration: float | None = None,
    kernels: str | None = None,
) -> dict[str, object]:
    """The checked configuration of a scenario: defaults, overrides, preload, plausibility.

    What :func:`build_scenario` builds from, and everything it checks before building anything
    heavy (no inverse kinematics, no network): names, values (:func:`~phmassage.tasks.config.apply_overrides`)
    and the plausibility rules of :mod:`phmassage.tasks.plausibility` (warnings are issued here).

    Raises
    ------
    ParameterError
        As :func:`build_scenario`.
    """
    require_choice("scenario", scenario, SCENARIOS)
    require_choice("task", task, TASKS)
    require_choice("controller", controller, CONTROLLERS)
    items = override_items(overrides)
    given = {name for name, _ in items}
    if duration is not None:
        if "sim.duration" in given:
            raise ParameterError(
                f"the duration is given twice: `duration` = {duration!r} and `sim.duration`; give one."
            )
        items.append(("sim.duration", require_positive("duration", duration, scalar=True)))
    if kernels is not None:
        if "sim.kernels" in given:
            raise ParameterError(
                f"the kernels are given twice: `kernels` = {kernels!r} and `sim.kernels`; give one."
            )
        items.append(("sim.kernels", require_choice("kernels", kernels, KINDS)))
    config = apply_overrides(scenario_config(scenario, task), items)
    has_preload = hasattr(config["motion"], "preload")  # tapping strikes from above: none
    if has_preload and "motion.preload" not in given:
        config = apply_overrides(config, [("motion.preload", _preload_for_target(config))])
    enforce(check_plausibility(config, controller), allow_implausible=config["sim"].allow_implausible)
    return config


def _finish(builder, contact, config):
    """The built network, and the config with ``sim.jacobian = "fd"`` where it has no composed one
    (the ideal rolling constraint)."""
    kernels = config["sim"].kernels
    if "head" in config:
        network = finish_network(builder, contact, kernels=kernels)
    else:
        network = builder.build(kernels=kernels)
    if network.jacobian_and_powers is None and config["sim"].jacobian == "network":
        config = apply_overrides(config, [("sim.jacobian", "fd")])
    return network, config


def _contact(human, head_radius: float, config):
    """The contact interface; for rolling, the ball head in its socket (tasks/rolling.py)."""
    if "head" in config:
        return ball_contact(human.surface, config)
    return ContactInterface(
        human.surface, head_radius=head_radius, normal=config["tissue"], tangential=config["friction"]
    )


def build_scenario(
    scenario: str = "lying",
    task: str = "pressing",
    *,
    controller: str = "A",
    overrides=(),
    duration: float | None = None,
    nested: bool = False,
    kernels: str | None = None,
) -> Scenario:
    """Build a ready-to-simulate massage scenario.

    The order is ``build_scenario(scenario, task)``, the scenario first (``build_scenario("sitting",
    "kneading")``), as in :func:`~phmassage.tasks.run.list_parameters`; :func:`~phmassage.tasks.run.run_task`
    takes ``(task, scenario)``, as the command line's ``--task … --scenario …``.  Pass them by
    keyword (``scenario=…, task=…``) to leave no doubt.

    Parameters
    ----------
    scenario : {"lying", "sitting"}
    task : {"pressing", "kneading", "plucking", "tapping", "rolling"}
    controller : {"A", "B", "C", "cartesian"}
    overrides : iterable of (name, value) or mapping
        Dotted-name overrides (``("tissue.stiffness", 6e3)``), validated by the records and
        typed by the field they replace (:func:`~phmassage.tasks.config.coerce_value`).
    duration : float or None
        Simulated time, s (instead of ``sim.duration``; giving both is an error).
    nested : bool
        The network is assembled from two subnetworks, :func:`robot_network` (arm +
        controller) and :func:`body_network` (the human on its support), joined by the contact
        interface.  False (default): their parts keep today's names (``"arm.q"``,
        ``"controller"``; the same network as before, bit for bit).  True: nested names
        (``"robot.arm.q"``, ``"body.human.q"``, ledger lines ``"dissipated.robot.arm"``), the same
        results.
    kernels : {"auto", "numba", "python"} or None
        How the components' law kernels run (:mod:`phmassage.kernels`; instead of
        ``sim.kernels``, default ``"auto"``: the kind ``PHMASSAGE_KERNELS`` names, else plain
        Python; giving both is an error).  Passed to
        :meth:`NetworkBuilder.build <phmassage.network.NetworkBuilder.build>`.

    Raises
    ------
    ParameterError
        For an unknown scenario, task, controller or parameter, a value a record refuses, a
        setting the plausibility rules refuse (:mod:`phmassage.tasks.plausibility`), or a
        massage site or motion out of the arm's reach (naming the parameters that put it
        there); nothing is built in that case.

    Warns
    -----
    PHMassageWarning
        For values outside their physical range (silenced by ``sim.allow_implausible``).
    """
    config = configure(
        scenario, task, controller=controller, overrides=overrides, duration=duration, kernels=kernels
    )
    sim: SimulationParams = config["sim"]
    site: SiteParams = config["site"]
    ctrl: ControllerParams = config["controller"]
    given = {name for name, _ in override_items(overrides)}

    with naming_overrides("arm", given):
        arm = _bundled_arm(config["arm"])
    human = human_body(config["human"])
    n = arm.n_joints
    T_ws = _site_pose(human, site)
    normal = T_ws[:3, 2]
    r = config["head"].radius if "head" in config else arm.head_radius  # rolling: the ball's
    start = T_ws[:3, 3] + normal * (r + site.start_gap)
    motion = MassageMotion(
        task, config["motion"], T_ws=T_ws, head_radius=r, start=start, ramp_time=site.ramp_time
    )

    # initial configuration: head at the start point, a comfortable elbow-bent posture
    guess = np.array([0.0, -0.6, 0.0, 1.6]) if scenario == "lying" else np.array([0.0, -0.3, 0.0, 1.2])
    ik = solve_head_position(
        arm, start, q_init=guess[:n] if n == 4 else None, posture=guess, raise_on_failure=False
    )
    if not ik.converged:
        raise ParameterError(
            f"the massage start point {_point(start)} m is out of the arm's reach (the head stops "
            f"{ik.error:.3g} m short): {_site_text(config, start - T_ws[:3, 3])}. Hint: move the site."
        )
    q0 = ik.q

    B = np.asarray(arm.params.rotor_inertia, float)
    b_theta = B / ctrl.inertia_ratio
    tissue: HuntCrossleyParams = config["tissue"]
    k_n = float(human.params.stiffness[2])  # support stiffness along the surface normal
    if controller == "cartesian":
        compliance = np.eye(3) / ctrl.cartesian_stiffness
    else:
        Jv = arm.head_jacobian(q0)[:3]
        compliance = Jv @ np.diag(1.0 / as_vector("controller.stiffness", ctrl.stiffness, n)) @ Jv.T
    if not site.compensate:
        compliance = np.zeros((3, 3))
        k_n = np.inf

    elastic = ElasticLaw(tissue.stiffness, tissue.exponent)
    command = CompensatedMotion(motion, elastic, compliance, 1.0 / k_n)
    with naming_overrides("controller", given):
        ctrl_component = _controller(arm, controller, config, command, q0, b_theta)
    contact = _contact(human, r, config)

    robot, body = robot_network(arm, ctrl_component), body_network(human)
    builder = NetworkBuilder()
    if nested:  # names "robot.arm.q", "body.human.q"
        builder.add("robot", robot)
        builder.add("body", body)
    else:  # the same parts under today's names ("arm.q"), the same network
        builder.include(robot)
        builder.include(body)
    r, h = ("robot.", "body.") if nested else ("", "")
    builder.add("contact", contact)
    builder.connect(f"{r}arm.tool", "contact.head")
    builder.connect(f"{h}human.surface", "contact.hum")
    builder.connect(f"{r}arm.head_pose", "contact.head_pose")
    builder.connect(f"{h}human.surface_pose", "contact.surface_pose")
    network, config = _finish(builder, contact, config)

    x0 = network.initial_state()
    x0[network.component_slice(f"{r}arm")] = arm.rest_state(q0)
    return Scenario(
        name=scenario,
        task=task,
        controller_variant=controller,
        network=network,
        x0=x0,
        config=config,
        motion=motion,
        command=command,
        t_span=(0.0, float(sim.duration)),
        site_pose=T_ws,
    )


def _controller(arm, variant: str, config, command, q0, b_theta) -> ImpedanceController:
    """The scenario's impedance controller: variant `variant` tracking `command` (Cartesian), or
    the joint reference that inverse kinematics makes of it (A, B, C)."""
    ctrl: ControllerParams = config["controller"]
    sim: SimulationParams = config["sim"]
    site: SiteParams = config["site"]
    tank = config["tank"].params() if config["tank"].enabled else None
    samples = build_cache.lookup(
        "gravity_samples", (BUNDLED_URDF, GRAVITY_SAMPLES), lambda: _gravity_samples(arm)
    )
    if variant == "cartesian":
        return ImpedanceController(
            arm,
            "cartesian",
            stiffness=ctrl.cartesian_stiffness,
            damping=ctrl.cartesian_damping * np.eye(3),
            reference=(command.position, command.velocity),
            shaped_inertia=b_theta,
            posture=q0,
            posture_stiffness=ctrl.posture_stiffness,
            tank=tank,
            gravity_samples=samples,
        )
    n = arm.n_joints
    q_ref = _joint_reference(arm, command, q0, sim.duration, site.reference_rate, config)
    return ImpedanceController(
        arm,
        variant,
        stiffness=as_vector("controller.stiffness", ctrl.stiffness, n),
        damping=as_vector("controller.damping", ctrl.damping, n),
        reference=q_ref,
        shaped_inertia=b_theta,
        tank=tank,
        gravity_samples=samples,
    )


#: configurations the controller's contraction and convexity checks sample (its default `n_samples`)
GRAVITY_SAMPLES = 256


def _gravity_samples(arm):
    """The samples of the controller's checks, ``sample_gravity(arm, n, None, GRAVITY_SAMPLES)``
    as :class:`ImpedanceController` draws them, arrays read-only: they depend on the arm's
    model only (its gravity and joint limits)."""
    samples = sample_gravity(arm, arm.n_joints, None, GRAVITY_SAMPLES)
    for a in (samples.q, *samples.hessians):
        a.setflags(write=False)
    return samples


def robot_network(arm: FlexibleJointArm, controller: ImpedanceController):
    """The robot as a network: the arm and its impedance controller.

    Wiring: ``controller.motor ── arm.motor``, ``arm.joint_state ─▶ controller``; its port is
    ``arm.tool`` (the head's wrench / twist, exported without a source: zero wrench alone), its
    signal ``arm.head_pose``.
    """
    b = NetworkBuilder()
    b.add("arm", arm)
    b.add("controller", controller)
    b.connect("controller.motor", "arm.motor")
    b.connect("arm.joint_state", "controller.joint_state")
    b.export("arm.tool")
    b.export("arm.head_pose")
    return b.build()


def body_network(human: HumanBody):
    """The body as a network: the human on its support.

    Its port is ``human.surface`` (exported without a source), its signal ``human.surface_pose``.
    """
    b = NetworkBuilder()
    b.add("human", human)
    b.export("human.surface")
    b.export("human.surface_pose")
    return b.build()


def _preload_for_target(config) -> float:
    """Preload giving `site.target_force` at the motion's mean indentation (elastic HC law)."""
    tissue = config["tissue"]
    d_target = (config["site"].target_force / tissue.stiffness) ** (1.0 / tissue.exponent)
    motion = config["motion"]
    if hasattr(motion, "amplitude"):
        return max(d_target - motion.amplitude / 2.0, 0.0)
    return d_target


#: tolerance of the joint reference's inverse kinematics, m
REFERENCE_TOL = 1e-11


def _joint_reference(arm, motion, q0, duration: float, rate: float, config) -> SampledReference:
    """q_d(t) by inverse kinematics of the head reference, sampled at `rate` and splined.

    The targets and their inverse kinematics come from :mod:`.build_cache` when a build of this
    process already solved the same reference (:func:`_reference_key`): the same numbers.

    Raises
    ------
    ParameterError
        If the reference leaves the arm's reach, naming the parameters that put it there.
    """
    n_samples = max(int(np.ceil(duration * rate)) + 1, 4)
    ts = np.linspace(0.0, duration, n_samples)
    targets, path = build_cache.lookup(
        "joint_reference", _reference_key(arm, motion, ts, q0), lambda: _solve_reference(arm, motion, ts, q0)
    )
    if not path.converged:
        i = path.failed_at
        raise ParameterError(_reference_reach_text(motion, ts[i], targets[i], path.errors[i], config))
    return SampledReference(ts, path.q)


def _solve_reference(arm, motion, ts, q0):
    """``(targets, IKPath)`` of the head reference `motion` at the times `ts`, arrays read-only."""
    targets = np.array([motion.position(t) for t in ts])
    path = solve_head_path(arm, targets, q0, tol=REFERENCE_TOL)
    for a in (targets, path.q, path.errors, path.iterations):
        a.setflags(write=False)
    return targets, path


def _reference_key(arm, command: CompensatedMotion, ts, q0):
    """Every value :func:`_solve_reference` depends on, as a :func:`~.build_cache.fingerprint`.

    The inverse kinematics reads the arm's head pose and Jacobian only: the bundled model and
    its head frame. The compensated reference ``x_m(t) − b f(d(t))`` is defined by the motion's
    task, parameters, site pose, head radius, start and ramp time, the feed-forward vector b and
    the elastic law f (:class:`~.references.CompensatedMotion`).
    """
    m = command.motion
    return build_cache.fingerprint(
        (
            BUNDLED_URDF,
            arm.params.head_frame,
            m.task,
            m.params,
            m.T_ws,
            m.head_radius,
            m.start,
            m.ramp_time,
            command.b,
            command.elastic_force,
            ts,
            q0,
            REFERENCE_TOL,
        )
    )


def _bundled_arm(params: ArmParams) -> FlexibleJointArm:
    """:meth:`FlexibleJointArm.bundled` with the URDF parsed once per process (:mod:`.build_cache`;
    each arm gets its own copy of the model)."""
    return FlexibleJointArm.from_model(build_cache.lookup("arm_model", BUNDLED_URDF, bundled_model), params)


@dataclass(frozen=True)
class ElasticLaw:
    """The elastic part of the Hunt–Crossley law, ``d -> (k dⁿ, n k dⁿ⁻¹)`` (N, N/m), for the
    compliance feed-forward of :class:`~.references.CompensatedMotion`."""

    stiffness: float  # k, N/m^n
    exponent: float  # n, dimensionless

    def __call__(self, d: float) -> tuple[float, float]:
        k, e = self.stiffness, self.exponent
        return k * d**e, e * k * d ** (e - 1.0)


def _point(p) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in p) + ")"


def _site_text(config, lift) -> str:
    """Which parameters place the massage site and the start point (for reach errors)."""
    site, human, arm = config["site"], config["human"], config["arm"]
    return (
        f"the body surface at `human.support_pose` {_point(human.support_pose[:3, 3])} m, the site "
        f"`site.offset_x` = {site.offset_x:g} m, `site.offset_y` = {site.offset_y:g} m along it, the head "
        f"lifted {np.linalg.norm(lift):.3g} m off it (`arm.head_radius` = {arm.head_radius:g} m + "
        f"`site.start_gap` = {site.start_gap:g} m)"
    )


def _reference_reach_text(command, t: float, target, residual: float, config) -> str:
    """The reach error of the joint reference at `t`: where it points, and what moved it there."""
    motion = command.motion
    site_origin = motion.T_ws[:3, 3]
    swing = motion.position(t) - site_origin
    feed = target - motion.position(t)
    fields = ", ".join(
        f"`motion.{f.name}` = {getattr(config['motion'], f.name):g} m"
        for f in dataclasses.fields(config["motion"])
        if f.name != "frequency"
    )
    site = config["site"]
    return (
        f"the head reference at t = {t:.3g} s asks for {_point(target)} m, out of the arm's reach (the head "
        f"stops {residual:.3g} m short): the site at {_point(site_origin)} m (`human.support_pose`, "
        f"`site.offset_x` = {site.offset_x:g} m, `site.offset_y` = {site.offset_y:g} m), the motion "
        f"({fields}) {np.linalg.norm(swing):.3g} m from it, the compliance feed-forward "
        f"{np.linalg.norm(feed):.3g} m further (`site.target_force` = {site.target_force:g} N, "
        f"`controller.stiffness`, `human.stiffness`; off with `site.compensate=false`)."
    )
