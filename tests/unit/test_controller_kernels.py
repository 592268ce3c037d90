"""Controller law kernels: the compiled kind equals the plain one; the storage path equals the terms one.

Oracles: the ``"python"`` kernels (the reference path, the same operations as before the kernels)
for the ``"numba"`` ones, to 1e-12 relative, along sequences of nearby and far joint states of
every variant (so that every entry kernel of :mod:`phmassage.components.controller.laws` runs:
the chord solver's, the inner loop's, each outer loop's terms and potential, the cartesian load);
for the storage computed from what H needs only (:meth:`storage_at`), the storage computed from
the point's full terms, bit for bit.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from tests.helpers import D_THETA, KQ, Q_D, assert_close

from phmassage import kernels
from phmassage.components.controller import ImpedanceController, TankParams
from phmassage.components.controller.laws import controller_kernels
from phmassage.components.references import SampledReference
from phmassage.errors import ParameterError
from phmassage.system import Context

needs_numba = pytest.mark.skipif(not kernels.numba_available(), reason="numba not installed")

CASES = ["A", "A-varying", "A-tank", "B", "B-varying", "C", "cartesian", "A-fixed_point"]


def _make(arm, case):
    tt = np.linspace(0.0, 3.0, 31)
    ref = SampledReference(tt, Q_D + 0.2 * np.sin(np.outer(tt, [1.0, 2.0, 0.5, 1.5])), bc_type="clamped")
    kw = dict(stiffness=KQ, damping=D_THETA, reference=ref, n_samples=16)
    variant, _, option = case.partition("-")
    if option == "varying":
        kw["stiffness"] = SampledReference(tt, np.outer(1.0 + 0.3 * np.sin(2.0 * tt), KQ), bc_type="clamped")
    elif option == "tank":
        kw.update(
            tank=TankParams(initial_energy=1.0, min_energy=0.05, max_energy=2.0),
            torque_derivative_damping=0.01,
        )
    elif option == "fixed_point":
        kw["method"] = "fixed_point"
    if variant == "cartesian":
        xs = np.array([0.45, 0.1, 0.05]) + 0.02 * np.sin(np.outer(tt, [1.0, 2.0, 0.5]))
        kw = dict(
            reference=SampledReference(tt, xs),
            stiffness=200.0,
            damping=20.0,
            posture_stiffness=2.0,
            n_samples=16,
        )
    return ImpedanceController(arm, variant, **kw)


def _points(arm, rng, case, n_points=24):
    """(x, t, joint_state) along a path of small steps with a far jump every 8 points."""
    th0 = Q_D + arm.gravity(Q_D) / arm.params.stiffness
    js = np.concatenate([Q_D + rng.normal(0, 0.01, 4), th0, rng.normal(size=4), rng.normal(size=4)])
    x = np.array([np.sqrt(2.0), 0.1]) if case.endswith("tank") else np.zeros(0)
    t = 0.1
    out = []
    for i in range(n_points):
        far = i % 8 == 7
        js = js + rng.normal(0, 0.2 if far else 1e-3, 16)
        t += 0.2 if far else 1e-3
        if x.size:
            x = x + np.array([rng.normal(0, 0.01), 1e-3])
        out.append((x.copy(), t, js.copy()))
    return out


def _evaluate(ctrl, x, t, js):
    """Every hot-path quantity at one point (a fresh cache, as the network gives)."""
    ctx = Context(t, (), {"joint_state": js}, {})
    y = ctrl.outputs(x, None, ctx)
    xdot, diss, time_p, nonp = ctrl.state_derivative_and_powers(x, None, ctx)
    H = ctrl.hamiltonian(x, ctx)
    H_storage = ctrl.hamiltonian(x, Context(t, (), {"joint_state": js}, {}))  # from what H needs only
    vals = [
        y,
        np.atleast_1d(diss),
        np.atleast_1d(time_p),
        np.atleast_1d(nonp),
        np.atleast_1d(H),
        np.atleast_1d(H_storage),
    ]
    if xdot is not None:
        vals.append(xdot)
    if ctrl.outer_loop.jacobian is not None:
        jac = ctrl.local_jacobian(x, None, ctx, {"joint_state": np.eye(16)})
        vals += [jac.ys["joint_state"], jac.ps["joint_state"], jac.fx]
    return vals


@pytest.mark.parametrize("case", CASES)
def test_storage_from_what_h_needs_equals_storage_from_terms(arm, rng, case):
    """H at a point without terms (the save points: the solve of q̄ and the potential kernel only)
    equals H from the point's full terms, bit for bit, along a path (the same sequence of solves)."""
    ctrl, twin = _make(arm, case), _make(arm, case)
    for x, t, js in _points(arm, rng, case):
        with_terms = Context(t, (), {"joint_state": js}, {})
        ctrl.terms(x, with_terms)
        H_terms = ctrl.hamiltonian(x, with_terms)
        H_alone = twin.hamiltonian(x, Context(t, (), {"joint_state": js}, {}))
        assert H_alone == H_terms
        assert np.array_equal(twin.solver.warm_start, ctrl.solver.warm_start)


