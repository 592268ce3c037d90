"""Run a massage task end to end: build, simulate, analyze, write data, figures and report.

This is what ``phmassage run`` calls. Output files go to a temporary folder beside the target
and are moved into place only when everything succeeded, so a failed run (bad parameter,
solver failure) leaves the target folder without result files.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

from ..errors import PHMassageError
from ..simulate import simulate
from .config import parameter_names, parse_assignment
from .references import TASKS
from .report import TaskAnalysis, analyze
from .scenarios import SCENARIOS, build_scenario, scenario_config

__all__ = ["run_task", "run_all", "simulate_scenario", "list_parameters", "RESULT_FILES"]

RESULT_FILES = (
    "result.npz",
    "result.csv",
    "forces.png",
    "energy.png",
    "contact.png",
    "report.md",
    "report.json",
)


def list_parameters(scenario: str = "lying", task: str = "pressing", controller: str = "A") -> str:
    """The dotted parameter names of a scenario with their default values."""
    config = scenario_config(scenario, task)
    out = []
    for name in parameter_names(config):
        section, field = name.split(".", 1)
        value = getattr(config[section], field)
        text = repr(value.tolist()) if hasattr(value, "tolist") else repr(value)
        if len(text) > 70:
            text = text[:67] + "..."
        out.append(f"{name} = {text}")
    return "\n".join(out)


def _parse_overrides(overrides):
    items = []
    for item in overrides or ():
        items.append(parse_assignment(item) if isinstance(item, str) else tuple(item))
    return items


def simulate_scenario(scenario, *, save_dt: float | None = None, progress=None, **solver_options):
    """Simulate a built :class:`~phmassage.tasks.scenarios.Scenario` with its own settings.

    The settings come from the scenario's ``sim`` section (method, rtol, atol, max_step,
    jacobian, save_dt); keyword arguments override them (``simulate``'s names).
    """
    sim = scenario.sim
    implicit = sim.method in ("Radau", "BDF", "LSODA")
    options = {
        "method": sim.method,
        "rtol": sim.rtol,
        "atol": sim.atol,
        "max_step": sim.max_step,
        "save_dt": sim.save_dt if save_dt is None else save_dt,
        "progress": progress,
        "jacobian": sim.jacobian if implicit else None,
    }
    options.update(solver_options)
    return simulate(
        scenario.network,
        scenario.t_span,
        scenario.x0,
        mode0=scenario.network.initial_mode(scenario.x0, scenario.t_span[0]),
        **options,
    )


def run_task(
    task: str = "pressing",
    scenario: str = "lying",
    *,
    duration: float | None = None,
    controller: str = "A",
    out=None,
    overrides=(),
    plots: bool = True,
    save_dt: float | None = None,
    progress=None,
) -> TaskAnalysis:
    """Build, simulate and report one task in one scenario; return its analysis.

    Writes ``result.npz``, ``result.csv``, ``forces.png``, ``energy.png``, ``contact.png``,
    ``report.md`` and ``report.json`` into `out` (default ``results/<task>-<scenario>``).

    Raises
    ------
    ParameterError
        For a bad task, scenario, controller or parameter override; nothing is written.
    SimulationError
        If the integration fails; nothing is written.
    """
    items = _parse_overrides(overrides)
    built = build_scenario(scenario, task, controller=controller, overrides=items, duration=duration)
    folder = Path(out) if out is not None else Path("results") / f"{task}-{scenario}"
    wall0 = time.perf_counter()
    result = simulate_scenario(built, save_dt=save_dt, progress=progress)
    analysis = analyze(built, result)
    analysis.metrics["wall_time_s"] = time.perf_counter() - wall0
    analysis.metrics["wall_over_sim"] = analysis.metrics["wall_time_s"] / max(
        analysis.metrics["duration_s"], 1e-12
    )
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}-", dir=folder.parent))
    try:
        result.save(tmp / "result.npz")
        result.to_csv(tmp / "result.csv")
        if plots:
            from ..plotting import save_all

            save_all(analysis, tmp)
        analysis.write(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for f in tmp.iterdir():
            shutil.move(str(f), folder / f.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    analysis.output = folder
    return analysis


def run_all(
    *, duration=None, controller="A", out=None, overrides=(), plots=True, save_dt: float | None = None
) -> str:
    """Run the 5 × 2 task × scenario grid; write ``summary.md`` and ``summary.json``; return the table."""
    import json

    root = Path(out) if out is not None else Path("results")
    rows = []
    for scenario in SCENARIOS:
        for task in TASKS:
            try:
                a = run_task(
                    task,
                    scenario,
                    duration=duration,
                    controller=controller,
                    out=root / f"{task}-{scenario}",
                    overrides=overrides,
                    plots=plots,
                    save_dt=save_dt,
                )
                rows.append({**a.report_dict(), "error": None})
            except PHMassageError as exc:
                rows.append({"task": task, "scenario": scenario, "controller": controller, "error": str(exc)})
    header = (
        "| task | scenario | peak f_n (N) | mean f_n (N) | contact | dissipated (J) | ledger rel | "
        "wall/sim | coupled stable |\n|---|---|---|---|---|---|---|---|---|"
    )
    lines = [header]
    for r in rows:
        if r.get("error"):
            lines.append(f"| {r['task']} | {r['scenario']} | error: {r['error']} | | | | | | |")
            continue
        lines.append(
            f"| {r['task']} | {r['scenario']} | {r['peak_normal_force_N']:.2f} | "
            f"{r['mean_normal_force_N']:.2f} | "
            f"{100 * r['contact_fraction']:.1f} % | {r['energy_dissipated_J']:.4f} | "
            f"{r['ledger_residual_rel']:.1e} | {r['wall_over_sim']:.3f} | "
            f"{'yes' if r['coupled_stable'] else 'no'} |"
        )
    table = "\n".join(lines)
    root.mkdir(parents=True, exist_ok=True)
    (root / "summary.md").write_text(f"# Massage grid, controller {controller}\n\n{table}\n")
    (root / "summary.json").write_text(json.dumps(rows, indent=2) + "\n")
    return table
