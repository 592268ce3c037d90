"""Sweeps under faults: values refused before any run, typed tables, missing extras, dead workers, timeouts.

Oracle: the documented behaviour of :func:`phmassage.tasks.sweep.run_sweep` and its back ends —
a refusal leaves `out` untouched (nothing ran), a failed point is a row with its error and the
others complete, Parquet columns keep their types and equal the CSV cells.
"""

from __future__ import annotations

import csv
import sys
import threading
import time

import pytest

from phmassage.cli import EXIT_CODES, main
from phmassage.errors import FileFormatError, ParameterError, ResourceError
from phmassage.tasks.sweep import make_spec, read_table, run_sweep
from phmassage.tasks.sweep.rows import column_types, from_text
from phmassage.tasks.sweep.table import arrow_table

SHORT = [("sim.save_dt", 0.0025)]  # 20 samples in a 0.05 s point (the plausibility minimum)


def _csv_rows(result):
    types = column_types(result.spec)
    with result.csv_path.open(newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        return [{c: from_text(v, types[c]) for c, v in zip(header, line)} for line in reader]


def test_unparsable_grid_values_are_refused_before_any_point(tmp_path, capsys):
    for grid, match in (
        ({"human.mass": [10.0, "abc"]}, r"swept value of `human.mass` does not parse.*must be a number"),
        ({"site.compensate": [True, "maybe"]}, r"`site.compensate` must be true or false"),
        ({"human.mass": [10.0, True]}, r"`human.mass` must be a number"),
        ({"arm.stiffness": ["1,2,3"]}, r"`arm.stiffness` must have 4 entries"),
    ):
        with pytest.raises(ParameterError, match=match):
            make_spec(grid=grid, duration=0.05, fixed=SHORT)
    rc = main(["sweep", "--grid", "human.mass=10,abc", "--out", str(tmp_path / "x"), "--quiet"])
    assert rc == EXIT_CODES["bad_input"] and not (tmp_path / "x").exists()
    assert "`human.mass`" in capsys.readouterr().err


def test_swept_values_are_typed_by_their_parameter():
    spec = make_spec(
        grid={"site.compensate": ["on", 0], "controller.stiffness": [100, [90, 90, 50, 50]]},
        duration=0.05,
        fixed=SHORT,
    )
    assert spec.points == (
        (True, 100.0),
        (True, [90.0, 90.0, 50.0, 50.0]),
        (False, 100.0),
        (False, [90.0, 90.0, 50.0, 50.0]),
    )


def test_parquet_keeps_its_types_whatever_the_cells():
    """Oracle: pyarrow's schema; a mixed string column is stored as the CSV text of its cells."""
    rows = [
        {"point": 0, "p": 1.5, "q": None, "s": "x"},
        {"point": 1, "p": None, "q": [1.0, 2.0], "s": 3.0},
    ]
    types = {"point": "int", "p": "float", "q": "float_list", "s": "string"}
    table = arrow_table(rows, list(types), types)
    assert [str(t) for t in table.schema.types] == ["int64", "double", "list<item: double>", "string"]
    assert table.column("s").to_pylist() == ["x", "3.0"]


def test_failed_points_keep_typed_columns_and_csv_equals_parquet(tmp_path):
    spec = make_spec(
        grid={"controller.stiffness": [250.0, 100.0], "site.compensate": [True, False]},
        duration=0.05,
        fixed=SHORT,
    )
    res = run_sweep(spec, tmp_path, backend="serial", progress=False)
    assert res.n_failed == 2
    import pyarrow.parquet as pq

    schema = pq.read_schema(res.parquet_path)
    assert str(schema.field("peak_normal_force_N").type) == "double"
    assert str(schema.field("site.compensate").type) == "bool"
    assert read_table(tmp_path) == _csv_rows(res) == res.rows


def test_csv_is_written_when_parquet_fails(tmp_path, monkeypatch):
    import pyarrow.parquet as pq

    def broken(*args, **kwargs):
        raise OSError("disk quota exceeded")

    monkeypatch.setattr(pq, "write_table", broken)
    spec = make_spec(grid={"controller.stiffness": [250.0]}, duration=0.05, fixed=SHORT)
    with pytest.raises(ResourceError, match=r"sweep.parquet.*disk quota exceeded.*same table is in"):
        run_sweep(spec, tmp_path, backend="serial", progress=False)
    assert (tmp_path / "sweep.csv").is_file() and not (tmp_path / "sweep.parquet").exists()
    assert not (tmp_path / "sweep.parquet.tmp").exists()


@pytest.mark.parametrize(("module", "backend"), [("pyarrow", "serial"), ("distributed", "dask")])
def test_missing_extra_is_one_line_before_any_work(tmp_path, monkeypatch, capsys, module, backend):
    for name in [m for m in sys.modules if m == module or m.startswith(module + ".")]:
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, module, None)
    if module == "pyarrow":
        monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    argv = ["sweep", "--grid", "tissue.stiffness=5e3", "--backend", backend, "--out", str(tmp_path / "o")]
    assert main([*argv, "--duration", "0.05", "--set", "sim.save_dt=0.0025", "--quiet"]) == EXIT_CODES["io"]
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"'{module}'" in err and "pip install 'phmassage[sweep]'" in err
    assert not (tmp_path / "o" / "sweep.journal.csv").exists()  # no point ran


