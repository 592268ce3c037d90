"""CVODE against LSODA on the default pressing run, interleaved in one process (ratios, not times).

Scenario: ``build_scenario("lying", "pressing", controller="A")``, 10 s, the scenario's own
settings (rtol 1e-7, atol 1e-9, max_step 0.01 s, the network's Jacobian, save_dt 0.01 s); the
``CVODE`` rows change only ``method`` (and ``rtol`` where the row says so).  Each row runs
`--repeats` times, the rows taking turns, and keeps its fastest run.  One JSON line per row:
``solver``, ``rtol``, ``wall_over_sim`` (s per simulated s), ``rhs_calls``, ``jac_calls``,
``events``, ``ledger_residual_rel``, ``force_rel_to_lsoda`` (max |f_n − f_n,LSODA| over the peak
LSODA force), and ``wall_ratio``, ``rhs_ratio`` to the LSODA row.  Timings are printed, never
asserted.  Without scikit-sundae the script prints ``{"missing": "scikit-sundae"}`` and exits 0.

Usage::

    .venv/bin/python benchmarks/bench_cvode.py [--duration 10] [--repeats 3] [--rtols 1e-7,1e-9,1e-10]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--rtols", default="1e-7,1e-9,1e-10", help="CVODE rows: comma-separated rtol")
    a = ap.parse_args()
    if importlib.util.find_spec("sksundae") is None:
        print(json.dumps({"missing": "scikit-sundae"}))
        return
    from phmassage.tasks.report import analyze
    from phmassage.tasks.run import simulate_scenario
    from phmassage.tasks.scenarios import build_scenario

    sc = build_scenario("lying", "pressing", controller="A", duration=a.duration)
    rows = [("LSODA", {})] + [("CVODE", {"method": "CVODE", "rtol": float(r)}) for r in a.rtols.split(",")]
    simulate_scenario(sc, method="CVODE", max_rhs_calls=50, throw=False)  # import, first solve
    best: dict[int, tuple] = {}
    for _ in range(a.repeats):
        for k, (_, options) in enumerate(rows):
            t0 = time.perf_counter()
            res = simulate_scenario(sc, **options)
            wall = time.perf_counter() - t0
            if k not in best or wall < best[k][0]:
                best[k] = (wall, res)
    ref_wall, ref = best[0]
    f_ref = analyze(sc, ref).normal_force
    for k, (solver, options) in enumerate(rows):
        wall, res = best[k]
        f = analyze(sc, res).normal_force
        force = float(np.max(np.abs(f - f_ref)) / np.max(np.abs(f_ref))) if f.shape == f_ref.shape else None
        row = {
            "solver": solver,
            "rtol": options.get("rtol", sc.sim.rtol),
            "wall_over_sim": wall / a.duration,
            "rhs_calls": res.stats.rhs_calls,
            "jac_calls": res.stats.jac_calls,
            "events": len(res.events),
            "ledger_residual_rel": res.ledger.residual_rel,
            "force_rel_to_lsoda": force,
            "wall_ratio": wall / ref_wall,
            "rhs_ratio": res.stats.rhs_calls / ref.stats.rhs_calls,
        }
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
