"""HumanBody and HumanParams (PHYSICS.md §2 human body, erratum 15; presets of §9.3)."""

from __future__ import annotations

import numpy as np
import pytest
from tests.helpers import assert_close, finite_difference_gradient

from phmassage.components.arm import FlexibleJointArm
from phmassage.components.human import HumanBody, HumanParams, damping_for_ratio, human_body
from phmassage.errors import ParameterError
from phmassage.linearization import fd_local_jacobian
from phmassage.ports import FLOW_OUT, PortKind
from phmassage.system import AbstractPHSystem

PRESETS = [HumanParams.lying, HumanParams.sitting]


def test_presets_values():
    """§9.3: lying 30 kg, 1.5e4 / 5e3 N/m, ζ = 0.3; sitting 15 kg, 5e3 N/m, ζ = 0.5."""
    ly = HumanParams.lying()
    assert ly.mass == 30.0
    assert_close(ly.stiffness, [5e3, 5e3, 1.5e4], atol=0)
    assert_close(ly.damping, 2 * 0.3 * np.sqrt(ly.stiffness * 30.0), rtol=1e-15)
    assert ly.damping[2] == pytest.approx(402.5, abs=0.1)
    assert_close(ly.support_pose[:3, 2], [0, 0, 1], atol=0, what="lying: outward normal +z")
    si = HumanParams.sitting()
    assert si.mass == 15.0
    assert_close(si.stiffness, np.full(3, 5e3), atol=0)
    assert si.damping[0] == pytest.approx(273.9, abs=0.1)
    assert_close(si.support_pose[:3, 2], [-1, 0, 0], atol=1e-15, what="sitting: normal back to the robot")
    assert np.linalg.det(si.support_pose[:3, :3]) == pytest.approx(1.0)
    assert HumanParams.lying(mass=35.0).mass == 35.0


def _reach(arm, target):
    """Planar IK (J1 = J3 = 0) for the head centre: shoulder at (0, 0, 0.08), links 0.30 and 0.36."""
    dx, dz = target[0], target[2] - 0.08
    r = np.hypot(dx, dz)
    c4 = (r**2 - 0.30**2 - 0.36**2) / (2 * 0.30 * 0.36)
    q4 = np.arccos(c4)  # elbow down (positive pitch about y lowers the forearm)
    q2 = -np.arctan2(dz, dx) - np.arctan2(0.36 * np.sin(q4), 0.30 + 0.36 * np.cos(q4))
    return np.array([0.0, q2, 0.0, q4])


@pytest.mark.parametrize("preset", PRESETS)
def test_preset_surface_reachable_by_bundled_arm(preset):
    """The head sphere (R = 0.02 m) can touch the rest surface with joints inside their limits."""
    arm = FlexibleJointArm.bundled()
    T = preset().support_pose
    target = T[:3, 3] + arm.head_radius * T[:3, 2]
    q = _reach(arm, target)
    assert np.all(q > arm.lower_limits) and np.all(q < arm.upper_limits)
    assert_close(arm.head_pose(q)[:3, 3], target, atol=1e-12)


@pytest.mark.parametrize("preset", PRESETS)
def test_power_balance_and_structure(preset, rng):
    """Pointwise Ḣ_I = V_humᵀW_hum − q̇ᵀD_I q̇ (relative 1e-12); ẋ = (J − R)∂H + g u; ∂H by FD."""
    body = HumanBody(preset())
    for _ in range(20):
        x = body.default_state() + np.concatenate([0.01 * rng.normal(size=3), 5 * rng.normal(size=3)])
        u = 20 * rng.normal(size=6)
        b = body.power_balance(x, u)
        assert abs(b["residual"]) <= 1e-12 * (abs(b["dH_dt"]) + abs(b["port"]) + abs(b["dissipated"]))
        assert b["dissipated"] >= 0
        J, R, g = body.structure(x)
        assert np.array_equal(J, -J.T) and np.allclose(R, R.T, atol=1e-12, rtol=0)
        assert np.linalg.eigvalsh(R)[0] >= -1e-9
        assert_close(
            body.state_derivative(x, u), (J - R) @ body.grad_hamiltonian(x) + g @ u, rtol=1e-12, atol=1e-9
        )
        assert_close(
            body.grad_hamiltonian(x), finite_difference_gradient(body.hamiltonian, x, 1e-5), atol=1e-5
        )
        y = body.outputs(x, u)
        assert_close(y[:3], x[3:] / body.params.mass, rtol=1e-15)
        assert np.all(y[3:] == 0)


