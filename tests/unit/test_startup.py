"""Start-up of ``phmassage run``: what is imported, and the ``timing`` object of report.json.

Oracles: ``sys.modules`` of a fresh interpreter (a subprocess, so that this session's imports do
not count); for the process start, a subprocess that sleeps a known time before importing
phmassage; for the timing object, its definition (phases within the total, 0 for what did not
run, the start-up carried by the first run of a process only).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from tests.helpers import run_python

from phmassage import _clock
from phmassage.tasks.run import run_task
from phmassage.tasks.timing import RunClock, RunTiming

SRC = str(Path(__file__).resolve().parents[2] / "src")
#: heavy packages the default run never needs before its figures (numba: not before a compile)
HEAVY = ("sympy", "matplotlib", "dask", "distributed", "pandas", "pyarrow", "numba", "PIL", "IPython")
KEYS = ["import_s", "build_s", "simulate_s", "analyze_s", "plots_s", "total_s"]


@pytest.mark.parametrize(
    "statement",
    [
        "import phmassage, phmassage.cli",
        "import phmassage.tasks.run",
        "from phmassage.tasks.scenarios import build_scenario; build_scenario()",
        "from phmassage.tasks.scenarios import build_scenario as b; b('sitting', 'kneading', controller='B')",
    ],
)
def test_run_path_loads_no_heavy_package(statement):
    """Nothing heavy after the imports and builds; numba only once a kernel is first called, which a
    build's structure check may do (the compiled kernels are then loaded at build, not later)."""
    heavy = HEAVY if "build_scenario" not in statement else tuple(h for h in HEAVY if h != "numba")
    loaded = "{m.split('.')[0] for m in sys.modules}"
    code = f"import sys\n{statement}\nprint(sorted({loaded} & set({heavy!r})))"
    assert run_python(code) == "[]"


def test_version_is_read_on_first_use():
    """``import phmassage, phmassage.cli`` reads no package metadata (importlib.metadata: 40-100 ms
    of a run); ``phmassage.__version__`` and ``phmassage --version`` give the installed version
    (oracle: importlib.metadata itself)."""
    code = (
        "import sys, contextlib, io\nimport phmassage, phmassage.cli\n"
        "before = 'importlib.metadata' in sys.modules\n"
        "out = io.StringIO()\n"
        "with contextlib.redirect_stdout(out), contextlib.suppress(SystemExit):\n"
        "    phmassage.cli.main(['--version'])\n"
        "from importlib.metadata import version\n"
        "print(before, phmassage.__version__ == version('phmassage'), out.getvalue().strip() == "
        "f'phmassage {version(\"phmassage\")}')"
    )
    assert run_python(code) == "False True True"


def test_python_kernels_never_load_numba():
    """With PHMASSAGE_KERNELS=python a build and a short run of a non-default variant never import
    numba (the fallback kind calls the plain functions only)."""
    code = (
        "import os, sys\n"
        "os.environ['PHMASSAGE_KERNELS'] = 'python'\n"
        "from phmassage.tasks.scenarios import build_scenario\n"
        "from phmassage.tasks.run import simulate_scenario\n"
        "sc = build_scenario('sitting', 'kneading', controller='B', duration=0.5)\n"
        "simulate_scenario(sc)\n"
        "print(sc.network.kernels, 'numba' in sys.modules)"
    )
    assert run_python(code) == "python False"


def test_process_start_precedes_the_package_import():
    """A process that sleeps 0.3 s before ``import phmassage`` started ≥ 0.25 s before it (Linux:
    /proc/self/stat, 10 ms ticks); elsewhere the fallback is the package import itself."""
    code = (
        "import time, sys; time.sleep(0.3)\n"
        "from phmassage import _clock\n"
        "print(_clock.PACKAGE_IMPORT_STARTED - _clock.process_start(), sys.platform)"
    )
    lead, platform = run_python(code).split()
    if platform.startswith("linux"):
        assert 0.25 <= float(lead) < 30.0
    else:
        assert float(lead) >= 0.0


def test_process_start_falls_back_to_the_package_import(monkeypatch):
    """Without /proc (another system), the start is the start of ``import phmassage`` (definition)."""
    monkeypatch.setattr(_clock, "_linux_process_age", lambda: None)
    assert _clock.process_start() == _clock.PACKAGE_IMPORT_STARTED


def test_clock_phases_and_the_first_run_of_a_process(monkeypatch):
    """The first clock of a process starts at the process start and carries the imports; a later
    one starts now with ``import_s = 0`` (definition, tasks/timing.py)."""
    monkeypatch.setattr(_clock, "_claimed", [False])
    start = _clock.process_start()
    first = RunClock.start(start + 0.125)
    assert first.origin == pytest.approx(start, abs=0.05) and first.import_s == pytest.approx(0.125, abs=0.05)
    later = RunClock.start(start + 0.125)
    assert later.import_s == 0.0 and later.origin > first.origin
    with later.phase("build_s"):
        pass
    with later.phase("build_s"):
        pass
    timing = later.timing()
    assert isinstance(timing, RunTiming) and list(timing.to_json()) == KEYS
    assert 0.0 < timing.build_s <= timing.total_s and timing.simulate_s == timing.plots_s == 0.0


def test_report_json_has_the_timing_of_therun_python(tmp_path, monkeypatch):
    """report.json["timing"]: the six keys, seconds ≥ 0, the phases within the total; no figures,
    no plots time; a second run of the process carries no imports."""
    monkeypatch.setattr(_clock, "_claimed", [False])
    a = run_task(duration=0.3, out=tmp_path / "a", plots=False)
    b = run_task(duration=0.3, out=tmp_path / "b", plots=False)
    for analysis, folder in ((a, "a"), (b, "b")):
        timing = json.loads((tmp_path / folder / "report.json").read_text())["timing"]
        assert list(timing) == KEYS and timing == analysis.report_dict()["timing"]
        assert all(v >= 0.0 for v in timing.values()) and timing["plots_s"] == 0.0
        phases = sum(timing[k] for k in KEYS[:-1])
        assert phases <= timing["total_s"] and timing["simulate_s"] > 0.0 and timing["build_s"] > 0.0
    assert a.timing.import_s > 0.0 and b.timing.import_s == 0.0


def _console(tmp_path, *args) -> subprocess.CompletedProcess:
    """``console_main`` with ``sys.argv = ["phmassage", *args]`` in a fresh interpreter that
    registers an ``atexit`` handler printing "teardown"."""
    code = (
        "import atexit, sys\natexit.register(lambda: print('teardown'))\n"
        f"from phmassage.cli import console_main\nsys.argv = ['phmassage', *{list(args)!r}]\nconsole_main()"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([SRC, os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)


def test_console_script_skips_the_teardown_after_run_only(tmp_path):
    """``console_main``: after ``run`` the process ends with ``os._exit`` (an ``atexit`` handler
    does not run), its output flushed and its files complete; other commands exit normally
    (the handler runs). Oracle: the handler's mark on stdout, the exit code, report.json."""
    out = tmp_path / "run"
    p = _console(tmp_path, "run", "--duration", "0.3", "--no-plots", "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert "coupled stable" in p.stdout and "teardown" not in p.stdout
    assert list(json.loads((out / "report.json").read_text())["timing"]) == KEYS
    p = _console(tmp_path, "animate", str(tmp_path / "none"))
    # exit code 4: a folder that cannot be read
    assert p.returncode == 4 and "teardown" in p.stdout, (p.returncode, p.stdout, p.stderr)
