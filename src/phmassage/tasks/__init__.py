"""phmassage.tasks: massage motions, ready-made scenarios, runs and their reports.

The names of tasks, scenarios and controllers (:mod:`phmassage.tasks.names`) are light; the
rest (numpy, scipy, Pinocchio) is imported on first use, so that ``import
phmassage.tasks.names`` and the command line's argument parsing stay quick.
"""

from __future__ import annotations

from .._lazy import lazy_getattr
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


__getattr__ = lazy_getattr(__name__, _LAZY, globals())


__all__ = ["TASKS", "SCENARIOS", "CONTROLLERS", *_LAZY]
