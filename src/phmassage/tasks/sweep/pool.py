"""The local process pool of the ``processes`` back end: one point per worker at a time, watched.

Why not :class:`concurrent.futures.ProcessPoolExecutor`: when one of its workers dies, the whole
pool is broken and every pending point fails with ``BrokenProcessPool``, and nothing says which
point killed it. Here the parent knows which point each worker runs, so:

* a worker that dies (killed, out of memory, a crash in compiled code) fails only its own point,
  with the exit code or signal in the ``error`` column, and is replaced;
* a point that runs longer than ``point_timeout`` (plus :data:`TIMEOUT_GRACE`, the time the
  worker's own alarm gets to stop it cleanly, :func:`~phmassage.tasks.sweep.worker.run_point`)
  has its worker killed and replaced, and is a failed row;
* shutting down (the end, an exception, Ctrl-C, SIGTERM) terminates every worker (SIGTERM, then
  SIGKILL after :data:`STOP_GRACE`) and waits for them;
* a worker that exits with an error before it is ready (it sends :data:`READY` first) stops the
  run with a :class:`~phmassage.errors.ResourceError`: it failed while Python started it, most
  often re-importing the main module (a script calling the sweep at its top level, without
  ``if __name__ == "__main__":``), and every other worker would fail the same way;
* a worker whose parent disappears (SIGKILL of the sweep) exits on its own: it holds the read
  end of a *lifeline* pipe whose only write end is the parent's, and a thread of the worker
  exits the process when that pipe reaches end of file.

Workers ignore SIGINT (Ctrl-C reaches the whole process group; the parent decides) and are
started with the ``forkserver`` context (``spawn`` where forkserver is unavailable), so they
inherit no file descriptor of the parent but the two pipes they are given.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from multiprocessing.connection import wait

from ...errors import ResourceError

__all__ = ["ProcessPool", "READY", "TIMEOUT_GRACE", "STOP_GRACE", "worker_main"]

#: seconds a worker gets beyond ``point_timeout`` before it is killed
TIMEOUT_GRACE = 5.0
#: seconds between SIGTERM and SIGKILL at shutdown
STOP_GRACE = 1.0
#: the first message of a worker: it started (Python's start-up, the main module's import, passed)
READY = "phmassage-worker-ready"


def _watch_lifeline(lifeline) -> None:
    try:
        lifeline.recv_bytes()  # blocks until the parent writes (never) or is gone (EOF)
    except (EOFError, OSError):
        pass
    os._exit(70)


def worker_main(tasks, lifeline, function) -> None:
    """A worker: run ``function(*args)`` for each ``args`` received on `tasks`, send back the result.

    Top-level (picklable for forkserver and spawn). Sends :data:`READY` first. Ends on ``None``,
    on end of file of `tasks` or of `lifeline` (the parent is gone).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_lifeline, args=(lifeline,), daemon=True).start()
    tasks.send(READY)
    while True:
        try:
            job = tasks.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        tasks.send(function(*job))


@dataclass
class _Worker:
    process: multiprocessing.process.BaseProcess
    tasks: object  # the parent's end of the duplex task pipe
    lifeline: object  # the parent's (only) write end of the lifeline
    point: int | None = None
    started: float = 0.0
    ready: bool = False  # it sent READY


