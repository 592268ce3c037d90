"""phmassage.tasks: massage motions, ready-made scenarios, runs and their reports."""

from .references import TASKS, MassageMotion
from .report import TaskAnalysis, analyze
from .run import run_all, run_task, simulate_scenario
from .scenarios import CONTROLLERS, SCENARIOS, Scenario, build_scenario, scenario_config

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
