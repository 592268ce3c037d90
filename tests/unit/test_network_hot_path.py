"""The network's fast paths equal its reference paths, bit for bit.

Oracle: the checked, named evaluation :meth:`Network.evaluate` (every component's
``state_derivative``, ``dissipated_power``, ``time_power``, ``nonpassive_power`` and
``hamiltonian`` called one by one) and, for the cache, the same network with
``network.caching = False``.  The fast paths (``rhs``, ``rhs_and_powers``,
``rhs_and_powers_stacked``, ``storages``, ``switching_functions``, ``port_values``, ``jacobian``)
must give the same floats: they make the same operations in the same order.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from tests.helpers import driven_chain

from phmassage.system import Context, make_context


def _chain():
    return driven_chain()


def _scenario(controller="A"):
    from phmassage.tasks.scenarios import build_scenario

    return build_scenario("lying", "pressing", controller=controller).network


def _same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _reference(net, t, x, mode):
    """ẋ, the ledger powers (in ``power_labels`` order) and the storages from ``evaluate``."""
    ev = net.evaluate(t, x, mode)
    comps = list(net.components)
    by_label = {
        **{f"dissipated.{c}": ev.dissipated[c] for c in comps},
        **{f"time.{c}": ev.time_power[c] for c in comps},
        **{f"nonpassive.{c}": ev.nonpassive[c] for c in comps},
        **{f"supplied.{p}": ev.supplied[p] for p in net.exported},
    }
    powers = np.array([by_label[label] for label in net.power_labels])
    return ev, ev.xdot, powers, np.array([ev.storage[c] for c in comps])


def _points(net, rng, n, scale):
    x0 = net.initial_state()
    return [(float(rng.uniform(0, 2)), x0 + scale * rng.standard_normal(net.n_states)) for _ in range(n)]


def _assert_fast_equals_reference(net, t, x, mode):
    for caching in (False, True):  # the reference evaluated without the cache, then with it
        net.caching = caching
        ev, rx, rp, rs = _reference(net, t, x, mode)
        xdot, powers = net.rhs_and_powers(t, x, mode)
        assert _same(xdot, rx) and _same(powers, rp)
        assert _same(net.rhs_and_powers_stacked(t, x, mode), np.concatenate([rx, rp]))
        assert _same(net.rhs(t, x, mode), rx)
        assert _same(net.storages(t, x, mode), rs)
        values = net.port_values(t, x, mode)
        assert all(_same(u, ev.inputs[p]) and _same(y, ev.outputs[p]) for p, (u, y) in values.items())
    net.caching = True


def test_make_context_is_an_ordinary_frozen_context():
    sig = {"a": np.ones(2)}
    ctx = make_context(0.5, 1, sig)
    assert type(ctx) is Context and ctx == Context(0.5, 1, sig) and ctx.signals is sig and ctx.cache is None
    assert dataclasses.replace(ctx, signals={}) == Context(t=0.5, mode=1, signals={})
    with pytest.raises(dataclasses.FrozenInstanceError):
        ctx.t = 1.0


def test_chain_fast_paths_equal_the_reference(rng):
    net = _chain()
    for t, x in _points(net, rng, 5, 1.0):
        _assert_fast_equals_reference(net, t, x, ())
        powers = net.rhs_and_powers(t, x, ())[1]
        assert powers[-2] != 0.0 and powers[-1] == 0.0  # the driven end supplies, the wall does not


@pytest.mark.parametrize("controller", ["A", "cartesian"])
@pytest.mark.parametrize("mode", [(0,), (1,)])
def test_scenario_fast_paths_equal_the_reference(rng, controller, mode):
    net = _scenario(controller)
    for t, x in _points(net, rng, 3, 1e-3):
        _assert_fast_equals_reference(net, t, x, mode)


def test_switching_functions_equal_the_components_at_the_evaluated_signals(rng):
    """The event path asks the publishers only for the signals the contact reads (the arm's
    ``signal("head_pose")``); the values are the contact's switching function at the signals
    ``evaluate`` reports."""
    net = _scenario()
    contact, sl = net.components["contact"], net.component_slice("contact")
    wired = {inp.split(".")[1]: out for out, inp in net.signal_connections if inp.startswith("contact.")}
    for mode in ((0,), (1,)):
        for t, x in _points(net, rng, 3, 1e-3):
            for caching in (False, True):
                net.caching = caching
                sw = net.switching_functions(t, x, mode)
                ev = net.evaluate(t, x, mode)
                ctx = Context(t, mode[0], {name: ev.signals[out] for name, out in wired.items()})
                assert _same(sw, np.array([contact.switching_function(x[sl], ctx)]))
    arm, xa = net.components["arm"], net.initial_state()[net.component_slice("arm")]
    assert _same(arm.signal("head_pose", xa), arm.signals(xa)["head_pose"])


@pytest.mark.parametrize("build", [_chain, _scenario])
def test_jacobian_is_the_same_with_and_without_the_cache(rng, build):
    net = build()
    for t, x in _points(net, rng, 2, 1e-3):
        mode = net.initial_mode(x, t)
        net.caching = False
        J0, P0 = net.jacobian_and_powers(t, x, mode)
        net.caching = True
        net.rhs(t, x, mode)  # fill the cache of the point first
        J1, P1 = net.jacobian_and_powers(t, x, mode)
        assert _same(J0, J1) and _same(P0, P1) and _same(net.jacobian(t, x, mode), J1)


def test_returned_arrays_are_new_and_kept_by_later_calls(rng):
    net = _chain()
    x = rng.normal(size=net.n_states)
    a, pa = net.rhs_and_powers(0.1, x, ())
    fa = net.rhs_and_powers_stacked(0.1, x, ())
    keep = (a.copy(), pa.copy(), fa.copy())
    net.rhs_and_powers(0.7, -x, ())
    net.rhs_and_powers_stacked(0.7, -x, ())
    assert _same(a, keep[0]) and _same(pa, keep[1]) and _same(fa, keep[2])
    assert not np.shares_memory(a, pa)
    assert net.switching_functions(0.1, x, ()).shape == (0,)
