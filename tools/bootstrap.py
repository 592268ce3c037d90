#!/usr/bin/env python3
"""Set up a private environment (.venv) once, then run the main job or the tests.

    python3 tools/bootstrap.py run [phmassage run options]   # the default massage simulation
    python3 tools/bootstrap.py test [pytest options]         # the whole test suite

Needs only Python >= 3.11. The environment is (re)installed when pyproject.toml changes, so a
second call is quick. Uses the standard library only.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / ".venv"
STAMP = VENV / ".setup-stamp"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")


def _python() -> Path:
    return BIN / ("python.exe" if os.name == "nt" else "python")


def _want_stamp() -> str:
    digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()
    return f"{digest} {sys.version_info[:2]}"


def ensure_environment() -> None:
    if sys.version_info < (3, 11):  # noqa: UP036 - the bootstrap may run on an older Python
        sys.exit(f"phmassage needs Python >= 3.11; this is {sys.version.split()[0]}.")
    if not _python().exists():
        print(f"[bootstrap] creating {VENV}", flush=True)
        venv.EnvBuilder(with_pip=True, clear=False).create(VENV)
    if STAMP.exists() and STAMP.read_text() == _want_stamp():
        return
    print("[bootstrap] installing phmassage with its dev extra (first run only)", flush=True)
    pip = [str(_python()), "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "install", "--upgrade", "pip"], check=True)
    subprocess.run([*pip, "install", "-e", f"{ROOT}[dev]"], check=True)
    STAMP.write_text(_want_stamp())


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in ("run", "test", "setup"):
        print(__doc__)
        return 2
    ensure_environment()
    command, rest = argv[0], argv[1:]
    if command == "setup":
        return 0
    if command == "run":
        return subprocess.call([str(BIN / "phmassage"), "run", *rest], cwd=ROOT)
    # test: pytest's exit code 5 (no tests collected) is a failure here as well
    return subprocess.call([str(_python()), "-m", "pytest", "-n", "2", *rest], cwd=ROOT)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
