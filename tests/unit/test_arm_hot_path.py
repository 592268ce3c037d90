"""FlexibleJointArm's fast paths equal its reference paths.

Oracles: the component form of PHYSICS.md §2 assembled from the arm's public rigid-body
quantities (M, C, g, J_R, T_w,head, U_g); the defaults of the component contract built from the
five members (``AbstractPHSystem.outputs``, ``state_derivative``, ``dissipated_power``, ``signal``);
an evaluation without a cache (every cached evaluation, in any call order, is bitwise the
uncached one); and the contiguous float64 evaluation for other input layouts.  Returned arrays
are the caller's own.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from tests.helpers import assert_close

from phmassage import kernels
from phmassage.components.arm import ArmParams, FlexibleJointArm
from phmassage.components.arm import element as arm_element
from phmassage.system import AbstractPHSystem, Context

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


def _cache_ctx() -> Context:
    """A context with an evaluation cache of its own, as the network hands out for one point."""
    return Context(cache={})


def _hot(arm, x, u, order, ctx=None):
    """The fast-path results at (x, u), the calls made in `order`, all with `ctx`."""
    out = {}
    for name in order:
        if name == "signals":
            s = arm.signals(x, ctx)
            out["joint_state"], out["head_pose"] = s["joint_state"], s["head_pose"]
        elif name == "signal":
            out["joint_state_1"] = arm.signal("joint_state", x, ctx)
            out["head_pose_1"] = arm.signal("head_pose", x, ctx)
        elif name == "outputs":
            out["y"] = arm.outputs(x, None, ctx)
        elif name == "sdp":
            xd, pd, pt, pn = arm.state_derivative_and_powers(x, u, ctx)
            out["xdot"], out["powers"] = xd, np.array([pd, pt, pn])
        elif name == "hamiltonian":
            out["H"] = np.array([arm.hamiltonian(x, ctx)])
        elif name == "jacobian":
            L = arm.local_jacobian(x, u, ctx)
            out.update({f"L.{k}": getattr(L, k) for k in ("fx", "fu", "yx", "yu", "px", "pu")})
            out.update({f"S.{k}": v for k, v in arm.signal_jacobians(x, ctx).items()})
    out["diss"] = np.array([arm.dissipated_power(x, u, ctx)])
    out["grad"] = arm.grad_hamiltonian(x, ctx)
    out["sd"] = arm.state_derivative(x, u, ctx)
    return out


ORDER = ("signals", "signal", "outputs", "sdp", "hamiltonian", "jacobian")


@pytest.mark.parametrize("friction", [False, True])
def test_hot_path_matches_component_form(rng, friction):
    """Each fast path vs the component form of PHYSICS.md §2 from the public quantities (1e-12)."""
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
        got = _hot(arm, x, u, ORDER[:5], _cache_ctx())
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
def test_fast_paths_equal_the_contract_defaults(rng, friction):
    """``outputs``, ``state_derivative`` and ``dissipated_power`` equal AbstractPHSystem's defaults
    built from ``grad_hamiltonian`` and ``structure`` (1e-12 relative: another operation order);
    ``state_derivative_and_powers`` is bitwise the separate calls plus zero time and non-passive
    powers; ``signal(name)`` is bitwise ``signals()[name]``, with and without a cache."""
    arm = _arm(friction)
    base = AbstractPHSystem
    for _ in range(5):
        x, u = _state(arm, rng), rng.normal(size=10)
        tol = dict(rtol=1e-12, atol=1e-12)
        assert_close(arm.outputs(x, u), base.outputs(arm, x, u), **tol, what="outputs")
        assert_close(arm.state_derivative(x, u), base.state_derivative(arm, x, u), **tol, what="ẋ")
        assert_close(arm.dissipated_power(x, u), base.dissipated_power(arm, x, u), **tol, what="P_d")
        xd, pd, pt, pn = arm.state_derivative_and_powers(x, u)
        assert np.array_equal(xd, arm.state_derivative(x, u)) and pd == arm.dissipated_power(x, u)
        assert (pt, pn) == (0.0, 0.0)
        ref = arm.signals(x)
        for ctx in (None, _cache_ctx()):
            for name in ("head_pose", "joint_state"):
                assert np.array_equal(arm.signal(name, x, ctx), ref[name]), name
        with pytest.raises(KeyError):
            arm.signal("no_such_signal", x)


@pytest.mark.parametrize("friction", [False, True])
def test_cached_evaluation_equals_a_fresh_one_in_any_order(rng, friction):
    """With one evaluation cache per point, whichever call fills it first, every result (hot path,
    local and signal Jacobians) is bitwise the evaluation without a cache."""
    arm = _arm(friction)
    x = _state(arm, rng)
    u = rng.normal(size=10)
    ref = _hot(arm, x, u, ORDER)  # no cache: every call evaluates afresh
    for order in itertools.permutations(ORDER):
        got = _hot(arm, x, u, order, _cache_ctx())
        for key, val in ref.items():
            assert np.array_equal(got[key], val), (order, key)
    for name in ORDER:  # a single call alone
        got = _hot(arm, x, u, (name,), _cache_ctx())
        for key, val in got.items():
            assert np.array_equal(val, ref[key]), (name, key)


def test_one_pinocchio_evaluation_per_point(rng, monkeypatch):
    """Through the cache, the mass-matrix pass (``crba``) runs once for every call at a point, and
    never for the lean ``signal("head_pose")``; without a cache each call evaluates afresh."""
    arm = _arm(True)
    x, u = _state(arm, rng), rng.normal(size=10)
    calls = []
    real = arm_element._crba

    def counted(*args):
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(arm_element, "_crba", counted)
    ctx = _cache_ctx()
    arm.signal("head_pose", x, ctx)
    assert calls == []
    _hot(arm, x, u, ORDER, ctx)
    assert len(calls) == 1
    calls.clear()
    _hot(arm, x, u, ORDER[:5])
    assert len(calls) > 1


def test_returned_arrays_are_the_callers_own(rng):
    """Overwriting every returned array changes nothing cached: the next calls give the same."""
    arm = _arm(False)
    x = _state(arm, rng)
    u = rng.normal(size=10)
    ref = _hot(arm, x, u, ORDER)
    ctx = _cache_ctx()
    first = _hot(arm, x, u, ORDER, ctx)
    for val in first.values():
        val[...] = np.nan  # writable and not the cache's
    again = _hot(arm, x, u, ORDER, ctx)
    for key, val in ref.items():
        assert np.array_equal(again[key], val), key
    s1, s2 = arm.signals(x, ctx), arm.signals(x, ctx)
    assert not any(np.shares_memory(s1[k], s2[k]) for k in s1)
    assert not np.shares_memory(arm.outputs(x, None, ctx), arm.outputs(x, None, ctx))
    assert not np.shares_memory(
        arm.state_derivative_and_powers(x, u, ctx)[0], arm.state_derivative(x, u, ctx)
    )


def test_other_input_layouts_give_the_same_results(rng):
    """Lists, strided views and big-endian arrays give the contiguous float64 results bitwise."""
    arm = _arm(True)
    x = _state(arm, rng)
    u = rng.normal(size=10)
    ref = _hot(arm, x, u, ORDER[:5])
    strided = np.zeros(32)
    strided[::2] = x
    for xx, uu in (
        (list(x), list(u)),
        (strided[::2], u),
        (x.astype(">f8"), u.astype(">f8")),
        (x.copy(), u.astype(np.float32).astype(float)),
    ):
        got = _hot(arm, xx, uu, ORDER[:5], _cache_ctx())
        same_u = np.array_equal(np.asarray(uu, dtype=float), u)
        for key, val in ref.items():
            if key in ("xdot", "sd") and not same_u:
                continue
            assert np.array_equal(got[key], val), key


def _viewing_gravity(real):
    """A ``computeGeneralizedGravity`` returning a view of one buffer per Data (later calls overwrite it)."""
    shared = {}

    def gravity_view(model, data, q):
        buf = shared.setdefault(id(data), np.zeros(model.nv))
        buf[:] = real(model, data, q)
        return buf[:]  # a view: numpy does not own it

    return gravity_view


def test_bindings_returning_views_of_the_data_give_the_same_results(monkeypatch, rng):
    """A Pinocchio binding returning views of the Data (overwritten by the controller's gravity
    calls in between) changes no cached result: the arm copies what it keeps."""
    real = arm_element._gravity
    ref_arm = _arm(False)
    x = _state(ref_arm, rng)
    u = rng.normal(size=10)
    ref = _hot(ref_arm, x, u, ORDER[:5])
    gravity_view = _viewing_gravity(real)
    monkeypatch.setattr(arm_element, "_gravity", gravity_view)
    arm = _arm(False)
    ctx = _cache_ctx()
    got = _hot(arm, x, u, ORDER[:5], ctx)
    arm.gravity_unchecked(x[:4] + 0.5)  # the controller's gravity call, in between
    later = arm.grad_hamiltonian(x, ctx)
    for key, val in ref.items():
        assert np.array_equal(got[key], val), key
    assert np.array_equal(later, ref["grad"])


@pytest.mark.parametrize("viewing", [False, True])
def test_gravity_unchecked_is_gravity_in_an_array_of_its_own(rng, monkeypatch, viewing):
    """The controller's lean path to g(q) and U_g(q): bitwise :meth:`gravity` and
    :meth:`potential_energy`, never overwritten by a later call; the former private names alias them."""
    if viewing:
        monkeypatch.setattr(arm_element, "_gravity", _viewing_gravity(arm_element._gravity))
    arm = _arm(False)
    q = rng.uniform(-1.0, 1.0, 4)
    g = arm.gravity_unchecked(q)
    ref = _arm(False).gravity(q)
    assert np.array_equal(g, ref)
    arm.gravity_unchecked(q + 0.3)  # a later call does not overwrite the first result
    assert np.array_equal(g, ref)
    assert arm.potential_energy_unchecked(q) == arm.potential_energy(q)
    assert arm._gravity_unchecked == arm.gravity_unchecked
    assert arm._potential_unchecked == arm.potential_energy_unchecked


def _compiled_vs_plain(arm, states, inputs):
    """The hot-path results of `arm` at each (x, u), bound first "python", then "numba"."""
    runs = []
    for kind in ("python", "numba"):
        arm.bind_kernels(kind)
        runs.append([_hot(arm, x, u, ORDER, _cache_ctx()) for x, u in zip(states, inputs)])
    arm.bind_kernels("python")
    return runs


@pytest.mark.skipif(not kernels.numba_available(), reason="numba not installed")
@pytest.mark.parametrize("friction", [False, True])
def test_compiled_kernels_equal_the_plain_ones(rng, friction):
    """Oracle: the "python" kind (the plain kernels of arm/laws.py).  The "numba" kind gives the
    same outputs, ẋ, powers, H, gradient and Jacobian blocks to 1e-12 relative at random states."""
    arm = _arm(friction)
    states = [_state(arm, rng) for _ in range(8)]
    inputs = [rng.normal(size=10) for _ in range(8)]
    plain, compiled = _compiled_vs_plain(arm, states, inputs)
    for a, b in zip(plain, compiled):
        for key in a:
            assert_close(b[key], a[key], rtol=1e-12, atol=1e-12 * (1.0 + np.abs(a[key]).max()), what=key)


@pytest.mark.skipif(not kernels.numba_available(), reason="numba not installed")
def test_compiled_kernels_equal_the_plain_ones_on_a_scenario():
    """Oracle: the "python" kind.  At the initial state of the pressing scenario and states along
    a short run of it (with the inputs the network hands the arm there), "numba" equals "python"
    to 1e-12 relative."""
    from phmassage.tasks.run import simulate_scenario
    from phmassage.tasks.scenarios import build_scenario

    scenario = build_scenario("lying", "pressing", duration=0.3)
    net = scenario.network
    result = simulate_scenario(scenario)
    arm = net.components["arm"]
    parts = [result.state(f"arm.{name}") for name, _ in arm.state_layout]
    states, inputs = [], []
    for i in np.linspace(0, len(result.t) - 1, 6).astype(int):
        ev = net.evaluate(result.t[i], result.x[i], tuple(np.atleast_1d(result.mode[i])))
        states.append(np.concatenate([part[i] for part in parts]))
        inputs.append(np.concatenate([ev.inputs["arm.motor"], ev.inputs["arm.tool"]]))
    plain, compiled = _compiled_vs_plain(arm, states, inputs)
    for a, b in zip(plain, compiled):
        for key in a:
            assert_close(b[key], a[key], rtol=1e-12, atol=1e-12 * (1.0 + np.abs(a[key]).max()), what=key)


def test_bind_kernels_defaults_to_python_and_checks_the_kind():
    """Before any bind the arm runs the plain kernels; an unknown kind is refused naming `kind`."""
    from phmassage.components.arm import laws
    from phmassage.errors import ParameterError

    arm = FlexibleJointArm.bundled()
    assert arm._terms_kernel is laws.arm_terms.py and arm._storage_kernel is laws.arm_storage.py
    with pytest.raises(ParameterError, match="`kind`"):
        arm.bind_kernels("fast")


@pytest.mark.parametrize("kind", ["python", "numba"])
def test_a_pickled_arm_is_bound_alike_and_gives_the_same_results(rng, kind):
    """Oracle: the original arm.  Pickled (process pools, copies) after binding `kind`, the copy
    is bound to the same kind and gives the same hot-path results bitwise."""
    import pickle

    if kind == "numba" and not kernels.numba_available():
        pytest.skip("numba not installed")
    arm = _arm(True)
    arm.bind_kernels(kind)
    copy = pickle.loads(pickle.dumps(arm))
    assert copy._kernel_kinds == arm._kernel_kinds
    x, u = _state(arm, rng), rng.normal(size=10)
    a, b = _hot(arm, x, u, ORDER, _cache_ctx()), _hot(copy, x, u, ORDER, _cache_ctx())
    for key in a:
        assert np.array_equal(a[key], b[key]), key


@pytest.mark.skipif(not kernels.numba_available(), reason="numba not installed")
def test_compiled_kernels_take_strided_inputs(rng):
    """Oracle: the contiguous evaluation.  A state and an input that are strided views (columns)
    give, with the "numba" kind, the same signals, outputs, ẋ, powers and H bitwise and no
    NumbaPerformanceWarning (the suite turns warnings into errors)."""
    arm = _arm(False)
    x, u = _state(arm, rng), rng.normal(size=10)
    X, U = np.stack([x, x], axis=1), np.stack([u, u], axis=1)
    arm.bind_kernels("numba")
    try:
        a, b = (_hot(arm, xi, ui, ORDER[:5], _cache_ctx()) for xi, ui in ((x, u), (X[:, 1], U[:, 1])))
    finally:
        arm.bind_kernels("python")
    for key in a:
        assert np.array_equal(a[key], b[key]), key
