"""The optional 6-DOF human body (PHYSICS.md §2, §9.3; issue 5): translation + rotation, exact PH form."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from phmassage.components.human import AbstractHumanBody, HumanBody, HumanBody6, HumanParams, human_body
from phmassage.errors import ParameterError
from phmassage.lie import exp3

INERTIA = np.array([[0.9, 0.05, -0.02], [0.05, 1.3, 0.08], [-0.02, 0.08, 0.7]])


def _body(**changes) -> HumanBody6:
    fields = {"rotational_inertia": INERTIA, "rotational_stiffness": [150.0, 250.0, 200.0], **changes}
    return HumanBody6(HumanParams.lying(**fields))


def _random_state(body, rng, psi_scale=0.8):
    x = body.default_state()
    x[0:3] += rng.normal(scale=0.02, size=3)
    x[3:6] = rng.normal(scale=psi_scale / np.sqrt(3), size=3)
    x[6:9] = rng.normal(scale=3.0, size=3)
    x[9:12] = rng.normal(scale=2.0, size=3)
    return x


def test_default_3dof_unchanged():
    body = HumanBody(HumanParams.lying())
    assert type(body) is HumanBody and body.n_states == 6
    assert HumanParams.lying() == HumanParams.lying()
    assert HumanParams.lying() != HumanParams.lying(rotational_inertia=1.0)


def test_factory_picks_the_class_and_the_classes_refuse_the_other_params():
    """``human_body`` picks HumanBody6 exactly when `rotational_inertia` is set; the two final
    classes are siblings (neither is the other's subclass) and refuse the other's parameters."""
    p3, p6 = HumanParams.lying(), HumanParams.lying(rotational_inertia=INERTIA)
    assert type(human_body(p3)) is HumanBody and type(human_body(p6)) is HumanBody6
    assert not issubclass(HumanBody6, HumanBody) and not issubclass(HumanBody, HumanBody6)
    assert issubclass(HumanBody, AbstractHumanBody) and issubclass(HumanBody6, AbstractHumanBody)
    with pytest.raises(ParameterError, match=r"`rotational_inertia`.*`human_body\(params\)`"):
        HumanBody(p6)
    with pytest.raises(ParameterError, match="HumanBody6 needs `rotational_inertia`"):
        HumanBody6(p3)
    with pytest.raises(ParameterError, match="`params` must be a HumanParams"):
        human_body({"mass": 30.0})
    assert repr(human_body(p6)).startswith("HumanBody6(mass=30.0 kg")


def test_grad_hamiltonian_matches_finite_differences():
    body = _body()
    rng = np.random.default_rng(1)
    for _ in range(5):
        x = _random_state(body, rng)
        g = body.grad_hamiltonian(x)
        fd = np.empty(12)
        for i in range(12):
            h = 1e-6 * max(1.0, abs(x[i]))
            e = np.zeros(12)
            e[i] = h
            fd[i] = (body.hamiltonian(x + e) - body.hamiltonian(x - e)) / (2 * h)
        np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-6 * np.abs(g).max())


def test_state_derivative_matches_structure():
    body = _body()
    rng = np.random.default_rng(2)
    for _ in range(5):
        x = _random_state(body, rng)
        u = rng.normal(scale=20.0, size=6)
        J, R, g = body.structure(x)
        assert np.abs(J + J.T).max() == 0.0
        assert np.allclose(R, R.T) and np.linalg.eigvalsh(R).min() >= 0.0
        ref = (J - R) @ body.grad_hamiltonian(x) + g @ u
        np.testing.assert_allclose(body.state_derivative(x, u), ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(body.outputs(x), g.T @ body.grad_hamiltonian(x), rtol=1e-12, atol=1e-12)
        e = body.grad_hamiltonian(x)
        assert body.dissipated_power(x, u) == pytest.approx(float(e @ R @ e), rel=1e-12)


def test_output_twist_and_pose():
    body = _body()
    x = _random_state(body, np.random.default_rng(3))
    R = body.params.support_pose[:3, :3] @ exp3(x[3:6])
    T = body.surface_pose(x)
    np.testing.assert_allclose(T[:3, :3], R, atol=1e-14)
    np.testing.assert_allclose(T[:3, 3], x[:3])
    np.testing.assert_allclose(body.signals(x)["surface_pose"], T.reshape(16))
    V = body.outputs(x)
    np.testing.assert_allclose(V[:3], x[6:9] / body.params.mass)
    np.testing.assert_allclose(V[3:], R @ np.linalg.solve(INERTIA, x[9:12]), rtol=1e-12)
    # ψ̇ reproduces Ṙ = R ω̂_b (finite difference along the flow)
    xd = body.state_derivative(x, np.zeros(6))
    h = 1e-6
    Rd = (body.rotation(x + h * xd) - body.rotation(x - h * xd)) / (2 * h)
    w_b = np.linalg.solve(INERTIA, x[9:12])
    from phmassage.lie import hat3

    np.testing.assert_allclose(Rd, R @ hat3(w_b), atol=1e-7)


def test_pointwise_power_balance():
    body = _body()
    rng = np.random.default_rng(4)
    worst = 0.0
    for _ in range(20):
        x = _random_state(body, rng)
        u = rng.normal(scale=30.0, size=6)
        pb = body.power_balance(x, u)
        scale = max(abs(pb["dH_dt"]), abs(pb["port"]), abs(pb["dissipated"]))
        worst = max(worst, abs(pb["residual"]) / scale)
    print(f"power balance: worst relative residual {worst:.2e}")
    assert worst <= 1e-10, worst


def _integrate(body, x0, T=2.0):
    return solve_ivp(
        lambda t, x: body.state_derivative(x, np.zeros(6)),
        (0.0, T),
        x0,
        method="DOP853",
        rtol=1e-11,
        atol=1e-12,
        dense_output=False,
        t_eval=np.linspace(0.0, T, 401),
    )


def test_energy_conserved_without_damping():
    body = _body(damping=np.zeros(3), rotational_damping=np.zeros(3))
    x0 = body.default_state()
    x0[0:3] += (0.01, -0.005, 0.003)
    x0[9:12] = INERTIA @ np.array([4.0, -5.0, 3.0])  # ω_b ≈ 7 rad/s
    sol = _integrate(body, x0)
    assert sol.success
    H = np.array([body.hamiltonian(x) for x in sol.y.T])
    psi = np.linalg.norm(sol.y[3:6], axis=0)
    assert 0.35 < psi.max() < 1.0, psi.max()  # the body really rotates
    drift = np.abs(H - H[0]).max() / H[0]
    print(f"energy drift {drift:.2e}, max |psi| {psi.max():.3f} rad")
    assert drift <= 1e-9, drift


def test_free_rotation_conserves_world_angular_momentum():
    body = _body(damping=np.zeros(3), rotational_stiffness=0.0, rotational_damping=0.0)
    x0 = body.default_state()
    x0[9:12] = INERTIA @ np.array([0.6, -0.3, 0.9])  # |ψ| stays well below π over 2 s
    sol = _integrate(body, x0)
    assert sol.success
    Lw = np.array([body.rotation(x) @ x[9:12] for x in sol.y.T])
    assert np.linalg.norm(sol.y[3:6, -1]) > 0.5
    dev = np.abs(Lw - Lw[0]).max() / np.linalg.norm(Lw[0])
    print(f"world angular momentum drift {dev:.2e}")
    assert dev <= 1e-9
    # the body angular momentum itself precesses (non-trivial Euler dynamics)
    assert np.abs(sol.y[9:12, -1] - x0[9:12]).max() > 1e-3


def test_rotational_damping_default_and_dissipation():
    p = HumanParams.lying(rotational_inertia=[1.0, 2.0, 0.5], rotational_stiffness=200.0)
    assert p.rotational_damping is None
    np.testing.assert_allclose(p.rotational_damping_value, 0.6 * np.sqrt(200.0 * np.array([1.0, 2.0, 0.5])))
    body = HumanBody6(p)
    x = body.default_state()
    x[9:12] = (1.0, 0.0, 0.0)
    assert body.dissipated_power(x) == pytest.approx(0.6 * np.sqrt(200.0) * 1.0)


@pytest.mark.parametrize(
    "bad",
    [
        np.diag([1.0, -1.0, 1.0]),
        np.array([[1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
        0.0,
        np.eye(2),
        "x",
    ],
)
def test_invalid_rotational_inertia(bad):
    with pytest.raises(ParameterError, match="rotational_inertia"):
        HumanParams.lying(rotational_inertia=bad)


def test_invalid_rotational_support():
    with pytest.raises(ParameterError, match="rotational_stiffness"):
        HumanParams.lying(rotational_inertia=1.0, rotational_stiffness=-1.0)
    with pytest.raises(ParameterError, match="rotational_damping"):
        HumanParams.lying(rotational_inertia=1.0, rotational_damping=[1.0, -2.0, 0.0])


@pytest.mark.slow
def test_lying_scenario_with_6dof_human():
    """The lying pressing network (arm, controller A, 6-DOF human, ContactInterface) via overrides,
    massage site off the surface-frame origin so the contact wrench has a moment: the ledger closes."""
    from phmassage.simulate.solve import simulate
    from phmassage.tasks.scenarios import build_scenario

    overrides = [("human.rotational_inertia", INERTIA), ("site.offset_x", 0.05), ("site.offset_y", 0.03)]
    sc = build_scenario("lying", "pressing", duration=0.5, overrides=overrides)
    net = sc.network
    assert isinstance(net.components["human"], HumanBody6)
    res = simulate(
        net, sc.t_span, sc.x0, mode0=net.initial_mode(sc.x0, 0.0), rtol=1e-8, atol=1e-10, max_step=0.01
    )
    assert res.success, res.message
    assert [e.guard for e in res.events] == ["contact.make"]
    psi = float(np.abs(res.state("human.psi")).max())
    print(f"ledger residual_rel {res.ledger.residual_rel:.2e}, max |psi| {psi:.2e} rad")
    assert res.ledger.residual_rel <= 1e-6, res.ledger.report()
    assert psi > 1e-5  # the contact wrench turns the body
