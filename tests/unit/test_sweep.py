"""Parameter sweeps: points, refusal before any run, failing points, journal and resume, CLI, plots.

Runs are short (0.5 s of pressing on a person lying, serial back end) and few; the back-end
equality test with a Dask cluster is in ``tests/physics/test_sweep_backends.py``.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from phmassage.cli import main
from phmassage.errors import ParameterError
from phmassage.tasks.sweep import (
    JOURNAL,
    METRIC_COLUMNS,
    TIMING_COLUMNS,
    comparable,
    grid_points,
    make_spec,
    parse_grid,
    parse_sample,
    read_table,
    run_sweep,
    sample_points,
)

DURATION = 0.5  # s per run: past the first contact, short enough for a unit test


# ---------------------------------------------------------------------------------------------- points


def test_grid_is_the_cartesian_product_first_name_slowest():
    names, pts = grid_points([("a.x", [1, 2]), ("b.y", ["u", "v", "w"])])
    assert names == ("a.x", "b.y")
    assert pts == [(1, "u"), (1, "v"), (1, "w"), (2, "u"), (2, "v"), (2, "w")]


def test_lhs_is_deterministic_and_stratified():
    ranges = {"tissue.stiffness": (1e3, 1e4), "human.mass": (10.0, 30.0)}
    names, a = sample_points(ranges, 8, seed=3)
    _, b = sample_points(ranges, 8, seed=3)
    _, c = sample_points(ranges, 8, seed=4)
    assert a == b and a != c
    arr = np.array(a)
    for j, (lo, hi) in enumerate(ranges.values()):
        strata = np.floor((arr[:, j] - lo) / (hi - lo) * 8).astype(int)
        assert sorted(strata) == list(range(8))  # one point per stratum in every dimension


def test_uniform_and_log_sampling_stay_in_bounds():
    _, pts = sample_points([("tissue.stiffness", (1e3, 1e5, "log"))], 50, seed=0, method="uniform")
    v = np.array(pts)[:, 0]
    assert np.all((v >= 1e3) & (v <= 1e5))
    assert np.sum(v < 1e4) > 10  # log scale: about half below the geometric mean


def test_parse_grid_and_sample():
    assert parse_grid("tissue.stiffness=-1,5e3") == ("tissue.stiffness", [-1.0, 5000.0])
    assert parse_grid("tank.enabled=true,false") == ("tank.enabled", [True, False])
    assert parse_grid("human.mass=10:20:3") == ("human.mass", [10.0, 15.0, 20.0])
    assert parse_sample("human.mass=10:20") == ("human.mass", (10.0, 20.0))
    for bad in ("tissue.stiffness", "=1,2", "human.mass=1:2:x"):
        with pytest.raises(ParameterError, match="`--grid`"):
            parse_grid(bad)
    with pytest.raises(ParameterError, match="`--sample`"):
        parse_sample("human.mass=1:2:lin")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"grid": {"tissue.stifness": [1.0]}}, r"unknown parameter `tissue.stifness`.*tissue.stiffness"),
        ({"grid": {"tissue.stiffness": [1.0]}, "fixed": ["human.mas=3"]}, r"unknown parameter `human.mas`"),
        ({"grid": {"tissue.stiffness": [1.0]}, "fixed": ["human.mass=-3"]}, r"`human.mass`"),
        ({"grid": {"tissue.stiffness": [1.0]}, "fixed": ["tissue.stiffness=3"]}, r"both swept and fixed"),
        ({"grid": {"tissue.stiffness": []}}, r"no values"),
        ({}, r"exactly one of `grid` and `sample`"),
        ({"sample": {"human.mass": (1.0, 2.0)}}, r"`n`"),
        ({"sample": {"human.mass": (2.0, 1.0)}, "n": 2}, r"lo ≤ hi"),
        ({"grid": {"human.mass": [1.0]}, "controller": "Z"}, r"`controller`"),
        ({"grid": {"human.mass": [1.0]}, "duration": -1.0}, r"`duration`"),
    ],
)
def test_bad_specs_are_refused(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        make_spec("pressing", "lying", **kwargs)


def test_bad_run_arguments_are_refused_before_anything_is_written(tmp_path):
    spec = make_spec(grid={"human.mass": [10.0]}, duration=DURATION)
    for kwargs, match in (
        ({"backend": "threads"}, "`backend`"),
        ({"workers": 0}, "`workers`"),
        ({"backend": "processes", "dask_local": 2}, "need backend 'dask'"),
        ({"backend": "dask", "dask_local": 2, "scheduler": "tcp://x:1"}, "at most one"),
    ):
        with pytest.raises(ParameterError, match=match):
            run_sweep(spec, tmp_path / "out", progress=False, **kwargs)
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------------------------- runs


@pytest.fixture(scope="module")
def failing_sweep(tmp_path_factory):
    """Three points, the first made to fail on purpose at its build (joint gains K_q = 250 N·m/rad
    that the controller's contraction check refuses: a value configure accepts)."""
    spec = make_spec(grid={"controller.stiffness": [250.0, 100.0, 120.0]}, duration=DURATION)
    out = tmp_path_factory.mktemp("failing")
    return run_sweep(spec, out, backend="serial", progress=False)


def test_failing_point_is_recorded_and_the_others_complete(failing_sweep):
    rows = failing_sweep.rows
    assert [r["point"] for r in rows] == [0, 1, 2]
    assert "`controller.stiffness`" in rows[0]["error"] and "ParameterError" in rows[0]["error"]
    assert rows[0]["peak_normal_force_N"] is None and rows[0]["coupled_stable"] is None
    for r in rows[1:]:
        assert r["error"] == "" and r["solver_status"] == 0
        assert r["peak_normal_force_N"] > 0.0 and r["duration_s"] == pytest.approx(DURATION)
        assert r["min_tank_energy_J"] is None  # no tank in this sweep
    assert failing_sweep.n_failed == 1


def test_table_columns_and_files_agree(failing_sweep):
    res = failing_sweep
    assert res.columns == ["point", "controller.stiffness", *METRIC_COLUMNS]
    assert read_table(res.folder) == res.rows  # the Parquet round trip is exact
    with res.csv_path.open(newline="") as fh:
        lines = list(csv.reader(fh))
    assert lines[0] == res.columns and len(lines) == 4
    assert float(lines[2][res.columns.index("peak_normal_force_N")]) == res.rows[1]["peak_normal_force_N"]
    spec = json.loads((res.folder / "sweep.json").read_text())
    assert spec["parameters"] == ["controller.stiffness"] and spec["points"] == [[250.0], [100.0], [120.0]]
    assert all(set(r) == set(res.columns) - set(TIMING_COLUMNS) for r in comparable(res.rows))


def test_interrupted_sweep_resumes_with_every_point_once(tmp_path, failing_sweep):
    """Oracle: the uninterrupted run of the same points (``failing_sweep``); the failed point 0 is
    retried on every resume (it fails again: a build error), the finished point 1 never."""
    spec = failing_sweep.spec
    seen = []

    def stop_after_two(row):
        seen.append(row["point"])
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, tmp_path, backend="serial", progress=False, on_row=stop_after_two)
    assert not (tmp_path / "sweep.parquet").exists()
    with (tmp_path / JOURNAL).open() as fh:
        assert len(fh.readlines()) == 1 + 2
    with (tmp_path / JOURNAL).open("a") as fh:
        fh.write("2,120.0,pressing,ly")  # a line torn by a kill mid-write
    ran = []
    res = run_sweep(spec, tmp_path, backend="serial", progress=False, on_row=lambda r: ran.append(r["point"]))
    assert ran == [0, 2] and res.n_resumed == 1 and res.n_retried == 1
    assert "(1 resumed, 1 failed points retried, 1 failed" in res.summary_text()
    assert [r["point"] for r in res.rows] == [0, 1, 2]
    assert comparable(res.rows) == comparable(failing_sweep.rows)
    with (tmp_path / JOURNAL).open() as fh:
        assert len(fh.readlines()) == 1 + 3
    again = run_sweep(
        spec, tmp_path, backend="serial", progress=False, on_row=lambda r: ran.append(r["point"])
    )
    assert ran == [0, 2, 0] and again.n_resumed == 2 and again.n_retried == 1  # only the failed one


