"""A callback of the network that raises or returns NaN during a run is reported as a
SimulationError naming it (phmassage.network.blame, run.py's failure handling)."""

from __future__ import annotations

import numpy as np
import pytest
from tests.helpers import clutch_network

from phmassage.components.linear import Damper, Mass, Spring
from phmassage.errors import SimulationError
from phmassage.network import NetworkBuilder
from phmassage.network.blame import find_culprit, probe_sources
from phmassage.simulate import simulate
from phmassage.system import AbstractPHSystem


def driven(source):
    """Velocity source → spring (k = 100) → mass → damper; state (s.x, m.p)."""
    b = NetworkBuilder()
    b.add("s", Spring(100.0))
    b.add("m", Mass(1.0))
    b.add("d", Damper(2.0, ports=("p",)))
    b.connect("s.right", "m.left")
    b.connect("m.right", "d.p")
    b.export("s.left", source=source)
    return b.build()


def late(value, t_fail=0.05):
    """A source that is fine until `t_fail`, then gives `value()` (or raises what it raises)."""
    return lambda t: np.array([0.1]) if t < t_fail else value()


def _raise():
    raise KeyError("table")


SOURCE = r"the source of exported port `s\.left` "


@pytest.mark.parametrize(
    ("value", "match", "cause"),
    [
        (lambda: 1 / 0, r"\(<lambda>, test_simulate_blame\.py:\d+\) raised ZeroDivision", ZeroDivisionError),
        (_raise, r"\(<lambda>, .*\) raised KeyError \(.table.\)", KeyError),
        (lambda: np.array([0.1, 0.2]), r"returned shape \(2,\) for a port of dim 1 \(it must", ValueError),
        (lambda: None, r"returned None", None),
        (lambda: np.array([np.nan]), r"returned array\(\[nan\]\)", None),
    ],
)  # fmt: skip
def test_a_failing_source_is_named(value, match, cause):
    """Oracle: the source is the only user code; it fails from t = 0.05 s on, so the error names
    it, at t >= 0.05 (before: 'a value out of float range ... lower max_step', a raw broadcast
    ValueError, or 'the right-hand side returned nan'), with the source's exception chained."""
    net = driven(late(value))
    with pytest.raises(SimulationError, match=SOURCE + match) as info:
        simulate(net, (0.0, 0.2), np.zeros(2))
    assert 0.05 <= info.value.t < 0.06 and "out of float range" not in str(info.value)
    if cause is None:
        assert info.value.__cause__ is None
    else:
        assert isinstance(info.value.__cause__, cause)
    res = simulate(net, (0.0, 0.2), np.zeros(2), throw=False)
    assert res.status == -1 and "`s.left`" in res.message


class Brittle(AbstractPHSystem):
    """A mass–spring whose gradient raises beyond |q| = 0.05 (a user's component with a bug)."""

    state_layout = (("q", 1), ("p", 1))
    ports = ()

    def hamiltonian(self, x, ctx=None):
        return 0.5 * x[1] ** 2 + 0.5 * x[0] ** 2

    def grad_hamiltonian(self, x, ctx=None):
        if abs(x[0]) > 0.05:
            raise RuntimeError("lookup table exhausted")
        return np.array([x[0], x[1]])

    def structure(self, x, ctx=None):
        return np.array([[0.0, 1.0], [-1.0, 0.0]]), np.zeros((2, 2)), np.zeros((2, 0))


def test_a_raising_component_is_named_with_its_method():
    """Oracle: from q0 = 0.1 the gradient raises at the first evaluation (t = 0); the message
    names the component and its method, and chains the RuntimeError."""
    b = NetworkBuilder()
    b.add("osc", Brittle())
    net = b.build()
    with pytest.raises(SimulationError, match=r"component `osc` \(Brittle\.grad_hamiltonian, .*\) raised "
                       r"RuntimeError \(lookup table exhausted\)") as info:  # fmt: skip
        simulate(net, (0.0, 1.0), np.array([0.1, 0.0]))
    assert isinstance(info.value.__cause__, RuntimeError) and info.value.t == 0.0


def test_a_raising_switching_function_is_named():
    """Oracle: the clutch's switching function raises from t = 0.3 s on (outside the right-hand
    side: the guards' evaluation); before, the bare ZeroDivisionError escaped simulate."""
    net = clutch_network(lambda t, s: 0.5 - t if t < 0.3 else 1 / 0)
    with pytest.raises(SimulationError, match=r"the switching function of `clutch` \(<lambda>, .*\) raised "
                       "ZeroDivisionError") as info:  # fmt: skip
        simulate(net, (0.0, 1.0), np.array([0.0, 0.1]))
    assert 0.3 <= info.value.t < 0.4 and isinstance(info.value.__cause__, ZeroDivisionError)


def test_a_nan_switching_function_is_refused():
    """Oracle: a NaN has no sign, so it selects no mode: refused where it appears (t = 0.3 s in the
    run; at the start, before the run), naming the component (before: accepted, the clutch stayed
    in its first mode)."""
    net = clutch_network(lambda t, s: 0.5 - t if t < 0.3 else float("nan"))
    with pytest.raises(SimulationError, match=r"the switching function of `clutch` returned nan") as info:
        simulate(net, (0.0, 1.0), np.array([0.0, 0.1]))
    assert 0.3 <= info.value.t < 0.4 and info.value.mode == (0,)
    for driver in ("lean", "solve_ivp"):
        res = simulate(net, (0.0, 1.0), np.array([0.0, 0.1]), driver=driver, throw=False)
        assert res.status == -1 and "returned nan" in res.message
    with pytest.raises(SimulationError, match=r"`clutch` returned nan at t = 0.5 s \(the start of `t_span`"):
        simulate(net, (0.5, 1.0), np.array([0.0, 0.1]))


def test_a_library_error_is_not_blamed_on_a_callback():
    """Oracle: an error raised in the network's own code (the unchecked hot path given no state)
    runs through no callback, and every source gives a value: find_culprit and probe_sources find
    nothing (the run then re-raises such an error as it is)."""
    net = driven(lambda t: np.array([0.1]))
    with pytest.raises(Exception) as info:
        net.rhs_and_powers_stacked(0.0, None)
    assert find_culprit(net, info.value) is None
    assert probe_sources(net, 0.0) is None


def test_the_library_s_own_errors_inside_the_right_hand_side_pass_through():
    """Oracle: the exception raised. A sweep point's time limit (PointTimeout, raised by SIGALRM
    wherever the run is, most often inside a right-hand side) must reach the sweep as itself, not
    be turned into 'the source ... raised PointTimeout'; here the source raises it at t = 0.05."""
    from phmassage.tasks.sweep.worker import PointTimeout

    def expire():
        raise PointTimeout("point 0 ran longer than `point_timeout` = 1 s")

    with pytest.raises(PointTimeout, match=r"^point 0 ran longer") as info:
        simulate(driven(late(expire)), (0.0, 0.2), np.zeros(2))
    assert info.value.__cause__ is None
