"""FlexibleJointArm's hot path (signals, outputs, state_derivative_and_powers, hamiltonian).

Oracles: the component form of PHYSICS.md §2 assembled from the arm's public rigid-body
quantities (M, C, g, J_R, T_w,head, U_g); a fresh arm evaluated in another call order (the
memo's lazy parts must not depend on the order: bitwise equal); and the contiguous float64
evaluation for other input layouts.  Returned arrays are the caller's own.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from tests.helpers import assert_close

from phmassage.components import arm as arm_module
from phmassage.components.arm import ArmParams, FlexibleJointArm

FRICTION = dict(
    stiffness=[400.0, 400.0, 200.0, 200.0],
    rotor_inertia=[0.30, 0.30, 0.10, 0.10],
    joint_damping=[1.0, 1.0, 0.5, 0.5],
    motor_friction=[0.05, 0.02, 0.01, 0.03],
)


def _arm(friction: bool) -> FlexibleJointArm:
    return FlexibleJointArm.bundled(ArmParams(**FRICTION) if friction else None)


def _state(arm, rng):
    lo, hi = arm.lower_limits, arm.upper_limits
    q = rng.uniform(0.8 * lo, 0.8 * hi)
    return arm.state_from(q, q + 0.05 * rng.normal(size=4), rng.normal(size=4), rng.normal(size=4))


def _hot(arm, x, u, order):
    """The hot-path results at (x, u), the calls made in `order`."""
    out = {}
    for name in order:
        if name == "signals":
            s = arm.signals(x)
            out["joint_state"], out["head_pose"] = s["joint_state"], s["head_pose"]
        elif name == "outputs":
            out["y"] = arm.outputs(x)
        elif name == "sdp":
            xd, pd, pt, pn = arm.state_derivative_and_powers(x, u)
            out["xdot"], out["powers"] = xd, np.array([pd, pt, pn])
        elif name == "hamiltonian":
            out["H"] = np.array([arm.hamiltonian(x)])
    out["diss"] = np.array([arm.dissipated_power(x)])
    out["grad"] = arm.grad_hamiltonian(x)
    out["sd"] = arm.state_derivative(x, u)
    return out


ORDER = ("signals", "outputs", "sdp", "hamiltonian")


@pytest.mark.parametrize("friction", [False, True])
def test_hot_path_matches_component_form(rng, friction):
    arm = _arm(friction)
    P = arm.params
    K, B, Dj, Dm = P.stiffness, P.rotor_inertia, P.joint_damping, P.motor_friction
    for _ in range(5):
        x = _state(arm, rng)
        u = rng.normal(size=10)
        q, th, p, pth = np.split(x, 4)
        M = arm.mass_matrix(q)
        dq = np.linalg.solve(M, p)
        dth = pth / B
        Jr = arm.head_jacobian(q)
        tau = K * (th - q)
        tau_j = tau + Dj * (dth - dq)
        g = arm.gravity(q)
        cq = arm.coriolis_matrix(q, dq).T @ dq
        xdot = np.concatenate([dq, dth, cq + tau_j - g + Jr.T @ u[4:], u[:4] - tau_j - Dm * dth])
        diss = (dth - dq) @ (Dj * (dth - dq)) + dth @ (Dm * dth)
        H = 0.5 * dq @ M @ dq + 0.5 * dth @ (B * dth) + 0.5 * tau @ (th - q) + arm.potential_energy(q)
        got = _hot(arm, x, u, ORDER)
        tol = dict(rtol=1e-12, atol=1e-12)
        assert_close(got["joint_state"], np.concatenate([q, th, dq, dth]), **tol, what="joint_state")
        assert_close(got["head_pose"], arm.head_pose(q).ravel(), **tol, what="head_pose")
        assert_close(got["y"], np.concatenate([dth, Jr @ dq]), **tol, what="outputs")
        assert_close(got["xdot"], xdot, **tol, what="ẋ")
        assert_close(got["sd"], xdot, **tol, what="state_derivative")
        assert_close(got["powers"], [diss, 0.0, 0.0], **tol, what="powers")
        assert_close(got["diss"], [diss], **tol, what="dissipated_power")
        assert_close(got["H"], [H], **tol, what="H")
        assert_close(got["grad"], np.concatenate([-cq - tau + g, tau, dq, dth]), **tol, what="∂H/∂x")


@pytest.mark.parametrize("friction", [False, True])
def test_call_order_does_not_change_results(rng, friction):
    """Whichever call fills the memo first, every result is bitwise the same."""
    x = _state(_arm(friction), rng)
    u = rng.normal(size=10)
    ref = _hot(_arm(friction), x, u, ORDER)
    for order in itertools.permutations(ORDER):
        got = _hot(_arm(friction), x, u, order)
        for key, val in ref.items():
            assert np.array_equal(got[key], val), (order, key)
    # a single call alone
    for name in ORDER:
        got = _hot(_arm(friction), x, u, (name,))
        for key, val in got.items():
            assert np.array_equal(val, ref[key]), (name, key)


def test_returned_arrays_are_the_callers_own(rng):
    arm = _arm(False)
    x = _state(arm, rng)
    u = rng.normal(size=10)
    ref = _hot(_arm(False), x, u, ORDER)
    first = _hot(arm, x, u, ORDER)
    for val in first.values():
        val[...] = np.nan  # writable and not the memo
    again = _hot(arm, x, u, ORDER)
    for key, val in ref.items():
        assert np.array_equal(again[key], val), key
    s1, s2 = arm.signals(x), arm.signals(x)
    assert not any(np.shares_memory(s1[k], s2[k]) for k in s1)
    assert not np.shares_memory(arm.outputs(x), arm.outputs(x))
    assert not np.shares_memory(arm.state_derivative_and_powers(x, u)[0], arm.state_derivative(x, u))


def test_other_input_layouts_give_the_same_results(rng):
    arm = _arm(True)
    x = _state(arm, rng)
    u = rng.normal(size=10)
    ref = _hot(_arm(True), x, u, ORDER)
    strided = np.zeros(32)
    strided[::2] = x
    for xx, uu in (
        (list(x), list(u)),
        (strided[::2], u),
        (x.astype(">f8"), u.astype(">f8")),
        (x.copy(), u.astype(np.float32).astype(float)),
    ):
        got = _hot(arm, xx, uu, ORDER)
        same_u = np.array_equal(np.asarray(uu, dtype=float), u)
        for key, val in ref.items():
            if key in ("xdot", "sd") and not same_u:
                continue
            assert np.array_equal(got[key], val), key


def test_memo_copies_pinocchio_results_that_are_views(monkeypatch, rng):
    """A binding returning views of the Data (overwritten by later calls) is detected and copied."""
    real = arm_module._gravity
    shared = {}

    def gravity_view(model, data, q):
        buf = shared.setdefault(id(data), np.zeros(model.nv))
        buf[:] = real(model, data, q)
        return buf[:]  # a view: numpy does not own it

    monkeypatch.setattr(arm_module, "_gravity", gravity_view)
    arm = _arm(False)
    assert arm._copy_results
    x = _state(arm, rng)
    u = rng.normal(size=10)
    got = _hot(arm, x, u, ORDER)
    gravity_view(arm.model, arm._data, x[:4] + 0.5)  # the controller's gravity call, in between
    later = arm.grad_hamiltonian(x)
    monkeypatch.setattr(arm_module, "_gravity", real)
    ref = _hot(_arm(False), x, u, ORDER)
    for key, val in ref.items():
        assert np.array_equal(got[key], val), key
    assert np.array_equal(later, ref["grad"])


def test_gravity_unchecked_is_gravity_in_an_array_of_its_own(rng, monkeypatch):
    """The controller's lean path to g(q): bitwise equal to :meth:`gravity`, never a view of the Data."""
    arm = _arm(False)
    q = rng.uniform(-1.0, 1.0, 4)
    g = arm._gravity_unchecked(q)
    assert np.array_equal(g, arm.gravity(q))
    arm._gravity_unchecked(q + 0.3)  # a later call does not overwrite the first result
    assert np.array_equal(g, arm.gravity(q))
    real = arm_module._gravity
    shared = {}

    def gravity_view(model, data, qq):
        buf = shared.setdefault(id(data), np.zeros(model.nv))
        buf[:] = real(model, data, qq)
        return buf[:]

    monkeypatch.setattr(arm_module, "_gravity", gravity_view)
    viewing = _arm(False)
    assert viewing._copy_results
    g1 = viewing._gravity_unchecked(q)
    viewing._gravity_unchecked(q + 0.3)
    assert np.array_equal(g1, g)


