"""The component contract as the network sees it: five members run, bad structures are refused.

Oracles: the energy ledger of a run (stored + dissipated − supplied constant, PHYSICS.md §1) for
components written with only the five members or only a feed-through declaration; the
port-Hamiltonian conditions J = −Jᵀ, R = Rᵀ ⪰ 0 (refusals name the component and the eigenvalue);
the contract's defaults for a user component's overrides; and the same simulation with the
network's cache turned off (docs/developer.md: "disabling caching changes nothing but speed").
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.helpers import assert_overrides_match_defaults, random_samples

from phmassage.components.linear import Mass, Spring
from phmassage.errors import ParameterError, PortError
from phmassage.network import NetworkBuilder
from phmassage.ports import EFFORT_OUT, FLOW_OUT, PortKind, PowerPort, SignalPort
from phmassage.simulate import simulate
from phmassage.system import AbstractPHSystem
from phmassage.tasks.scenarios import build_scenario

_FORCE_PORT = PowerPort("end", 1, FLOW_OUT, PortKind.TRANSLATIONAL)


class Duffing(AbstractPHSystem):
    """A user component with the five members only: a damped hardening oscillator.

    ``H = p²/(2m) + ½kq² + ¼k₃q⁴``, ``J = [[0, 1], [−1, 0]]``, ``R = diag(0, r)``, ``g = (0, 1)``:
    one force port ``end`` (force in, velocity p/m out).
    """

    state_layout = (("q", 1), ("p", 1))
    ports = (_FORCE_PORT,)

    def __init__(self, m=1.5, k=20.0, k3=300.0, r=0.4):
        self.m, self.k, self.k3, self.r = m, k, k3, r

    def hamiltonian(self, x, ctx=None):
        q, p = x
        return p * p / (2 * self.m) + 0.5 * self.k * q * q + 0.25 * self.k3 * q**4

    def grad_hamiltonian(self, x, ctx=None):
        q, p = x
        return np.array([self.k * q + self.k3 * q**3, p / self.m])

    def structure(self, x, ctx=None):
        return np.array([[0.0, 1.0], [-1.0, 0.0]]), np.diag([0.0, self.r]), np.array([[0.0], [1.0]])


class ViscousLink(AbstractPHSystem):
    """A stateless damper with only ``feedthrough`` besides its layout and ports: ``y = c d dᵀ v``."""

    state_layout = ()
    ports = (
        PowerPort("left", 1, EFFORT_OUT, PortKind.TRANSLATIONAL),
        PowerPort("right", 1, EFFORT_OUT, PortKind.TRANSLATIONAL),
    )

    def __init__(self, c=2.5):
        self.c = c

    def feedthrough(self, x, ctx=None):
        return np.zeros((2, 2)), self.c * np.array([[1.0, -1.0], [-1.0, 1.0]])


def _chain(oscillator=None, link=None):
    """Driven wall → spring → mass → link → oscillator: every contract path in one network."""
    b = NetworkBuilder()
    b.add("spring", Spring(80.0))
    b.add("mass", Mass(2.0))
    b.add("link", link or ViscousLink())
    b.add("osc", oscillator or Duffing())
    b.connect("spring.right", "mass.left")
    b.connect("mass.right", "link.left")
    b.connect("link.right", "osc.end")
    b.export("spring.left", source=lambda t: np.array([0.3 * np.sin(4.0 * t)]))
    return b.build()


def test_five_members_and_a_feedthrough_run_and_close_the_ledger():
    net = _chain()
    assert net.components["link"].has_feedthrough and not net.components["osc"].has_feedthrough
    x0 = np.array([0.01, 0.2, 0.1, -0.3])
    res = simulate(net, (0.0, 2.0), x0, rtol=1e-11, atol=1e-13, save_dt=0.01)
    assert res.ledger.energy_dissipated > 0.05  # the link and the oscillator's R both dissipate
    assert res.ledger.check(rel=1e-9) <= 1e-9 * res.ledger.energy_dissipated


def test_a_user_components_overrides_match_the_defaults(rng):
    """A faster Duffing (closed-form outputs and fused powers) passes the defaults' comparison."""

    class FastDuffing(Duffing):
        def outputs(self, x, u=None, ctx=None):
            return np.array([x[1] / self.m])

        def state_derivative_and_powers(self, x, u, ctx=None):
            q, p = x
            v = p / self.m
            return np.array([v, -(self.k * q + self.k3 * q**3) - self.r * v + u[0]]), self.r * v * v, 0.0, 0.0

    fast = FastDuffing()
    checked = assert_overrides_match_defaults(fast, random_samples(fast, rng, 8))
    assert checked == ("outputs", "state_derivative_and_powers")
    slow, quick = _chain(), _chain(fast)
    x = np.array([0.02, -0.1, 0.3, 0.05])
    np.testing.assert_allclose(
        quick.rhs_and_powers_stacked(0.2, x), slow.rhs_and_powers_stacked(0.2, x), rtol=1e-14
    )


