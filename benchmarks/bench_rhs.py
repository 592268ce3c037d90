"""Cost of the network's hot-path calls on the default pressing run, µs per call (one JSON line).

Simulates the default pressing scenario (``build_scenario("lying", "pressing", controller="A")``)
for `--duration` s, then replays, on states between its save points (quarter steps, in time
order, as the solver's calls come), ``Network.rhs_and_powers`` (``rhs_us``), ``Network.storages``
(``storages_us``, at the save points), ``Network.switching_functions`` (``switching_us``) and
``Network.jacobian_and_powers`` (``jacobian_us``, every 10th point).  Each figure is the fastest
of `--repeat` passes: a steadier figure than ``bench_simulate.py``'s in-run ``rhs_us`` for
comparing versions of the hot path.

Usage::

    .venv/bin/python benchmarks/bench_rhs.py [--duration 4] [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import time


def _best(fn, points, repeat):
    best = float("inf")
    for _ in range(repeat):
        fresh = [(t, x + 0.0, m) for t, x, m in points]  # new arrays: the memos key on bytes
        t0 = time.perf_counter()
        for t, x, m in fresh:
            fn(t, x, m)
        best = min(best, time.perf_counter() - t0)
    return round(1e6 * best / len(points), 2)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=4.0, help="simulated time, s")
    ap.add_argument("--repeat", type=int, default=5, help="passes; the fastest is reported")
    args = ap.parse_args(argv)
    from phmassage.tasks.run import simulate_scenario
    from phmassage.tasks.scenarios import build_scenario

    sc = build_scenario("lying", "pressing", controller="A", duration=args.duration)
    res = simulate_scenario(sc)
    net = sc.network
    saved = [(float(t), x, tuple(int(v) for v in m)) for t, x, m in zip(res.t, res.x, res.mode)]
    between = []
    for (t0, x0, m0), (t1, x1, _) in zip(saved[:-1], saved[1:]):
        for a in (0.0, 0.25, 0.5, 0.75):
            between.append((t0 + a * (t1 - t0), x0 + a * (x1 - x0), m0))
    row = {
        "rhs_us": _best(net.rhs_and_powers, between, args.repeat),
        "storages_us": _best(net.storages, saved, args.repeat),
        "switching_us": _best(net.switching_functions, between, args.repeat),
        "jacobian_us": _best(net.jacobian_and_powers, between[::10], args.repeat),
        "points": len(between),
    }
    print(json.dumps(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
