"""Unit tests of the normal tissue laws (PHYSICS.md §4): values, clamp, power balance, errors.

Oracles: the closed forms of PHYSICS.md §4 (f, U, P on both clamp branches, dU/dt = f ḋ − P),
finite differences, and for the fast paths the reference paths: the law's kernel against the
element's methods and its array path (bitwise), the element's outputs/ẋ/P against the defaults
of the component contract built from its five members and its feed-through.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.helpers import assert_close, finite_difference_gradient

from phmassage import kernels
from phmassage.components.tissue import (
    RESTITUTION_RELATIONS,
    HuntCrossleyContact,
    HuntCrossleyParams,
    KelvinVoigtContact,
    KelvinVoigtParams,
    NormalForce,
    chi_from_restitution,
    effective_restitution,
    hunt_crossley,
    hunt_crossley_partials,
    hunt_crossley_storage,
    kelvin_voigt,
    kelvin_voigt_partials,
    kelvin_voigt_storage,
    max_penetration,
)
from phmassage.errors import ParameterError
from phmassage.kernels import entry
from phmassage.system import AbstractPHSystem, check_structure

# ----------------------------------------------------------------------------- parameters


def test_defaults_are_section_9_2():
    p = HuntCrossleyParams()
    assert (p.stiffness, p.exponent, p.damping, p.alpha) == (5e3, 1.5, 1.5e4, 3.0)
    hc = HuntCrossleyContact(p)
    assert_close(hc.force(0.01, 0.0), 5.0, rtol=1e-12)  # §9.2: f(10 mm) = 5 N
    assert_close(hc.force(0.02, 0.0), 14.142135623730951, rtol=1e-12)  # ≈ 14 N


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"stiffness": -300.0}, "stiffness"),
        ({"stiffness": 0.0}, "stiffness"),
        ({"stiffness": float("nan")}, "stiffness"),
        ({"exponent": 0.0}, "exponent"),
        ({"exponent": -1.5}, "exponent"),
        ({"damping": -1.0}, "damping"),
    ],
)
def test_hunt_crossley_params_errors(kwargs, name):
    with pytest.raises(ParameterError, match=f"`{name}`"):
        HuntCrossleyParams(**kwargs)


@pytest.mark.parametrize("e", [0.0, -0.2, 1.0 + 1e-12, 1.5, float("nan"), "x"])
def test_restitution_outside_unit_interval(e):
    with pytest.raises(ParameterError, match="`restitution`"):
        HuntCrossleyParams.from_restitution(stiffness=5e3, exponent=1.5, restitution=e, impact_velocity=0.1)
    with pytest.raises(ParameterError, match="`restitution`"):
        chi_from_restitution(e)


def test_from_restitution_other_errors():
    with pytest.raises(ParameterError, match="`relation`.*'hunt-crossley'"):
        HuntCrossleyParams.from_restitution(
            stiffness=5e3, exponent=1.5, restitution=0.7, impact_velocity=0.1, relation="hunt_crosley"
        )
    with pytest.raises(ParameterError, match="`impact_velocity`"):
        HuntCrossleyParams.from_restitution(stiffness=5e3, exponent=1.5, restitution=0.7, impact_velocity=0.0)
    with pytest.raises(ParameterError, match="`stiffness`"):
        HuntCrossleyParams.from_restitution(
            stiffness=-1.0, exponent=1.5, restitution=0.7, impact_velocity=0.1
        )
    with pytest.raises(ParameterError, match="`exponent`"):
        HuntCrossleyParams.from_restitution(stiffness=1.0, exponent=0.0, restitution=0.7, impact_velocity=0.1)
    with pytest.raises(ParameterError, match="`alpha`"):
        HuntCrossleyParams.from_alpha(stiffness=1.0, exponent=1.5, alpha=-1.0)
    with pytest.raises(ParameterError, match="`chi`"):
        effective_restitution(-0.1)


def test_from_restitution_relations():
    """Oracle: the table of PHYSICS.md §4, λ = χ k / v_in."""
    k, v, e = 5e3, 0.1, 0.7
    chis = {
        "hunt-crossley": 1.5 * (1 - e),
        "marhefka-orin": 1.5 * (1 - e),
        "lankarani-nikravesh": 0.75 * (1 - e * e),
        "gonthier": (1 - e * e) / e,
        "flores": 1.6 * (1 - e) / e,
        "exact": chi_from_restitution(e),
    }
    assert set(chis) == set(RESTITUTION_RELATIONS)
    for relation, chi in chis.items():
        p = HuntCrossleyParams.from_restitution(
            stiffness=k, exponent=1.5, restitution=e, impact_velocity=v, relation=relation
        )
        assert_close(p.damping, chi * k / v, rtol=1e-14, what=relation)
    p1 = HuntCrossleyParams.from_restitution(stiffness=k, exponent=1.5, restitution=1.0, impact_velocity=v)
    assert p1.damping == 0.0


def test_exact_inversion_round_trip():
    for chi in [1e-4, 0.01, 0.3, 1.0, 3.0, 20.0]:
        e = effective_restitution(chi)
        assert 0.0 < e < 1.0
        assert_close(chi_from_restitution(e), chi, rtol=1e-9, what=f"χ(e(χ)), χ={chi}")
    # e_eff decreases with χ, and ≈ 1 − 2χ/3 for small χ (the Hunt–Crossley relation).
    es = [effective_restitution(c) for c in np.linspace(0.0, 5.0, 30)]
    assert np.all(np.diff(es) < 0)
    assert_close(effective_restitution(1e-5), 1 - 2e-5 / 3, rtol=1e-10)


def test_max_penetration_limit():
    """Oracle: d_max → [(n+1) m v²/(2k)]^{1/(n+1)} as λ → 0 (PHYSICS.md §4)."""
    ref = (2.5 * 1.0 * 0.01 / (2 * 5e3)) ** (1 / 2.5)
    assert_close(max_penetration(1.0, 0.1, 5e3, 1.5, 0.0), ref, rtol=1e-15)
    assert_close(max_penetration(1.0, 0.1, 5e3, 1.5, 1e-6), ref, rtol=1e-6)


# ----------------------------------------------------------------------------- laws


def test_hunt_crossley_clamp_and_zero_outside():
    hc = HuntCrossleyContact(HuntCrossleyParams(stiffness=5e3, exponent=1.5, damping=1.5e4))
    assert hc.force(0.0, 1.0) == 0.0
    assert hc.force(-0.01, 1.0) == 0.0
    assert hc.stored_energy(-0.01) == 0.0
    assert hc.dissipated_power(-0.01, 1.0) == 0.0
    # clamp threshold ḋ = −k/λ = −1/3 m/s
    assert hc.force(0.01, -0.34) == 0.0 and hc.is_clamped(0.01, -0.34)
    assert hc.force(0.01, -0.33) > 0.0 and not hc.is_clamped(0.01, -0.33)
    assert_close(
        hc.dissipated_power(0.01, -0.5), 5e3 * 0.01**1.5 * 0.5, rtol=1e-14, what="clamped P = −k dⁿ ḋ"
    )


@pytest.mark.parametrize("law", ["hc", "kv"])
def test_pointwise_power_balance_of_the_law(law, rng):
    """Oracle: dU/dt = f ḋ − P (PHYSICS.md §4), with dU/dt = ∂U/∂d ḋ, both clamp branches."""
    el = (
        HuntCrossleyContact(HuntCrossleyParams(stiffness=4e3, exponent=1.7, damping=2e4))
        if law == "hc"
        else KelvinVoigtContact(KelvinVoigtParams(stiffness=1e3, damping=30.0))
    )
    n_clamped = 0
    for _ in range(400):
        d = rng.uniform(-0.005, 0.03)
        d_dot = rng.uniform(-1.0, 1.0)
        f = el.force(d, d_dot)
        p = el.dissipated_power(d, d_dot)
        dU = el.elastic_force(d) * d_dot
        assert f >= 0.0 and p >= 0.0
        assert abs(dU - (f * d_dot - p)) <= 1e-10 * max(1.0, abs(dU)), (d, d_dot)
        n_clamped += d > 0 and f == 0.0
        # gradient of U is the elastic force
        if d > 1e-4:
            g = finite_difference_gradient(lambda z: el.stored_energy(float(z[0])), np.array([d]), h=1e-7)
            assert_close(g[0], el.elastic_force(d), rtol=1e-6)
    assert n_clamped > 10  # both branches exercised


@pytest.mark.parametrize("law", ["hc", "kv"])
def test_ph_element_power_balance(law, rng):
    """Oracle: the PH element's power_balance residual dH/dt − uᵀy + P vanishes (≤ 1e-10)."""
    el = HuntCrossleyContact() if law == "hc" else KelvinVoigtContact()
    assert el.n_states == 1 and el.ports[0].name == "normal" and el.has_feedthrough
    for _ in range(200):
        x = np.array([rng.uniform(-0.01, 0.03)])
        u = np.array([rng.uniform(-1.0, 1.0)])
        b = el.power_balance(x, u)
        assert abs(b["residual"]) <= 1e-10 * max(1.0, abs(b["port"])), b
        assert b["dissipated"] >= 0.0


