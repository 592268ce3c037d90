"""Benchmark the sweep back ends: speed-up of a process pool and a Dask cluster over serial.

Sweep: pressing on a person lying, controller A, ``--points`` points (default 8: a grid of
``controller.damping`` values), ``--duration`` simulated seconds each (default 1 s). Each back
end of ``--backends`` (default all three) runs the same points into its own temporary folder;
the wall time includes starting the pool or the cluster, so it is what a user waits for.

First line: ``build_s_first`` and ``build_s_cached``, the wall time of building the default
scenario (10 s of pressing) in this process the first time and again (the inverse kinematics and
the model from :mod:`phmassage.tasks.build_cache`). Then one JSON line per back end:

``backend``, ``workers``, ``points``, ``duration_s`` (simulated per run), ``wall_s``,
``points_per_s`` (points / wall), ``run_s_mean`` (mean wall time of one run inside its worker),
``speedup`` (the first row's wall / this wall) and ``same_table`` (the table equals the first
row's of the same method, without the wall-time columns). ``--set NAME=VALUE`` (repeatable) fixes a
parameter at every point, as ``phmassage sweep --set`` does; ``--methods LSODA,CVODE`` runs every
back end once per solver (``sim.method``, a ``method`` key in each row; CVODE needs the ``cvode``
extra), all in one run so that their ratios compare. Timings are printed, never asserted. If dask
or pyarrow is missing the script prints ``{"missing": ...}`` and exits 0.

Usage::

    .venv/bin/python benchmarks/bench_sweep.py [--points 8] [--duration 1.0] [--workers N]
        [--backends serial,processes,dask]

Issue 16's sweep figure is ``--points 48 --workers 2 --backends processes`` (with ``--methods
LSODA,CVODE``: the default solver and the CVODE option side by side); compare trees in one sitting
by running it with ``PYTHONPATH=<tree>/src`` for each, interleaved.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=8)
    parser.add_argument("--duration", type=float, default=1.0)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--backends", default="serial,processes,dask")
    parser.add_argument(
        "--set",
        dest="fixed",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="fix a parameter at every point (repeatable), e.g. sim.rtol=1e-8",
    )
    parser.add_argument(
        "--methods",
        default="",
        help="comma-separated solvers (sim.method) to run each back end with, e.g. LSODA,CVODE "
        "(default: the scenario's own)",
    )
    args = parser.parse_args(argv)
    backends = [b.strip() for b in args.backends.split(",") if b.strip()]
    try:
        if "dask" in backends:
            import distributed  # noqa: F401
        import pyarrow  # noqa: F401
    except ImportError as exc:
        print(json.dumps({"missing": str(exc)}))
        return 0
    from phmassage.tasks.scenarios import build_scenario
    from phmassage.tasks.sweep import comparable, make_spec, run_sweep

    builds = []
    for _ in range(2):
        t0 = time.perf_counter()
        build_scenario("lying", "pressing")
        builds.append(time.perf_counter() - t0)
    print(json.dumps({"build_s_first": round(builds[0], 4), "build_s_cached": round(builds[1], 4)}))
    dampings = [2.0 + 2.0 * i for i in range(args.points)]
    methods = [m.strip() for m in args.methods.split(",") if m.strip()] or [None]
    specs = {
        m: make_spec(
            duration=args.duration,
            grid={"controller.damping": dampings},
            fixed=[*args.fixed, *([f"sim.method={m}"] if m else [])],
        )
        for m in methods
    }
    options = {"serial": {}, "processes": {"workers": args.workers}, "dask": {"dask_local": args.workers}}
    runs = [(m, b, options[b]) for m in methods for b in backends]
    first_wall = None
    first_rows = {}
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        for method, backend, kwargs in runs:
            spec = specs[method]
            t0 = time.perf_counter()
            res = run_sweep(
                spec, os.path.join(tmp, f"{method}-{backend}"), backend=backend, progress=False, **kwargs
            )
            wall = time.perf_counter() - t0
            if first_wall is None:
                first_wall = wall
            first_rows.setdefault(method, comparable(res.rows))
            run_times = [r["wall_time_s"] for r in res.rows if r["wall_time_s"] is not None]
            line = {
                "backend": backend,
                **({"method": method} if method else {}),
                "workers": kwargs.get("workers", kwargs.get("dask_local", 1)),
                "points": spec.n_points,
                "duration_s": args.duration,
                "wall_s": round(wall, 3),
                "points_per_s": round(spec.n_points / wall, 3),
                "run_s_mean": round(sum(run_times) / max(len(run_times), 1), 3),
                "speedup": round(first_wall / wall, 3),
                "same_table": comparable(res.rows) == first_rows[method],
                "failed": res.n_failed,
            }
            print(json.dumps(line), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