@pytest.mark.parametrize("rotational", [False, True])
@pytest.mark.parametrize("preset", PRESETS)
def test_fast_paths_equal_the_contract_defaults(preset, rotational, rng):
    """Each override equals the default of the component contract built from the five members
    (AbstractPHSystem's ``outputs``, ``state_derivative``, ``dissipated_power`` from H, ∂H and
    (J, R, g); ``signal`` from ``signals``) to round-off (1e-12 relative: other operation order),
    ``state_derivative_and_powers`` bitwise the separate calls, and the 3-DOF closed-form local
    Jacobian the default's forward differences (a linear map: their round-off ε|ẋ|/h ≲ 1e-5)."""
    params = preset(rotational_inertia=[0.8, 1.2, 1.0]) if rotational else preset()
    body = human_body(params)
    base = AbstractPHSystem
    for _ in range(10):
        x = body.default_state() + rng.normal(scale=0.05, size=body.n_states)
        u = rng.normal(scale=10.0, size=6)
        tol = dict(rtol=1e-12, atol=1e-12)
        assert_close(body.outputs(x, u), base.outputs(body, x, u), **tol, what="outputs")
        assert_close(body.state_derivative(x, u), base.state_derivative(body, x, u), **tol, what="ẋ")
        assert_close(body.dissipated_power(x, u), base.dissipated_power(body, x, u), **tol, what="P_d")
        xd, pd, pt, pn = body.state_derivative_and_powers(x, u)
        assert np.array_equal(xd, body.state_derivative(x, u)) and pd == body.dissipated_power(x, u)
        assert (pt, pn) == (0.0, 0.0)
        assert np.array_equal(body.signal("surface_pose", x), body.signals(x)["surface_pose"])
    if not rotational:
        L, F = body.local_jacobian(x, u), fd_local_jacobian(body, x, u, None)
        for name in ("fx", "fu", "yx", "yu", "px", "pu"):
            assert_close(getattr(L, name), getattr(F, name), atol=1e-5, what=name)


def test_rest_ports_signals():
    body = HumanBody(HumanParams.lying())
    x = body.default_state()
    assert body.hamiltonian(x) == 0.0
    assert np.all(body.state_derivative(x, np.zeros(6)) == 0)
    (port,) = body.ports
    assert (port.name, port.dim, port.causality, port.kind, port.frame) == (
        "surface",
        6,
        FLOW_OUT,
        PortKind.SPATIAL,
        "world",
    )
    assert body.state_layout == (("q", 3), ("p", 3))
    assert [(s.name, s.size) for s in body.signal_outputs] == [("surface_pose", 16)]
    x2 = x.copy()
    x2[:3] += [0.01, -0.02, -0.005]
    T = body.signals(x2)["surface_pose"].reshape(4, 4)
    expected = body.params.support_pose.copy()
    expected[:3, 3] += [0.01, -0.02, -0.005]
    assert_close(T, expected, atol=1e-15)


def test_static_deflection_under_a_push():
    """A constant normal force f on the lying body: static deflection f / k_normal."""
    body = HumanBody(HumanParams.lying())
    x = body.default_state()
    x[2] -= 20.0 / 1.5e4
    u = np.array([0, 0, -20.0, 0.3, -0.2, 0.1])  # the torque part does no work (ω = 0)
    assert_close(body.state_derivative(x, u), np.zeros(6), atol=1e-12)


def test_surface_attribute_default_plane():
    surfaces = pytest.importorskip("phmassage.contact.surfaces")
    body = HumanBody(HumanParams.lying())
    assert isinstance(body.surface, surfaces.Plane)
    marker = surfaces.Sphere(0.1)
    assert HumanBody(HumanParams.lying(surface=marker)).surface is marker
    with pytest.raises(ParameterError, match="`surface` must be None .* not a known surface"):
        HumanParams.lying(surface=float("inf"))  # `--set human.surface=inf`


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("mass", -1.0, "`mass` must be positive"),
        ("stiffness", [1e3, -1e3, 1e3], "`stiffness` must be positive"),
        ("stiffness", [1e3, 1e3], r"`stiffness` must have shape \(3,\)"),
        ("damping", [-1.0, 0, 0], "`damping` must be non-negative"),
        ("support_pose", np.diag([1.0, 1.0, 2.0, 1.0]), "`support_pose`"),
        ("support_pose", np.eye(3), "`support_pose`"),
    ],
)
def test_params_errors(field, value, match):
    with pytest.raises(ParameterError, match=match):
        HumanParams.lying(**{field: value})


def test_body_requires_params():
    with pytest.raises(ParameterError, match="`params`"):
        HumanBody({"mass": 30.0})
    assert damping_for_ratio(0.5, [5e3], 15.0)[0] == pytest.approx(273.86, abs=0.01)
