"""Unit tests of phmassage.dirac.switched: the contact Dirac structure (PHYSICS.md §7), the paper's
printed one (erratum 10), SwitchedDirac and ContactJunction."""

from __future__ import annotations

import numpy as np
import pytest

from phmassage.dirac import explicit
from phmassage.dirac.kernel import KernelDirac
from phmassage.dirac.switched import (
    ContactJunction,
    SwitchedDirac,
    contact_dirac,
    paper_contact_dirac,
)
from phmassage.errors import DiracError, ParameterError

P = np.eye(6)[[0, 1, 2, 5]]


def _adjoint(R, p):
    hat = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
    return np.block([[R, hat @ R], [np.zeros((3, 3)), R]])


def _random_G(rng):
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    Q *= np.sign(np.linalg.det(Q))
    return P @ _adjoint(Q, rng.normal(size=3))


def _members(d, rng, k=5):
    fb, eb = d.image_basis()
    c = rng.normal(size=(d.n, k))
    return fb @ c, eb @ c  # columns are (f, e) pairs


@pytest.mark.parametrize("s", [0.0, 1.0, 0.37, -2.0])
def test_corrected_structure_is_dirac(s, rng):
    G = _random_G(rng)
    d = contact_dirac(s, G)
    assert np.max(np.abs(d.E @ d.F.T + d.F @ d.E.T)) <= d.tol
    assert np.linalg.matrix_rank(np.hstack([d.F, d.E])) == 20
    f, e = _members(d, rng)
    np.testing.assert_allclose(np.sum(e * f, axis=0), 0.0, atol=1e-12)


def test_explicit_relations_in_contact(rng):
    """Oracle: the explicit relations of PHYSICS.md §7 satisfy E e + F f = 0."""
    G = _random_G(rng)
    for s in (0.0, 1.0):
        d = contact_dirac(s, G)
        V_hum, V_head, w_s, w_d = (
            rng.normal(size=6),
            rng.normal(size=6),
            rng.normal(size=4),
            rng.normal(size=4),
        )
        xi = (1 - s) * G @ (V_head - V_hum)
        wc = w_s + w_d
        e = np.concatenate([(1 - s) * G.T @ wc, -(1 - s) * G.T @ wc, w_s, w_d])
        f = np.concatenate([V_hum, V_head, xi, xi])
        assert d.contains(e, f)
        assert abs(d.power_residual(e, f)) < 1e-12 * (1 + np.abs(e).max() * np.abs(f).max())


def test_no_relative_motion_means_no_storage_flow(rng):
    """V_head = V_hum ⇒ V_stor = 0 (the paper's printed F would give a sum of twists)."""
    G = _random_G(rng)
    d = contact_dirac(0.0, G)
    V = rng.normal(size=6)
    # solve for V_stor, V_diss given V_hum = V_head = V (rows 12..19 only involve flows)
    rows = d.F[12:]
    rhs = -(rows[:, :6] @ V + rows[:, 6:12] @ V)
    V_sd = np.linalg.solve(rows[:, 12:], rhs)
    np.testing.assert_allclose(V_sd, 0.0, atol=1e-14)


@pytest.mark.parametrize("same", [True, False])
def test_paper_structure_is_rejected_for_contact(same, rng):
    """Erratum 10: the printed E, F fail EFᵀ + FEᵀ = 0 for s = 0 for any adjoints."""
    Ad_a = _adjoint(np.eye(3), rng.normal(size=3))
    Ad_c = Ad_a if same else _adjoint(np.eye(3), rng.normal(size=3))
    E, F = paper_contact_dirac(0.0, Ad_a, Ad_c)
    assert np.linalg.matrix_rank(np.hstack([F, E])) == 20  # rank holds: it cannot prove power continuity
    with pytest.raises(DiracError, match=r"max \|EFᵀ \+ FEᵀ\| = "):
        KernelDirac(E, F)
    # its flow rows sum the twists: V_stor = (s − 1) P Ad_a (V_hum + V_head) ≠ 0 without relative motion
    V = rng.normal(size=6)
    V_stor = np.linalg.solve(F[12:16, 12:16], -(F[12:16, :6] @ V + F[12:16, 6:12] @ V))
    assert np.linalg.norm(V_stor) > 0.1


def test_paper_structure_separated_is_trivially_dirac():
    E, F = paper_contact_dirac(1.0, np.eye(6), np.eye(6))
    KernelDirac(E, F)


def test_contact_dirac_validates():
    with pytest.raises(ParameterError, match="`G`"):
        contact_dirac(0.0, np.zeros((6, 4)))
    with pytest.raises(ParameterError, match="`s`"):
        contact_dirac(float("nan"), P)


def test_switched_dirac_checks_modes():
    sd = SwitchedDirac([contact_dirac(1.0, P), contact_dirac(0.0, P)])
    assert sd.modes == ("0", "1") and len(sd) == 2
    assert sd[1] is sd["1"]
    with pytest.raises(ParameterError, match="unknown mode"):
        sd["x"]
    with pytest.raises(ParameterError, match="out of range"):
        sd[2]
    with pytest.raises(ParameterError, match="KernelDirac"):
        SwitchedDirac({"a": np.eye(2)})
    with pytest.raises(ParameterError, match="at least one"):
        SwitchedDirac([])
    other = KernelDirac(np.zeros((2, 2)), np.eye(2))
    with pytest.raises(DiracError, match="same ports"):
        SwitchedDirac([contact_dirac(1.0, P), other])


def test_contact_junction_matches_structure_and_conserves_power(rng):
    junction = ContactJunction()
    assert junction.modes == ("separated", "contact")
    G = _random_G(rng)
    for mode, s in enumerate((1.0, 0.0)):
        V_hum, V_head, w_s, w_d = (
            rng.normal(size=6),
            rng.normal(size=6),
            rng.normal(size=4),
            rng.normal(size=4),
        )
        W_hum, W_head, xi = junction.apply(mode, G, V_hum, V_head, w_s + w_d)
        np.testing.assert_allclose(W_hum, (1 - s) * G.T @ (w_s + w_d), atol=1e-14)
        np.testing.assert_allclose(W_head, -(1 - s) * G.T @ (w_s + w_d), atol=1e-14)
        np.testing.assert_allclose(xi, (1 - s) * G @ (V_head - V_hum), atol=1e-14)
        e = np.concatenate([W_hum, W_head, w_s, w_d])
        f = np.concatenate([V_hum, V_head, xi, xi])
        assert junction.dirac(mode, G).contains(e, f)
        power = W_hum @ V_hum + W_head @ V_head + w_s @ xi + w_d @ xi
        assert abs(power) < 1e-12 * (1 + np.abs(e).max() * np.abs(f).max())
        _, _, xi0 = junction.apply(mode, G, V_hum, V_hum, w_s)
        np.testing.assert_array_equal(xi0, 0.0)


def test_contact_junction_reduces_once(monkeypatch, rng):
    """The reduction runs at construction (once per mode), never in apply()."""
    calls = []
    original = explicit.reduce_to_explicit

    def counting(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(explicit, "reduce_to_explicit", counting)
    junction = ContactJunction()
    assert len(calls) == 2
    G = _random_G(rng)
    for _ in range(100):
        junction.apply(1, G, rng.normal(size=6), rng.normal(size=6), rng.normal(size=4))
    assert len(calls) == 2
    assert len(junction.maps) == 2


def test_contact_junction_validates():
    with pytest.raises(ParameterError, match="same non-zero length"):
        ContactJunction(modes=("a",), s_values=(1.0, 0.0))