def test_vectorized_matches_scalar(rng):
    hc = HuntCrossleyContact()
    kv = KelvinVoigtContact()
    d = rng.uniform(-0.01, 0.03, 50)
    v = rng.uniform(-1.0, 1.0, 50)
    for el in (hc, kv):
        assert_close(el.force(d, v), [el.force(a, b) for a, b in zip(d, v)], rtol=1e-15)
        assert_close(el.stored_energy(d), [el.stored_energy(a) for a in d], rtol=1e-15)
        assert_close(el.dissipated_power(d, v), [el.dissipated_power(a, b) for a, b in zip(d, v)], rtol=1e-15)


def test_kelvin_voigt_params():
    with pytest.raises(ParameterError, match="`stiffness`"):
        KelvinVoigtParams(stiffness=-1.0)
    with pytest.raises(ParameterError, match="`damping`"):
        KelvinVoigtParams(damping=-1.0)
    p = KelvinVoigtParams(stiffness=1e3, damping=2 * 0.2 * np.sqrt(1e3 * 0.8))
    assert_close(p.damping_ratio(0.8), 0.2, rtol=1e-14)
    assert KelvinVoigtParams(stiffness=1.0, damping=10.0).restitution(1.0) == 0.0  # overdamped


def test_params_type_checked():
    with pytest.raises(ParameterError, match="`params`"):
        HuntCrossleyContact(KelvinVoigtParams())
    with pytest.raises(ParameterError, match="`params`"):
        KelvinVoigtContact(HuntCrossleyParams())


