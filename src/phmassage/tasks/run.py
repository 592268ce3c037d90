"""Run a massage task end to end: build, simulate, analyze, write data, figures and report.

This is what ``phmassage run`` calls. The output folder is checked before the simulation
(:func:`check_output_folder`); the files go to a temporary folder beside it and are moved into
place together only when everything succeeded (:func:`publish`), so a failed run (bad
parameter, solver failure, a full disk) leaves the target folder as it was.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..errors import PHMassageError, PHMassageWarning, ResourceError
from ..kernels import resolve_kind
from ..simulate import LimitPolicy, simulate
from ..simulate.policies import IMPLICIT
from .config import parameter_names, parse_assignment
from .record import RunRecord
from .references import TASKS
from .report import TaskAnalysis, analyze
from .scenarios import SCENARIOS, build_scenario, configure, scenario_config
from .timing import RunClock

#: perf_counter reading at the end of the run machinery's imports (``timing.import_s``)
_IMPORTS_DONE = time.perf_counter()

__all__ = [
    "run_task",
    "run_all",
    "run_grid",
    "GridResult",
    "simulate_scenario",
    "list_parameters",
    "check_output_folder",
    "publish",
    "RESULT_FILES",
]

RESULT_FILES = (
    "result.npz",
    "result.csv",
    "forces.png",
    "energy.png",
    "contact.png",
    "report.md",
    "report.json",
)
#: written with ``animate=True``; removed as stale when a later run in the folder does not animate
ANIMATION_FILES = ("animation.html", "animation.gif")


def list_parameters(scenario: str = "lying", task: str = "pressing", controller: str = "A") -> str:
    """The dotted parameter names of a scenario with the values a run uses when none is set.

    Those are the defaults (:func:`~phmassage.tasks.scenarios.scenario_config`), except
    ``motion.preload``: a run derives it from ``site.target_force`` unless it is set
    (:func:`~phmassage.tasks.scenarios.configure`), and the list shows that value with a note.
    The order is ``(scenario, task)``, as :func:`~phmassage.tasks.scenarios.build_scenario`'s (the
    opposite of :func:`run_task`'s ``(task, scenario)``); keywords leave no doubt.
    """
    defaults = scenario_config(scenario, task)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PHMassageWarning)
        config = configure(scenario, task, controller=controller)
    out = []
    for name in parameter_names(config):
        section, field = name.split(".", 1)
        value = getattr(config[section], field)
        text = repr(value.tolist()) if hasattr(value, "tolist") else repr(value)
        if len(text) > 70:
            text = text[:67] + "..."
        default = getattr(defaults[section], field)
        if name == "motion.preload" and value != default:
            text += f"  (from site.target_force unless set; the record's default is {default!r})"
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
    jacobian, save_dt, driver); keyword arguments override them (``simulate``'s names). The
    scenario's jacobian goes with an implicit method only: a `method` given here without a
    `jacobian` takes it if implicit, and none if explicit (``RK45``, ``DOP853``).
    """
    sim = scenario.sim
    method = solver_options.get("method", sim.method)
    options = {
        "method": sim.method,
        "rtol": sim.rtol,
        "atol": sim.atol,
        "max_step": sim.max_step,
        "save_dt": sim.save_dt if save_dt is None else save_dt,
        "progress": progress,
        "jacobian": sim.jacobian if method in IMPLICIT else None,
        "driver": sim.driver,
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
    timeout_s: float | None = None,
    animate: bool = False,
    figures=None,
) -> TaskAnalysis:
    """Build, simulate and report one task in one scenario; return its analysis.

    The order is ``run_task(task, scenario)``, the task first, as the command line's ``--task …
    --scenario …`` and the folder ``results/<task>-<scenario>`` (``run_task("kneading",
    "sitting")``); :func:`~phmassage.tasks.scenarios.build_scenario` and :func:`list_parameters`
    take ``(scenario, task)``.  Keywords (``task=…, scenario=…``) leave no doubt.

    Writes ``result.npz``, ``result.csv``, ``forces.png``, ``energy.png``, ``contact.png``,
    ``report.md`` and ``report.json`` into `out` (default ``results/<task>-<scenario>``);
    ``report.json`` keeps what the run was made from under ``"run"``
    (:class:`~phmassage.tasks.record.RunRecord`).  With `animate`, also ``animation.html`` and
    ``animation.gif`` (:func:`phmassage.animation.write_animation`).

    The figures are drawn by a helper process (:class:`phmassage.plotting.FigureProcess`) that
    imports matplotlib while the run builds and simulates: `figures` is one started earlier
    (``phmassage run`` starts it before its own imports), which the run then owns and ends; by
    default the run starts one (none where this process has imported matplotlib: the figures
    are drawn here, with its settings).

    The files are written into a temporary folder beside `out` and moved into place together
    at the end (:func:`publish`): a failure leaves what `out` held before untouched, and the
    result files of an earlier run that this one does not write (the figures of a run with
    plots, under a run without) are removed, so stale figures never sit beside new data.

    Raises
    ------
    ParameterError
        For a bad task, scenario, controller or parameter override; nothing is written.
    ResourceError
        If `out` cannot be written (under a file, no permission, a result name taken by a
        folder); checked before the simulation; nothing is written.
    SimulationError
        If the integration fails, or takes longer than `timeout_s` wall-clock seconds (None: no
        limit; it bounds the simulation only, not the build before it); nothing is written.
    ResourceError
        With `animate`, if the animation cannot be written: the run's other files are written
        (the animation comes after them). A network the animation cannot draw is refused
        (ParameterError) before the simulation.
    """
    clock = RunClock.start(_IMPORTS_DONE)
    items = _parse_overrides(overrides)
    if save_dt is not None:
        items.append(("sim.save_dt", save_dt))
    LimitPolicy(timeout_s=timeout_s)  # a bad timeout is refused before anything is built
    folder = Path(out) if out is not None else Path("results") / f"{task}-{scenario}"
    from .. import plotting

    if not plots and figures is not None:
        figures.close()
        figures = None
    elif plots and figures is None:
        figures = plotting.FigureProcess.start()  # imports matplotlib while this one builds
    try:
        with clock.phase("build_s"):
            built = build_scenario(scenario, task, controller=controller, overrides=items, duration=duration)
            check_output_folder(folder, RESULT_FILES + ANIMATION_FILES)
            if animate:  # refused before the simulation, not after it
                from ..animation.scene import animated_components

                animated_components(built.network)
        wall0 = time.perf_counter()
        with clock.phase("simulate_s"):
            result = simulate_scenario(built, progress=progress, timeout_s=timeout_s)
        if figures is not None:
            with clock.phase("plots_s"):
                figures.send_ledger(result.ledger)  # the energy figure is drawn during the analysis
        with clock.phase("analyze_s"):
            analysis = analyze(built, result)
    except BaseException:
        if figures is not None:
            figures.close()
        raise
    analysis.metrics["wall_time_s"] = time.perf_counter() - wall0
    analysis.metrics["wall_over_sim"] = analysis.metrics["wall_time_s"] / max(
        analysis.metrics["duration_s"], 1e-12
    )

    def write(tmp: Path) -> None:
        try:
            if figures is not None:
                with clock.phase("plots_s"):
                    figures.send(analysis, tmp)  # drawn while the data files are written
            result.save(tmp / "result.npz")
            result.to_csv(tmp / "result.csv")
            if plots:
                with clock.phase("plots_s"):
                    if figures is not None:
                        figures.wait()
                    else:
                        plotting.save_all(analysis, tmp)
        finally:
            if figures is not None:  # before `publish` removes a failed run's folder
                figures.close()
        analysis.timing = clock.timing()
        analysis.write(tmp)
        kind = resolve_kind(built.sim.kernels)  # "auto" as $PHMASSAGE_KERNELS resolved it for the build
        sim = built.sim
        record = RunRecord(task, scenario, controller, sim.duration, sim.save_dt, tuple(items), kind)
        record.write_into(tmp / "report.json")

    publish(folder, write, RESULT_FILES + ANIMATION_FILES)
    analysis.output = folder
    if animate:  # after the data: a failure here leaves the run's files in place
        from ..animation import write_animation

        try:
            write_animation((built, result), out=folder, analysis=analysis)
        except (PHMassageError, OSError) as exc:
            raise ResourceError(
                f"the run is written into `out` = {str(folder)!r}, but its animation could not be: {exc}"
            ) from exc
    return analysis


