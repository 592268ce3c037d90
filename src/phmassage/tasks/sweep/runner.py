"""The entry of a sweep: :func:`run_sweep` runs the points not yet journaled and writes the table."""

from __future__ import annotations

import contextlib
import inspect
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ..._validation import require_choice, require_positive
from ...errors import ParameterError, ResourceError
from ..run import check_output_folder
from .backends import BACKENDS, RUNNERS, require_extra
from .journal import JOURNAL, Journal, finished_rows
from .rows import column_types, normalise_row
from .spec import SPEC_JSON, SweepSpec
from .table import TABLE_CSV, TABLE_PARQUET, arrow_table, write_table

__all__ = ["SweepResult", "run_sweep"]


@dataclass
class SweepResult:
    """The table of a finished sweep and where it was written."""

    #: What was swept (task, scenario, points, fixed overrides).
    spec: SweepSpec
    #: One dict per point, in point order, keyed by :attr:`columns`: ``point``, the swept values,
    #: then ``METRIC_COLUMNS`` (the metrics, ``error``: None or the failure's message, ``warnings``,
    #: ``wall_time_s``).
    rows: list[dict]
    #: The table's columns, in order.
    columns: list[str]
    #: The output folder.
    folder: Path
    #: ``sweep.csv`` and ``sweep.parquet`` in it.
    csv_path: Path
    parquet_path: Path
    #: Rows taken from the journal of an earlier, interrupted sweep.
    n_resumed: int = 0
    #: Points that had failed in that journal, run again.
    n_retried: int = 0
    #: Wall-clock time of the sweep, s.
    wall_time_s: float = 0.0
    #: Figures drawn from the table (``phmassage sweep`` sets it: :func:`~phmassage.sweep_plots.plot_sweep`).
    figures: list[Path] = field(default_factory=list)

    @property
    def n_failed(self) -> int:
        """Number of rows with an ``error``."""
        return sum(1 for r in self.rows if r["error"])

    def to_arrow(self):
        """The table as a :class:`pyarrow.Table`."""
        return arrow_table(self.rows, self.columns, column_types(self.spec))

    def summary_text(self) -> str:
        """One line: points, resumed, failed, coupled stable, wall time, where the table is."""
        stable = sum(1 for r in self.rows if r["coupled_stable"])
        # a run whose books did not close certifies nothing either way (TaskAnalysis.books_close)
        open_books = sum(1 for r in self.rows if r["coupled_stable"] is False and r["books_close"] is False)
        uncertified = f", {open_books} not certified: their books did not close" if open_books else ""
        retried = f", {self.n_retried} failed points retried" if self.n_retried else ""
        return (
            f"sweep of {len(self.rows)} points ({self.n_resumed} resumed{retried}, {self.n_failed} failed, "
            f"{stable} coupled stable{uncertified}) in {self.wall_time_s:.1f} s; table: "
            f"{self.csv_path}, {self.parquet_path}"
        )