# ----------------------------------------------------------------------------- kernels and fast paths


def test_kernels_closed_forms():
    """Oracle: PHYSICS.md §4 at d = 10 mm: f = k dⁿ(1 + αḋ), P = λdⁿḋ², the clamp P = −k dⁿ ḋ;
    Kelvin–Voigt f = k d + cḋ; the storages U = k dⁿ⁺¹/(n+1), ½kd² with ∂U/∂d."""
    k, n, lam = 5e3, 1.5, 1.5e4
    d = 0.01
    f, p = hunt_crossley(d, 0.1, k, n, lam)
    assert_close([f, p], [k * d**n * (1 + 3.0 * 0.1), lam * d**n * 0.01], rtol=1e-14)
    assert hunt_crossley(d, -1.0, k, n, lam) == (0.0, k * d**n * 1.0)
    assert hunt_crossley(-d, 1.0, k, n, lam) == (0.0, 0.0)
    assert_close(hunt_crossley_storage(d, k, n), [k * d**2.5 / 2.5, k * d**n], rtol=1e-14)
    assert kelvin_voigt(d, 0.1, 1e3, 10.0) == NormalForce(11.0, 0.1)
    assert kelvin_voigt(d, -2.0, 1e3, 10.0) == (0.0, 1e3 * d * 2.0)
    assert_close(kelvin_voigt_storage(d, 1e3), [0.05, 10.0], rtol=1e-14)


@pytest.mark.parametrize("law", [HuntCrossleyContact(), KelvinVoigtContact()], ids=["hc", "kv"])
def test_kernel_is_the_element_and_the_array_path(law, rng):
    """Bitwise, on every branch (d ≤ 0, unclamped, the clamp and its edge): the kernel is the law's
    ``force``/``dissipated_power``, the PH element's ``outputs``/``dissipated_power`` and the
    array path; the storage kernel is the element's H and ∂H."""
    k = law.params.stiffness
    c = law.params.damping
    ds = np.array([-1e-3, 0.0, 1e-9, 2e-3, 8e-3])
    vs = np.array([*rng.normal(0, 0.1, 6), -k / c, -2.0 * k / c, 0.0])
    if isinstance(law, KelvinVoigtContact):
        vs = np.concatenate((vs, -k * ds[3:] / c))  # the KV clamp edge k d + c ḋ = 0
    for d in ds.tolist():
        for v in vs.tolist():
            r = law.kernel(d, v, *law.coefficients)
            assert r == law.force_and_power(d, v) == (law.force(d, v), law.dissipated_power(d, v))
            x, u = np.array([d]), np.array([v])
            assert (law.outputs(x, u)[0], law.dissipated_power(x, u)) == r
            assert r.force >= 0.0 and r.power >= 0.0
            assert law.force_and_power_partials(d, v)[:2] == r
        U, fe = law.storage_kernel(d, *law.storage_coefficients)
        assert (law.hamiltonian(np.array([d])), law.grad_hamiltonian(np.array([d]))[0]) == (U, fe)
    D, V = np.meshgrid(ds, vs)
    assert np.array_equal(law.force(D, V), [[law.force(a, b) for a, b in zip(r, s)] for r, s in zip(D, V)])
    assert np.array_equal(law.stored_energy(ds), [law.stored_energy(a) for a in ds.tolist()])