# ---------------------------------------------------------------------------------------------- refusals
class _Linear1(AbstractPHSystem):
    """One state, H = ½x², with the J and R it is given (for the refusals)."""

    state_layout = (("x", 1),)
    ports = (PowerPort("end", 1, FLOW_OUT, PortKind.TRANSLATIONAL),)

    def __init__(self, J=0.0, R=0.0):
        self.J, self.R = J, R

    def hamiltonian(self, x, ctx=None):
        return 0.5 * float(x[0] ** 2)

    def grad_hamiltonian(self, x, ctx=None):
        return x.copy()

    def structure(self, x, ctx=None):
        J = self.J(x) if callable(self.J) else self.J
        R = self.R(x) if callable(self.R) else self.R
        return np.array([[J]]), np.array([[R]]), np.ones((1, 1))


def _with(name, comp):
    b = NetworkBuilder()
    b.add("spring", Spring(10.0, ports=("a",)))
    b.add(name, comp)
    b.connect("spring.a", f"{name}.end")
    return b


def test_negative_dissipation_is_refused_at_build():
    with pytest.raises(
        ParameterError, match=r"component `bad`: `R` must be positive semidefinite.*eigenvalue -1\b"
    ):
        _with("bad", _Linear1(R=-1.0)).build()


def test_a_non_skew_J_is_refused_at_build():
    with pytest.raises(ParameterError, match=r"component `tilted`: `J` must be skew-symmetric"):
        _with("tilted", _Linear1(J=0.5)).build()


def test_a_structure_bad_only_near_the_initial_state_is_refused():
    """R = −x² vanishes at the initial state x = 0; the perturbed samples see it negative."""
    with pytest.raises(
        ParameterError, match=r"component `sly`: `R` must be positive semidefinite.*eigenvalue -"
    ):
        _with("sly", _Linear1(R=lambda x: -float(x[0] ** 2))).build()


def test_failures_at_perturbed_samples_are_skipped_but_not_at_the_initial_state():
    """Oracle: a member that raises only away from x = 0 passes the build; one that raises at the
    initial state is a ParameterError naming the component and its member, the exception chained
    (before: the bare RuntimeError)."""

    def only_at_zero(x):
        if x[0] != 0.0:
            raise RuntimeError("outside my domain")
        return 0.0

    net = _with("picky", _Linear1(R=only_at_zero)).build()  # the perturbed samples are skipped
    assert net.n_states == 2

    def never(x):
        raise RuntimeError("cannot evaluate")

    with pytest.raises(
        ParameterError,
        match=r"component `broken` \(_Linear1\.structure, test_network_contract\.py:\d+\) raised "
        r"RuntimeError \(cannot evaluate\) at the network's initial state",
    ) as info:
        _with("broken", _Linear1(R=never)).build()
    assert isinstance(info.value.__cause__, RuntimeError)


def test_check_structures_at_one_state():
    """R = 1 − x² is fine near 0 (the build passes) and negative at x = 2 (−3), where it is asked."""
    net = _with("soft", _Linear1(R=lambda x: 1.0 - float(x[0] ** 2))).build()
    net.check_structures(0.0, np.array([0.0, 0.5]))
    with pytest.raises(ParameterError, match=r"component `soft`.*eigenvalue -3\b"):
        net.check_structures(0.0, np.array([0.0, 2.0]))


def test_incomplete_components_and_feedthrough_flags_are_refused_at_add():
    class NoStructure(AbstractPHSystem):
        state_layout = (("x", 1),)
        ports = ()

        def hamiltonian(self, x, ctx=None):
            return 0.0

    class Flagged(ViscousLink):
        has_feedthrough = True

    b = NetworkBuilder()
    with pytest.raises(
        ParameterError, match=r"`half` \(NoStructure\) has 1 states.*`grad_hamiltonian`, `structure`"
    ):
        b.add("half", NoStructure())
    with pytest.raises(
        ParameterError, match=r"`flag` \(Flagged\): class Flagged sets `has_feedthrough`.*`feedthrough"
    ):
        b.add("flag", Flagged())
    assert NoStructure().missing_members() == ("grad_hamiltonian", "structure")


