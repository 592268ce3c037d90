"""Sweep back ends give the same table: Dask local cluster and process pool against serial.

Oracle: the serial run of the same 24 points in this process. Runs are deterministic, so every
column but the wall time (:data:`phmassage.tasks.sweep.TIMING_COLUMNS`) must be equal
bit for bit, in point order, whatever order the workers finished in.
"""

from __future__ import annotations

import pytest

from phmassage.tasks.sweep import comparable, make_spec, read_table, run_sweep

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

DURATION = 0.6  # s per run: into contact (first touch near 0.3 s), short enough for 2 cores


@pytest.fixture(scope="module")
def spec():
    """24 points: 4 joint gains (one refused on purpose by the controller's contraction check at
    the build) × 3 dampings × 2 frequencies."""
    return make_spec(
        "pressing",
        "lying",
        duration=DURATION,
        grid={
            "controller.stiffness": [250.0, 100.0, 120.0, 150.0],
            "controller.damping": [4.0, 8.0, 12.0],
            "motion.frequency": [0.5, 1.0],
        },
    )


@pytest.fixture(scope="module")
def serial(spec, tmp_path_factory):
    return run_sweep(spec, tmp_path_factory.mktemp("serial"), backend="serial", progress=False)


@pytest.mark.slow
def test_dask_local_cluster_matches_serial(spec, serial, tmp_path):
    assert spec.n_points == 24
    res = run_sweep(spec, tmp_path, backend="dask", dask_local=2, progress=False)
    assert [r["point"] for r in res.rows] == list(range(24))
    assert sum(1 for r in res.rows if r["error"]) == 6  # the controller.stiffness = 250 column
    assert all(r["contact_fraction"] > 0.0 for r in res.rows if not r["error"])
    assert comparable(res.rows) == comparable(serial.rows)
    assert comparable(read_table(tmp_path)) == comparable(read_table(serial.folder))


@pytest.mark.slow
def test_process_pool_matches_serial_and_resumes(spec, serial, tmp_path):
    seen = []

    def stop_after_five(row):
        seen.append(row["point"])
        if len(seen) == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, tmp_path, backend="processes", workers=2, progress=False, on_row=stop_after_five)
    res = run_sweep(spec, tmp_path, backend="processes", workers=2, progress=False)
    assert res.n_resumed + res.n_retried == 5  # the failed points among the five run again
    assert [r["point"] for r in res.rows] == list(range(24))
    assert comparable(res.rows) == comparable(serial.rows)


@pytest.mark.slow
def test_running_scheduler_by_address(tmp_path):
    from distributed import LocalCluster

    few = make_spec("pressing", "lying", duration=DURATION, grid={"controller.stiffness": [250.0, 150.0]})
    local = dict(n_workers=1, processes=True, threads_per_worker=1, dashboard_address="127.0.0.1:0")
    with LocalCluster(**local) as cluster:
        res = run_sweep(
            few, tmp_path / "d", backend="dask", scheduler=cluster.scheduler_address, progress=False
        )
    assert res.rows[0]["error"].startswith("ParameterError") and res.rows[1]["error"] == ""
    ref = run_sweep(few, tmp_path / "s", backend="serial", progress=False)
    assert comparable(res.rows) == comparable(ref.rows)
