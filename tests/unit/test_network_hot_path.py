"""The network's hot path (contexts, inputs, assembly of ẋ and powers) equals its element-by-element form.

Oracle: the assembly `Network.rhs_and_powers` used before it was fused (ẋ and the powers written
entry by entry from each component's ``state_derivative_and_powers``, every Context built by the
dataclass ``__init__``), rebuilt here from the public component methods; results must be equal bit
for bit.  Also: ``simulate``'s stacked call, ``storages`` and ``switching_functions`` against
per-component calls, and returned arrays that are never reused.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from phmassage.components.linear import Damper, Mass, Spring
from phmassage.network import NetworkBuilder
from phmassage.system import Context, _make_context


def _chain():
    """Source → mass → damper (feedthrough) → mass → spring → wall, with an exported force source."""
    b = NetworkBuilder()
    b.add("m1", Mass(2.0))
    b.add("d", Damper(3.0))
    b.add("m2", Mass(1.5))
    b.add("k", Spring(40.0))
    b.connect("m1.right", "d.left")
    b.connect("d.right", "m2.left")
    b.connect("m2.right", "k.left")
    b.export("m1.left", lambda t: np.array([np.sin(3.0 * t)]))
    b.export("k.right")
    return b.build()


def _scenario():
    from phmassage.tasks.scenarios import build_scenario

    return build_scenario("lying", "pressing", controller="A").network


def _reference(net, t, x, mode):
    """The element-by-element assembly: dataclass Contexts, ``Y``/``U`` by index arrays, setitems."""
    names = list(net.components)
    comps = [net.components[n] for n in names]
    xs = [net.component_slice(n) for n in names]
    switched = list(net.switched_components)
    modes = [mode[switched.index(n)] if n in switched else 0 for n in names]
    published = {}
    for i, c in enumerate(comps):
        if c.signal_outputs:
            published[names[i]] = c.signals(x[xs[i]], Context(t, modes[i], {}))
    ctxs = []
    for i, n in enumerate(names):
        sig = {}
        for out, inp in net.signal_connections:
            ic, iname = inp.split(".")
            if ic == n:
                oc, on = out.split(".")
                sig[iname] = published[oc][on]
        ctxs.append(Context(t, modes[i], sig))
    U, Y = net._inputs(t, x, ctxs)
    nc = len(comps)
    xdot = np.empty(net.n_states)
    powers = np.empty(3 * nc + len(net.exported))
    for k, c in enumerate(comps):
        us = net._slots[k].us
        xd, powers[k], powers[nc + k], powers[2 * nc + k] = c.state_derivative_and_powers(
            x[xs[k]], U[us], ctxs[k]
        )
        if xs[k].stop > xs[k].start:
            xdot[xs[k]] = xd
    for j, p in enumerate(net.exported):
        sl = net.port_slice(p)
        powers[3 * nc + j] = U[sl] @ Y[sl]
    storages = np.array([c.hamiltonian(x[xs[k]], ctxs[k]) for k, c in enumerate(comps)])
    return xdot, powers, storages


def _same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def test_make_context_is_an_ordinary_frozen_context():
    sig = {"a": np.ones(2)}
    ctx = _make_context(0.5, 1, sig)
    assert type(ctx) is Context and ctx == Context(0.5, 1, sig) and ctx.signals is sig
    assert dataclasses.replace(ctx, signals={}) == Context(t=0.5, mode=1, signals={})
    with pytest.raises(dataclasses.FrozenInstanceError):
        ctx.t = 1.0


def test_chain_hot_path_is_bit_identical_to_the_reference(rng):
    net = _chain()
    for _ in range(5):
        t, x = float(rng.uniform(0, 2)), rng.normal(size=net.n_states)
        xdot, powers = net.rhs_and_powers(t, x, ())
        rx, rp, rs = _reference(net, t, x, ())
        assert _same(xdot, rx) and _same(powers, rp)
        assert _same(net._rhs_and_powers_flat(t, x, ()), np.concatenate([rx, rp]))
        assert _same(net.rhs(t, x, ()), rx)
        assert _same(net.storages(t, x, ()), rs)
        assert powers[-2] != 0.0 and powers[-1] == 0.0  # the driven end supplies, the wall does not


@pytest.mark.parametrize("mode", [(0,), (1,)])
def test_scenario_hot_path_is_bit_identical_to_the_reference(rng, mode):
    net = _scenario()
    x0 = net.initial_state()
    for _ in range(3):
        t, x = float(rng.uniform(0, 2)), x0 + rng.normal(0, 1e-3, net.n_states)
        rx, rp, rs = _reference(net, t, x, mode)
        xdot, powers = net.rhs_and_powers(t, x, mode)
        assert _same(xdot, rx) and _same(powers, rp)
        assert _same(net._rhs_and_powers_flat(t, x, mode), np.concatenate([rx, rp]))
        assert _same(net.storages(t, x, mode), rs)
        sw = net.switching_functions(t, x, mode)
        ctx = _reference_switch_ctx(net, t, x, mode)
        sl = net.component_slice("contact")
        assert _same(sw, np.array([net.components["contact"].switching_function(x[sl], ctx)]))


def _reference_switch_ctx(net, t, x, mode):
    arm, hum = net.components["arm"], net.components["human"]
    sa, sh = net.component_slice("arm"), net.component_slice("human")
    sig = {
        "head_pose": arm.signals(x[sa], Context(t, 0, {}))["head_pose"],
        "surface_pose": hum.signals(x[sh], Context(t, 0, {}))["surface_pose"],
    }
    return Context(t, mode[0], sig)


def test_returned_arrays_are_new_and_kept_by_later_calls(rng):
    net = _chain()
    x = rng.normal(size=net.n_states)
    a, pa = net.rhs_and_powers(0.1, x, ())
    fa = net._rhs_and_powers_flat(0.1, x, ())
    keep = (a.copy(), pa.copy(), fa.copy())
    net.rhs_and_powers(0.7, -x, ())
    net._rhs_and_powers_flat(0.7, -x, ())
    assert _same(a, keep[0]) and _same(pa, keep[1]) and _same(fa, keep[2])
    assert not np.shares_memory(a, pa)
    s1 = net.switching_functions(0.1, x, ())
    assert s1.shape == (0,)


def test_switching_functions_ask_only_for_the_signals_read(rng):
    """The event path reads the arm's lean ``signal("head_pose")`` (fresh states: forward kinematics
    only) and the human's default ``signal`` (``signals()[name]``); values bitwise the reference's."""
    from phmassage.system import AbstractPHSystem

    net = _scenario()
    arm, hum = net.components["arm"], net.components["human"]
    assert type(hum).signal is AbstractPHSystem.signal and type(arm).signal is not AbstractPHSystem.signal
    x0 = net.initial_state()
    sl = net.component_slice("contact")
    for mode in ((0,), (1,)):
        for _ in range(3):
            t, x = float(rng.uniform(0, 2)), x0 + rng.normal(0, 1e-3, net.n_states)
            sw = net.switching_functions(t, x, mode)
            ctx = _reference_switch_ctx(net, t, x, mode)
            assert _same(sw, np.array([net.components["contact"].switching_function(x[sl], ctx)]))
            sh = net.component_slice("human")
            assert _same(hum.signal("surface_pose", x[sh]), hum.signals(x[sh])["surface_pose"])
