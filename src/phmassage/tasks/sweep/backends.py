"""The back ends of a sweep (``serial``, ``processes``, ``dask``; described in :mod:`phmassage.tasks.sweep`).

Each calls the same top-level worker :func:`~phmassage.tasks.sweep.worker.run_point` and yields
its rows in the order they finish; :data:`RUNNERS` maps a back-end name to its generator.
"""

from __future__ import annotations

import os
import time

from ..names import BACKENDS
from .worker import run_point

__all__ = ["BACKENDS", "RUNNERS", "run_serial", "run_processes", "run_dask"]


def run_serial(spec, todo, **_):
    """Run the points `todo` of `spec` one after the other in this process."""
    for i in todo:
        yield run_point(i, spec.overrides(i), spec.task, spec.scenario, spec.controller, spec.duration)


def run_processes(spec, todo, *, workers=None, **_):
    """Run the points `todo` on `workers` local processes (forkserver, else spawn; default all cores)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    if ctx.get_start_method() == "forkserver":
        ctx.set_forkserver_preload([run_point.__module__])  # import phmassage once, not per worker
    n = min(workers or os.cpu_count() or 1, len(todo))
    pool = ProcessPoolExecutor(max_workers=n, mp_context=ctx)
    try:
        futures = [
            pool.submit(
                run_point, i, spec.overrides(i), spec.task, spec.scenario, spec.controller, spec.duration
            )
            for i in todo
        ]
        for fut in as_completed(futures):
            yield fut.result()
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def run_dask(spec, todo, *, workers=None, scheduler=None, dask_local=None, **_):
    """Run the points `todo` on the Dask scheduler `scheduler`, else on a local cluster.

    A point that crashed its worker on every retry (:class:`distributed.KilledWorker`) is a
    failed row, as any other failed run.
    """
    from distributed import Client, KilledWorker, LocalCluster, as_completed

    cluster = None
    if scheduler is not None:
        client = Client(scheduler)
    else:
        n = dask_local or workers or os.cpu_count() or 1
        cluster = LocalCluster(
            # ":0": the scheduler's HTTP server on a free port (with None it still tries 8787, and
            # the cluster fails to start when anything else holds that port)
            n_workers=n,
            processes=True,
            threads_per_worker=1,
            dashboard_address=":0",
            silence_logs=40,
        )
        client = Client(cluster)
    try:
        futures = [
            client.submit(
                run_point,
                i,
                spec.overrides(i),
                spec.task,
                spec.scenario,
                spec.controller,
                spec.duration,
                pure=False,
                key=f"phmassage-sweep-{os.getpid()}-{time.monotonic_ns()}-{i}",
            )
            for i in todo
        ]
        point_of = {fut.key: i for fut, i in zip(futures, todo)}
        for fut in as_completed(futures):
            try:
                yield fut.result()
            except KilledWorker as exc:  # the point crashed its worker (every retry): a failed row
                i = point_of[fut.key]
                row = {
                    "point": i,
                    "task": spec.task,
                    "scenario": spec.scenario,
                    "controller": spec.controller,
                }
                yield row | {"error": f"KilledWorker: {exc}", "warnings": ""}
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


#: back-end name → generator of finished rows ``(spec, todo, *, workers, scheduler, dask_local)``
RUNNERS = {"serial": run_serial, "processes": run_processes, "dask": run_dask}