def test_garbage_specification_is_a_file_format_error(tmp_path, capsys):
    spec = make_spec(grid={"controller.stiffness": [250.0]}, duration=0.05, fixed=SHORT)
    (tmp_path / "sweep.journal.csv").write_text("point\n")
    (tmp_path / "sweep.json").write_bytes(b"\x00\xffnot json")
    with pytest.raises(FileFormatError, match="is not a sweep specification"):
        run_sweep(spec, tmp_path, backend="serial", progress=False)
    argv = [
        "sweep",
        "--grid",
        "controller.stiffness=250",
        "--duration",
        "0.05",
        "--set",
        "sim.save_dt=0.0025",
    ]
    assert main([*argv, "--out", str(tmp_path), "--quiet", "--backend", "serial"]) == EXIT_CODES["io"]
    assert "sweep.json` is not a sweep specification" in capsys.readouterr().err


def test_unreachable_scheduler(tmp_path, monkeypatch):
    import phmassage.tasks.sweep.backends as backends

    monkeypatch.setattr(backends, "CONNECT_TIMEOUT", 1.0)
    spec = make_spec(grid={"tissue.stiffness": [5e3]}, duration=0.05, fixed=SHORT)
    with pytest.raises(
        ResourceError, match=r"cannot reach the Dask scheduler `scheduler` = 'tcp://127.0.0.1:9'"
    ):
        run_sweep(spec, tmp_path / "o", backend="dask", scheduler="tcp://127.0.0.1:9", progress=False)
    assert not (tmp_path / "o" / "sweep.journal.csv").exists()


@pytest.mark.parametrize("backend", ["serial", "processes"])
def test_point_timeout_fails_only_its_point(tmp_path, backend):
    """Point 0 simulates 90 s (~6 s of computing here); a 1.5 s limit stops it, the rest run."""
    spec = make_spec(grid={"sim.duration": [90.0, 0.05, 0.06]}, fixed=SHORT)
    res = run_sweep(spec, tmp_path, backend=backend, workers=1, progress=False, point_timeout=1.5)
    assert res.rows[0]["error"].startswith("PointTimeout: point 0 ran longer than `point_timeout` = 1.5 s")
    assert [r["error"] for r in res.rows[1:]] == ["", ""]


def _sweep_workers():
    """The pool's worker processes: children of this process's forkserver."""
    import psutil

    me = psutil.Process()
    out = []
    for child in me.children():
        if "forkserver" in " ".join(child.cmdline()):
            out.extend(child.children())
    return out


def test_killed_worker_fails_its_point_and_the_pool_goes_on(tmp_path):
    """SIGKILL of the worker running point 0 (a 90 s simulation): that point fails, the rest complete."""
    pytest.importorskip("psutil")
    spec = make_spec(grid={"sim.duration": [90.0, 0.05, 0.06, 0.07]}, fixed=SHORT)
    killed = []

    def killer():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not killed:
            workers = _sweep_workers()
            if workers and time.time() - workers[0].create_time() > 1.5:
                workers[0].kill()
                killed.append(workers[0].pid)
            time.sleep(0.05)

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    res = run_sweep(spec, tmp_path, backend="processes", workers=1, progress=False)
    thread.join()
    assert killed
    assert res.rows[0]["error"] == "WorkerDied: the worker running this point was killed by SIGKILL"
    assert [r["error"] for r in res.rows[1:]] == ["", "", ""]
    assert res.rows[1]["peak_normal_force_N"] is not None or res.rows[1]["error"] == ""


