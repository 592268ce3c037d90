"""The documentation builds with Sphinx, warnings as errors (API reference from docstrings), and
the worked examples of the how-to run as doctests."""

from __future__ import annotations

import doctest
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


def test_howto_examples_run():
    """Oracle: the outputs printed in docs/howto.md ("Write a component": a five-member component,
    a stateless resistor with only `feedthrough`, their network, its ledger and a refusal)."""
    result = doctest.testfile(
        str(ROOT / "docs" / "howto.md"), module_relative=False, optionflags=doctest.NORMALIZE_WHITESPACE
    )
    assert result.failed == 0 and result.attempted >= 15