def test_journal_of_another_sweep_is_refused(tmp_path, failing_sweep):
    (tmp_path / JOURNAL).write_text((failing_sweep.folder / JOURNAL).read_text())
    (tmp_path / "sweep.json").write_text((failing_sweep.folder / "sweep.json").read_text())
    other = make_spec(grid={"controller.stiffness": [260.0]}, duration=DURATION)
    with pytest.raises(ParameterError, match="different sweep"):
        run_sweep(other, tmp_path, backend="serial", progress=False)


def test_progress_lines(tmp_path, capsys):
    spec = make_spec(grid={"controller.stiffness": [250.0]}, duration=DURATION)
    run_sweep(spec, tmp_path, backend="serial", progress=True)
    assert "[1/1] point 0: error: ParameterError" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------- CLI, plots


def test_cli_smoke(tmp_path, capsys):
    out = tmp_path / "sw"
    rc = main(
        ["sweep", "--duration", str(DURATION), "--grid", "controller.stiffness=250,100", "--backend"]
        + ["serial"]
        + ["--out", str(out), "--quiet"]
    )
    assert rc == 3  # a point failed: EXIT_CODES["run_failed"], after the table is written
    assert "sweep of 2 points (0 resumed, 1 failed" in capsys.readouterr().out
    for name in ("sweep.csv", "sweep.parquet", "coupled_stable.png", "peak_normal_force_N.png"):
        assert (out / name).stat().st_size > 0


