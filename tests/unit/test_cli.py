"""`phmassage run`: refusal of bad parameters before anything is written; the output set."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import pytest
from tests.helpers import REPORT_KEYS

from phmassage.cli import main
from phmassage.tasks.run import RESULT_FILES


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "phmassage.cli", *args], capture_output=True, text=True)


def test_negative_tissue_stiffness_is_refused_and_nothing_written(tmp_path):
    out = tmp_path / "run"
    p = _cli("run", "--set", "tissue.stiffness=-1", "--out", str(out), "--duration", "0.5")
    assert p.returncode != 0
    assert "tissue.stiffness" in p.stderr
    assert list(tmp_path.iterdir()) == []  # no folder, no temporary files, nothing half-written


def test_unknown_name_lists_close_matches(tmp_path, capsys):
    rc = main(["run", "--set", "tissue.stifness=6e3", "--out", str(tmp_path / "x"), "--duration", "0.5"])
    assert rc != 0
    err = capsys.readouterr().err
    assert "unknown parameter `tissue.stifness`" in err and "tissue.stiffness" in err
    assert not (tmp_path / "x").exists()


def test_list_parameters(capsys):
    assert main(["run", "--list-parameters"]) == 0
    out = capsys.readouterr().out
    assert "tissue.stiffness = 5000.0" in out and "controller.stiffness" in out


@pytest.mark.slow
def test_short_run_writes_every_file(tmp_path):
    out = tmp_path / "press"
    rc = main(["run", "--duration", "2.5", "--out", str(out)])
    assert rc == 0
    for name in RESULT_FILES:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    report = json.loads((out / "report.json").read_text())
    for key in REPORT_KEYS:
        assert key in report, key
    assert report["task"] == "pressing" and report["scenario"] == "lying" and report["controller"] == "A"
    assert report["ledger_residual_rel"] <= 1e-6
    assert all({"check", "value", "passed"} <= set(e) for e in report["evidence"])
    timing = ["import_s", "build_s", "simulate_s", "analyze_s", "plots_s", "total_s"]  # issue 16
    assert list(report["timing"]) == timing and report["timing"]["plots_s"] > 0.0


def test_names_module_and_cli_import_nothing_heavy():
    """Oracle: ``sys.modules`` of a fresh interpreter after importing the names and the CLI."""
    code = (
        "import sys, phmassage.tasks.names, phmassage.cli; "
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'numpy', 'scipy', 'pinocchio'}))"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[]"


def test_every_module_takes_its_names_from_one_place():
    """Oracle: identity with :mod:`phmassage.tasks.names` (no module spells its own copy)."""
    from phmassage import cli
    from phmassage.tasks import names, references, scenarios
    from phmassage.tasks.sweep import BACKENDS
    from phmassage.tasks.sweep.backends import RUNNERS

    assert references.TASKS is names.TASKS and scenarios.TASKS is names.TASKS
    assert scenarios.SCENARIOS is names.SCENARIOS and scenarios.CONTROLLERS is names.CONTROLLERS
    assert BACKENDS is names.BACKENDS and tuple(RUNNERS) == names.BACKENDS
    (commands,) = [a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    choices = {
        (cmd, a.dest): a.choices
        for cmd, sub in commands.choices.items()
        for a in sub._actions
        if a.choices is not None
    }
    assert choices[("run", "task")] is names.TASKS and choices[("sweep", "task")] is names.TASKS
    assert choices[("run", "scenario")] is names.SCENARIOS
    assert choices[("sweep", "controller")] is names.CONTROLLERS
    assert choices[("sweep", "backend")] is names.BACKENDS
    assert choices[("sweep", "sampling")] is names.SAMPLINGS