@pytest.mark.slow
@pytest.mark.parametrize("dashboard", [False, True])
def test_local_dask_cluster_listens_on_loopback_only(dashboard, capsys):
    """Oracle: the listening sockets of this process and its children (psutil)."""
    psutil = pytest.importorskip("psutil")
    pytest.importorskip("distributed")
    from phmassage.tasks.sweep.backends import DaskBackend

    spec = make_spec(grid={"tissue.stiffness": [5e3]}, duration=0.05, fixed=SHORT)
    with DaskBackend(spec, dask_local=1, dashboard=dashboard) as backend:
        procs = [psutil.Process(), *psutil.Process().children(recursive=True)]
        listening = [
            c.laddr for p in procs for c in p.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN
        ]
        link = backend.client.dashboard_link
    assert listening, "the cluster listens somewhere"
    assert {a.ip for a in listening} <= {"127.0.0.1", "::1"}, listening
    err = capsys.readouterr().err
    if dashboard:
        assert "127.0.0.1" in link and f"dashboard at {link}" in err
    else:
        assert "dashboard" not in err


def test_values_run_would_refuse_are_refused_before_any_point(tmp_path, capsys):
    """Oracle: ``phmassage run --set tissue.stiffness=nan`` (and =-1) exits 2 with nothing written;
    a sweep over those values must do the same, naming the point, whatever the other values."""
    for grid, match in (
        ({"tissue.stiffness": [5e3, float("nan")]}, r"point 1 \(`tissue.stiffness` = nan\).*must be finite"),
        ({"tissue.stiffness": [-1.0, 5e3]}, r"point 0 .*`tissue.stiffness`.*positive"),
        ({"sim.save_dt": [0.0025, 1.0]}, r"point 1 .*`sim.save_dt`.*at least 20"),  # a plausibility error
    ):
        with pytest.raises(ParameterError, match=match):
            make_spec(grid=grid, duration=0.05, fixed=[] if "sim.save_dt" in grid else SHORT)
    for argv in (
        ["--grid", "tissue.stiffness=nan,-1"],
        ["--sample", "tissue.stiffness=-2:-1", "--n", "2"],
        ["--grid", "tissue.stiffness=3e3,3000"],  # one value twice
        ["--grid", "tissue.stiffness=3e3,4e3", "--n", "3"],  # --n means nothing with a grid
    ):
        out = tmp_path / "x"
        rc = main(["sweep", *argv, "--duration", "0.05", "--set", "sim.save_dt=0.0025", "--out", str(out)])
        assert rc == EXIT_CODES["bad_input"] and not out.exists(), argv
    err = capsys.readouterr().err
    assert "gives the value 3000.0 twice" in err and "`n` = 3 is the number of points of a `sample`" in err


def test_a_resumed_sweep_retries_its_timed_out_points(tmp_path):
    """Oracle: run_sweep's docstring: a point the journal holds as failed runs again on resume.
    Point 0 times out under a 0.05-s limit; the same sweep without the limit finishes it, and
    takes point 1 from the journal."""
    spec = make_spec(grid={"controller.damping": [4.0, 8.0]}, duration=0.3, fixed=SHORT)
    first = run_sweep(spec, tmp_path, backend="serial", progress=False, point_timeout=1e-3)
    assert first.n_failed >= 1 and first.rows[0]["error"].startswith("PointTimeout")
    ran = []
    again = run_sweep(
        spec, tmp_path, backend="serial", progress=False, on_row=lambda r: ran.append(r["point"])
    )
    failed_before = [r["point"] for r in first.rows if r["error"]]
    assert ran == failed_before and again.n_retried == len(failed_before) and again.n_failed == 0
    assert f"{len(failed_before)} failed points retried, 0 failed" in again.summary_text()


def test_a_script_without_the_main_guard_is_refused_with_the_guard_named(tmp_path):
    """A script calling ``run_sweep`` (processes back end) at its top level, with no
    ``if __name__ == "__main__":``: each forkserver/spawn worker imports it again as ``__mp_main__``.

    Oracle: multiprocessing's "Safe importing of main module" rule and run_sweep's docstring — the
    worker's own call raises at once naming the guard, the caller raises ResourceError naming it
    (not rows of WorkerDied), and the `out` folder, new, is not created.
    """
    import os
    import subprocess

    script = tmp_path / "unguarded.py"
    out = tmp_path / "out"
    script.write_text(
        "from phmassage.tasks.sweep import make_spec, run_sweep\n"
        "spec = make_spec(grid={'controller.stiffness': [100.0, 120.0]}, duration=0.05,\n"
        "                 fixed=[('sim.save_dt', 0.0025)])\n"
        f"run_sweep(spec, {str(out)!r}, backend='processes', workers=2, progress=False)\n"
        "print('RETURNED')\n"
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 1
    assert "RETURNED" not in proc.stdout
    assert "ResourceError: `run_sweep` was called while a worker process" in proc.stderr  # the worker's
    assert "ResourceError: the sweep's worker processes cannot start" in proc.stderr  # the caller's
    assert 'if __name__ == "__main__":' in proc.stderr.splitlines()[-1]
    assert not out.exists()