class _Progress:
    """Progress on stderr: a tqdm bar on a terminal (when tqdm is installed), else a line per point."""

    def __init__(self, total: int, done: int, mode):
        self.total, self.count = total, done
        self._bar = None
        if mode is None:
            mode = sys.stderr.isatty()
            if mode:
                try:
                    from tqdm import tqdm

                    self._bar = tqdm(total=total, initial=done, unit="point", file=sys.stderr)
                except ImportError:
                    pass
            else:
                mode = True  # a line per point when not on a terminal
        self.mode = mode

    def update(self, row: dict) -> None:
        self.count += 1
        if self._bar is not None:
            self._bar.update(1)
        elif self.mode:
            status = (
                f"error: {row['error']}"
                if row["error"]
                else (
                    f"peak f_n {row['peak_normal_force_N']:.2f} N, coupled stable "
                    f"{'yes' if row['coupled_stable'] else 'no'}"
                )
            )
            print(f"[{self.count}/{self.total}] point {row['point']}: {status}", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _remove(paths: list[Path]) -> None:
    """Remove the files and the (then empty) folder a sweep that did not start created."""
    for path in paths:
        with contextlib.suppress(OSError):
            path.rmdir() if path.is_dir() else path.unlink()


def _refuse_in_worker_import() -> None:
    """ResourceError if this call runs in a worker process importing the main module again.

    The ``forkserver`` and ``spawn`` start methods run the main script of the parent again in each
    worker, as module ``__mp_main__`` (:mod:`multiprocessing`, "Safe importing of main module"):
    a top-level ``run_sweep`` call would start a sweep inside every worker.
    """
    frame = inspect.currentframe()
    while frame is not None:
        if frame.f_code.co_name == "<module>" and frame.f_globals.get("__name__") == "__mp_main__":
            raise ResourceError(
                "`run_sweep` was called while a worker process of the 'processes' back end imports "
                "the main module again (as `__mp_main__`): call it under "
                '`if __name__ == "__main__":` in your script.'
            )
        frame = frame.f_back


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM raises KeyboardInterrupt here (if nobody else handles it), so the sweep shuts down cleanly."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        yield  # the caller's handler (the command line has one) stays in charge
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt("SIGTERM")

    signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def run_sweep(
    spec: SweepSpec,
    out,
    *,
    backend: str = "processes",
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: int | None = None,
    progress: bool | None = None,
    on_row: Callable[[dict], None] | None = None,
    dashboard: bool = False,
    point_timeout: float | None = None,
) -> SweepResult:
    """Run every point of `spec` not yet in the journal of `out`; write the table; return it.

    A point the journal holds as failed (its error, a timeout, a worker that died) is run again:
    a resumed sweep retries its failed points (``n_retried``; the summary says how many).

    Parameters
    ----------
    spec : SweepSpec
        From :func:`make_spec`.
    out : path-like
        Output folder: ``sweep.json``, ``sweep.journal.csv``, ``sweep.csv``, ``sweep.parquet``.
    backend : {"serial", "processes", "dask"}
    workers : int or None
        Worker processes of the ``processes`` back end (default: all cores); the size of the
        local Dask cluster when neither `scheduler` nor `dask_local` is given.
    scheduler : str or None
        Address of a running Dask scheduler (``dask`` back end).
    dask_local : int or None
        Start a :class:`distributed.LocalCluster` of this many single-threaded worker processes.
    progress : bool or None
        None: a tqdm bar on a terminal, else a line per finished point on stderr; False: quiet.
    on_row : callable or None
        Called with each finished row after it is journaled; its exceptions (and a
        KeyboardInterrupt) stop the sweep, leaving the journal to resume from.
    dashboard : bool
        Serve the dashboard of a local Dask cluster (on 127.0.0.1, a free port; the link on
        stderr). Off by default.
    point_timeout : float or None
        Wall-clock limit of one point, s; a point past it is a failed row (``PointTimeout``),
        and the ``processes`` back end replaces a worker that does not stop by itself.

    Ctrl-C and SIGTERM (when no other handler is installed) stop the sweep cleanly: every worker
    process and cluster it started is ended, the journal holds every row finished so far, and
    the same call resumes from it. A worker that dies fails only the point it was running.

    Returns
    -------
    SweepResult

    Raises
    ------
    ParameterError
        For a bad back end or worker count, or an `out` folder holding a different sweep's
        journal; nothing runs in that case.
    ResourceError
        For a missing optional dependency (pyarrow; distributed for ``dask``: the message names
        the extra), an `out` that cannot be written, an unreachable scheduler; nothing runs.
        Also when ``sweep.parquet`` cannot be written, after ``sweep.csv`` is.
        Also when the workers of the ``processes`` back end fail at start-up (a script calling
        ``run_sweep`` at its top level, without the ``__main__`` guard); no table is written, and
        an `out` that held no journal is left as it was.
    FileFormatError
        For an `out` folder whose ``sweep.json`` or journal is not one.
    """
    _refuse_in_worker_import()
    require_choice("backend", backend, BACKENDS)
    for name, value in (("workers", workers), ("dask_local", dask_local)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
            raise ParameterError(f"`{name}` must be a positive integer; got {value!r}.")
    if scheduler is not None and dask_local is not None:
        raise ParameterError("give at most one of `scheduler` and `dask_local`.")
    if (scheduler is not None or dask_local is not None) and backend != "dask":
        raise ParameterError(f"`scheduler` and `dask_local` need backend 'dask'; got {backend!r}.")
    if dashboard and (backend != "dask" or scheduler is not None):
        raise ParameterError(
            "`dashboard` is the dashboard of a local Dask cluster: backend 'dask', no `scheduler`."
        )
    if point_timeout is not None:
        point_timeout = require_positive("point_timeout", point_timeout, scalar=True)
    require_extra("pyarrow.parquet", "sweep", "a sweep (its table sweep.parquet)")
    folder = Path(out)
    check_output_folder(folder, (TABLE_CSV, TABLE_PARQUET, SPEC_JSON, JOURNAL))
    created = [p for p in (folder / SPEC_JSON, folder / JOURNAL, folder) if not p.exists()]
    folder.mkdir(parents=True, exist_ok=True)
    types = column_types(spec)
    columns = spec.columns()
    done = finished_rows(folder, spec, types)
    retried = sorted(i for i, row in done.items() if row["error"])  # failed (timed out, died): again
    for i in retried:
        del done[i]
    n_resumed = len(done)
    todo = [i for i in range(spec.n_points) if i not in done]
    wall0 = time.perf_counter()
    with _sigterm_as_interrupt():
        options = dict(
            workers=workers,
            scheduler=scheduler,
            dask_local=dask_local,
            dashboard=dashboard,
            point_timeout=point_timeout,
        )
        with RUNNERS[backend if todo else "serial"](spec, **options) as runner:
            journal = Journal(folder / JOURNAL, columns, [done[i] for i in sorted(done)])
            bar = _Progress(spec.n_points, n_resumed, progress)
            rows = runner.rows(todo)
            n_new = 0
            try:
                for raw in rows:
                    row = normalise_row(raw, spec, types)
                    done[row["point"]] = row
                    journal.append(row)
                    n_new += 1
                    bar.update(row)
                    if on_row is not None:
                        on_row(row)
            except ResourceError:
                if not n_new and folder / JOURNAL in created:  # workers that could not start
                    journal.close()
                    _remove(created)
                raise
            finally:
                rows.close()
                journal.close()
                bar.close()
    ordered = [done[i] for i in range(spec.n_points)]
    paths = write_table(folder, ordered, columns, types)
    return SweepResult(
        spec=spec,
        rows=ordered,
        columns=columns,
        folder=folder,
        csv_path=paths.csv,
        parquet_path=paths.parquet,
        n_resumed=n_resumed,
        n_retried=len(retried),
        wall_time_s=time.perf_counter() - wall0,
    )
