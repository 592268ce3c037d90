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
    a :class:`concurrent.futures.ProcessPoolExecutor` with the ``forkserver`` context
    (``spawn`` where forkserver is unavailable), all cores by default;
``"dask"``
    a Dask distributed cluster: an existing scheduler (``scheduler="tcp://host:8786"``; its
    workers must have phmassage installed) or a :class:`distributed.LocalCluster` of
    ``dask_local`` single-threaded worker processes (its HTTP server on a free port).

Each back end calls the same top-level worker :func:`run_point` ``(point, overrides, task,
scenario, controller, duration) -> dict``. Every finished row is appended to the CSV journal
``sweep.journal.csv`` in the output folder and flushed at once, so an interrupted sweep, run
again with the same arguments, skips the finished points and runs only the rest. A failing run
(a value a parameter record refuses, a solver failure, the penetration limit) is a row with its
message in the ``error`` column; the sweep goes on.

The final table, ordered by point index whatever the back end, is written as ``sweep.csv``
and ``sweep.parquet`` (pyarrow), beside ``sweep.json`` (the sweep's specification). Runs are
deterministic, so the tables of two back ends are identical except for the timing columns
:data:`TIMING_COLUMNS` (wall time), which :func:`comparable` drops before a comparison.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._validation import require_choice
from ..errors import ParameterError
from .config import apply_overrides, parameter_names, parse_assignment, parse_value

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
]

BACKENDS = ("serial", "processes", "dask")

#: result columns of every row, after ``point`` and the swept parameters, with their types
METRIC_COLUMNS: dict[str, str] = {
    "task": "string",
    "scenario": "string",
    "controller": "string",
    "duration_s": "float",
    "peak_normal_force_N": "float",
    "mean_normal_force_N": "float",
    "contact_fraction": "float",
    "energy_dissipated_J": "float",
    "ledger_residual_max_J": "float",
    "ledger_residual_rel": "float",
    "coupled_stable": "bool",
    "max_penetration_m": "float",
    "force_ripple_N": "float",
    "loss_of_contact_count": "int",
    "min_tank_energy_J": "float",
    "solver_status": "int",
    "solver_message": "string",
    "error": "string",
    "warnings": "string",
    "wall_time_s": "float",
}

#: columns that depend on the machine and its load; dropped by :func:`comparable`
TIMING_COLUMNS = ("wall_time_s",)

JOURNAL = "sweep.journal.csv"
TABLE_CSV = "sweep.csv"
TABLE_PARQUET = "sweep.parquet"
SPEC_JSON = "sweep.json"


# ----------------------------------------------------------------------------------------------
# points


def grid_points(grid: Mapping[str, Sequence] | Sequence[tuple[str, Sequence]]):
    """The full Cartesian product of per-parameter values, first name varying slowest.

    Parameters
    ----------
    grid : mapping or sequence of (name, values)
        Dotted parameter name → the values it takes, in order.

    Returns
    -------
    names : tuple of str
    points : list of tuple
        One tuple of values per point, in :func:`itertools.product` order.

    Raises
    ------
    ParameterError
        If a name repeats or has no values.

    Examples
    --------
    >>> grid_points({"tissue.stiffness": [1e3, 2e3], "tissue.exponent": [1.5]})
    (('tissue.stiffness', 'tissue.exponent'), [(1000.0, 1.5), (2000.0, 1.5)])
    """
    items = list(grid.items()) if isinstance(grid, Mapping) else [tuple(i) for i in grid]
    names = tuple(name for name, _ in items)
    _require_distinct("grid", names)
    for name, values in items:
        if len(values) == 0:
            raise ParameterError(f"`grid` entry `{name}` has no values.")
    return names, [tuple(p) for p in itertools.product(*(list(v) for _, v in items))]


