"""Run every examples/*.py in quick mode; each must exit 0 (they check their own ledgers)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPTS = sorted((Path(__file__).resolve().parents[2] / "examples").glob("*.py"))


@pytest.mark.slow
@pytest.mark.parametrize("path", SCRIPTS, ids=lambda p: p.stem)
def test_example_script(path):
    env = {**os.environ, "PHMASSAGE_QUICK": "1", "MPLBACKEND": "Agg"}
    p = subprocess.run([sys.executable, str(path)], capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, f"{path.name} failed:\n{p.stdout[-2000:]}\n{p.stderr[-4000:]}"
