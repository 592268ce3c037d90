"""The back ends of a sweep (``serial``, ``processes``, ``dask``; described in :mod:`phmassage.tasks.sweep`).

Each is a context manager: entering it acquires what it needs (worker processes, a Dask cluster
or a connection to a scheduler) and fails there, before any point runs, with a one-line
:class:`~phmassage.errors.ResourceError` (an unreachable scheduler, a missing optional
dependency naming the extra to install); :meth:`rows` then yields the rows of the points in the
order they finish; leaving it (at the end, on an exception, Ctrl-C or SIGTERM) stops every
worker process and cluster it started. Every back end calls the same top-level worker
:func:`~phmassage.tasks.sweep.worker.run_point`; :data:`RUNNERS` maps a back-end name to its class.

Local services listen on the loopback interface only: a local Dask cluster binds its scheduler,
workers and HTTP server to 127.0.0.1, and serves the dashboard (on a free port) only when asked
(``dashboard=True``, ``phmassage sweep --dashboard``).
"""

from __future__ import annotations

import importlib
import os
import sys
import time

from ...errors import ResourceError
from ..names import BACKENDS
from .pool import ProcessPool
from .worker import failed_row, run_point

__all__ = [
    "BACKENDS",
    "RUNNERS",
    "SerialBackend",
    "ProcessBackend",
    "DaskBackend",
    "require_extra",
    "run_serial",
    "run_processes",
    "run_dask",
]

#: seconds to wait for a Dask scheduler given by address
CONNECT_TIMEOUT = 10.0


def require_extra(module: str, extra: str, what: str):
    """Import `module`, or raise a one-line :class:`ResourceError` naming the extra that installs it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ResourceError(
            f"{what} needs the optional dependency {module.split('.')[0]!r}, which is not installed: "
            f"pip install 'phmassage[{extra}]'"
        ) from None


def _args(spec, i, timeout_s):
    return (i, spec.overrides(i), spec.task, spec.scenario, spec.controller, spec.duration, timeout_s)


class _Backend:
    """Shared plumbing: the spec, the per-point timeout, entering and leaving."""

    def __init__(self, spec, *, point_timeout=None, **_):
        self.spec = spec
        self.point_timeout = point_timeout

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release what :meth:`__enter__` acquired (nothing here)."""

    def failed(self, i: int, message: str) -> dict:
        s = self.spec
        return failed_row(i, s.overrides(i), s.task, s.scenario, s.controller, message)


class SerialBackend(_Backend):
    """The points one after the other in this process."""

    def rows(self, todo):
        for i in todo:
            yield run_point(*_args(self.spec, i, self.point_timeout))


class ProcessBackend(_Backend):
    """The points on `workers` local processes (:class:`~.pool.ProcessPool`; default all cores)."""

    def __init__(self, spec, *, workers=None, point_timeout=None, **_):
        super().__init__(spec, point_timeout=point_timeout)
        self.workers = workers
        self.pool = None

    def rows(self, todo):
        n = min(self.workers or os.cpu_count() or 1, len(todo))
        self.pool = ProcessPool(
            n,
            run_point,
            self.failed,
            point_timeout=self.point_timeout,
            preload=[run_point.__module__],  # import phmassage once, not per worker
        )
        yield from self.pool.run([(i, _args(self.spec, i, self.point_timeout)) for i in todo])

    def close(self) -> None:
        if self.pool is not None:
            self.pool.close()


class DaskBackend(_Backend):
    """The points on the Dask scheduler `scheduler`, else on a local cluster of `dask_local` workers.

    A point that crashed its worker on every retry (:class:`distributed.KilledWorker`) is a
    failed row, as any other failed run. The local cluster listens on 127.0.0.1 only; its
    dashboard is served (on a free port, link on stderr) only with `dashboard`.
    """

    def __init__(
        self, spec, *, workers=None, scheduler=None, dask_local=None, dashboard=False, point_timeout=None, **_
    ):
        super().__init__(spec, point_timeout=point_timeout)
        distributed = require_extra("distributed", "sweep", "the dask back end")
        self.cluster = None
        if scheduler is not None:
            try:
                self.client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError, ValueError) as exc:
                raise ResourceError(
                    f"cannot reach the Dask scheduler `scheduler` = {scheduler!r} within "
                    f"{CONNECT_TIMEOUT:g} s: {exc}"
                ) from None
        else:
            n = dask_local or workers or os.cpu_count() or 1
            self.cluster = distributed.LocalCluster(
                n_workers=n,
                processes=True,
                threads_per_worker=1,
                host="127.0.0.1",
                # the scheduler's HTTP server on a free loopback port (":0" would bind every
                # interface); the dashboard pages only when asked for
                dashboard_address="127.0.0.1:0",
                scheduler_kwargs={"dashboard": bool(dashboard)},
                silence_logs=40,
            )
            self.client = distributed.Client(self.cluster)
            if dashboard:
                print(f"phmassage: dashboard at {self.client.dashboard_link}", file=sys.stderr)

    def rows(self, todo):
        from distributed import KilledWorker, as_completed

        spec = self.spec
        futures = [
            self.client.submit(
                run_point,
                *_args(spec, i, self.point_timeout),
                pure=False,
                key=f"phmassage-sweep-{os.getpid()}-{time.monotonic_ns()}-{i}",
            )
            for i in todo
        ]
        point_of = {fut.key: i for fut, i in zip(futures, todo)}
        try:
            for fut in as_completed(futures):
                try:
                    yield fut.result()
                except KilledWorker as exc:  # the point crashed its worker (every retry): a failed row
                    yield self.failed(point_of[fut.key], f"KilledWorker: {exc}")
        finally:
            self.client.cancel([f for f in futures if not f.done()])

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


#: back-end name → class, ``RUNNERS[name](spec, *, workers, scheduler, dask_local, dashboard, point_timeout)``
RUNNERS = {"serial": SerialBackend, "processes": ProcessBackend, "dask": DaskBackend}


def _generator(name):
    def run(spec, todo, **options):
        with RUNNERS[name](spec, **options) as backend:
            yield from backend.rows(todo)

    run.__name__ = f"run_{name}"
    run.__doc__ = (
        f"Rows of the points `todo` of `spec` on the ``{name}`` back end ({RUNNERS[name].__name__})."
    )
    return run


run_serial = _generator("serial")
run_processes = _generator("processes")
run_dask = _generator("dask")
