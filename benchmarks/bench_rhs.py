"""Cost of the network's hot-path calls on the default pressing run, µs per call, and their ratios.

Simulates the default pressing scenario (``build_scenario("lying", "pressing", controller="A")``)
for `--duration` s, then replays, on states between its save points (quarter steps, in time
order, as the solver's calls come), ``Network.rhs_and_powers_stacked`` (``rhs_us``),
``Network.storages`` (``storages_us``, at the save points), ``Network.switching_functions``
(``switching_us``), ``Network.port_values`` of the head port (``ports_us``, at the save points)
and ``Network.jacobian_and_powers`` (``jacobian_us``, every 10th point).

Rows, measured in one process with their passes interleaved (so that a load on the machine
weighs on every row alike: for each figure, the rows' passes alternate); each figure is the
fastest of `--repeat` passes:

* ``plan``: the per-mode evaluation plans (``network.plan = True``, the default);
* ``reference``: the generic evaluation (``network.plan = False``);
* ``python``: the plans over a network built with ``kernels="python"`` (the components' law
  kernels as plain Python), beside ``plan`` on one built with ``kernels="numba"`` (when numba is
  installed; the first compile happens before the passes).

The ``glue`` row is the network's own cost: the same network with every component replaced by
a stub returning its recorded results at one state (``Network(declaration)`` of the stubs), the
plans against the reference path, per call of ``rhs_and_powers_stacked``, ``storages`` and
``switching_functions`` over `--glue-points` states.  The last line gives the ratios
``reference / plan`` and ``python / plan`` per call.

Usage::

    .venv/bin/python benchmarks/bench_rhs.py [--duration 4] [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import time


def _pass(fn, points) -> float:
    fresh = [(t, x + 0.0, m) for t, x, m in points]  # new arrays: the caches key on the bytes
    t0 = time.perf_counter()
    for t, x, m in fresh:
        fn(t, x, m)
    return 1e6 * (time.perf_counter() - t0) / len(points)


def _calls(net, saved, between):
    """``{figure: (callable (t, x, mode), points)}`` of one network."""
    head = "arm.tool"

    def ports(t, x, m):
        return net.port_values(t, x, m, (head,))

    return {
        "rhs_us": (net.rhs_and_powers_stacked, between),
        "storages_us": (net.storages, saved),
        "switching_us": (net.switching_functions, between),
        "ports_us": (ports, saved),
        "jacobian_us": (net.jacobian_and_powers, between[::10]),
    }


class _Stub:
    """A component that returns its recorded results (everything else is the component's)."""

    def __init__(self, comp, x, u, ctx, published):
        self._comp = comp
        self._signals = published
        self._y = comp.outputs(x, u if comp.has_feedthrough else None, ctx) if comp.n_inputs else None
        self._sdp = comp.state_derivative_and_powers(x, u, ctx)
        self._h = comp.hamiltonian(x, ctx)

    def __getattr__(self, name):
        return getattr(self._comp, name)

    def signals(self, x, ctx):
        return self._signals

    def outputs(self, x, u=None, ctx=None):
        return self._y

    def state_derivative_and_powers(self, x, u, ctx=None):
        return self._sdp

    def state_derivative(self, x, u, ctx=None):
        return self._sdp[0]

    def hamiltonian(self, x, ctx=None):
        return self._h

    def switching_function(self, x, ctx):
        return 0.1


def _glue(net, t, x, mode, n_points, repeat) -> dict:
    """µs per call of the network alone (stub components), plans and reference path."""
    import dataclasses

    import numpy as np

    from phmassage.network import Network

    ctxs, U, _ = net.mode_plan(mode).inputs(t, x)
    stubs = {}
    for k, (name, comp) in enumerate(net.components.items()):
        xi = x[net.component_slice(name)]
        us = [net.port_slice(f"{name}.{p.name}") for p in comp.ports]
        u = np.concatenate([U[sl] for sl in us]) if us else np.zeros(0)
        published = comp.signals(xi, ctxs[k]) if comp.signal_outputs else {}
        stubs[name] = _Stub(comp, xi, u, ctxs[k], published)
    stub = Network(dataclasses.replace(net.declaration, components=stubs))
    xs = [(t, x + 1e-9 * i, mode) for i in range(n_points)]
    best = {}
    for fig, name in (
        ("rhs_us", "rhs_and_powers_stacked"),
        ("storages_us", "storages"),
        ("switching_us", "switching_functions"),
    ):
        for _ in range(repeat):
            for plan in (True, False):
                stub.plan = plan
                key = (plan, fig)
                best[key] = min(best.get(key, float("inf")), _pass(getattr(stub, name), xs))
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=4.0, help="simulated time, s")
    ap.add_argument("--repeat", type=int, default=7, help="passes; the fastest is reported")
    ap.add_argument("--glue-points", type=int, default=5000, help="states of the glue row")
    args = ap.parse_args(argv)
    from phmassage.kernels import numba_available
    from phmassage.tasks.run import simulate_scenario
    from phmassage.tasks.scenarios import build_scenario

    def build(kernels):
        return build_scenario("lying", "pressing", controller="A", duration=args.duration, kernels=kernels)

    sc = build("auto")
    res = simulate_scenario(sc)
    saved = [(float(t), x, tuple(int(v) for v in m)) for t, x, m in zip(res.t, res.x, res.mode)]
    between = []
    for (t0, x0, m0), (t1, x1, _) in zip(saved[:-1], saved[1:]):
        for a in (0.0, 0.25, 0.5, 0.75):
            between.append((t0 + a * (t1 - t0), x0 + a * (x1 - x0), m0))
    net = sc.network
    rows = {"plan": (net, True), "reference": (net, False)}
    if net.kernels == "numba" and numba_available():
        rows["python"] = (build("python").network, True)
    best = {r: {} for r in rows}
    calls = {row: _calls(network, saved, between) for row, (network, _) in rows.items()}
    for fig in calls["plan"]:  # the passes compared run next to each other
        for _ in range(args.repeat):
            for row, (network, plan) in rows.items():
                network.plan = plan
                fn, points = calls[row][fig]
                best[row][fig] = min(best[row].get(fig, float("inf")), _pass(fn, points))
    net.plan = True
    for row in rows:
        line = {"row": row, "kernels": rows[row][0].kernels, "plan": rows[row][1]}
        line.update({k: round(v, 2) for k, v in best[row].items()})
        line["points"] = len(between)
        print(json.dumps(line))
    glue = _glue(net, *saved[len(saved) // 2], args.glue_points, args.repeat)
    for plan in (True, False):
        line = {"row": "glue", "plan": plan}
        line.update({fig: round(v, 2) for (p, fig), v in glue.items() if p == plan})
        print(json.dumps(line))
    ratios = {"row": "ratios"}
    for fig in ("rhs_us", "storages_us", "switching_us"):
        ratios[f"glue.reference/plan.{fig}"] = round(glue[(False, fig)] / glue[(True, fig)], 3)
    for row in rows:
        if row != "plan":
            for fig, v in best[row].items():
                ratios[f"{row}/plan.{fig}"] = round(v / best["plan"][fig], 3)
    print(json.dumps(ratios))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
