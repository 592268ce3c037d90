"""Limits of a run: ``simulate(max_rhs_calls=, timeout_s=)`` and ``phmassage run --timeout``.

Oracle: a run that reaches a limit fails as a solver failure does (``SimulationError`` with the
time reached, the mode, the largest state entry and a hint; ``status = -1`` with
``throw=False``); a limit not reached changes nothing (bit-identical arrays).
"""

from __future__ import annotations

import numpy as np
import pytest

from phmassage.cli import EXIT_CODES, main
from phmassage.errors import ParameterError, SimulationError
from phmassage.simulate import LimitPolicy, simulate
from phmassage.simulate.toys import Oscillator, PressedMass


def test_a_long_run_is_stopped_by_either_limit():
    """A run far longer than its limits (10⁶ s of an oscillator at max_step 1e-3 s) stops with the
    limit's message.  (The issue's x0 = (1e150, 0), which made LSODA take steps of ~1e-159 s, is now
    refused before integrating: test below.)"""
    net = Oscillator()
    long_run = dict(max_step=1e-3)
    with pytest.raises(SimulationError) as info:
        simulate(net, (0.0, 1e6), [1.0, 0.0], max_rhs_calls=2000, **long_run)
    err = info.value
    assert "stopped by `max_rhs_calls` = 2000" in str(err) and "largest state entry `spring" in str(err)
    assert err.mode == () and err.x.shape == (2,)
    assert "\n" not in str(err)
    with pytest.raises(SimulationError, match=r"stopped by `timeout_s` = 0.3 s"):
        simulate(net, (0.0, 1e6), [1.0, 0.0], timeout_s=0.3, **long_run)
    failed = simulate(net, (0.0, 1e6), [1.0, 0.0], max_rhs_calls=2000, throw=False, **long_run)
    assert failed.status == -1 and "max_rhs_calls" in failed.message


def test_a_limit_not_reached_changes_nothing():
    net = PressedMass(k_t=200.0)
    kw = dict(rtol=1e-8, n_points=101)
    plain = simulate(net, (0.0, 1.0), net.initial_state(), **kw)
    limited = simulate(net, (0.0, 1.0), net.initial_state(), max_rhs_calls=10**7, timeout_s=600.0, **kw)
    np.testing.assert_array_equal(limited.t, plain.t)
    np.testing.assert_array_equal(limited.x, plain.x)
    np.testing.assert_array_equal(limited.ledger.residual, plain.ledger.residual)
    assert limited.stats.rhs_calls == plain.stats.rhs_calls


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"max_rhs_calls": 0}, "`max_rhs_calls`"),
        ({"max_rhs_calls": 2.5}, "`max_rhs_calls`"),
        ({"max_rhs_calls": True}, "`max_rhs_calls`"),
        ({"timeout_s": -1.0}, "`timeout_s`"),
        ({"timeout_s": float("nan")}, "`timeout_s`"),
        ({"timeout_s": True}, "`timeout_s`"),
    ],
)
def test_bad_limits_are_refused(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        LimitPolicy(**kwargs)
    with pytest.raises(ParameterError, match=match):
        simulate(Oscillator(), (0.0, 1.0), **kwargs)


def test_run_timeout_is_a_failed_run_with_nothing_written(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "--timeout", "0.3", "--no-plots", "--out", str(out)]) == EXIT_CODES["run_failed"]
    err = capsys.readouterr().err.strip()
    # the command line names its option, `--timeout`, where the library says `timeout_s`
    assert err.count("\n") == 0 and "stopped by `--timeout` = 0.3 s" in err and "Hint:" in err
    assert list(tmp_path.iterdir()) == []
    assert main(["run", "--timeout", "-1", "--out", str(out)]) == EXIT_CODES["bad_input"]
    assert "`--timeout` must be positive" in capsys.readouterr().err


class _Overflowing(Oscillator):
    """An oscillator whose right-hand side divides by a gap 2 − |q| that is zero beyond |q| = 2."""

    def rhs(self, t, x, mode):
        gap = max(0.0, 2.0 - abs(float(x[0])))  # a Python float: 0.0 / 0.0 raises
        return np.array([x[1] / self.m, -self.k * x[0] * (gap / gap)])


def test_an_arithmetic_error_in_the_network_is_a_simulation_error():
    """Oracle: the non-finite diagnostic (the issue's ZeroDivisionError from a kernel under DOP853)."""
    net = _Overflowing(q0=1.0)
    with pytest.raises(SimulationError) as info:
        simulate(net, (0.0, 10.0), [3.0, 0.0], method="DOP853")
    msg = str(info.value)
    assert (
        "raised ZeroDivisionError (float division by zero)" in msg and "largest state entry `spring.q`" in msg
    )
    assert info.value.t == 0.0 and "implicit method" in info.value.hint


def test_an_absurd_initial_state_is_refused_before_integrating():
    """The issue's example ``simulate(net, (0, 1), [1e150, 0])`` on a 2-state oscillator ran for
    ever (LSODA shrinking its steps): now one ParameterError naming the entry, before any work."""
    from phmassage.components.linear import Mass, Spring
    from phmassage.errors import ParameterError
    from phmassage.network import NetworkBuilder
    from phmassage.simulate import simulate

    b = NetworkBuilder()
    b.add("spring", Spring(10.0, ports=("left",)))
    b.add("mass", Mass(1.0, ports=("left",)))
    b.connect("mass.left", "spring.left")
    net = b.build()
    with pytest.raises(ParameterError, match=r"`x0` entry `spring.x` = 1e\+150 is beyond 1e\+30"):
        simulate(net, (0.0, 1.0), [1e150, 0.0])