@needs_numba
@pytest.mark.parametrize("case", CASES)
def test_numba_kernels_equal_python_kernels(arm, rng, case):
    """Every hot-path output of the numba-bound controller equals the python-bound one to 1e-12
    (relative to the quantity's scale) along a path of nearby states and far jumps."""
    py, nb = _make(arm, case), _make(arm, case)
    py.bind_kernels("python")
    nb.bind_kernels("numba")
    for i, (x, t, js) in enumerate(_points(arm, rng, case)):
        for a, b in zip(_evaluate(py, x, t, js), _evaluate(nb, x, t, js)):
            scale = max(float(np.max(np.abs(a))), 1e-300) if np.size(a) else 1.0
            assert_close(b, a, rtol=1e-12, atol=1e-12 * scale, what=f"{case} point {i}")


def test_bind_kernels_validates_the_kind_and_pickles_as_it(arm):
    """An unknown kind is refused naming `kind`; a bound controller pickles with its kind."""
    ctrl = _make(arm, "A")
    with pytest.raises(ParameterError, match="`kind`"):
        ctrl.bind_kernels("fast")
    assert pickle.loads(pickle.dumps(controller_kernels("python"))) is controller_kernels("python")
    ctrl.bind_kernels("python")
    copy = pickle.loads(pickle.dumps(ctrl))
    js = np.concatenate([Q_D, Q_D + arm.gravity(Q_D) / arm.params.stiffness, np.ones(4), np.ones(4)])
    ctx = Context(0.2, (), {"joint_state": js}, {})
    assert np.array_equal(
        copy.outputs(np.zeros(0), None, ctx), ctrl.outputs(np.zeros(0), None, dict_ctx(ctx))
    )


def dict_ctx(ctx):
    return Context(ctx.t, ctx.mode, ctx.signals, {})


@pytest.mark.parametrize("kind", ["python", pytest.param("numba", marks=needs_numba)])
def test_chord_residual_step_is_the_residual_then_the_chord_step(rng, kind):
    """The fused kernel returns the residual of :func:`chord_residual` and, while ``‖r‖ > stop``,
    the step of :func:`chord_step` from the same r, bit for bit (the plain functions are the
    oracle); at or below `stop`, or without `step`, the residual r in place of the step."""
    from phmassage.components.controller.laws import chord_residual, chord_step

    kern = controller_kernels(kind).chord_residual_step
    g, q, a, c, kinv = (rng.normal(size=4) for _ in range(5))
    M = rng.normal(size=(4, 4))
    r_ref, nr_ref = chord_residual(g, q, a, c, kinv, True)
    step_ref = chord_step(q, M, r_ref)
    assert np.array_equal(r_ref, g * kinv + c + a * q) and nr_ref == np.linalg.norm(r_ref)
    r, nr, out = kern(g, q, a, c, kinv, True, M, True, 0.5 * nr_ref)
    assert nr == nr_ref and np.array_equal(r, r_ref) and np.array_equal(out, step_ref)
    for step, stop in ((True, nr_ref), (False, 0.0)):
        r, nr, out = kern(g, q, a, c, kinv, True, M, step, stop)
        assert nr == nr_ref and np.array_equal(r, r_ref) and np.array_equal(out, r_ref)
    # without a slope (a = 1, not read): as with a of ones
    r, nr, _ = kern(g, q, np.full(4, np.nan), c, kinv, False, M, False, 0.0)
    assert np.array_equal(r, chord_residual(g, q, np.ones(4), c, kinv, True)[0])
