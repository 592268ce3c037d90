"""Closed-form local Jacobians of the components against central differences (phmassage.linearization).

Oracle everywhere: central differences (h = 1e-6) of the component's own public ``state_derivative``
and ``outputs`` (and ``signals``), written out here independently of ``fd_local_jacobian``; the
default forward-difference implementation is checked against the same oracle.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from phmassage.components import FlexibleJointArm, HumanParams, human_body
from phmassage.linearization import LocalJacobian, fd_local_jacobian, fd_signal_jacobians
from phmassage.ports import FLOW_OUT, PortKind, PowerPort
from phmassage.system import AbstractPHSystem, Context


def _central(component, x, u, ctx=None, tangents=None, h=1e-6):
    """Central differences of (ẋ, y) w.r.t. x, u and along signal tangents: dict of blocks."""
    n, m = x.size, u.size

    def f(xx, uu, cc):
        xd = component.state_derivative(xx, uu, cc) if n else np.zeros(0)
        return np.asarray(xd, dtype=float), np.asarray(component.outputs(xx, uu, cc), dtype=float)

    fx, yx = np.zeros((n, n)), np.zeros((m, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        (a, b), (c, d) = f(x + e, u, ctx), f(x - e, u, ctx)
        fx[:, j], yx[:, j] = (a - c) / (2 * h), (b - d) / (2 * h)
    fu, yu = np.zeros((n, m)), np.zeros((m, m))
    for j in range(m):
        e = np.zeros(m)
        e[j] = h
        (a, b), (c, d) = f(x, u + e, ctx), f(x, u - e, ctx)
        fu[:, j], yu[:, j] = (a - c) / (2 * h), (b - d) / (2 * h)
    fs, ys = {}, {}
    for name, T in (tangents or {}).items():
        sig = np.asarray(ctx.signals[name], dtype=float)
        fs[name], ys[name] = np.zeros((n, T.shape[1])), np.zeros((m, T.shape[1]))
        for j in range(T.shape[1]):
            sp = dict(ctx.signals, **{name: sig + h * T[:, j]})
            sm = dict(ctx.signals, **{name: sig - h * T[:, j]})
            (a, b) = f(x, u, dataclasses.replace(ctx, signals=sp))
            (c, d) = f(x, u, dataclasses.replace(ctx, signals=sm))
            fs[name][:, j], ys[name][:, j] = (a - c) / (2 * h), (b - d) / (2 * h)
    return {"fx": fx, "fu": fu, "yx": yx, "yu": yu, "fs": fs, "ys": ys}


def _assert_blocks(L: LocalJacobian, ref: dict, rel: float, what: str):
    for key in ("fx", "fu", "yx", "yu"):
        a, b = getattr(L, key), ref[key]
        assert a.shape == b.shape, f"{what}.{key}: shape {a.shape} != {b.shape}"
        scale = max(1.0, float(np.max(np.abs(b)))) if b.size else 1.0
        err = float(np.max(np.abs(a - b))) if b.size else 0.0
        assert err <= rel * scale, f"{what}.{key}: max error {err:.3e} > {rel:g} × {scale:.3g}"
    for key in ("fs", "ys"):
        assert set(getattr(L, key)) == set(ref[key]), f"{what}.{key}: signal names differ"
        for name, b in ref[key].items():
            a = getattr(L, key)[name]
            scale = max(1.0, float(np.max(np.abs(b)))) if b.size else 1.0
            err = float(np.max(np.abs(a - b))) if b.size else 0.0
            assert err <= rel * scale, f"{what}.{key}[{name}]: max error {err:.3e} > {rel:g} × {scale:.3g}"


def _arm_point(arm, rng):
    n = arm.n_states // 4
    q = rng.normal(scale=0.8, size=n)
    x = arm.state_from(q, q + 0.02 * rng.normal(size=n), rng.normal(size=n), rng.normal(size=n))
    u = np.concatenate([rng.normal(scale=5.0, size=n), rng.normal(scale=20.0, size=6)])
    return x, u


@pytest.fixture(scope="module")
def ur5():
    pytest.importorskip("example_robot_data")
    return FlexibleJointArm.from_example_robot_data("ur5")


@pytest.mark.parametrize("robot", ["bundled", "ur5"])
def test_arm_local_jacobian_matches_central_differences(robot, rng, request):
    """Pinocchio-derived closed form (RNEA / kinematics derivatives, differenced curvature) vs differences."""
    arm = FlexibleJointArm.bundled() if robot == "bundled" else request.getfixturevalue("ur5")
    for _ in range(4):
        x, u = _arm_point(arm, rng)
        _assert_blocks(arm.local_jacobian(x, u), _central(arm, x, u), 2e-7, f"{robot} arm")


def test_arm_signal_jacobians_match_differences(rng):
    """∂(joint state, head pose)/∂x in closed form vs central differences of ``signals``."""
    arm = FlexibleJointArm.bundled()
    x, _ = _arm_point(arm, rng)
    S = arm.signal_jacobians(x)
    h = 1e-6
    for name in ("joint_state", "head_pose"):
        ref = np.zeros_like(S[name])
        for j in range(x.size):
            e = np.zeros(x.size)
            e[j] = h
            ref[:, j] = (arm.signals(x + e)[name] - arm.signals(x - e)[name]) / (2 * h)
        np.testing.assert_allclose(S[name], ref, atol=1e-7 * max(1.0, np.abs(ref).max()))


def test_arm_velocity_derivative_is_zero_at_rest_and_linear_in_w():
    """Structure: at q̇ = 0 and W = 0 the curvature block vanishes, so ∂ṗ/∂q = −K − ∂g/∂q exactly."""
    arm = FlexibleJointArm.bundled()
    q = np.array([0.3, -0.4, 0.2, 0.5])
    x = arm.rest_state(q)
    L = arm.local_jacobian(x, np.zeros(10))
    expected = -np.diag(arm.params.stiffness) - arm.gravity_derivative(q)
    np.testing.assert_allclose(L.fx[8:12, :4], expected, atol=1e-6)


@pytest.mark.parametrize("rotational", [False, True])
def test_human_local_jacobian(rotational, rng):
    """3-DOF: exact constant blocks; 6-DOF: the forward-difference default; both vs central differences."""
    params = HumanParams.lying(rotational_inertia=[0.8, 1.2, 1.0]) if rotational else HumanParams.lying()
    body = human_body(params)
    x = body.default_state() + rng.normal(scale=0.05, size=body.n_states)
    u = rng.normal(scale=10.0, size=6)
    _assert_blocks(body.local_jacobian(x, u), _central(body, x, u), 1e-6, "human")
    S = body.signal_jacobians(x)["surface_pose"]
    np.testing.assert_allclose(S, fd_signal_jacobians(body, x)["surface_pose"], atol=1e-6)


class _Squarer(AbstractPHSystem):
    """A nonlinear toy with a signal input: ẋ = −x³ + u·s₀, y = x + s₁·u (feedthrough)."""

    has_feedthrough = True

    @property
    def state_layout(self):
        return (("x", 1),)

    @property
    def ports(self):
        return (PowerPort("p", 1, FLOW_OUT, PortKind.GENERIC),)

    def hamiltonian(self, x, ctx=None):
        return 0.5 * float(x[0] ** 2)

    def grad_hamiltonian(self, x, ctx=None):
        return np.array([x[0]])

    def structure(self, x, ctx=None):
        return np.zeros((1, 1)), np.zeros((1, 1)), np.ones((1, 1))

    def state_derivative(self, x, u, ctx=None):
        s = ctx.signals["s"]
        return np.array([-(x[0] ** 3) + u[0] * s[0]])

    def outputs(self, x, u=None, ctx=None):
        s = ctx.signals["s"]
        return np.array([x[0] + s[1] * u[0]])


def test_default_forward_differences_with_signal_tangents():
    """fd_local_jacobian against the toy's closed form, including directional signal derivatives."""
    toy = _Squarer()
    x, u = np.array([0.7]), np.array([1.3])
    ctx = Context(t=0.0, signals={"s": np.array([2.0, -0.5])})
    T = np.array([[1.0, 0.0], [0.0, 3.0]])
    L = fd_local_jacobian(toy, x, u, ctx, {"s": T})
    np.testing.assert_allclose(L.fx, [[-3 * 0.7**2]], rtol=1e-6)
    np.testing.assert_allclose(L.fu, [[2.0]], rtol=1e-6)
    np.testing.assert_allclose(L.yx, [[1.0]], rtol=1e-6)
    np.testing.assert_allclose(L.yu, [[-0.5]], rtol=1e-6)
    np.testing.assert_allclose(L.fs["s"], [[1.3, 0.0]], rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(L.ys["s"], [[0.0, 3.0 * 1.3]], rtol=1e-6, atol=1e-7)
    _assert_blocks(L, _central(toy, x, u, ctx, {"s": T}), 1e-6, "toy")
