"""The documentation builds with Sphinx, warnings as errors (API reference from docstrings)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_docs_build_without_warnings(tmp_path):
    html = tmp_path / "html"
    out = subprocess.run(
        [sys.executable, "-m", "sphinx", "-q", "-W", "-b", "html", str(ROOT / "docs"), str(html)],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, f"sphinx-build failed:\n{out.stdout}\n{out.stderr}"
    assert (html / "api.html").exists()
    shutil.rmtree(html, ignore_errors=True)