def test_undeclared_state_layout_or_ports_is_refused_at_add():
    """Oracle: the contract's first two members are plain declarations without a value on the base
    class, so a component that sets neither (or only one) is reported by `missing_members()` and
    refused by `add` naming what is missing; one set in `__init__` or as a property is complete."""

    class Bare(AbstractPHSystem):
        pass

    class LayoutOnly(AbstractPHSystem):
        def __init__(self):
            self.state_layout = ()

    class AsProperty(LayoutOnly):
        @property
        def ports(self):
            return ()

    assert Bare().missing_members() == ("state_layout", "ports")
    assert LayoutOnly().missing_members() == ("ports",)
    assert AsProperty().missing_members() == ()
    b = NetworkBuilder()
    with pytest.raises(ParameterError, match=r"`bare` \(Bare\) does not declare `state_layout`, `ports`"):
        b.add("bare", Bare())
    with pytest.raises(ParameterError, match=r"`half` \(LayoutOnly\) does not declare `ports`;"):
        b.add("half", LayoutOnly())
    b.add("whole", AsProperty())


def test_a_port_declared_twice_is_refused_at_add():
    """Oracle: port names are unique within a component (docs/developer.md). Before the check, the
    twin of a port declared twice was accepted; its input was never written (np.empty) and the
    right-hand side read uninitialised memory or raised IndexError."""
    port = PowerPort("p", 1, EFFORT_OUT, PortKind.TRANSLATIONAL)

    class Twins(_Linear1):
        ports = (port, port)

        def structure(self, x, ctx=None):
            return np.zeros((1, 1)), np.zeros((1, 1)), np.ones((1, 2))

    class SignalClash(_Linear1):
        signal_outputs = (SignalPort("end", 1),)

    b = NetworkBuilder()
    with pytest.raises(PortError, match=r"component `twins` \(Twins\) declares the port `p` twice"):
        b.add("twins", Twins())
    with pytest.raises(
        PortError, match=r"`clash` \(SignalClash\) declares the port `end` twice.*`signal_outputs`"
    ):
        b.add("clash", SignalClash())
    b.add("twins", _Linear1())  # the refusals added nothing: the name is still free


@pytest.mark.parametrize(
    "attrs, match",
    [
        ({"ports": PowerPort("end", 1, FLOW_OUT)}, r"`ports` must be a tuple of PowerPort; got PowerPort"),
        ({"state_layout": ("x",)}, r"`state_layout` must be a tuple of \(name, size\) pairs.*'x'"),
        ({"state_layout": (("x", 1), ("x", 1))}, r"`state_layout` names the state `x` twice"),
        ({"state_layout": (("x", 2), ("y", -1))}, r"`state_layout` entry `y` has size -1"),
        ({"state_layout": (("x", 1.0),)}, r"`state_layout` entry `x` has size 1\.0"),
    ],
)
def test_a_malformed_declaration_is_refused_at_add(attrs, match):
    """Oracle: `state_layout` is a tuple of distinct (name, size ≥ 0) pairs and `ports` a tuple of
    PowerPort (docs/developer.md); each of these raised TypeError or ValueError from the builder's
    internals, or none at all (a negative size), before."""
    comp = type("Bad", (_Linear1,), attrs)()
    with pytest.raises((ParameterError, PortError), match=r"component `bad` \(Bad\): " + match):
        NetworkBuilder().add("bad", comp)


class _Shaped(_Linear1):
    """`_Linear1` with one member replaced (for the shape and finiteness refusals)."""

    def __init__(self, **members):
        super().__init__()
        self.members = members

    def hamiltonian(self, x, ctx=None):
        return self.members.get("H", super().hamiltonian)(x)

    def grad_hamiltonian(self, x, ctx=None):
        return self.members.get("grad", super().grad_hamiltonian)(x)

    def structure(self, x, ctx=None):
        J, R, g = super().structure(x, ctx)
        return self.members.get("J", J), self.members.get("R", R), self.members.get("g", g)


