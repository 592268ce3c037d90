"""The main command without the optional extras (a plain ``pip install phmassage``).

Oracle: a fresh interpreter in which the modules of the extras cannot be imported (an import hook
refuses them, as if they were not installed): ``phmassage run`` works; ``phmassage sweep`` stops
before any point with one line naming the extra to install (exit code 4).
"""

from __future__ import annotations

import subprocess
import sys

EXTRAS = ("pyarrow", "dask", "distributed", "example_robot_data", "tqdm", "sksundae")

_HOOK = f"""
import importlib.abc, sys
class _NotInstalled(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in {EXTRAS!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}")
sys.meta_path.insert(0, _NotInstalled())
import phmassage.cli
sys.exit(phmassage.cli.main(sys.argv[1:]))
"""


def _cli(tmp_path, *argv):
    return subprocess.run(
        [sys.executable, "-c", _HOOK, *argv], capture_output=True, text=True, cwd=tmp_path, timeout=300
    )


def test_run_needs_no_extra(tmp_path):
    p = _cli(tmp_path, "run", "--duration", "0.3", "--no-plots", "--out", "run")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "run" / "report.json").is_file()


def test_sweep_names_its_extra_before_any_point(tmp_path):
    p = _cli(tmp_path, "sweep", "--grid", "tissue.stiffness=5e3,6e3", "--duration", "0.3", "--out", "sw")
    assert p.returncode == 4
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "pip install 'phmassage[sweep]'" in lines[0] and "'pyarrow'" in lines[0]
    assert not (tmp_path / "sw").exists()
