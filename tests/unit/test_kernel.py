"""Unit tests of phmassage.dirac.kernel: checks, messages, membership, image basis, composition."""

from __future__ import annotations

import numpy as np
import pytest

from phmassage.dirac.kernel import KernelDirac, compose, default_tolerance, join
from phmassage.errors import DiracError, ParameterError, PortError

# The junction f_a = f_b, e_a = -e_b of two 1-D ports.
F_J = np.array([[1.0, -1.0], [0.0, 0.0]])
E_J = np.array([[0.0, 0.0], [1.0, 1.0]])


def test_junction_is_dirac_and_contains_its_pairs():
    d = KernelDirac(E_J, F_J, port_dims={"a": 1, "b": 1})
    assert d.n == 2 and d.ports == {"a": 1, "b": 1}
    assert d.contains([2.0, -2.0], [0.5, 0.5])
    assert not d.contains([2.0, 2.0], [0.5, 0.5])
    assert d.power_residual([2.0, -2.0], [0.5, 0.5]) == 0.0
    assert d.slice("b") == slice(1, 2)


def test_violation_message_says_by_how_much():
    E = E_J.copy()
    E[1, 1] = 1.0 + 3.2e-3  # e_a + (1 + δ) e_b = 0 : not power conserving
    with pytest.raises(DiracError, match=r"max \|EFᵀ \+ FEᵀ\| = 3\.2e-03 \(tolerance 1e-10\)"):
        KernelDirac(E, F_J, tol=1e-10)


def test_rank_deficiency_is_refused():
    with pytest.raises(DiracError, match=r"rank \[F\|E\] = 1, expected 2"):
        KernelDirac(np.zeros((2, 2)), F_J)


def test_default_tolerance_scales_with_matrices():
    """Scaling E and F by 1e6 must not turn rounding into a violation (tolerance is relative)."""
    rng = np.random.default_rng(1)
    A = rng.normal(size=(5, 5))
    K = A - A.T
    d = KernelDirac(1e6 * K, 1e6 * np.eye(5))
    assert d.tol == pytest.approx(default_tolerance(1e6 * K, 1e6 * np.eye(5)))
    assert d.tol > 1e-3  # 16 n eps ‖E‖‖F‖ with norms ~1e6·√5 and ~1e6·(5..10)


def test_more_rows_than_n_is_allowed():
    E = np.vstack([E_J, E_J])
    F = np.vstack([F_J, F_J])
    d = KernelDirac(E, F)
    Er, Fr = d.kernel_rows()
    assert Er.shape == (2, 2)
    KernelDirac(Er, Fr)


@pytest.mark.parametrize(
    ("kwargs", "err", "match"),
    [
        ({"E": np.zeros((2, 3)), "F": np.zeros((2, 2))}, ParameterError, "same shape"),
        ({"E": E_J, "F": F_J, "port_dims": (1, 2)}, ParameterError, "add up"),
        ({"E": E_J, "F": F_J, "port_dims": {"a": 0, "b": 2}}, ParameterError, "`port_dims` entry `a`"),
        ({"E": E_J, "F": F_J, "tol": -1.0}, ParameterError, "`tol`"),
        ({"E": [["x", 1], [1, 1]], "F": F_J}, ParameterError, "`E`"),
    ],
)
def test_bad_arguments(kwargs, err, match):
    with pytest.raises(err, match=match):
        KernelDirac(kwargs.pop("E"), kwargs.pop("F"), **kwargs)


def test_unknown_port_slice():
    d = KernelDirac(E_J, F_J, port_dims=(1, 1))
    assert list(d.ports) == ["0", "1"]
    with pytest.raises(PortError, match="unknown port `c`"):
        d.slice("c")


