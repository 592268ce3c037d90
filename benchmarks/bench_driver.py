"""What the lean driver saves over ``solve_ivp``: counts on the default run, one JSON line per driver.

Scenario: ``build_scenario("lying", "pressing")`` (controller A), 10 s by default, simulated by
``phmassage.tasks.run.simulate_scenario`` with ``driver="solve_ivp"`` (scipy's ``solve_ivp``,
``dense_output=True``) and ``driver="lean"`` (:mod:`phmassage.simulate.driver`), interleaved
(a warm-up run first: a scenario's first run differs from later ones).

Keys: ``driver``, ``switching_calls`` (calls of ``network.switching_functions``),
``dense_outputs`` (interpolants built: ``OdeSolver.dense_output`` calls), ``rhs_calls``,
``nfev``, ``steps`` (accepted steps: ``n_dense`` of ``solve_ivp``), ``events``, ``identical``
(the lean run's ``t``, ``x`` and ledger lines ``np.array_equal`` to ``solve_ivp``'s), and
``wall_s`` (median of ``--repeat`` interleaved runs; printed, never asserted; the A/B ratio
``lean_over_solve_ivp`` in the last line).  Counts are exact; wall times are noisy on a shared
machine.

Usage::

    .venv/bin/python benchmarks/bench_driver.py [--duration 10] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
from scipy.integrate import OdeSolver

from phmassage.tasks.run import simulate_scenario
from phmassage.tasks.scenarios import build_scenario

DRIVERS = ("solve_ivp", "lean")


class Counter:
    """Counts calls of a method of a class (patched on the class, restored by :meth:`close`)."""

    def __init__(self, cls, name):
        self.cls, self.name, self.n = cls, name, 0
        self.original = getattr(cls, name)
        original = self.original

        def counted(obj, *args, **kwargs):
            self.n += 1
            return original(obj, *args, **kwargs)

        setattr(cls, name, counted)

    def close(self):
        setattr(self.cls, self.name, self.original)


def run(scenario, driver):
    switching = Counter(type(scenario.network), "switching_functions")
    dense = Counter(OdeSolver, "dense_output")
    try:
        t0 = time.perf_counter()
        res = simulate_scenario(scenario, driver=driver)
        wall = time.perf_counter() - t0
    finally:
        switching.close()
        dense.close()
    return res, wall, switching.n, dense.n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    scenario = build_scenario("lying", "pressing", duration=a.duration)
    simulate_scenario(scenario)  # warm-up
    walls = {d: [] for d in DRIVERS}
    rows = {}
    for _ in range(a.repeat):
        for driver in DRIVERS:
            res, wall, n_switch, n_dense = run(scenario, driver)
            walls[driver].append(wall)
            rows[driver] = (res, n_switch, n_dense)
    ref = rows["solve_ivp"][0]
    for driver in DRIVERS:
        res, n_switch, n_dense = rows[driver]
        same = (
            np.array_equal(res.t, ref.t)
            and np.array_equal(res.x, ref.x)
            and all(np.array_equal(res.ledger.line(k), ref.ledger.line(k)) for k in ref.ledger.line_names)
        )
        row = {
            "driver": driver,
            "switching_calls": n_switch,
            "dense_outputs": n_dense,
            "rhs_calls": res.stats.rhs_calls,
            "nfev": res.stats.nfev,
            "events": len(res.events),
            "identical": bool(same),
            "wall_s": statistics.median(walls[driver]),
        }
        print(json.dumps(row), flush=True)
    ratio = statistics.median(walls["lean"]) / statistics.median(walls["solve_ivp"])
    print(json.dumps({"lean_over_solve_ivp": ratio, "repeat": a.repeat}))


if __name__ == "__main__":
    main()
