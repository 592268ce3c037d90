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

The last line gives the ratios ``reference / plan`` and ``python / plan`` per call.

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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=4.0, help="simulated time, s")
    ap.add_argument("--repeat", type=int, default=7, help="passes; the fastest is reported")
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
    ratios = {"row": "ratios"}
    for row in rows:
        if row != "plan":
            for fig, v in best[row].items():
                ratios[f"{row}/plan.{fig}"] = round(v / best["plan"][fig], 3)
    print(json.dumps(ratios))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
