"""The policy records simulate's keyword arguments build, and the run object they drive."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from phmassage.errors import ParameterError
from phmassage.simulate import EventPolicy, Guard, SavePolicy, SolverPolicy, simulate
from phmassage.simulate.run import SimulationRun
from phmassage.simulate.toys import PressedMass


def test_policies_are_frozen_comparable_and_hashable():
    """Arrays are kept as tuples of floats: equal options give equal (and equally hashed) records."""
    a = SavePolicy(t_eval=np.array([0.0, 0.5, 1.0]))
    b = SavePolicy(t_eval=[0, 0.5, 1])
    assert a == b and hash(a) == hash(b) and a.t_eval == (0.0, 0.5, 1.0)
    s = SolverPolicy(atol=np.array([1e-9, 1e-8]))
    assert s.atol == (1e-9, 1e-8) and s == SolverPolicy(atol=[1e-9, 1e-8])
    g = Guard("floor", lambda t, x, m: x[0], -1)
    e = EventPolicy(guards=[g])
    assert e.guards == (g,) and hash(e) == hash(EventPolicy(guards=(g,)))
    for policy, field in ((a, "n_points"), (s, "rtol"), (e, "min_dwell")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(policy, field, 1)


def test_solver_policy_defaults_and_tolerances():
    """energy_atol defaults to rtol × 1 J; atol broadcasts, or is checked against n."""
    s = SolverPolicy(rtol=1e-7)
    assert s.energy_atol == 1e-7 and s.method == "LSODA" and s.is_implicit and s.max_step == math.inf
    np.testing.assert_array_equal(s.solver_atol(2, 3), [1e-9, 1e-9, 1e-7, 1e-7, 1e-7])
    v = SolverPolicy(atol=(1e-9, 1e-6), energy_atol=1e-3)
    np.testing.assert_array_equal(v.solver_atol(2, 1), [1e-9, 1e-6, 1e-3])
    with pytest.raises(ParameterError, match=r"`atol` must be a positive number or an array of shape \(3,\)"):
        v.state_atol(3)
    assert SolverPolicy(method="RK45").options(np.ones(1), None) == {
        "rtol": 1e-6,
        "atol": np.ones(1),
        "max_step": math.inf,
    }


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: SolverPolicy(method="Euler"), "`method` must be one of"),
        (lambda: SolverPolicy(rtol=0.0), "`rtol`"),
        (lambda: SolverPolicy(atol="abc"), "`atol`"),
        (lambda: SolverPolicy(atol=[[1e-9]]), "`atol`"),
        (lambda: SolverPolicy(atol=[1e-9, -1.0]), "`atol`"),
        (lambda: SolverPolicy(energy_atol=-1.0), "`energy_atol`"),
        (lambda: SolverPolicy(jacobian="exact", method="BDF"), "`jacobian` must be None"),
        (lambda: SolverPolicy(jacobian="fd", method="DOP853"), "no effect with `method` = 'DOP853'"),
        (lambda: SavePolicy(n_points=10, save_dt=0.1), "at most one of `t_eval`, `n_points`, `save_dt`"),
        (lambda: SavePolicy(n_points=2.5), "`n_points`"),
        (lambda: SavePolicy(n_points="ten"), "`n_points`"),
        (lambda: SavePolicy(t_eval=[]), "`t_eval` must be a non-empty"),
        (lambda: SavePolicy(t_eval=[0.0, 0.0]), "strictly increasing"),
        (lambda: SavePolicy(save_dt=0.0), "`save_dt`"),
        (lambda: EventPolicy(min_dwell=-1.0), r"`min_dwell` must be non-negative and finite, s; got -1\.0"),
        (lambda: EventPolicy(min_dwell="long"), "`min_dwell`"),
        (lambda: EventPolicy(max_penetration=-0.1), "`max_penetration`"),
        (lambda: EventPolicy(guards=[lambda t, x, m: x[0]]), "`guards` must contain Guard objects"),
        (lambda: EventPolicy(guards=3), "`guards` must be a sequence"),
    ],
)
def test_policy_errors_name_the_argument(make, match):
    with pytest.raises(ParameterError, match=match):
        make()


def test_save_policy_times():
    """Oracle: numpy's linspace / arange; t_eval must lie within t_span."""
    np.testing.assert_array_equal(SavePolicy(n_points=5).times(0.0, 2.0), np.linspace(0.0, 2.0, 5))
    np.testing.assert_array_equal(SavePolicy(save_dt=0.3).times(0.0, 1.0), 0.3 * np.arange(4))
    assert SavePolicy().times(0.0, 1.0) is None
    with pytest.raises(ParameterError, match=r"`t_eval` must lie within `t_span` = \(0.0, 1.0\)"):
        SavePolicy(t_eval=[0.5, 1.5]).times(0.0, 1.0)


def test_the_run_object_with_default_policies_is_simulate_with_default_arguments():
    """Oracle: simulate(net, t_span, x0); same bits, so the defaults of the two agree."""
    net = PressedMass(k_t=200.0)
    x0 = net.initial_state()
    run = SimulationRun(
        net, (0.0, 2.0), x0.copy(), (0,), solver=SolverPolicy(), save=SavePolicy(), events=EventPolicy()
    )
    assert run.status is None and run.t == 0.0 and run.samples.t == [0.0]
    run.step()
    assert run.stats.segments == 1 and run.t > 0.0 and run.status is None
    res = run.run().result()
    assert run.status == 0 and res.message == "the end of `t_span` was reached"
    ref = simulate(net, (0.0, 2.0), x0)
    np.testing.assert_array_equal(res.t, ref.t)
    np.testing.assert_array_equal(res.x, ref.x)
    assert res.events == ref.events and res.stats.segments == ref.stats.segments
