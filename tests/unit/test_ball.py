"""The ball head in its socket (components/ball.py; docs/physics.md, "Rolling head").

Oracles: the inner contact interface's own power balance (the ball only re-routes its head twist
and torque), central differences of the normal storage U along the motion of the poses, the
closed forms of the bearing (torque −D_b(ω_b − ω_t), dissipation D_b|ω_b − ω_t|²) and of a
solid ball's inertia, central differences of ẋ, y and the powers (local Jacobian), and the
inner interface's relative twist ξ for the ideal model's slip port.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.helpers import assert_close

from phmassage.components.ball import BallContactInterface, BallParams, ball_orientations
from phmassage.contact.surfaces import Plane, Sphere
from phmassage.errors import ParameterError
from phmassage.system import Context, check_structure
from phmassage.testing import assert_local_jacobian, central_difference

SEPARATED, CONTACT = 0, 1


def _poses(rng, surface, depth=0.008):
    """A head pose `depth` inside `surface` (a sphere of radius 0.3 at the origin or a plane)."""
    from phmassage.lie.so3 import exp3

    T_h = np.eye(4)
    T_h[:3, :3] = exp3(rng.normal(size=3))
    T_s = np.eye(4)
    if isinstance(surface, Sphere):
        T_h[:3, 3] = [0.01, 0.02, 0.3 + 0.03 - depth]
        T_s[:3, :3] = exp3(0.1 * rng.normal(size=3))
    else:
        T_h[:3, 3] = [0.01, 0.02, 0.03 - depth]
    return T_h, T_s


def _ctx(T_h, T_s, mode=CONTACT):
    return Context(mode=mode, signals={"head_pose": T_h.ravel(), "surface_pose": T_s.ravel()})


def _sample(rng, ball, ideal=False):
    scale = np.r_[[5e-5] * 3, [1e-3, 1e-3, 1e-2] * (0 if ideal else 1)]
    x = rng.normal(size=ball.n_states) * scale
    u = rng.normal(size=ball.n_inputs) * 0.1
    return x, u


@pytest.mark.parametrize("rolling", ["compliant", "ideal"])
@pytest.mark.parametrize("surface", [Plane(), Sphere(0.3)], ids=["plane", "sphere"])
def test_power_balance(rng, rolling, surface):
    """uᵀy = dH_b/dt + dU/dt + Ṗ + P_diss, with dU/dt from central differences of U.

    The head centre moves with the tool's v_t and the surface with the human's translation (its
    rotation set to zero), so U(t) is the normal storage along that motion.
    """
    ball = BallContactInterface(surface, BallParams(rolling=rolling))
    T_h, T_s = _poses(rng, surface)
    x, u = _sample(rng, ball, ideal=rolling == "ideal")
    u[9:12] = 0.0  # the human does not rotate: its pose moves by the translation only
    ctx = _ctx(T_h, T_s)
    y = ball.outputs(x, u, ctx)
    xdot = ball.state_derivative(x, u, ctx)
    p = ball.dissipated_power(x, u, ctx)

    def U(h):
        Th, Ts = T_h.copy(), T_s.copy()
        Th[:3, 3] += h * u[0:3]
        Ts[:3, 3] += h * u[6:9]
        return ball.inner.normal_energy(_ctx(Th, Ts))

    dU = (U(1e-6) - U(-1e-6)) / 2e-6
    dH = ball.grad_hamiltonian(x, ctx) @ xdot
    assert_close(u @ y, dH + dU + p, atol=1e-9 * max(1.0, abs(u @ y)), what="power balance")
    assert p >= 0.0


def test_bearing_and_inertia_closed_forms():
    """Separated: L̇ = −D_b(ω_b − ω_t), the arm's torque y = −D_b(ω_b − ω_t), P = D_b|ω_b − ω_t|²."""
    params = BallParams(radius=0.025, mass=0.2, bearing_damping=2e-3)
    assert params.inertia == pytest.approx(0.4 * 0.2 * 0.025**2, rel=1e-15)
    ball = BallContactInterface(Plane(), params)
    T_h = np.eye(4)
    T_h[2, 3] = 0.1  # far above the surface
    ctx = _ctx(T_h, np.eye(4), SEPARATED)
    w_b, w_t = np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.1, -0.2])
    x = np.r_[params.inertia * w_b, 0.0, 0.0, 0.0]
    u = np.r_[0.1, 0.0, 0.0, w_t, np.zeros(6)]
    torque = -2e-3 * (w_b - w_t)
    assert_close(ball.state_derivative(x, u, ctx)[:3], torque, atol=1e-15, what="L̇")
    y = ball.outputs(x, u, ctx)
    assert_close(y[3:6], torque, atol=1e-15, what="bearing torque on the arm (y = −W)")
    assert_close(np.r_[y[:3], y[6:]], np.zeros(9), atol=0.0, what="no contact force")
    assert ball.dissipated_power(x, u, ctx) == pytest.approx(2e-3 * np.sum((w_b - w_t) ** 2), rel=1e-14)
    assert_close(ball.spin(x), w_b, atol=1e-15, what="ω_b = L_b/I_b")


