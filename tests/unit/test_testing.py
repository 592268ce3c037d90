"""phmassage.testing: the asserts pass on every in-tree component and fail, saying where, on planted errors.

Oracles: components with a planted error (a wrong gradient sign, unreported dissipation, booked
generation, a wrong Jacobian entry), the paper's printed contact Dirac structure (erratum 10), a
ledger whose books do not close; and, for the passing side, the library's components and the
pressing scenario's network with every controller variant (their storages depend on signals, so
their balance is checked along the network flow).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

from phmassage.components import (
    Damper,
    FlexibleJointArm,
    HumanBody,
    HumanBody6,
    HumanParams,
    HuntCrossleyContact,
    KelvinVoigtContact,
    LinearPHSystem,
    Mass,
    Spring,
)
from phmassage.components.human import human_body
from phmassage.components.springs import KineticFriction, SpatialDamper, SpatialSpring, TangentialSpringSlider
from phmassage.dirac.switched import SwitchedDirac, contact_dirac, paper_contact_dirac
from phmassage.errors import ParameterError
from phmassage.linearization import LocalJacobian
from phmassage.ports import FLOW_OUT, PortKind, PowerPort
from phmassage.simulate import EnergyLedger
from phmassage.system import AbstractPHSystem, Context
from phmassage.tasks.run import simulate_scenario
from phmassage.tasks.scenarios import build_scenario
from phmassage.testing import (
    assert_dirac,
    assert_ledger_closes,
    assert_local_jacobian,
    assert_passive,
    assert_power_balance,
)
from phmassage.testing import strategies as pst

G_CONTACT = np.eye(6)[[0, 1, 2, 5]]


# ------------------------------------------------------------------------------------------ planted
class _PlantedMass(AbstractPHSystem):
    """A point mass with a planted error: `kind` "sign" (∂H/∂p = −p/m), "leak" (friction −c v in ṗ,
    not reported), "active" (anti-damping +c v booked as negative dissipation), "source" (a force
    +c v booked as non-passive power)."""

    def __init__(self, kind: str, m: float = 2.0, c: float = 0.5):
        self.kind, self.m, self.c = kind, m, c
        self._ports = (PowerPort("left", 1, FLOW_OUT, PortKind.TRANSLATIONAL),)

    @property
    def state_layout(self):
        return (("p", 1),)

    @property
    def ports(self):
        return self._ports

    def hamiltonian(self, x, ctx=None):
        return 0.5 * float(x[0] ** 2) / self.m

    def grad_hamiltonian(self, x, ctx=None):
        return -x / self.m if self.kind == "sign" else x / self.m

    def structure(self, x, ctx=None):
        return np.zeros((1, 1)), np.zeros((1, 1)), np.ones((1, 1))

    def state_derivative(self, x, u, ctx=None):
        v = x[0] / self.m
        extra = {"leak": -self.c * v, "active": self.c * v, "source": self.c * v}.get(self.kind, 0.0)
        return np.array([u[0] + extra]) if self.kind != "sign" else super().state_derivative(x, u, ctx)

    def dissipated_power(self, x, u, ctx=None):
        v = x[0] / self.m
        return -self.c * v * v if self.kind == "active" else 0.0

    def nonpassive_power(self, x, u, ctx=None):
        v = x[0] / self.m
        return self.c * v * v if self.kind == "source" else 0.0


class _WrongJacobianSpring(AbstractPHSystem):
    """A Spring whose local Jacobian has ∂y_right/∂x off by 10 %."""

    def __init__(self):
        self.spring = Spring(100.0)

    @property
    def state_layout(self):
        return self.spring.state_layout

    @property
    def ports(self):
        return self.spring.ports

    def hamiltonian(self, x, ctx=None):
        return self.spring.hamiltonian(x)

    def grad_hamiltonian(self, x, ctx=None):
        return self.spring.grad_hamiltonian(x)

    def structure(self, x, ctx=None):
        return self.spring.structure(x)

    def local_jacobian(self, x, u, ctx=None, signal_tangents=None):
        return LocalJacobian(
            np.zeros((1, 1)), np.array([[-1.0, 1.0]]), np.array([[-100.0], [110.0]]), np.zeros((2, 2))
        )


def test_wrong_gradient_sign_names_the_state():
    with pytest.raises(AssertionError, match=r"`grad_hamiltonian` disagrees .* state entry `p`: ∂H/∂x = -"):
        assert_power_balance(_PlantedMass("sign"))


def test_unreported_dissipation_names_the_port_and_the_amount():
    with pytest.raises(
        AssertionError, match=r"fails by -\d.*port powers uᵀy: `left` .*unreported dissipation"
    ):
        assert_power_balance(_PlantedMass("leak"))
    x, u = np.array([2.0]), np.array([0.0])  # v = 1 m/s: 0.5 W lost, none reported
    with pytest.raises(AssertionError, match=r"fails by -5\.000e-01 W"):
        assert_power_balance(_PlantedMass("leak"), x, u)


def test_passivity_catches_booked_generation():
    """Books that close but generate: negative dissipation, or a source on the non-passive line."""
    assert_power_balance(_PlantedMass("active"))
    with pytest.raises(AssertionError, match="reports negative dissipation"):
        assert_passive(_PlantedMass("active"))
    assert_power_balance(_PlantedMass("source"))
    assert_passive(_PlantedMass("source"))  # the non-passive line is allowed by default ...
    with pytest.raises(AssertionError, match=r"not passive: dH/dt exceeds the supplied power by"):
        assert_passive(_PlantedMass("source"), allow=())  # ... not when asked to be strict


def test_wrong_local_jacobian_names_the_entry():
    with pytest.raises(
        AssertionError, match=r"`_WrongJacobianSpring.yx`\[1, 0\] \(∂ `right` / ∂ `x`\) = 110"
    ):
        assert_local_jacobian(_WrongJacobianSpring(), np.array([0.01]), np.array([0.1, -0.2]))


def test_dirac_checks():
    """The corrected contact structure passes in both modes; the printed one fails for s = 0."""
    assert_dirac(contact_dirac(0.0, G_CONTACT))
    assert_dirac(
        SwitchedDirac({"separated": contact_dirac(1.0, G_CONTACT), "contact": contact_dirac(0.0, G_CONTACT)})
    )
    E, F = paper_contact_dirac(0.0, np.eye(6), np.eye(6))
    with pytest.raises(AssertionError, match=r"is not Dirac: \(EFᵀ \+ FEᵀ\)\[\d+, \d+\] = "):
        assert_dirac((E, F))
    with pytest.raises(AssertionError, match=r"rank \[F\|E\] = 1"):
        assert_dirac((np.zeros((2, 2)), np.array([[1.0, 0.0], [0.0, 0.0]])))
    ports = {"hum": 6, "head": 6, "stor": 4, "diss": 4}
    with pytest.raises(AssertionError, match=r"a member carries the power .* per port: `hum` "):
        assert_dirac((E, F, ports), tol=1e3)  # past the kernel check, the power check sees it


def test_ledger_that_does_not_close_names_the_line():
    t = np.linspace(0.0, 1.0, 11)
    closed = EnergyLedger(t, {"storage.m": 1.0 - 0.5 * t, "dissipated.m": 0.5 * t})
    assert_ledger_closes(closed, rtol=1e-12)
    leaky = EnergyLedger(t, {"storage.m": 1.0 - 0.5 * t, "dissipated.m": 0.4 * t})
    with pytest.raises(AssertionError, match=r"max \|r\| = 1\.000e-01 J.*`storage.m`"):
        assert_ledger_closes(leaky, rtol=1e-6)


def test_non_finite_samples_and_wrong_arguments_are_refused():
    """Oracle: no balance holds at a NaN state, so a NaN sample is refused naming it (before: an
    AssertionError blaming the component); a non-ledger, or a negative tolerance, is refused
    saying what was expected (before: AttributeError on None)."""
    with pytest.raises(ParameterError, match=r"`x` must be finite; row 0, entry `x` is nan"):
        assert_power_balance(Spring(100.0), x=[[np.nan]])
    with pytest.raises(ParameterError, match=r"`u` must be finite; row 1, entry `left` is inf"):
        assert_power_balance(Spring(100.0), x=[[0.1], [0.2]], u=[[0.0, 0.0], [np.inf, 0.0]])
    with pytest.raises(
        ParameterError, match=r"`result` must be a SimulationResult or an EnergyLedger; got NoneType"
    ):
        assert_ledger_closes(None)
    closed = EnergyLedger(np.linspace(0.0, 1.0, 3), {"storage.m": np.ones(3)})
    with pytest.raises(ParameterError, match="`rtol` must be non-negative"):
        assert_ledger_closes(closed, rtol=-1.0)


# ------------------------------------------------------------------------------------------ in-tree
def _components():
    arm = FlexibleJointArm.bundled()
    return [
        ("mass", Mass(2.0), None),
        ("spring", Spring(100.0), None),
        ("damper", Damper(3.0), None),
        ("linear", LinearPHSystem([[0, 1], [-1, 0]], np.diag([0.0, 0.5]), [[0], [1]], np.eye(2)), None),
        ("hunt-crossley", HuntCrossleyContact(), np.abs(np.random.default_rng(1).normal(size=(8, 1))) * 0.01),
        ("kelvin-voigt", KelvinVoigtContact(), None),
        ("spatial-spring", SpatialSpring(np.diag([1e3] * 3 + [10.0] * 3)), None),
        ("spatial-damper", SpatialDamper(np.diag([10.0] * 6)), None),
        ("human", HumanBody(HumanParams.lying()), None),
        ("human6", HumanBody6(HumanParams.lying(rotational_inertia=[0.8, 1.2, 1.0])), None),
        ("arm", arm, None),
    ]


@pytest.mark.parametrize("name, component, x", _components(), ids=[c[0] for c in _components()])
def test_in_tree_components_pass(name, component, x, rng):
    assert_power_balance(component, x=x)
    assert_passive(component, x=x)
    if x is None:
        x = component.default_state() + 0.05 * rng.normal(size=component.n_states)
    # rtol 1e-5: components without a closed form use the forward-difference default (error ~√ε · f'')
    assert_local_jacobian(component, np.atleast_2d(x)[0], rng.normal(size=component.n_inputs), rtol=1e-5)


@pytest.mark.parametrize(
    "component", [KineticFriction(), TangentialSpringSlider()], ids=["friction", "slider"]
)
def test_signal_reading_elements_pass_with_their_signal(component):
    ctx = Context(signals={"normal_force": np.array([10.0])})
    assert_power_balance(component, ctx=ctx, scale=0.01)
    assert_passive(component, ctx=ctx, scale=0.01)
    with pytest.raises(Exception, match="reads the signals `normal_force`"):
        assert_power_balance(component)


@pytest.mark.parametrize(
    "controller, overrides",
    [("A", ()), ("B", ()), ("C", ()), ("cartesian", ()), ("A", (("tank.enabled", True),))],
    ids=["A", "B", "C", "cartesian", "A-tank"],
)
def test_pressing_network_passes_for_every_controller(controller, overrides):
    """Arm, controller, human and contact interface along the network flow, separated and in contact."""
    sc = build_scenario("lying", "pressing", controller=controller, overrides=overrides, duration=1.2)
    res = simulate_scenario(sc)
    for t_probe in (0.3, 1.0):
        i = int(np.searchsorted(res.t, t_probe))
        t, x, mode = float(res.t[i]), res.x[i], tuple(int(m) for m in res.mode[i])
        # atol 1e-7 W: the controller's storage comes from the chord solve of q̄ (stopping rule
        # 1e-13 rad), whose round-off the differences along the flow divide by their step
        assert_power_balance(sc.network, x, t=t, mode=mode, atol=1e-7)
        assert_passive(sc.network, x, t=t, mode=mode, atol=1e-7)
        assert_local_jacobian(sc.network, x, t=t, mode=mode, rtol=1e-5)
    assert res.mode[-1][0] == 1  # the second probe was in contact
    assert_ledger_closes(res, rtol=2e-6 if controller != "C" else 1e-5)
    assert_dirac(sc.network)


# ------------------------------------------------------------------------------------------ strategies
@settings(max_examples=15, deadline=None)
@given(params=pst.hunt_crossley_params(), d=pst.vectors(1, 0.02), v=pst.vectors(1, 0.2))
def test_strategy_hunt_crossley(params, d, v):
    assert_power_balance(HuntCrossleyContact(params), np.abs(d) + 1e-3, v)


@settings(max_examples=10, deadline=None)
@given(params=pst.human_params(rotational=True), data=pst.st.data())
def test_strategy_human(params, data):
    body = human_body(params)
    x, u = data.draw(pst.points(body, 0.05, 10.0))
    assert_power_balance(body, x, u)
    assert_passive(body, x, u)


@settings(max_examples=5, deadline=None)
@given(params=pst.arm_params(), data=pst.st.data())
def test_strategy_arm(params, data):
    arm = FlexibleJointArm.bundled(params)
    x, u = data.draw(pst.points(arm, 0.5, 5.0))
    assert_power_balance(arm, x, u)


@settings(max_examples=10, deadline=None)
@given(tank=pst.tank_params(), kv=pst.kelvin_voigt_params(), slider=pst.tangential_tissue_params())
def test_strategy_records_are_valid(tank, kv, slider):
    assert tank.min_energy <= tank.initial_energy <= tank.max_energy
    assert kv.stiffness > 0 and slider.tangential_stiffness > 0
