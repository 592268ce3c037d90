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
``speedup`` (the first back end's wall / this wall) and ``same_table`` (the table equals the first
back end's without the wall-time columns). Timings are printed, never asserted. If dask or
pyarrow is missing the script prints ``{"missing": ...}`` and exits 0.

Usage::

    .venv/bin/python benchmarks/bench_sweep.py [--points 8] [--duration 1.0] [--workers N]
        [--backends serial,processes,dask]

Issue 16's sweep figure is ``--points 48 --workers 2 --backends processes``; compare trees in one
sitting by running it with ``PYTHONPATH=<tree>/src`` for each, interleaved.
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
    spec = make_spec(duration=args.duration, grid={"controller.damping": dampings})
    options = {"serial": {}, "processes": {"workers": args.workers}, "dask": {"dask_local": args.workers}}
    runs = [(b, options[b]) for b in backends]
    serial_wall = None
    serial_rows = None
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        for backend, kwargs in runs:
            t0 = time.perf_counter()
            res = run_sweep(spec, os.path.join(tmp, backend), backend=backend, progress=False, **kwargs)
            wall = time.perf_counter() - t0
            if serial_wall is None:
                serial_wall, serial_rows = wall, comparable(res.rows)
            run_times = [r["wall_time_s"] for r in res.rows if r["wall_time_s"] is not None]
            line = {
                "backend": backend,
                "workers": kwargs.get("workers", kwargs.get("dask_local", 1)),
                "points": spec.n_points,
                "duration_s": args.duration,
                "wall_s": round(wall, 3),
                "points_per_s": round(spec.n_points / wall, 3),
                "run_s_mean": round(sum(run_times) / max(len(run_times), 1), 3),
                "speedup": round(serial_wall / wall, 3),
                "same_table": comparable(res.rows) == serial_rows,
                "failed": res.n_failed,
            }
            print(json.dumps(line), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
