"""What a run was made from, kept in its ``report.json`` so the run folder can be rebuilt.

:func:`~phmassage.tasks.run.run_task` stores under the key ``"run"`` of ``report.json``::

    "run": {"task": "pressing", "scenario": "lying", "controller": "A", "duration": 10.0,
            "save_dt": 0.01, "overrides": [["tissue.stiffness", 6000.0], ...], "kernels": "python"}

(the overrides as given, values in JSON: numbers, booleans, strings, lists for vectors;
``kernels`` the kind of law kernels the run used, ``sim.kernels`` resolved: ``"numba"`` or
``"python"``, also when ``PHMASSAGE_KERNELS`` chose it; absent in folders written before).
:func:`scenario_of_run` rebuilds the :class:`~phmassage.tasks.scenarios.Scenario` of a folder
from it, so that ``SimulationResult.load(folder / "result.npz")`` can be evaluated again (forces,
poses: ``phmassage animate``).  A folder written before the key existed is rebuilt from the
task, scenario and controller of its report with the default parameters, with a warning.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, ParameterError, PHMassageWarning, ResourceError

__all__ = ["RUN_KEY", "RunRecord", "read_run_record", "scenario_of_run"]

#: The key of ``report.json`` that holds the :class:`RunRecord`.
RUN_KEY = "run"


def _to_json(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple | list):
        return [_to_json(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return {"repr": repr(value)}  # not rebuildable; kept so the report says what was set


def _from_json(name: str, value):
    if isinstance(value, dict):
        raise ParameterError(
            f"override `{name}` = {value.get('repr')} was not a plain value and cannot be rebuilt "
            "from report.json. Hint: pass the scenario and the result, e.g. "
            "write_animation((scenario, result), out=...)."
        )
    if isinstance(value, list):
        if all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
            return np.array(value, dtype=float)
        return tuple(value)
    return value


@dataclass(frozen=True)
class RunRecord:
    """Task, scenario, controller, duration (s), save spacing (s) and overrides of a run."""

    task: str
    scenario: str
    controller: str
    duration: float
    save_dt: float | None = None
    overrides: tuple = ()  # ((dotted name, value), ...), values as given
    kernels: str | None = None  # the kernel kind the run used (phmassage.kernels.resolve_kind)

    def to_json(self) -> dict:
        """The JSON object stored under ``report.json["run"]``."""
        return {
            "task": self.task,
            "scenario": self.scenario,
            "controller": self.controller,
            "duration": float(self.duration),
            "save_dt": None if self.save_dt is None else float(self.save_dt),
            "overrides": [[str(n), _to_json(v)] for n, v in self.overrides],
            "kernels": self.kernels,
        }

    @classmethod
    def from_json(cls, d: dict, *, source: str = "report.json") -> RunRecord:
        """Read the object written by :meth:`to_json` (from the file `source`, named in the error).

        Raises
        ------
        FileFormatError
            A field missing or of the wrong type.
        """
        try:
            return cls(
                task=str(d["task"]),
                scenario=str(d["scenario"]),
                controller=str(d["controller"]),
                duration=float(d["duration"]),
                save_dt=None if d.get("save_dt") is None else float(d["save_dt"]),
                overrides=tuple((str(n), v) for n, v in d.get("overrides", ())),
                kernels=None if d.get("kernels") is None else str(d["kernels"]),
            )
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise FileFormatError(f"{source!r}: the key `{RUN_KEY}` is malformed: {exc!r}.") from exc

    def write_into(self, report_path) -> None:
        """Add this record under ``"run"`` to the ``report.json`` at `report_path`."""
        path = Path(report_path)
        report = json.loads(path.read_text())
        report[RUN_KEY] = self.to_json()
        path.write_text(json.dumps(report, indent=2) + "\n")


def read_run_record(folder) -> RunRecord:
    """The :class:`RunRecord` of a run folder (from its ``report.json``).

    Raises
    ------
    ResourceError
        The folder has no ``report.json``, or it cannot be read.
    FileFormatError
        A ``report.json`` that is not a JSON object, a malformed record, or (without a record) one
        that names no task, scenario, controller and duration.
    """
    path = Path(folder) / "report.json"
    if not path.is_file():
        raise ResourceError(
            f"`folder` {str(folder)!r} holds no report.json: not the output folder of `phmassage run`."
        )
    try:
        report = json.loads(path.read_text())
    except OSError as exc:
        raise ResourceError(f"cannot read {str(path)!r}: {exc}") from exc
    except ValueError as exc:  # not JSON, or not UTF-8
        raise FileFormatError(f"{str(path)!r} is not a phmassage report: not JSON ({exc}).") from exc
    if not isinstance(report, dict):
        raise FileFormatError(f"{str(path)!r} is not a phmassage report: not a JSON object.")
    if RUN_KEY in report:
        return RunRecord.from_json(report[RUN_KEY], source=str(path))
    if not {"task", "scenario", "controller", "duration_s"} <= report.keys():
        raise FileFormatError(f"{str(path)!r} names no task, scenario, controller and duration.")
    warnings.warn(
        f"{str(path)!r} has no `{RUN_KEY}` record (written before it existed): the scenario is "
        "rebuilt with its default parameters, which may differ from the run's overrides.",
        PHMassageWarning,
        stacklevel=2,
    )
    old = {k: report[k] for k in ("task", "scenario", "controller")} | {"duration": report["duration_s"]}
    return RunRecord.from_json(old, source=str(path))


def scenario_of_run(folder):
    """Rebuild the :class:`~phmassage.tasks.scenarios.Scenario` a run folder was simulated from.

    Raises
    ------
    ResourceError
        No ``report.json``.
    FileFormatError
        A malformed ``report.json`` or record (:func:`read_run_record`).
    ParameterError
        An override that cannot be rebuilt.
    """
    from .scenarios import build_scenario

    record = read_run_record(folder)
    overrides = [(name, _from_json(name, value)) for name, value in record.overrides]
    return build_scenario(
        record.scenario,
        record.task,
        controller=record.controller,
        overrides=overrides,
        duration=record.duration,
    )