def sample_points(
    ranges: Mapping[str, tuple] | Sequence[tuple],
    n: int,
    *,
    seed: int = 0,
    method: str = "lhs",
):
    """`n` points drawn from per-parameter ranges with ``numpy.random.default_rng(seed)``.

    Parameters
    ----------
    ranges : mapping or sequence of (name, (lo, hi)) or (name, (lo, hi, "log"))
        Bounds of each dotted parameter; ``"log"`` samples uniformly in log(value)
        (``0 < lo``).
    n : int
        Number of points, ≥ 1.
    seed : int
        Seed of the generator; the same seed gives the same points.
    method : {"lhs", "uniform"}
        Latin hypercube (one point per stratum of width 1/n in every dimension, strata paired by
        independent permutations) or independent uniform draws.

    Returns
    -------
    names : tuple of str
    points : list of tuple of float

    Raises
    ------
    ParameterError
        For ``n < 1``, an unknown method, a repeated name or bad bounds.

    Examples
    --------
    >>> names, pts = sample_points({"human.mass": (10.0, 20.0)}, 4, seed=1)
    >>> sorted(int(p[0] // 2.5) for p in pts)  # one point in each quarter of [10, 20]
    [4, 5, 6, 7]
    """
    require_choice("method", method, ("lhs", "uniform"))
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ParameterError(f"`n` must be a positive integer; got {n!r}.")
    items = list(ranges.items()) if isinstance(ranges, Mapping) else [tuple(i) for i in ranges]
    names = tuple(name for name, _ in items)
    _require_distinct("sample", names)
    bounds = []
    for name, rng_ in items:
        lo, hi, *rest = tuple(rng_)
        is_log = bool(rest) and rest[0] == "log"
        if rest and not is_log:
            raise ParameterError(f"`sample` entry `{name}`: the third field must be 'log'; got {rest[0]!r}.")
        lo, hi = float(lo), float(hi)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise ParameterError(f"`sample` entry `{name}` needs finite lo ≤ hi; got {lo!r}:{hi!r}.")
        if is_log and lo <= 0.0:
            raise ParameterError(f"`sample` entry `{name}` on a log scale needs lo > 0; got {lo!r}.")
        bounds.append((lo, hi, is_log))
    rng = np.random.default_rng(seed)
    d = len(bounds)
    if method == "lhs":
        u = np.empty((n, d))
        for j in range(d):
            u[:, j] = (rng.permutation(n) + rng.random(n)) / n
    else:
        u = rng.random((n, d))
    cols = []
    for j, (lo, hi, is_log) in enumerate(bounds):
        if is_log:
            cols.append(np.exp(np.log(lo) + u[:, j] * (np.log(hi) - np.log(lo))))
        else:
            cols.append(lo + u[:, j] * (hi - lo))
    return names, [tuple(float(c[i]) for c in cols) for i in range(n)]


def parse_grid(text: str) -> tuple[str, list]:
    """Parse ``"name=v1,v2,..."`` (values as ``--set`` parses them) or ``"name=lo:hi:n"`` (linspace).

    Examples
    --------
    >>> parse_grid("tissue.stiffness=1e3,2e3")
    ('tissue.stiffness', [1000.0, 2000.0])
    >>> parse_grid("human.mass=10:20:3")
    ('human.mass', [10.0, 15.0, 20.0])
    """
    name, values = _split("grid", text)
    if ":" in values and "," not in values:
        parts = values.split(":")
        try:
            lo, hi, k = float(parts[0]), float(parts[1]), int(parts[2])
            if len(parts) != 3 or k < 1:
                raise ValueError
        except (ValueError, IndexError):
            raise ParameterError(f"`--grid` takes name=v1,v2,... or name=lo:hi:n; got {text!r}.") from None
        return name, [float(v) for v in np.linspace(lo, hi, k)]
    out = []
    for part in values.split(","):
        if part.strip():
            v = parse_value(part)
            out.append(float(v) if isinstance(v, int) and not isinstance(v, bool) else v)
    if not out:
        raise ParameterError(f"`--grid` entry `{name}` has no values; got {text!r}.")
    return name, out


def parse_sample(text: str) -> tuple[str, tuple]:
    """Parse ``"name=lo:hi"`` or ``"name=lo:hi:log"``.

    Examples
    --------
    >>> parse_sample("tissue.stiffness=1e3:1e4:log")
    ('tissue.stiffness', (1000.0, 10000.0, 'log'))
    """
    name, values = _split("sample", text)
    parts = [p.strip() for p in values.split(":")]
    try:
        if len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] != "log"):
            raise ValueError
        bounds = (float(parts[0]), float(parts[1]), *parts[2:])
    except ValueError:
        raise ParameterError(f"`--sample` takes name=lo:hi or name=lo:hi:log; got {text!r}.") from None
    return name, bounds