@pytest.mark.parametrize(
    "members, match",
    [
        (
            {"g": np.ones((1, 2))},
            r"`g` must be an n_states × n_inputs matrix .*shape \(1, 1\); got shape \(1, 2\)",
        ),
        (
            {"J": np.zeros((2, 2))},
            r"`J` must be an n_states × n_states matrix .*\(1, 1\); got shape \(2, 2\)",
        ),
        (
            {"grad": lambda x: np.array([x[0], 0.0])},
            r"`grad_hamiltonian` must be a vector.*\(1,\); got shape \(2,\)",
        ),
        (
            {"H": lambda x: np.array([0.5 * x[0] ** 2, 1.0])},
            r"`hamiltonian` must be a real scalar.*got shape \(2,\)",
        ),
        ({"R": np.array([[np.nan]])}, r"`R` must be finite; got entry \(0, 0\) = nan"),
        ({"H": lambda x: np.inf}, r"`hamiltonian` must be finite; got inf"),
        ({"J": "zero"}, r"`J` must be numeric"),
    ],
)
def test_members_of_the_wrong_shape_or_not_finite_are_refused_at_build(members, match):
    """Oracle: H is a scalar, ∂H/∂x has n entries, J and R are n × n and g n × m (docs/physics.md
    §1), every entry finite. Before the check the build passed and the right-hand side raised a
    numpy broadcasting or matmul error, or (R = [[nan]]) returned nan; the message now names the
    component, the member and the expected against the actual shape."""
    with pytest.raises(ParameterError, match=r"component `odd`: " + match):
        _with("odd", _Shaped(**members)).build()


def test_a_feedthrough_of_the_wrong_shape_is_refused_at_build():
    """Oracle: S and P are m × m (m = 2 inputs here); (1, 1) matrices were accepted before."""

    class Link(ViscousLink):
        def feedthrough(self, x, ctx=None):
            return np.zeros((1, 1)), np.eye(1)

    with pytest.raises(
        ParameterError, match=r"`link`: `S` must be an n_inputs × n_inputs.*\(2, 2\); got shape \(1, 1\)"
    ):
        _chain(link=Link())


def test_values_not_finite_only_at_perturbed_samples_are_skipped():
    """Oracle: a perturbed sample may lie outside a component's domain (checks.py); R = nan away from
    x = 0 builds (as a failure there is skipped), R = nan at the initial state does not."""
    net = _with("edge", _Linear1(R=lambda x: 0.0 if x[0] == 0.0 else np.nan)).build()
    assert net.n_states == 2
    with pytest.raises(ParameterError, match=r"component `edge`: `R` must be finite"):
        net.check_structures(0.0, np.array([0.0, 0.1]))


# ---------------------------------------------------------------------------------------------- caching
def test_caching_off_gives_the_same_chain_run_bit_for_bit():
    x0 = np.array([0.01, 0.2, 0.1, -0.3])
    runs = []
    for caching in (True, False):
        net = _chain()
        net.caching = caching
        runs.append(simulate(net, (0.0, 1.0), x0, rtol=1e-9, atol=1e-12, save_dt=0.01))
    a, b = runs
    assert a.x.tobytes() == b.x.tobytes() and a.ledger.residual.tobytes() == b.ledger.residual.tobytes()


@pytest.mark.slow
def test_caching_off_gives_the_same_scenario_run():
    """0.5 s of pressing (contact make included) with and without the cache, to 1e-9.

    Not bit for bit: the controller's static equivalent is warm-started from its previous
    solve, which the cache changes the order of (round-off within the solve's tolerance).
    """
    from phmassage.tasks.run import simulate_scenario
    from phmassage.tasks.scenarios import build_scenario

    runs = []
    for caching in (True, False):
        sc = build_scenario("lying", "pressing", duration=0.5)
        sc.network.caching = caching
        runs.append(simulate_scenario(sc))
    a, b = runs
    assert a.t.shape == b.t.shape and [e.time for e in a.events] == pytest.approx(
        [e.time for e in b.events], abs=1e-9
    )
    scale = np.maximum(1.0, np.max(np.abs(a.x), axis=0))
    assert np.max(np.abs(a.x - b.x) / scale) <= 1e-9
    assert b.ledger.energy_dissipated == pytest.approx(a.ledger.energy_dissipated, rel=1e-9)


def test_a_built_network_starts_without_a_warm_start():
    """Oracle: the build's sample checks evaluate H, ∂H/∂x and the structure of every component,
    which moves the controller's static-solver warm start; `build` forgets it, so the first
    evaluation of a built network equals that after `reset_workspace()`, bit for bit (without the
    reset they differed by ~1e-10 on the default scenario)."""
    net = build_scenario("lying", "pressing", controller="A", duration=1.0).network
    x = net.initial_state()
    x = x + 1e-3 * np.random.default_rng(3).standard_normal(x.size)
    first = net.rhs_and_powers_stacked(0.1, x, net.initial_mode(x))
    net.reset_workspace()
    np.testing.assert_array_equal(net.rhs_and_powers_stacked(0.1, x, net.initial_mode(x)), first)