def test_cli_refuses_unknown_names_before_running(tmp_path, capsys):
    for argv, match in (
        (["--grid", "tissue.stifness=1,2"], "tissue.stiffness"),
        (["--sample", "human.mass=1:2", "--n", "2", "--x", "human.mas"], "`--x`"),
        (["--grid", "human.mass=1,2", "--metric", "peak_force"], "`--metric`"),
    ):
        assert main(["sweep", *argv, "--out", str(tmp_path / "x")]) == 2
        assert match in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def _fake_rows(grid: bool):
    rows = []
    rng = np.random.default_rng(1)
    pts = [(a, b) for a in (1.0, 2.0, 3.0) for b in (10.0, 20.0)] if grid else rng.random((6, 2)).tolist()
    for i, (a, b) in enumerate(pts):
        rows.append(
            {"point": i, "p.a": a, "p.b": b, "coupled_stable": i % 2 == 0, "peak_normal_force_N": a * b}
            | {"error": "boom" if i == 3 else ""}
        )
    return rows


@pytest.mark.parametrize("grid", [True, False])
def test_plots(tmp_path, grid):
    from phmassage.sweep_plots import plot_sweep

    rows = _fake_rows(grid)
    paths = plot_sweep(rows, tmp_path, parameters=("p.a", "p.b"))
    assert [p.name for p in paths] == ["coupled_stable.png", "peak_normal_force_N.png"]
    (tmp_path / "line").mkdir()
    (line,) = plot_sweep(rows, tmp_path / "line", parameters=("p.a",), metric="peak_normal_force_N")
    assert all(p.stat().st_size > 0 for p in [*paths, line])
    with pytest.raises(ParameterError, match="`metric`"):
        plot_sweep(rows, tmp_path, parameters=("p.a",), metric="nope")


def test_cli_sweep_killed_then_resumed(tmp_path):
    """A real SIGKILL after two finished points; the rerun finishes each point exactly once."""
    import signal
    import subprocess
    import sys

    out = tmp_path / "killed"
    argv = [sys.executable, "-m", "phmassage.cli", "sweep", "--backend", "serial", "--out", str(out)]
    argv += ["--duration", str(DURATION), "--grid", "tissue.stiffness=3e3,4e3,5e3,6e3,7e3,8e3", "--no-plots"]
    proc = subprocess.Popen(argv, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    finished = 0
    try:
        for line in proc.stderr:
            finished += line.startswith("[")
            if finished == 2:
                proc.send_signal(signal.SIGKILL)
                break
    finally:
        proc.wait(timeout=60)
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL and not (out / "sweep.csv").exists()
    done = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "sweep of 6 points (" in done.stdout and " resumed" in done.stdout
    n_resumed = int(done.stdout.split("(")[1].split()[0])
    assert 2 <= n_resumed < 6
    assert [r["point"] for r in read_table(out)] == list(range(6))


def test_points_whose_books_do_not_close_are_counted_as_not_certified(tmp_path):
    """Oracle: the ledger identity; at rtol 1e-3 the residual is far above the books' 1e-6 of the
    energy moved, at the scenario's 1e-7 it is not (tests/unit/test_report_verdict.py)."""
    spec = make_spec(duration=DURATION, grid={"sim.rtol": [1e-7, 1e-3]})
    res = run_sweep(spec, tmp_path, backend="serial", progress=False)
    assert [r["books_close"] for r in res.rows] == [True, False]
    assert res.rows[1]["coupled_stable"] is False
    assert "1 coupled stable, 1 not certified: their books did not close" in res.summary_text()
    assert [r["books_close"] for r in read_table(res.folder)] == [True, False]  # through Parquet


def test_a_journal_written_before_a_result_column_existed_resumes(tmp_path, failing_sweep):
    """Oracle: the uninterrupted run (``failing_sweep``). A journal without the `books_close`
    column (as phmassage wrote them before it) resumes: its rows have that cell None, the other
    points run, and the journal is rewritten with every column. A journal missing a parameter
    column is still refused."""
    spec = failing_sweep.spec
    with (failing_sweep.folder / JOURNAL).open(newline="") as fh:
        lines = list(csv.reader(fh))
    drop = lines[0].index("books_close")
    old = [[f for k, f in enumerate(line) if k != drop] for line in lines[:3]]  # header, points 0, 1
    with (tmp_path / JOURNAL).open("w", newline="") as fh:
        csv.writer(fh).writerows(old)
    (tmp_path / "sweep.json").write_text((failing_sweep.folder / "sweep.json").read_text())
    ran = []
    res = run_sweep(spec, tmp_path, backend="serial", progress=False, on_row=lambda r: ran.append(r["point"]))
    assert ran == [0, 2] and res.n_resumed == 1  # the failed point 0 is retried
    assert [r["books_close"] for r in res.rows] == [None, None, failing_sweep.rows[2]["books_close"]]
    assert comparable([{**r, "books_close": None} for r in res.rows[:2]]) == comparable(
        [{**r, "books_close": None} for r in failing_sweep.rows[:2]]
    )
    with (tmp_path / JOURNAL).open(newline="") as fh:
        assert next(csv.reader(fh)) == lines[0]
    no_param = [[f for k, f in enumerate(line) if k != 1] for line in lines[:2]]
    with (tmp_path / JOURNAL).open("w", newline="") as fh:
        csv.writer(fh).writerows(no_param)
    with pytest.raises(ParameterError, match="not those of this sweep"):
        run_sweep(spec, tmp_path, backend="serial", progress=False)