def _split(option: str, text: str) -> tuple[str, str]:
    if "=" not in text or not text.split("=", 1)[0].strip():
        raise ParameterError(f"`--{option}` takes name=values; got {text!r}.")
    name, values = text.split("=", 1)
    return name.strip(), values


def _require_distinct(option: str, names: Sequence[str]) -> None:
    seen = set()
    for name in names:
        if name in seen:
            raise ParameterError(f"`{option}` names `{name}` twice.")
        seen.add(name)
    if not names:
        raise ParameterError(f"`{option}` needs at least one parameter.")


# ----------------------------------------------------------------------------------------------
# the specification


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs: one task, scenario and controller at numbered parameter points.

    Attributes
    ----------
    task, scenario, controller : str
    duration : float or None
        Simulated time per run, s (None: the scenario's ``sim.duration``).
    parameters : tuple of str
        The swept dotted names, one column each.
    points : tuple of tuple
        Values of `parameters` at point 0, 1, …
    fixed : tuple of (str, object)
        Overrides applied at every point (``--set``), before the swept values.
    """

    task: str
    scenario: str
    controller: str
    duration: float | None
    parameters: tuple[str, ...]
    points: tuple[tuple, ...]
    fixed: tuple[tuple[str, object], ...] = ()

    @property
    def n_points(self) -> int:
        """Number of points."""
        return len(self.points)

    def overrides(self, point: int) -> list[tuple[str, object]]:
        """The override list of point `point`: the fixed ones, then the swept values."""
        return [*self.fixed, *zip(self.parameters, self.points[point])]

    def columns(self) -> list[str]:
        """Column order of the table: ``point``, the swept parameters, :data:`METRIC_COLUMNS`."""
        return ["point", *self.parameters, *METRIC_COLUMNS]

    def to_json(self) -> dict:
        """The specification as plain JSON values (written to ``sweep.json``; resume checks it)."""
        return {
            "task": self.task,
            "scenario": self.scenario,
            "controller": self.controller,
            "duration": self.duration,
            "parameters": list(self.parameters),
            "points": [[_plain(v) for v in p] for p in self.points],
            "fixed": [[n, _plain(v)] for n, v in self.fixed],
        }


def _plain(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v


def make_spec(
    task: str = "pressing",
    scenario: str = "lying",
    *,
    controller: str = "A",
    duration: float | None = None,
    grid=None,
    sample=None,
    n: int | None = None,
    seed: int = 0,
    method: str = "lhs",
    fixed=(),
) -> SweepSpec:
    """Build and check a :class:`SweepSpec` before anything runs.

    Parameters
    ----------
    task, scenario, controller : str
        As :func:`~phmassage.tasks.scenarios.build_scenario`.
    duration : float or None
        Simulated time per run, s.
    grid : mapping or sequence of (name, values), optional
        Cartesian grid (:func:`grid_points`); exclusive with `sample`.
    sample : mapping or sequence of (name, (lo, hi[, "log"])), optional
        Ranges to sample (:func:`sample_points`) with `n`, `seed`, `method`.
    n, seed, method
        See :func:`sample_points`.
    fixed : iterable of (name, value) or "name=value" strings
        Overrides applied at every point.

    Raises
    ------
    ParameterError
        For a bad task, scenario, controller or duration; an unknown parameter name (swept or
        fixed; with close matches, the message of :func:`~phmassage.tasks.config.apply_overrides`);
        a fixed value its record refuses; neither or both of `grid` and `sample`. Swept *values*
        are not checked here: a value a record refuses fails only its own point.
    """
    from .references import TASKS
    from .scenarios import CONTROLLERS, SCENARIOS, scenario_config

    require_choice("task", task, TASKS)
    require_choice("scenario", scenario, SCENARIOS)
    require_choice("controller", controller, CONTROLLERS)
    if duration is not None:
        duration = float(duration)
        if not (math.isfinite(duration) and duration > 0.0):
            raise ParameterError(f"`duration` must be positive and finite; got {duration!r}.")
    if (grid is None) == (sample is None):
        raise ParameterError("give exactly one of `grid` and `sample`.")
    if grid is not None:
        names, points = grid_points(grid)
    else:
        if n is None:
            raise ParameterError("`n` (number of sample points) is required with `sample`.")
        names, points = sample_points(sample, n, seed=seed, method=method)
    fixed_items = tuple(parse_assignment(f) if isinstance(f, str) else tuple(f) for f in fixed)
    clash = set(names) & {name for name, _ in fixed_items}
    if clash:
        raise ParameterError(f"{', '.join(f'`{c}`' for c in sorted(clash))} both swept and fixed (`--set`).")
    # the scenario config once: names are checked (with close matches) and fixed values validated
    config = apply_overrides(scenario_config(scenario, task), fixed_items)
    known = set(parameter_names(config))
    defaults = [(name, _default(config, name) if name in known else None) for name in names]
    apply_overrides(config, defaults)  # unknown names: ParameterError with close matches
    return SweepSpec(
        task=task,
        scenario=scenario,
        controller=controller,
        duration=duration,
        parameters=tuple(names),
        points=tuple(tuple(_plain(v) for v in p) for p in points),
        fixed=fixed_items,
    )


def _default(config, name: str):
    section, fieldname = name.split(".", 1)
    return getattr(config[section], fieldname)


# ----------------------------------------------------------------------------------------------
# one point


def run_point(point: int, overrides, task: str, scenario: str, controller: str, duration) -> dict:
    """Build, simulate and analyse one sweep point; return its flat result row.

    Top-level and picklable: this is what every back end ships to its workers. It never raises
    for a failed run: the exception's type and message go to the ``error`` column and the metric
    columns are None. Warnings raised during the run are recorded in the ``warnings`` column
    (and not raised), so every back end sees the same outcome.

    Parameters
    ----------
    point : int
        Point index.
    overrides : list of (str, object)
        Dotted overrides of this point.
    task, scenario, controller : str
    duration : float or None
        Simulated time, s.

    Returns
    -------
    dict
        ``point``, each override's value under its dotted name, and :data:`METRIC_COLUMNS`.
    """
    from .report import analyze
    from .run import simulate_scenario
    from .scenarios import build_scenario

    row: dict = {"point": int(point)}
    for name, value in overrides:
        row[name] = _plain(value)
    row.update(dict.fromkeys(METRIC_COLUMNS))
    row.update(task=task, scenario=scenario, controller=controller, error="", warnings="")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            built = build_scenario(
                scenario, task, controller=controller, overrides=overrides, duration=duration
            )
            wall0 = time.perf_counter()
            result = simulate_scenario(built)
            analysis = analyze(built, result)
            wall = time.perf_counter() - wall0
            m = analysis.metrics
            row.update(
                duration_s=float(m["duration_s"]),
                peak_normal_force_N=float(m["peak_normal_force_N"]),
                mean_normal_force_N=float(m["mean_normal_force_N"]),
                contact_fraction=float(m["contact_fraction"]),
                energy_dissipated_J=float(m["energy_dissipated_J"]),
                ledger_residual_max_J=float(m["ledger_residual_max_J"]),
                ledger_residual_rel=float(m["ledger_residual_rel"]),
                coupled_stable=bool(analysis.coupled_stable),
                max_penetration_m=float(m["max_penetration_m"]),
                force_ripple_N=float(m["force_ripple_N"]),
                loss_of_contact_count=int(m["loss_of_contact_count"]),
                min_tank_energy_J=_min_tank_energy(built, result),
                solver_status=int(result.status),
                solver_message=str(result.message),
                wall_time_s=wall,
            )
        except Exception as exc:  # a failed run is a row, never the end of the sweep
            row["error"] = f"{type(exc).__name__}: {exc}"
    row["warnings"] = "; ".join(sorted({f"{w.category.__name__}: {w.message}" for w in caught}))
    return row


def _min_tank_energy(built, result) -> float | None:
    ctrl = built.network.components["controller"]
    if getattr(ctrl, "tank", None) is None:
        return None
    return float(np.min(ctrl.tank_energy(result.state("controller.tank"))))


# ----------------------------------------------------------------------------------------------
# the table, its journal and its files


def _type_of_values(values) -> str:
    vals = [v for v in values if v is not None]
    if vals and all(isinstance(v, bool | np.bool_) for v in vals):
        return "bool"
    if all(isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool) for v in vals):
        return "float"
    return "string"


def _column_types(spec: SweepSpec) -> dict[str, str]:
    types = {"point": "int"}
    for j, name in enumerate(spec.parameters):
        types[name] = _type_of_values([p[j] for p in spec.points])
    types.update(METRIC_COLUMNS)
    return types


def _to_text(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool | np.bool_):
        return "true" if v else "false"
    if isinstance(v, float | np.floating):
        return repr(float(v))
    if isinstance(v, list | tuple):
        return json.dumps(v)
    return str(v)


def _from_text(text: str, kind: str):
    if kind == "string":
        return text
    if text == "":
        return None
    if kind == "float":
        return float(text)
    if kind == "int":
        return int(text)
    if kind == "bool":
        return {"true": True, "false": False}[text]
    raise AssertionError(kind)  # pragma: no cover


def _normalise(row: dict, spec: SweepSpec, types: dict[str, str]) -> dict:
    """A row in column order with the spec's own parameter values (exact) and typed metrics."""
    out = {"point": int(row["point"])}
    for name, value in zip(spec.parameters, spec.points[out["point"]]):
        out[name] = value
    for name in METRIC_COLUMNS:
        v = row.get(name)
        kind = types[name]
        if v is not None and kind == "float":
            v = float(v)
        elif v is not None and kind == "int":
            v = int(v)
        elif v is not None and kind == "bool":
            v = bool(v)
        elif kind == "string":
            v = "" if v is None else str(v)
        out[name] = v
    return out


def _read_journal(path: Path, spec: SweepSpec, types: dict[str, str]) -> dict[int, dict]:
    """Finished rows of a journal by point index (the first of each); a torn last line is dropped."""
    columns = spec.columns()
    done: dict[int, dict] = {}
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            return done
        if header != columns:
            raise ParameterError(
                f"the journal `{path}` has columns {header}, not those of this sweep ({columns}); "
                "use another `out` folder or delete the journal."
            )
        for fields in reader:
            if len(fields) != len(columns):
                continue  # a line torn by the interruption
            try:
                raw = {c: _from_text(f, types[c]) for c, f in zip(columns, fields)}
            except (ValueError, KeyError):
                continue
            point = raw["point"]
            if 0 <= point < spec.n_points and point not in done:
                done[point] = _normalise(raw, spec, types)
    return done


class _Journal:
    """Append-only CSV of finished rows, flushed (and fsynced) after each row."""

    def __init__(self, path: Path, columns: list[str], rows: Iterable[dict]):
        tmp = path.with_suffix(".tmp")
        with tmp.open("w", newline="") as fh:  # rewrite the valid rows: no torn line stays behind
            w = csv.writer(fh)
            w.writerow(columns)
            for r in rows:
                w.writerow([_to_text(r[c]) for c in columns])
        os.replace(tmp, path)
        self.columns = columns
        self._fh = path.open("a", newline="")
        self._writer = csv.writer(self._fh)

    def append(self, row: dict) -> None:
        self._writer.writerow([_to_text(row[c]) for c in self.columns])
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()


def _arrow_table(rows: list[dict], columns: list[str], types: dict[str, str]):
    import pyarrow as pa

    kinds = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "string": pa.string()}
    schema = pa.schema([(c, kinds[types[c]]) for c in columns])
    return pa.Table.from_pylist([{c: r[c] for c in columns} for r in rows], schema=schema)