@pytest.mark.parametrize("law", [HuntCrossleyContact(), KelvinVoigtContact()], ids=["hc", "kv"])
def test_element_against_the_contract_defaults_and_its_feedthrough(law, rng):
    """The feed-through ``(0, ∂f/∂ḋ at ḋ = 0)`` against central differences of the outputs and
    the closed form (λdⁿ, c), P ⪰ 0 (check_structure); where the law is unclamped the element's
    outputs, ẋ and P equal the contract's defaults ``gᵀ∂H + Pu``, ``(J − R)∂H + gu``, ``uᵀPu``
    (1e-12 relative: the law is affine in ḋ there)."""
    assert law.has_feedthrough and "has_feedthrough" not in vars(type(law))
    base = AbstractPHSystem
    p = law.params
    for _ in range(50):
        d = float(rng.uniform(-0.005, 0.02))
        x = np.array([d])
        S, P = law.feedthrough(x)
        check_structure(law, x, name="tissue")
        kappa = (
            (p.damping * d**p.exponent if isinstance(law, HuntCrossleyContact) else p.damping)
            if d > 0
            else 0.0
        )
        assert S[0, 0] == 0.0
        assert_close(P[0, 0], kappa, rtol=1e-14)
        h = 1e-7
        num = (law.outputs(x, np.array([h]))[0] - law.outputs(x, np.array([-h]))[0]) / (2 * h)
        assert_close(P[0, 0], num, rtol=1e-6, atol=1e-9)
        u = np.array([rng.uniform(-0.1, 0.1)])
        assert_close(law.state_derivative(x, u), base.state_derivative(law, x, u), rtol=1e-15)
        if law.force(d, float(u[0])) > 0.0:  # d > 0, unclamped
            assert_close(law.outputs(x, u), base.outputs(law, x, u), rtol=1e-12)
            assert_close(law.dissipated_power(x, u), base.dissipated_power(law, x, u), rtol=1e-12)


@entry
def _all_normal_laws(d, d_dot, out):
    """Every normal-law kernel at (d, ḋ) with the §9.2 and a Kelvin–Voigt set of coefficients."""
    a, b = hunt_crossley(d, d_dot, 5e3, 1.5, 1.5e4), kelvin_voigt(d, d_dot, 1e3, 10.0)
    c, e = hunt_crossley_storage(d, 5e3, 1.5), kelvin_voigt_storage(d, 1e3)
    pa, pb = hunt_crossley_partials(d, d_dot, 5e3, 1.5, 1.5e4), kelvin_voigt_partials(d, d_dot, 1e3, 10.0)
    for i in range(2):
        out[i], out[2 + i], out[4 + i], out[6 + i] = a[i], b[i], c[i], e[i]
    for i in range(6):
        out[8 + i], out[14 + i] = pa[i], pb[i]


@pytest.mark.skipif(not kernels.numba_available(), reason="numba not installed")
def test_law_kernels_compile_and_equal_the_plain_ones(rng):
    """Oracle: the plain kernels.  Compiled into one numba kernel, every normal law (value,
    partials, storage) gives the same floats to 1e-12, clamped, unclamped and separated."""
    for d, d_dot in [(0.01, 0.1), (0.005, -5.0), (-0.001, 0.2), *rng.uniform(-0.01, 0.02, (20, 2))]:
        a, b = np.empty(20), np.empty(20)
        _all_normal_laws.py(float(d), float(d_dot), a)
        _all_normal_laws.jit(float(d), float(d_dot), b)
        assert_close(b, a, rtol=1e-12, atol=0.0, what=f"laws at d={d}, ḋ={d_dot}")
