"""Unit tests of EnergyLedger, the ledger quadratures and the Jacobian hooks."""

from __future__ import annotations

import numpy as np
import pytest

from phmassage.errors import EnergyBalanceError, ParameterError
from phmassage.simulate import EnergyLedger, check_jacobian, simulate
from phmassage.simulate.plant import Plant, fd_jacobian
from phmassage.simulate.toys import Oscillator, PressedMass


def _ledger(r_bump=0.0):
    t = np.linspace(0.0, 1.0, 5)
    H = 1.0 - 0.5 * t
    return EnergyLedger(
        t,
        {
            "storage.a": H,
            "dissipated.a": 0.3 * t + np.array([0, 0, r_bump, 0, 0]),
            "supplied.a.port": -0.1 * t,
            "reset.a": 0.1 * t,
            "time.a": np.zeros(5),
        },
    )


def test_residual_of_a_closed_book():
    """0.5 J left the storage: 0.3 dissipated, 0.1 supplied out, 0.1 removed at a reset."""
    led = _ledger()
    np.testing.assert_allclose(led.residual, [0, 0, 0, 0, 0], atol=1e-15)
    assert led.energy_dissipated == pytest.approx(0.4)
    assert led.residual_max == pytest.approx(0.0, abs=1e-15)
    assert led.residual_rel == pytest.approx(0.0, abs=1e-14)
    assert led.check(rel=1e-12) < 1e-12
    assert led.summary()["dissipated.a"]["final"] == pytest.approx(0.3)
    assert set(led.lines_of("storage")) == {"a"}
    assert "residual max" in led.report()


def test_check_names_the_worst_time_and_the_line():
    led = _ledger(r_bump=1e-3)
    with pytest.raises(
        EnergyBalanceError, match=r"t = 0\.5 s.*between t = 0\.25 and 0\.5 s.*`storage\.a`"
    ) as info:
        led.check(rel=1e-6)
    assert info.value.t == 0.5 and info.value.line == "storage.a"
    assert info.value.residual == pytest.approx(1e-3)
    with pytest.raises(EnergyBalanceError, match="tolerance 1.000e-04 J"):
        led.check(tol=1e-4)
    assert led.check(tol=1e-2) == pytest.approx(1e-3)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"rel": -1.0}, "`rel` must be non-negative"), ({"rel": np.nan}, "`rel` must be finite"),
     ({"tol": -1e-3}, "`tol` must be non-negative"), ({"tol": np.inf}, "`tol` must be finite")],
)  # fmt: skip
def test_check_refuses_bad_tolerances(kwargs, match):
    """Oracle: a negative or non-finite tolerance bounds nothing (before, rel = -1 made a closed
    book fail with 'tolerance -1.06e-02 J')."""
    with pytest.raises(ParameterError, match=match):
        _ledger().check(**kwargs)


def test_a_jacobian_callable_of_the_wrong_shape_is_refused():
    """Oracle: the oscillator has 2 states, so ∂ẋ/∂x is (2, 2); a (3, 3) callable is refused at
    its first call, t = 0, naming `jacobian` and the shapes (before: a broadcast ValueError from
    inside the solver); one that raises likewise, with its exception chained."""
    net = Oscillator()
    with pytest.raises(ParameterError, match=r"`jacobian` must be a callable .* shape \(2, 2\); at t = 0 s "
                       r"it returned shape \(3, 3\)"):  # fmt: skip
        simulate(net, (0.0, 1.0), method="Radau", jacobian=lambda t, x, mode: np.zeros((3, 3)))
    with pytest.raises(ParameterError, match=r"`jacobian` .* it raised KeyError") as info:
        simulate(net, (0.0, 1.0), method="Radau", jacobian=lambda t, x, mode: {}["J"], throw=False)
    assert isinstance(info.value.__cause__, KeyError)


def test_bad_lines_are_refused():
    t = np.zeros(3)
    with pytest.raises(ValueError, match="kind"):
        EnergyLedger(t, {"magic.a": np.zeros(3)})
    with pytest.raises(ValueError, match="shape"):
        EnergyLedger(t, {"storage.a": np.zeros(2)})
    with pytest.raises(ParameterError, match="`storage.b`"):
        EnergyLedger(t, {"storage.a": np.zeros(3)}).line("storage.b")


def test_conservative_scale_and_inf_rel():
    t = np.array([0.0, 1.0])
    led = EnergyLedger(t, {"storage.a": np.array([1.0, 1.0 + 1e-9])})
    assert led.energy_dissipated == 0.0 and led.residual_rel == float("inf")
    with pytest.raises(EnergyBalanceError, match="moved"):
        led.check(rel=1e-12)


def test_quadratures_integrate_the_powers():
    """Oracle: the quadrature of the press damper equals a fine trapezoid of its power."""
    net = PressedMass(k_t=200.0)
    res = simulate(
        net, (0.0, 1.0), net.initial_state(), method="DOP853", rtol=1e-11, atol=1e-13, save_dt=1e-4
    )
    q = res.evaluate()
    seg = np.concatenate([[True], np.diff(res.t) > 0])  # drop duplicate event samples
    trap = np.trapezoid(q["dissipated.press"][seg], res.t[seg])
    assert res.ledger.line("dissipated.press")[-1] == pytest.approx(trap, rel=1e-6)
    assert res.x.shape[1] == net.n_states


@pytest.mark.parametrize("mode", [(0,), (1,)])
def test_toy_jacobian_against_finite_differences(rng, mode):
    """Oracle: central differences of rhs; the hook simulate uses for implicit solvers."""
    net = PressedMass(k_t=200.0)
    for _ in range(5):
        x = np.array([rng.uniform(-0.02, 0.02), rng.uniform(-0.1, 0.1), rng.uniform(-0.01, 0.01)])
        assert check_jacobian(net, rng.uniform(0, 2), x, mode) < 1e-6
    assert check_jacobian(Oscillator(), 0.0, np.array([0.3, -0.2]), ()) < 1e-8


def test_our_fd_jacobian_includes_the_power_rows(rng):
    """Forward differences over x give ∂ẋ/∂x and ∂P/∂x; the quadrature columns are zero."""
    net = PressedMass(k_t=200.0)
    x = np.array([-0.01, -0.02, 0.003])
    plant = Plant(net, (1,))
    J = fd_jacobian(plant, 0.3, np.concatenate([x, np.zeros(plant.nq)]), (1,))
    np.testing.assert_allclose(J[:3, :3], net.jacobian(0.3, x, (1,)), rtol=1e-5, atol=1e-4)
    assert np.all(J[:, 3:] == 0)
    # ∂P_press/∂p = 2 c_s (v − ż_d) / m
    v, vd = x[1] / net.m, net.setpoint(0.3)[1]
    assert J[3, 1] == pytest.approx(2 * net.cs * (v - vd) / net.m, rel=1e-5)


def test_jacobian_callable_is_used():
    net = PressedMass()
    calls = []

    def jac(t, x, mode):
        calls.append(t)
        return net.jacobian(t, x, mode)

    res = simulate(net, (0.0, 1.0), net.initial_state(), method="BDF", jacobian=jac)
    assert calls and res.stats.jac_calls == len(calls)
