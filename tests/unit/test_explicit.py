"""Unit tests of phmassage.dirac.explicit: reduction, port splits, resistive closure, kernel form."""

from __future__ import annotations

import numpy as np
import pytest

from phmassage.dirac.explicit import (
    ExplicitPH,
    close_resistive_ports,
    explicit_to_kernel,
    reduce_to_explicit,
)
from phmassage.dirac.kernel import KernelDirac
from phmassage.errors import DiracError, ParameterError, PortError


def _mass_dirac():
    """Mass with one force port: f_x = −ṗ, ṗ = e_b, f_b = ∂H/∂p  (F f + E e = 0)."""
    F = np.eye(2)
    E = np.array([[0.0, 1.0], [-1.0, 0.0]])
    return KernelDirac(E, F, port_dims={"x": 1, "b": 1})


def test_mass_reduces_to_unit_input():
    ph = reduce_to_explicit(_mass_dirac(), 1)
    np.testing.assert_array_equal(ph.J, [[0.0]])
    np.testing.assert_array_equal(ph.g, [[1.0]])
    np.testing.assert_array_equal(ph.S, [[0.0]])
    assert ph.inputs == (("b", "effort", 1),)
    assert ph.input_slice("b") == slice(0, 1)


def test_flow_input_of_a_mass_is_inadmissible():
    """The velocity of a mass cannot be imposed in explicit form: F̃ is singular."""
    with pytest.raises(DiracError, match="inadmissible port split"):
        reduce_to_explicit(_mass_dirac(), 1, inputs="flow")


def test_oscillator_closed_form():
    """Spring–mass on (x, p) with a force port, written in kernel form and reduced back."""
    J = np.array([[0.0, 1.0], [-1.0, 0.0]])
    g = np.array([[0.0], [1.0]])
    kf = explicit_to_kernel(J, None, g)
    ph = reduce_to_explicit(kf.dirac, kf.n_states, inputs=kf.inputs)
    np.testing.assert_allclose(ph.J, J, atol=1e-15)
    np.testing.assert_allclose(ph.g, g, atol=1e-15)
    assert np.all(ph.R == 0)


def test_flow_input_on_a_spring_gives_feedthrough_free_map():
    """A spring (state x, H = ½kx²) with its end velocity as input: ẋ = v, y = kx; as flow input
    of the boundary port the reduction must give g = 1 (u = f_b)."""
    # Variables f = (f_x, f_b), e = (e_x, e_b); relations: −ẋ = f_x, ẋ = f_b ⇒ f_x + f_b = 0;
    # e_b = e_x (the force at the end is the spring force) ⇒ e_b − e_x = 0.
    F = np.array([[1.0, 1.0], [0.0, 0.0]])
    E = np.array([[0.0, 0.0], [-1.0, 1.0]])
    d = KernelDirac(E, F, port_dims={"x": 1, "end": 1})
    ph = reduce_to_explicit(d, 1, inputs={"end": "flow"})
    np.testing.assert_allclose(ph.g, [[1.0]])
    with pytest.raises(DiracError, match="inadmissible"):
        reduce_to_explicit(d, 1, inputs={"end": "effort"})


def test_resistive_closure_gives_R():
    kf = explicit_to_kernel(np.zeros((2, 2)), np.diag([0.5, 2.0]), np.eye(2))
    assert kf.resistive["resistive"].shape == (2, 2)
    ph = reduce_to_explicit(kf.dirac, 2, inputs=kf.inputs, resistive=kf.resistive)
    np.testing.assert_allclose(ph.R, np.diag([0.5, 2.0]), atol=1e-15)
    assert ph.inputs == (("input", "effort", 2),)


def test_resistor_on_an_open_port_is_feedthrough_P():
    """A pure feedthrough port pair: y = S u; closing one side with a resistor leaves P ⪰ 0."""
    S = np.array([[0.0, 1.0], [-1.0, 0.0]])
    ph = ExplicitPH(
        np.zeros((0, 0)),
        np.zeros((0, 0)),
        np.zeros((0, 2)),
        S,
        np.zeros((2, 2)),
        np.zeros((0, 2)),
        (("a", "effort", 1), ("r", "effort", 1)),
    )
    closed = close_resistive_ports(ph, {"r": 3.0})
    # y_r = −u_a, u_r = −3 y_r = 3 u_a, y_a = u_r = 3 u_a: a resistor seen through a gyrator.
    np.testing.assert_allclose(closed.P, [[3.0]])
    np.testing.assert_allclose(closed.S, [[0.0]])


def test_resistor_coupling_state_and_port_gives_cross_term():
    """Mass p dragged through a damper c by an imposed velocity v: ṗ = c(v − p/m).

    Oracle: the hand-written law; and the dissipation matrix [[R, G_c], [G_cᵀ, P]] is c·[[1, −1], [−1, 1]].
    """
    c = 2.0
    # lossless core: ṗ = u_r, y_r = ∂H/∂p − v (damper velocity), y_v = u_r: g = (1, 0), S = [[0, −1], [1, 0]]
    ph = ExplicitPH(
        np.zeros((1, 1)),
        np.zeros((1, 1)),
        np.array([[1.0, 0.0]]),
        np.array([[0.0, -1.0], [1.0, 0.0]]),
        np.zeros((2, 2)),
        np.zeros((1, 2)),
        (("r", "effort", 1), ("v", "effort", 1)),
    )
    closed = close_resistive_ports(ph, {"r": c})
    e, v = 0.7, 0.2
    np.testing.assert_allclose(closed.state_derivative(np.array([e]), np.array([v])), [c * (v - e)])
    np.testing.assert_allclose(closed.dissipation_matrix(), c * np.array([[1.0, -1.0], [-1.0, 1.0]]))


@pytest.mark.parametrize(
    ("call", "err", "match"),
    [
        (lambda d: reduce_to_explicit("d", 1), ParameterError, "`dirac`"),
        (lambda d: reduce_to_explicit(d, 3), ParameterError, "`n_states`"),
        (lambda d: reduce_to_explicit(d, 1, {"nope": "flow"}), PortError, "`nope`"),
        (lambda d: reduce_to_explicit(d, 1, ["torque"]), ParameterError, "'effort' or 'flow'"),
        (lambda d: reduce_to_explicit(d, 1, ["flow", "flow"]), PortError, "one entry per boundary port"),
        (lambda d: reduce_to_explicit(d, 1, resistive={"b": -1.0}), ParameterError, "non-negative"),
        (lambda d: reduce_to_explicit(d, 1, resistive={"q": 1.0}), PortError, "unknown input port `q`"),
    ],
)
def test_errors(call, err, match):
    with pytest.raises(err, match=match):
        call(_mass_dirac())


def test_n_states_must_not_split_a_port():
    d = KernelDirac(np.zeros((2, 2)), np.eye(2))  # one port "0" of dim 2
    with pytest.raises(ParameterError, match="splits port"):
        reduce_to_explicit(d, 1)


def test_explicit_to_kernel_validates():
    with pytest.raises(ParameterError, match="skew"):
        explicit_to_kernel(np.eye(2), None, np.zeros((2, 1)))
    with pytest.raises(ParameterError, match="`R`"):
        explicit_to_kernel(np.zeros((2, 2)), -np.eye(2), np.zeros((2, 1)))
    with pytest.raises(ParameterError, match="`mix`"):
        explicit_to_kernel(np.zeros((1, 1)), None, np.zeros((1, 1)), mix=np.zeros((2, 2)))