def test_image_basis_spans_and_is_lossless(rng):
    A = rng.normal(size=(4, 4))
    M = rng.normal(size=(4, 4))  # another kernel representation of {f = -(A - Aᵀ) e}
    d = KernelDirac(M @ (A - A.T), M)
    fb, eb = d.image_basis()
    assert fb.shape == eb.shape == (4, 4)
    np.testing.assert_allclose(d.F @ fb + d.E @ eb, 0.0, atol=1e-12)
    # ⟨e, f⟩ vanishes on D: eᵀf is a skew bilinear form on the basis
    np.testing.assert_allclose(eb.T @ fb + fb.T @ eb, 0.0, atol=1e-12)


def test_compose_two_junctions_is_a_junction():
    """Oracle: with the pairing f₁ = f₂, e₁ = −e₂ of docs/conventions.md, x and y see
    f_x = f_s1 = f_s2 = f_y and e_x = −e_s1 = e_s2 = −e_y: the junction itself."""
    a = KernelDirac(E_J, F_J, port_dims={"x": 1, "s": 1})
    b = KernelDirac(E_J, F_J, port_dims={"s": 1, "y": 1})
    c = compose(a, b, ["s"])
    assert list(c.ports) == ["x", "y"]
    assert c.contains([1.0, -1.0], [2.0, 2.0])
    assert not c.contains([1.0, 1.0], [2.0, -2.0])


def _lever(n):
    """``f₁ = n f₀``, ``e₀ = −n e₁`` (the transformer of docs/conventions.md)."""
    return KernelDirac([[1.0, n], [0.0, 0.0]], [[0.0, 0.0], [-n, 1.0]], port_dims={"in": 1, "out": 1})


def test_lever_and_gear_compose_to_plus_three():
    """Oracle: a lever of 2 followed by a gear of 1.5 is a transformer of ratio +3 (the worked
    example of docs/conventions.md); the former pairing f₁ = −f₂, e₁ = e₂ gave −3."""
    c = compose(_lever(2.0), _lever(1.5), [("out", "in")])
    assert list(c.ports) == ["in", "out"]
    assert c.contains([-3.0, 1.0], [1.0, 3.0])
    assert not c.contains([3.0, 1.0], [1.0, -3.0])
    j = join({"lever": _lever(2.0), "gear": _lever(1.5)}, [("lever.out", "gear.in")])
    assert list(j.ports) == ["lever.in", "gear.out"]
    assert j.contains([-3.0, 1.0], [1.0, 3.0])


def test_join_errors():
    a = _lever(2.0)
    with pytest.raises(PortError, match="unknown port `a.nope`"):
        join({"a": a}, [("a.in", "a.nope")])
    with pytest.raises(PortError, match="bonded twice"):
        join({"a": a, "b": a}, [("a.out", "b.in"), ("a.out", "b.out")])
    wide = KernelDirac(np.zeros((3, 3)), np.eye(3), port_dims={"s": 2, "y": 1})
    with pytest.raises(PortError, match="dimensions differ"):
        join({"a": a, "w": wide}, [("a.out", "w.s")])
    with pytest.raises(ParameterError, match="structure `w` must be a KernelDirac"):
        join({"w": "x"}, [])


def test_compose_pairs_and_name_clashes():
    a = KernelDirac(E_J, F_J, port_dims={"x": 1, "s": 1})
    b = KernelDirac(E_J, F_J, port_dims={"t": 1, "x": 1})
    c = compose(a, b, [("s", "t")])
    assert list(c.ports) == ["d1.x", "d2.x"]


def test_compose_errors():
    a = KernelDirac(E_J, F_J, port_dims={"x": 1, "s": 1})
    with pytest.raises(PortError, match="not a port of `d2`"):
        compose(a, a, [("s", "nope")])
    wide = KernelDirac(np.zeros((3, 3)), np.eye(3), port_dims={"s": 2, "y": 1})
    with pytest.raises(PortError, match="dimensions differ"):
        compose(a, wide, ["s"])
    with pytest.raises(ParameterError, match="KernelDirac"):
        compose(a, "b", ["s"])