def check_output_folder(folder, names=RESULT_FILES) -> None:
    """Refuse an output folder the run could not write, before any work is done.

    Raises
    ------
    ResourceError
        If `folder` exists and is not a folder, lies under a file, is (or would be created in)
        a folder without write permission, or holds a folder where a result file of `names`
        goes (``result.npz/``).
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ResourceError(f"`out` = {str(folder)!r} exists and is not a folder.")
    probe = folder.absolute().parent  # where the temporary folder goes
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise ResourceError(f"`out` = {str(folder)!r} lies under the file {str(probe)!r}.")
    for where in (probe, folder) if folder.is_dir() else (probe,):
        try:  # os.access alone says yes to root on a read-only file system
            if not os.access(where, os.W_OK | os.X_OK):
                raise PermissionError("permission denied")
            os.rmdir(tempfile.mkdtemp(prefix=".phmassage-probe-", dir=where))
        except OSError as exc:
            raise ResourceError(
                f"`out` = {str(folder)!r}: cannot write into {str(where)!r} ({exc})."
            ) from None
    for name in names:
        if (folder / name).exists() and not (folder / name).is_file():
            raise ResourceError(
                f"`out` = {str(folder)!r} holds a folder {name!r} where the run writes a file; "
                "move it away or choose another `out`."
            )


def publish(folder, write, names=RESULT_FILES) -> None:
    """Call ``write(tmp)`` on a temporary folder beside `folder`, then move the set into `folder`.

    If `folder` does not exist or holds only files of `names`, it is swapped whole with the
    temporary folder (two renames); otherwise (other files live there) each new file replaces
    its namesake (``os.replace``) and the files of `names` that this set lacks are removed.
    Whatever fails, the temporary folder and any parent folder made for it are removed and
    `folder` keeps what it held before.

    Raises
    ------
    ResourceError
        For any OS error while writing or moving (disk full, permission), naming `folder`.
    """
    folder = Path(folder).absolute()
    made = _missing_parents(folder)
    tmp = None
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}-", dir=folder.parent))
        tmp.chmod(0o777 & ~_umask())  # mkdtemp's 0700 would become the folder's mode
        write(tmp)
        if not folder.exists():
            os.replace(tmp, folder)
            tmp = None
        elif {p.name for p in folder.iterdir()} <= set(names) and not _holds_cwd(folder):
            old = Path(tempfile.mkdtemp(prefix=f".{folder.name}-old-", dir=folder.parent))
            os.replace(folder, old / folder.name)
            try:
                os.replace(tmp, folder)
            except BaseException:
                os.replace(old / folder.name, folder)
                raise
            tmp = None
            shutil.rmtree(old, ignore_errors=True)
        else:
            new = {p.name for p in tmp.iterdir()}
            for name in sorted(new):
                os.replace(tmp / name, folder / name)
            for name in set(names) - new:
                (folder / name).unlink(missing_ok=True)
        made = []
    except OSError as exc:
        raise ResourceError(f"cannot write the results into `out` = {str(folder)!r}: {exc}") from exc
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        for p in made:  # innermost first; only the folders this call made, if still empty
            with contextlib.suppress(OSError):
                p.rmdir()


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _holds_cwd(folder: Path) -> bool:
    cwd = Path.cwd().resolve()
    target = folder.resolve()
    return cwd == target or target in cwd.parents


def _missing_parents(folder: Path) -> list[Path]:
    """The ancestors of `folder` that do not exist yet, innermost first."""
    out = []
    p = folder.parent
    while not p.exists() and p.parent != p:
        out.append(p)
        p = p.parent
    return out


@dataclass(frozen=True)
class GridResult:
    """What :func:`run_grid` ran: the summary table and one row per task × scenario."""

    table: str
    rows: list  # report dicts, with "error" (None, or the message) and "error_type"

    @property
    def n_failed(self) -> int:
        """Number of runs that failed."""
        return sum(1 for r in self.rows if r.get("error"))


def run_all(**options) -> str:
    """Run the 5 × 2 task × scenario grid; write ``summary.md`` and ``summary.json``; return the table.

    Takes the keywords of :func:`run_grid` (which also returns the rows and the number of failed
    runs) and forwards them.
    """
    return run_grid(**options).table


def run_grid(
    *,
    duration=None,
    controller="A",
    out=None,
    overrides=(),
    plots=True,
    save_dt: float | None = None,
    timeout_s: float | None = None,
    animate: bool = False,
    rename_options: Callable[[str], str] | None = None,
) -> GridResult:
    """Run the 5 × 2 task × scenario grid; write ``summary.md`` and ``summary.json``.

    The overrides are checked against all ten configurations before the first run (a bad value
    fails at once, not six times); a run that fails later is a row with its error, and the grid
    goes on.  `rename_options`, if given, rewrites each row's error message before it is
    tabled and written: the CLI names its options there (``--timeout`` for `timeout_s`), as it
    does in the message of a single run.

    Raises
    ------
    ParameterError
        For an override or a setting refused by any of the ten configurations; nothing runs.
    ResourceError
        If `out` cannot be written; nothing runs.
    """
    import json

    root = Path(out) if out is not None else Path("results")
    LimitPolicy(timeout_s=timeout_s)
    items = _parse_overrides(overrides)
    if save_dt is not None:
        items.append(("sim.save_dt", save_dt))
    for scenario in SCENARIOS:
        for task in TASKS:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", PHMassageWarning)  # each run warns for itself
                configure(scenario, task, controller=controller, overrides=items, duration=duration)
    check_output_folder(root, ("summary.md", "summary.json"))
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
                    overrides=items,
                    plots=plots,
                    timeout_s=timeout_s,
                    animate=animate,
                )
                rows.append({**a.report_dict(), "error": None, "error_type": None})
            except PHMassageError as exc:
                error = str(exc) if rename_options is None else rename_options(str(exc))
                rows.append(
                    {"task": task, "scenario": scenario, "controller": controller}
                    | {"error": error, "error_type": type(exc).__name__}
                )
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
    try:
        root.mkdir(parents=True, exist_ok=True)
        for name, text in (
            ("summary.md", f"# Massage grid, controller {controller}\n\n{table}\n"),
            ("summary.json", json.dumps(rows, indent=2) + "\n"),
        ):
            tmp = root / f".{name}.tmp"
            tmp.write_text(text)
            os.replace(tmp, root / name)
    except OSError as exc:
        raise ResourceError(f"cannot write the summary into `out` = {str(root)!r}: {exc}") from exc
    return GridResult(table=table, rows=rows)