def test_lean_head_pose_signal_matches_signals_and_keeps_the_memo(rng):
    """``signal("head_pose")``: bitwise the signals' pose, fresh or memoized, the memo untouched."""
    arm, fresh = _arm(False), _arm(False)
    x, y = _state(arm, rng), _state(arm, rng)
    ref_x, ref_y = fresh.signals(x), _arm(False).signals(y)
    u = rng.normal(size=arm.n_inputs)
    xdot = _arm(False).state_derivative(x, u)
    arm.signals(x)  # memo at x
    key, memo = arm._memo_key, arm._memo
    pose = arm.signal("head_pose", y)  # not in the memo: FK only, memo kept
    assert np.array_equal(pose, ref_y["head_pose"])
    assert arm._memo_key == key and arm._memo is memo
    assert np.array_equal(arm.state_derivative(x, u), xdot)  # the memo's entry is still x's
    pose[:] = 9.0
    assert np.array_equal(arm.signal("head_pose", y), ref_y["head_pose"])
    for name in ("head_pose", "joint_state"):
        got = arm.signal(name, x)
        assert np.array_equal(got, ref_x[name])
        got[:] = 9.0  # the caller's own
        assert np.array_equal(arm.signal(name, x), ref_x[name])
    assert np.array_equal(arm.signal("head_pose", list(y)), ref_y["head_pose"])