@pytest.mark.parametrize("rolling", ["compliant", "ideal"])
def test_structure_and_feedthrough(rng, rolling):
    """J skew, R ⪰ 0, P ⪰ 0 (check_structure); the ball's rows of (J − R)∂H + g u are its L̇."""
    ball = BallContactInterface(Sphere(0.3), BallParams(rolling=rolling))
    T_h, T_s = _poses(rng, Sphere(0.3))
    ctx = _ctx(T_h, T_s)
    x, u = _sample(rng, ball, ideal=rolling == "ideal")
    check_structure(ball, x, ctx, name="ball")
    J, R, g = ball.structure(x, ctx)
    flow = (J - R) @ ball.grad_hamiltonian(x, ctx) + g @ u
    assert_close(flow[:3], ball.state_derivative(x, u, ctx)[:3], atol=1e-12, what="L̇ from the structure")
    S, P = ball.feedthrough(x, ctx)
    assert_close(S + S.T, np.zeros_like(S), atol=1e-12, what="S skew")
    # the declared feed-through is the incremental ∂y/∂u (central differences)
    D = central_difference(lambda uu: ball.outputs(x, uu, ctx), np.zeros(ball.n_inputs), h=1e-7)
    assert_close(S + P, D, atol=1e-6 * max(1.0, np.max(np.abs(D))), what="∂y/∂u at u = 0")


@pytest.mark.parametrize("surface", [Plane(), Sphere(0.3)], ids=["plane", "sphere"])
def test_local_jacobian_against_differences(rng, surface):
    """The compliant model's chain-rule Jacobian equals central differences of ẋ, y and P."""
    ball = BallContactInterface(surface, BallParams())
    T_h, T_s = _poses(rng, surface)
    ctx = _ctx(T_h, T_s)
    tangents = {"head_pose": rng.normal(size=(16, 2)), "surface_pose": rng.normal(size=(16, 1))}
    for _ in range(3):
        x, u = _sample(rng, ball)
        # 1e-5 of each block's scale: what the inner interface itself meets against central
        # differences at such points (the slider's yield law is sharply curved; 1e-6 fails there too)
        assert_local_jacobian(ball, x, u, ctx, tangents, rtol=1e-5, atol=0.0)


def test_ideal_slip_port(rng):
    """The constraint flow is the inner interface's ξ (x, y, ω_z) at the ball's twist, and the
    constraint wrench does no work on the whole: uᵀ(Y_λ λ) + λᵀc = ω_bᵀ(G_L λ)."""
    ball = BallContactInterface(Sphere(0.3), BallParams(rolling="ideal"))
    assert [p.name for p in ball.ports] == ["head", "hum", "constraint"] and ball.layout.names == ("ball",)
    T_h, T_s = _poses(rng, Sphere(0.3))
    ctx = _ctx(T_h, T_s)
    x, u = _sample(rng, ball, ideal=True)
    y = ball.outputs(x, u, ctx)
    xi = ball.contact_state(x, u, ctx).xi
    assert_close(y[12:15], xi[[0, 1, 3]], atol=1e-14, what="slip = ξ")
    lam = u[12:15]
    u0 = u.copy()
    u0[12:15] = 0.0
    dy = y[:12] - ball.outputs(x, u0, ctx)[:12]
    dL = ball.state_derivative(x, u, ctx) - ball.state_derivative(x, u0, ctx)
    assert_close(u[:12] @ dy + lam @ y[12:15], ball.spin(x) @ dL, atol=1e-14, what="λ power")
    assert ball.constraint_active(CONTACT) and not ball.constraint_active(SEPARATED)
    assert not BallContactInterface(Plane()).constraint_active(CONTACT)


def test_reset_keeps_the_spin():
    """At make the inner deformation resets (E_reset = P(g)); L_b is untouched."""
    ball = BallContactInterface(Plane())
    x = np.array([1e-5, 2e-5, 3e-5, 1e-3, -2e-3, 0.01])
    new, e = ball.reset(x, CONTACT, _ctx(np.eye(4), np.eye(4)))
    assert_close(new, [1e-5, 2e-5, 3e-5, 0.0, 0.0, 0.0], atol=0.0, what="state after make")
    assert e == pytest.approx(ball.inner.tangential.stored_energy(x[3:]), rel=1e-15)


def test_bad_parameters():
    with pytest.raises(ParameterError, match="`radius`"):
        BallParams(radius=-0.01)
    with pytest.raises(ParameterError, match="`rolling`"):
        BallParams(rolling="sliding")
    with pytest.raises(ParameterError, match="`bearing_damping`"):
        BallParams(bearing_damping=-1.0)
    with pytest.raises(ParameterError, match="`surface`"):
        BallContactInterface("plane")
    with pytest.raises(ParameterError, match="`ball`"):
        BallContactInterface(Plane(), ball=0.03)


def test_orientation_for_display(rng):
    """A constant spin ω turns the ball by exp3(ω t) (Rodrigues), whatever the sampling."""
    from phmassage.lie.so3 import exp3

    w = np.array([0.3, -1.2, 2.0])
    t = np.sort(rng.uniform(0.0, 2.0, 40))
    t[0] = 0.0
    R = ball_orientations(t, np.tile(w, (t.size, 1)))
    assert_close(R[-1], exp3(w * t[-1]), atol=1e-12, what="R_b(t_end)")
    assert_close(R[-1] @ R[-1].T, np.eye(3), atol=1e-12, what="orthogonality")