def _write_table(
    folder: Path, rows: list[dict], columns: list[str], types: dict[str, str]
) -> tuple[Path, Path]:
    import pyarrow.parquet as pq

    p_csv, p_pq = folder / TABLE_CSV, folder / TABLE_PARQUET
    tmp = folder / (TABLE_CSV + ".tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for r in rows:
            w.writerow([_to_text(r[c]) for c in columns])
    os.replace(tmp, p_csv)
    tmp = folder / (TABLE_PARQUET + ".tmp")
    pq.write_table(_arrow_table(rows, columns, types), tmp)
    os.replace(tmp, p_pq)
    return p_csv, p_pq


def read_table(path) -> list[dict]:
    """Rows of a ``sweep.parquet`` (or of a sweep folder) as a list of dicts, in point order."""
    import pyarrow.parquet as pq

    path = Path(path)
    if path.is_dir():
        path = path / TABLE_PARQUET
    return pq.read_table(path).to_pylist()


def comparable(rows: Iterable[dict]) -> list[dict]:
    """Rows without the :data:`TIMING_COLUMNS`: what must agree between back ends."""
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


@dataclass
class SweepResult:
    """The table of a finished sweep and where it was written."""

    spec: SweepSpec
    rows: list[dict]
    columns: list[str]
    folder: Path
    csv_path: Path
    parquet_path: Path
    n_resumed: int = 0  # rows taken from the journal of an earlier, interrupted sweep
    wall_time_s: float = 0.0
    figures: list[Path] = field(default_factory=list)

    @property
    def n_failed(self) -> int:
        """Number of rows with an ``error``."""
        return sum(1 for r in self.rows if r["error"])

    def to_arrow(self):
        """The table as a :class:`pyarrow.Table`."""
        return _arrow_table(self.rows, self.columns, _column_types(self.spec))

    def summary_text(self) -> str:
        """One line: points, resumed, failed, coupled stable, wall time, where the table is."""
        stable = sum(1 for r in self.rows if r["coupled_stable"])
        return (
            f"sweep of {len(self.rows)} points ({self.n_resumed} resumed, {self.n_failed} failed, "
            f"{stable} coupled stable) in {self.wall_time_s:.1f} s; table: {self.csv_path}, "
            f"{self.parquet_path}"
        )


# ----------------------------------------------------------------------------------------------
# back ends


def _run_serial(spec, todo, **_):
    for i in todo:
        yield run_point(i, spec.overrides(i), spec.task, spec.scenario, spec.controller, spec.duration)


def _run_processes(spec, todo, *, workers=None, **_):
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    if ctx.get_start_method() == "forkserver":
        ctx.set_forkserver_preload([__name__])  # import phmassage once, not once per worker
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


def _run_dask(spec, todo, *, workers=None, scheduler=None, dask_local=None, **_):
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


_BACKENDS = {"serial": _run_serial, "processes": _run_processes, "dask": _run_dask}


class _Progress:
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
) -> SweepResult:
    """Run every point of `spec` not yet in the journal of `out`; write the table; return it.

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

    Returns
    -------
    SweepResult

    Raises
    ------
    ParameterError
        For a bad back end or worker count, or an `out` folder holding a different sweep's
        journal; nothing runs in that case.
    """
    require_choice("backend", backend, BACKENDS)
    for name, value in (("workers", workers), ("dask_local", dask_local)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
            raise ParameterError(f"`{name}` must be a positive integer; got {value!r}.")
    if scheduler is not None and dask_local is not None:
        raise ParameterError("give at most one of `scheduler` and `dask_local`.")
    if (scheduler is not None or dask_local is not None) and backend != "dask":
        raise ParameterError(f"`scheduler` and `dask_local` need backend 'dask'; got {backend!r}.")
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    spec_path = folder / SPEC_JSON
    spec_json = spec.to_json()
    journal_path = folder / JOURNAL
    types = _column_types(spec)
    columns = spec.columns()
    done: dict[int, dict] = {}
    if journal_path.exists():
        old = json.loads(spec_path.read_text()) if spec_path.exists() else None
        if old != json.loads(json.dumps(spec_json)):
            raise ParameterError(
                f"`out` = {str(folder)!r} holds the journal of a different sweep; "
                "use another folder or delete it to start over."
            )
        done = _read_journal(journal_path, spec, types)
    spec_path.write_text(json.dumps(spec_json, indent=2) + "\n")
    n_resumed = len(done)
    todo = [i for i in range(spec.n_points) if i not in done]
    journal = _Journal(journal_path, columns, [done[i] for i in sorted(done)])
    bar = _Progress(spec.n_points, n_resumed, progress)
    wall0 = time.perf_counter()
    try:
        if todo:
            rows = _BACKENDS[backend](spec, todo, workers=workers, scheduler=scheduler, dask_local=dask_local)
            try:
                for raw in rows:
                    row = _normalise(raw, spec, types)
                    done[row["point"]] = row
                    journal.append(row)
                    bar.update(row)
                    if on_row is not None:
                        on_row(row)
            finally:
                rows.close()
    finally:
        journal.close()
        bar.close()
    ordered = [done[i] for i in range(spec.n_points)]
    p_csv, p_pq = _write_table(folder, ordered, columns, types)
    return SweepResult(
        spec=spec,
        rows=ordered,
        columns=columns,
        folder=folder,
        csv_path=p_csv,
        parquet_path=p_pq,
        n_resumed=n_resumed,
        wall_time_s=time.perf_counter() - wall0,
    )
