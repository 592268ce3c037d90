"""phmassage.tasks: massage motions, ready-made scenarios, runs and their reports.

The names of tasks, scenarios and controllers (:mod:`phmassage.tasks.names`) are light; the
rest (numpy, scipy, Pinocchio) is imported on first use, so that ``import
phmassage.tasks.names`` and the command line's argument parsing stay quick.
"""

from __future__ import annotations

import importlib

from .names import CONTROLLERS, SCENARIOS, TASKS

_LAZY = {
    "MassageMotion": "references",
    "Scenario": "scenarios",
    "build_scenario": "scenarios",
    "scenario_config": "scenarios",
    "simulate_scenario": "run",
    "run_task": "run",
    "run_all": "run",
    "analyze": "report",
    "TaskAnalysis": "report",
}


def __getattr__(name):
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "TASKS",
    "SCENARIOS",
    "CONTROLLERS",
    "MassageMotion",
    "Scenario",
    "build_scenario",
    "scenario_config",
    "simulate_scenario",
    "run_task",
    "run_all",
    "analyze",
    "TaskAnalysis",
]
