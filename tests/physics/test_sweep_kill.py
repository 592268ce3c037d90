"""Kill tests: SIGTERM, SIGINT (to the process group, as Ctrl-C) and SIGKILL of a 20-point sweep
on 2 processes at random moments, then resume.

Oracle, after each signal: no process of the sweep (found by an environment marker that the
forkserver and the workers inherit) still running 5 s after the signal; the journal holds each
point at most once. After the resume: exit code 0, every point exactly once in the table, and the
CSV table equal, cell for cell, to the Parquet one.

The default suite makes :data:`TRIES` = 1 try per signal (about 20 s on two cores);
``PHMASSAGE_EXHAUSTIVE=1`` makes the 10 tries per signal of the acceptance (a few minutes). The
moments are drawn from a seeded generator: after k finished points (k uniform in 0..19, k = 0
includes the start-up: imports, the forkserver, the first workers) plus a uniform delay.
"""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
import uuid

import numpy as np
import pytest

psutil = pytest.importorskip("psutil")
pytest.importorskip("pyarrow")

from phmassage.tasks.sweep import make_spec, read_table  # noqa: E402
from phmassage.tasks.sweep.rows import column_types, from_text  # noqa: E402

EXHAUSTIVE = bool(os.environ.get("PHMASSAGE_EXHAUSTIVE"))
TRIES = 10 if EXHAUSTIVE else 1
N_POINTS = 20
ARGS = ["--duration", "0.05", "--set", "sim.save_dt=0.0025", "--grid", f"human.mass=10:30:{N_POINTS}"]
EXPECTED = {signal.SIGTERM: 143, signal.SIGINT: 130, signal.SIGKILL: -signal.SIGKILL}


def _sweep_argv(out):
    return [sys.executable, "-m", "phmassage.cli", "sweep", "--backend", "processes", "--workers", "2"] + [
        "--out",
        str(out),
        "--no-plots",
        *ARGS,
    ]


def _marked(marker: str) -> list:
    """Live (non-zombie) processes whose environment carries `marker`."""
    out = []
    for p in psutil.process_iter(["pid"]):
        try:
            if p.environ().get("PHMASSAGE_KILL_TEST") == marker and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
        except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
            continue
    return out


def _kill_once(out, sig, k: int, delay: float):
    marker = uuid.uuid4().hex
    env = {**os.environ, "PHMASSAGE_KILL_TEST": marker}
    stdout = (out.parent / f"stdout-{marker}.txt").open("w")
    proc = subprocess.Popen(
        _sweep_argv(out),
        env=env,
        stdout=stdout,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group: SIGINT to the group is Ctrl-C
    )
    seen = 0
    try:
        if k > 0:
            for line in proc.stderr:
                seen += line.startswith("[")
                if seen >= k:
                    break
        time.sleep(delay)
        if sig == signal.SIGINT:
            os.killpg(proc.pid, sig)
        else:
            proc.send_signal(sig)
        t_signal = time.monotonic()
        proc.wait(timeout=30)
        while _marked(marker) and time.monotonic() - t_signal < 5.0:
            time.sleep(0.1)
        left = [(p.pid, p.name()) for p in _marked(marker)]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
        stdout.close()
    assert left == [], f"still running 5 s after {sig.name}: {left}"
    finished = "sweep of" in (out.parent / f"stdout-{marker}.txt").read_text()
    if seen and not finished:  # main() was running: the signal must have been handled
        assert proc.returncode == EXPECTED[sig], proc.returncode
    return proc.returncode


def _journal_points(out):
    path = out / "sweep.journal.csv"
    if not path.exists():
        return []
    with path.open(newline="") as fh:
        return [line[0] for line in csv.reader(fh)][1:]


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGKILL], ids=lambda s: s.name)
def test_signal_then_resume(tmp_path, sig):
    rng = np.random.default_rng(17 + int(sig))
    out = tmp_path / "sweep"
    for _ in range(TRIES):
        _kill_once(out, sig, int(rng.integers(0, N_POINTS)), float(rng.uniform(0.0, 0.6)))
        points = [p for p in _journal_points(out) if p.isdigit()]
        assert len(points) == len(set(points))
    done = subprocess.run(_sweep_argv(out), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    table = read_table(out)
    assert [r["point"] for r in table] == list(range(N_POINTS))
    types = column_types(make_spec(grid={"human.mass": list(np.linspace(10, 30, N_POINTS))}))
    types = {**types, "sim.save_dt": "float"}
    with (out / "sweep.csv").open(newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        from_csv = [{c: from_text(v, types[c]) for c, v in zip(header, line)} for line in reader]
    assert from_csv == table
    assert all(r["error"] == "" for r in table)
