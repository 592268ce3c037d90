"""What the lean driver saves over ``solve_ivp``: counts on the default run, one JSON line per driver.

Scenario: ``build_scenario("lying", "pressing")`` (controller A), 10 s by default, simulated by
``phmassage.tasks.run.simulate_scenario`` with ``driver="solve_ivp"`` (scipy's ``solve_ivp``,
``dense_output=True``) and ``driver="lean"`` (:mod:`phmassage.simulate.driver`), interleaved
(a warm-up run first: a scenario's first run differs from later ones).

Keys: ``driver``, ``switching_calls`` (calls of ``network.switching_functions``),
``dense_outputs`` (interpolants built: ``OdeSolver.dense_output`` calls), ``rhs_calls``,
``nfev``, ``steps`` (accepted steps: ``n_dense`` of ``solve_ivp``), ``events``, ``identical``
(the lean run's ``t``, ``x`` and ledger lines ``np.array_equal`` to ``solve_ivp``'s), and
``wall_s`` (median of ``--repeat`` interleaved runs) and ``outside_rhs_cpu_s`` (process CPU time
of the run less that inside the network's right-hand sides and Jacobians: what the driver, the
guards and the saving cost), and their A/B ratios in the last line (printed, never asserted).
Counts are exact; times are noisy on a shared machine, the CPU time outside the right-hand side
less so.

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
    """Counts calls of a method of a class and their CPU time (patched on the class, restored by
    :meth:`close`)."""

    def __init__(self, cls, name):
        self.cls, self.name, self.n, self.cpu = cls, name, 0, 0.0
        self.original = getattr(cls, name)
        original = self.original

        def counted(obj, *args, **kwargs):
            self.n += 1
            t0 = time.process_time()
            try:
                return original(obj, *args, **kwargs)
            finally:
                self.cpu += time.process_time() - t0

        setattr(cls, name, counted)

    def close(self):
        setattr(self.cls, self.name, self.original)


def run(scenario, driver):
    """One run: the result, wall and CPU time, and the counters."""
    cls = type(scenario.network)
    counters = {
        "switching": Counter(cls, "switching_functions"),
        "dense": Counter(OdeSolver, "dense_output"),
        "rhs": Counter(cls, "rhs_and_powers_stacked"),
        "jac": Counter(cls, "jacobian_and_powers"),
    }
    try:
        t0, c0 = time.perf_counter(), time.process_time()
        res = simulate_scenario(scenario, driver=driver)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        for c in counters.values():
            c.close()
    return res, wall, cpu, counters


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    scenario = build_scenario("lying", "pressing", duration=a.duration)
    simulate_scenario(scenario)  # warm-up
    walls = {d: [] for d in DRIVERS}
    outside = {d: [] for d in DRIVERS}
    rows = {}
    for _ in range(a.repeat):
        for driver in DRIVERS:
            res, wall, cpu, counters = run(scenario, driver)
            walls[driver].append(wall)
            outside[driver].append(cpu - counters["rhs"].cpu - counters["jac"].cpu)
            rows[driver] = (res, counters["switching"].n, counters["dense"].n)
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
            "outside_rhs_cpu_s": statistics.median(outside[driver]),
        }
        print(json.dumps(row), flush=True)
    ratio = statistics.median(walls["lean"]) / statistics.median(walls["solve_ivp"])
    outside_ratio = statistics.median(outside["lean"]) / statistics.median(outside["solve_ivp"])
    print(json.dumps({"lean_over_solve_ivp": ratio, "outside_rhs_lean_over_solve_ivp": outside_ratio}))


if __name__ == "__main__":
    main()
