"""Property tests of phmassage.dirac (hypothesis, bounded sizes; seeds drawn by hypothesis).

Identities for any input: explicit → kernel → explicit is the identity on (J, R, g); compositions
of Dirac structures are Dirac; members of a Dirac structure carry zero power; every mode of the
corrected contact structure is Dirac and the paper's printed one is not for s = 0.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from phmassage.dirac.explicit import explicit_to_kernel, reduce_to_explicit
from phmassage.dirac.kernel import KernelDirac, compose
from phmassage.dirac.switched import contact_dirac, paper_contact_dirac
from phmassage.errors import DiracError
from phmassage.testing import assert_dirac

seeds = st.integers(0, 2**32 - 1)
P = np.eye(6)[[0, 1, 2, 5]]


def well_conditioned(rng, n):
    """Q1 diag(σ) Q2 with σ in [0.5, 2]: an invertible mixing matrix with cond ≤ 4."""
    Q1, _ = np.linalg.qr(rng.normal(size=(n, n)))
    Q2, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return Q1 @ np.diag(rng.uniform(0.5, 2.0, n)) @ Q2


def random_dirac(rng, dims):
    """A random Dirac structure on ports of `dims`: graph of a skew K, some columns of E and F
    swapped (swapping keeps EFᵀ + FEᵀ = 0 and covers F singular), premultiplied by a random mix."""
    n = sum(dims)
    A = rng.normal(size=(n, n))
    E, F = A - A.T, np.eye(n)
    swap = rng.random(n) < 0.4
    E[:, swap], F[:, swap] = F[:, swap].copy(), E[:, swap].copy()
    M = well_conditioned(rng, n)
    return KernelDirac(M @ E, M @ F, port_dims={f"p{i}": d for i, d in enumerate(dims)})


@given(seed=seeds, n=st.integers(1, 6), m=st.integers(0, 3), lossless=st.booleans())
def test_explicit_kernel_round_trip(seed, n, m, lossless):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    J = A - A.T
    B = rng.normal(size=(n, rng.integers(1, n + 1)))
    R = np.zeros((n, n)) if lossless else B @ B.T  # PSD, possibly singular
    g = rng.normal(size=(n, m))
    N = n + (0 if lossless else n) + m
    kf = explicit_to_kernel(J, R, g, mix=well_conditioned(rng, N))
    ph = reduce_to_explicit(kf.dirac, kf.n_states, inputs=kf.inputs, resistive=kf.resistive)
    scale = 1.0 + max(np.abs(J).max(), np.abs(R).max(), np.abs(g).max(initial=0.0))
    tol = 1e-11 * scale**2  # solve with a cond ≤ 4 mix and a resistive closure: rounding only
    np.testing.assert_allclose(ph.J, J, atol=tol)
    np.testing.assert_allclose(ph.R, R, atol=tol)
    np.testing.assert_allclose(ph.g, g, atol=tol)
    np.testing.assert_allclose(ph.S, 0.0, atol=tol)
    np.testing.assert_allclose(ph.P, 0.0, atol=tol)
    np.testing.assert_allclose(ph.cross, 0.0, atol=tol)


@given(seed=seeds, d1=st.lists(st.integers(1, 3), min_size=1, max_size=3), k=st.integers(1, 3))
def test_members_have_zero_power(seed, d1, k):
    rng = np.random.default_rng(seed)
    d = random_dirac(rng, d1)
    fb, eb = d.image_basis()
    for _ in range(k):
        c = rng.normal(size=d.n)
        f, e = fb @ c, eb @ c
        assert d.contains(e, f)
        assert abs(d.power_residual(e, f)) <= 1e-12 * (f @ f + e @ e)
    assert_dirac(d, n_samples=k, seed=seed)  # the same, on members drawn from the kernel of [F|E]


@given(
    seed=seeds,
    a=st.lists(st.integers(1, 3), min_size=0, max_size=2),
    shared=st.lists(st.integers(1, 3), min_size=1, max_size=2),
    b=st.lists(st.integers(1, 3), min_size=0, max_size=2),
)
def test_composition_is_dirac(seed, a, shared, b):
    rng = np.random.default_rng(seed)
    d1 = random_dirac(rng, shared + a)
    d2 = random_dirac(rng, b + shared)
    pairs = [(f"p{i}", f"p{len(b) + i}") for i in range(len(shared))]
    c = compose(d1, d2, pairs)  # the constructor checks EFᵀ + FEᵀ = 0 and the rank
    assert c.n == sum(a) + sum(b)
    S = c.E @ c.F.T + c.F @ c.E.T
    assert np.abs(S).max(initial=0.0) <= c.tol
    if c.n:
        # Elimination can cancel: the rows of [F|E] of c may be much smaller than those of d1, d2, and
        # the rounding (relative to d1, d2) is amplified by their ratio to σ_min of c's rows.
        norm_in = np.linalg.norm(np.hstack([d1.F, d1.E])) + np.linalg.norm(np.hstack([d2.F, d2.E]))
        sigma = np.linalg.svd(np.hstack([c.F, c.E]), compute_uv=False)[c.n - 1]
        fb, eb = c.image_basis()
        np.testing.assert_allclose(eb.T @ fb + fb.T @ eb, 0.0, atol=1e-13 * norm_in / sigma)


def _random_G(rng):
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    Q *= np.sign(np.linalg.det(Q))
    p = rng.normal(size=3)
    hat = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
    return P @ np.block([[Q, hat @ Q], [np.zeros((3, 3)), Q]]), np.block(
        [[Q, hat @ Q], [np.zeros((3, 3)), Q]]
    )


@given(seed=seeds, s=st.one_of(st.sampled_from([0.0, 1.0]), st.floats(-3.0, 3.0)))
def test_contact_structure_is_dirac_in_every_mode(seed, s):
    rng = np.random.default_rng(seed)
    G, _ = _random_G(rng)
    d = contact_dirac(s, G)
    assert np.linalg.matrix_rank(np.hstack([d.F, d.E])) == 20
    # V_head = V_hum ⇒ V_stor = V_diss = 0
    V = rng.normal(size=6)
    rows = d.F[12:]
    V_sd = np.linalg.solve(rows[:, 12:], -(rows[:, :6] + rows[:, 6:12]) @ V)
    np.testing.assert_allclose(V_sd, 0.0, atol=1e-12 * (1 + np.abs(G).max()) * np.abs(V).max())
    assert_dirac(d, seed=seed)  # EFᵀ + FEᵀ = 0, rank [F|E] = 20, members carry no power


@given(seed=seeds)
def test_paper_structure_fails_in_contact(seed):
    rng = np.random.default_rng(seed)
    _, Ad_a = _random_G(rng)
    _, Ad_c = _random_G(rng)
    E, F = paper_contact_dirac(0.0, Ad_a, Ad_c)
    try:
        KernelDirac(E, F)
    except DiracError as exc:
        assert "max |EFᵀ + FEᵀ|" in str(exc)
    else:  # pragma: no cover - the property under test
        raise AssertionError("the paper's printed contact structure was accepted for s = 0")
