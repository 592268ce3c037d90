"""The linear components (Mass, Spring, Damper, LinearPHSystem) against the contract's defaults.

Oracles: the textbook laws of each element (PHYSICS.md §1: ``ṗ = ΣF``, ``y = p/m``; ``ẋ = v_r − v_l``,
``y = (−kx, kx)``; ``y = c d dᵀ v``, ``P = c(v_r − v_l)²``), and for every default a component
overrides, the default built from its five members (``tests.helpers.assert_overrides_match_defaults``).
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.helpers import assert_close, assert_overrides_match_defaults, random_samples

from phmassage.components.linear import Damper, LinearPHSystem, Mass, Spring
from phmassage.errors import ParameterError
from phmassage.system import check_structure


def test_mass_spring_damper_are_declarations_only(rng):
    """Mass, Spring and Damper override no default: their laws come from the five members."""
    for comp in (Mass(2.0), Spring(100.0), Damper(3.0), Mass(1.0, ports=("a",)), Damper(2.0, ports=("a",))):
        assert assert_overrides_match_defaults(comp, random_samples(comp, rng)) == ()
        check_structure(comp, rng.standard_normal(comp.n_states))


def test_mass_law(rng):
    m = Mass(2.0, ports=("a", "b", "c"))
    for x, u, _ in random_samples(m, rng):
        assert_close(m.state_derivative(x, u), [u.sum()], rtol=1e-15, what="ṗ = ΣF")
        assert_close(m.outputs(x, u), np.full(3, x[0] / 2.0), rtol=1e-15, what="y = p/m")
        assert m.dissipated_power(x, u) == 0.0
        assert m.hamiltonian(x) == pytest.approx(x[0] ** 2 / 4.0, rel=1e-15)


def test_spring_law(rng):
    k = Spring(100.0)
    for x, u, _ in random_samples(k, rng):
        assert_close(k.state_derivative(x, u), [u[1] - u[0]], rtol=1e-15, what="ẋ = v_r − v_l")
        assert_close(k.outputs(x, u), [-100.0 * x[0], 100.0 * x[0]], rtol=1e-15, what="y = (−kx, kx)")
        assert k.power_balance(x, u)["residual"] == pytest.approx(0.0, abs=1e-12)


def test_damper_law_from_its_feedthrough(rng):
    d = Damper(3.0)
    assert d.has_feedthrough and d.n_states == 0
    for _, u, _ in random_samples(d, rng):
        dv = u[1] - u[0]
        assert_close(d.outputs(np.zeros(0), u), [-3.0 * dv, 3.0 * dv], rtol=1e-15, atol=1e-15, what="y")
        assert d.dissipated_power(np.zeros(0), u) == pytest.approx(3.0 * dv * dv, rel=1e-14)
        assert d.state_derivative_and_powers(np.zeros(0), u)[0] is None  # stateless: no ẋ


def test_linear_ph_system_overrides_equal_the_defaults(rng):
    """LinearPHSystem's precomputed (J − R)Q and gᵀQ give the defaults' values to round-off."""
    A = rng.standard_normal((4, 4))
    B = rng.standard_normal((4, 4))
    Q = B @ B.T + np.eye(4)
    C = rng.standard_normal((4, 4))
    sys = LinearPHSystem(A - A.T, C @ C.T, rng.standard_normal((4, 2)), Q)
    checked = assert_overrides_match_defaults(sys, random_samples(sys, rng, 8))
    assert set(checked) == {"outputs", "state_derivative", "dissipated_power"}
    check_structure(sys, rng.standard_normal(4))


def test_the_helper_catches_a_wrong_override(rng):
    """A LinearPHSystem whose outputs drop a term differs from the default: the helper says so."""

    class Wrong(LinearPHSystem):
        def outputs(self, x, u=None, ctx=None):
            return 0.5 * super().outputs(x, u, ctx)

    w = Wrong([[0.0, 1.0], [-1.0, 0.0]], np.zeros((2, 2)), [[0.0], [1.0]], np.eye(2))
    with pytest.raises(AssertionError, match="outputs"):
        assert_overrides_match_defaults(w, random_samples(w, rng))


@pytest.mark.parametrize("bad", [np.array([1.0, 2.0]), [2.0], np.array([2.0]), (3.0,)])
def test_the_elements_take_one_number(bad):
    """Oracle: m, k and c are scalars (docs/physics.md §1); an array was accepted and failed later
    in a network's matmul (Mass(np.array([1., 2.])) built, its rhs raised)."""
    for make, name in ((Mass, "m"), (Spring, "k"), (Damper, "c")):
        with pytest.raises(ParameterError, match=f"`{name}` must be a number"):
            make(bad)


def test_linear_ph_system_refuses_negative_state_sizes():
    """Oracle: sizes are non-negative; (3, -1) added up to n = 2 and was accepted before."""
    with pytest.raises(ParameterError, match="`state_names` entry `b` has size -1"):
        LinearPHSystem(
            [[0, 1], [-1, 0]], np.zeros((2, 2)), [[0], [1]], np.eye(2), state_names=[("a", 3), ("b", -1)]
        )