class ProcessPool:
    """Up to `n_workers` worker processes running `function` on jobs; see the module docstring.

    Parameters
    ----------
    n_workers : int
    function : callable
        Top-level, picklable; called as ``function(*args)`` in a worker; returns a picklable row.
    failed_row : callable
        ``failed_row(point, message) -> row`` for a point whose worker died or timed out.
    point_timeout : float or None
        Seconds; None for no limit.
    preload : sequence of str
        Modules the forkserver imports once (so that workers start without importing them).
    """

    def __init__(
        self,
        n_workers: int,
        function: Callable,
        failed_row: Callable[[int, str], dict],
        *,
        point_timeout: float | None = None,
        preload: Sequence[str] = (),
    ):
        methods = multiprocessing.get_all_start_methods()
        self._ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
        if self._ctx.get_start_method() == "forkserver" and preload:
            self._ctx.set_forkserver_preload(list(preload))
        self.n_workers = int(n_workers)
        self.function = function
        self.failed_row = failed_row
        self.point_timeout = point_timeout
        self._workers: list[_Worker] = []
        self.n_replaced = 0  # workers started to replace one that died or timed out

    # ------------------------------------------------------------------ workers
    def _start(self) -> _Worker:
        parent_tasks, child_tasks = self._ctx.Pipe(duplex=True)
        life_r, life_w = self._ctx.Pipe(duplex=False)
        proc = self._ctx.Process(target=worker_main, args=(child_tasks, life_r, self.function), daemon=True)
        proc.start()
        child_tasks.close()
        life_r.close()
        worker = _Worker(proc, parent_tasks, life_w)
        self._workers.append(worker)
        return worker

    def _stop(self, worker: _Worker, *, kill: bool = False) -> None:
        proc = worker.process
        if proc.is_alive():
            proc.kill() if kill else proc.terminate()
        for conn in (worker.tasks, worker.lifeline):
            conn.close()
        self._workers.remove(worker)

    def pids(self) -> list[int]:
        """Process ids of the live workers."""
        return [w.process.pid for w in self._workers if w.process.is_alive()]

    def close(self) -> None:
        """Terminate every worker (SIGTERM, SIGKILL after :data:`STOP_GRACE`) and wait for them."""
        procs = [w.process for w in self._workers]
        for w in list(self._workers):
            self._stop(w)
        deadline = time.monotonic() + STOP_GRACE
        for p in procs:
            p.join(max(0.0, deadline - time.monotonic()))
        for p in procs:
            if p.is_alive():
                p.kill()
                p.join()

    def __enter__(self) -> ProcessPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ running
    def _dispatch(self, pending: list, running: dict) -> None:
        """Send the next pending jobs to idle workers (started as needed) up to `n_workers` running."""
        for w in [w for w in self._workers if w.point is None and not w.process.is_alive()]:
            self._stop(w)  # an idle worker that died: replaced below if needed
        while pending and len(running) < self.n_workers:
            idle = next((w for w in self._workers if w.point is None), None) or self._start()
            point, args = pending[-1]
            try:
                idle.tasks.send(args)
            except OSError:  # it died while idle: replace it
                self._stop(idle, kill=True)
                continue
            pending.pop()
            idle.point, idle.started = point, time.monotonic()
            running[point] = idle

    def run(self, jobs: Sequence[tuple[int, tuple]]) -> Iterator[dict]:
        """Run ``(point, args)`` jobs; yield each row as it finishes (a failed row if its worker died).

        The workers that finished get their next jobs before the rows are yielded, so they do not
        wait while the caller journals the rows."""
        pending = list(reversed(jobs))
        running: dict[int, _Worker] = {}
        while pending or running:
            self._dispatch(pending, running)
            timeout = None
            if self.point_timeout is not None:
                limit = self.point_timeout + TIMEOUT_GRACE
                first = min(w.started for w in running.values())
                timeout = max(0.0, first + limit - time.monotonic())
            by_handle = {}
            for w in running.values():
                by_handle[w.tasks] = w
                by_handle[w.process.sentinel] = w
            ready = wait(list(by_handle), timeout)
            done = {by_handle[h].point: by_handle[h] for h in ready}
            rows = []
            for point, w in done.items():
                row = None
                if w.tasks.poll():
                    try:
                        row = w.tasks.recv()
                    except (EOFError, OSError):
                        row = None
                if row == READY:
                    w.ready = True
                    continue
                if row is None:  # the worker died on this point
                    w.process.join(1.0)
                    if not w.ready and w.process.exitcode is not None and w.process.exitcode > 0:
                        raise ResourceError(_startup_text(w.process.exitcode))
                    row = self.failed_row(point, _death_text(w.process.exitcode))
                    self._stop(w, kill=True)
                    self.n_replaced += 1
                else:
                    w.point = None
                del running[point]
                rows.append(row)
            if self.point_timeout is not None:
                now = time.monotonic()
                for point, w in list(running.items()):
                    if now - w.started > self.point_timeout + TIMEOUT_GRACE:
                        self._stop(w, kill=True)
                        w.process.join(1.0)
                        self.n_replaced += 1
                        del running[point]
                        rows.append(
                            self.failed_row(
                                point,
                                f"PointTimeout: point {point} ran longer than `point_timeout` = "
                                f"{self.point_timeout:g} s; its worker was stopped",
                            )
                        )
            if rows:
                self._dispatch(pending, running)
            yield from rows


def _startup_text(exitcode) -> str:
    return (
        f"the sweep's worker processes cannot start: one exited with code {exitcode} before running "
        "any point (its traceback is on stderr). Each worker imports the main module again: a script "
        'that calls `run_sweep` must call it under `if __name__ == "__main__":`, and its top level '
        "must import without error."
    )


def _death_text(exitcode) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"WorkerDied: the worker running this point was killed by {name}"
    return f"WorkerDied: the worker running this point exited with code {exitcode}"
