"""Parameter sweeps: coupled-stability and performance maps over dotted parameters.

A sweep runs one task in one scenario at many points of parameter space (any dotted name of
:func:`phmassage.tasks.config.parameter_names`, e.g. ``controller.stiffness``,
``tissue.exponent``, ``human.mass``) and summarises every run by one flat row. The points come
from a full Cartesian grid (:func:`grid_points`, first name varies slowest) or from a seeded
Latin-hypercube or uniform sample (:func:`sample_points`, ``numpy.random.default_rng(seed)``);
either way they are deterministic and numbered ``point = 0, 1, …``.

The runs go through one of three back ends, chosen by name:

``"serial"``
    one after the other in this process;
``"processes"``
    local worker processes (:mod:`.pool`: ``forkserver`` context, ``spawn`` where forkserver is
    unavailable; all cores by default) watched one point at a time: a worker that dies fails
    only its point (``WorkerDied``) and is replaced;
``"dask"``
    a Dask distributed cluster: an existing scheduler (``scheduler="tcp://host:8786"``; its
    workers must have phmassage installed) or a :class:`distributed.LocalCluster` of
    ``dask_local`` single-threaded worker processes, listening on 127.0.0.1 only (its
    dashboard only with ``dashboard=True``).

Each back end calls the same top-level worker :func:`run_point` ``(point, overrides, task,
scenario, controller, duration, timeout_s) -> dict``; a ``point_timeout`` makes an overrunning
point a failed row (``PointTimeout``). Ctrl-C and SIGTERM end every worker and cluster the sweep
started; the journal keeps every finished row. Every finished row is appended to the CSV journal
``sweep.journal.csv`` in the output folder and flushed at once, so an interrupted sweep, run
again with the same arguments, skips the finished points and runs only the rest. A failing run
(a value a parameter record refuses, a solver failure, the penetration limit, a dead worker, a
timeout) is a row with its message in the ``error`` column; the sweep goes on. A swept value that
does not even parse as its parameter (a word for a number) is refused before any point runs.

The final table, ordered by point index whatever the back end, is written as ``sweep.csv``
and then ``sweep.parquet`` (pyarrow, checked before any point runs; its columns typed whatever
the failures), beside ``sweep.json`` (the sweep's specification). Runs are
deterministic, so the tables of two back ends are identical except for the timing columns.

The package, one idea per module: :mod:`.points` (grid, sample, their ``--grid``/``--sample``
forms), :mod:`.spec` (:class:`SweepSpec`, :func:`make_spec`), :mod:`.rows` (columns, types, the
text form of a cell), :mod:`.worker` (:func:`run_point`), :mod:`.pool` (the local worker
processes), :mod:`.backends`, :mod:`.journal`
(resume, torn lines dropped), :mod:`.table` (CSV and Parquet) and :mod:`.runner`
(:func:`run_sweep`, :class:`SweepResult`).
"""

from __future__ import annotations

from .backends import BACKENDS
from .journal import JOURNAL
from .points import grid_points, parse_grid, parse_sample, sample_points
from .rows import METRIC_COLUMNS, TIMING_COLUMNS
from .runner import SweepResult, run_sweep
from .spec import SPEC_JSON, SweepSpec, make_spec
from .table import TABLE_CSV, TABLE_PARQUET, comparable, read_table
from .worker import run_point

__all__ = [
    "BACKENDS",
    "METRIC_COLUMNS",
    "TIMING_COLUMNS",
    "SweepSpec",
    "SweepResult",
    "grid_points",
    "sample_points",
    "parse_grid",
    "parse_sample",
    "make_spec",
    "run_point",
    "run_sweep",
    "comparable",
    "read_table",
    "JOURNAL",
    "SPEC_JSON",
    "TABLE_CSV",
    "TABLE_PARQUET",
]
