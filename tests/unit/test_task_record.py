"""What a run was made from (tasks/record.py): report.json["run"] and the rebuilt scenario."""

from __future__ import annotations

import json

import numpy as np
import pytest

from phmassage.contact.surfaces import Sphere
from phmassage.errors import FileFormatError, ParameterError, PHMassageWarning, ResourceError
from phmassage.tasks.record import RunRecord, read_run_record, scenario_of_run


def _folder(tmp_path, report: dict):
    (tmp_path / "report.json").write_text(json.dumps(report))
    return tmp_path


def test_record_round_trip_through_report_json(tmp_path):
    """Oracle: the values written; vectors come back as float arrays, string lists as tuples."""
    record = RunRecord(
        "kneading",
        "sitting",
        "B",
        2.5,
        0.02,
        (("tissue.stiffness", 6e3), ("controller.stiffness", np.array([1.0, 2.0, 3.0, 4.0]))),
    )
    folder = _folder(tmp_path, {"task": "kneading", "peak_normal_force_N": 1.0})
    record.write_into(folder / "report.json")
    report = json.loads((folder / "report.json").read_text())
    assert report["peak_normal_force_N"] == 1.0  # the rest of the report is kept
    assert report["run"]["overrides"] == [
        ["tissue.stiffness", 6000.0],
        ["controller.stiffness", [1, 2, 3, 4]],
    ]
    back = read_run_record(folder)
    assert (back.task, back.scenario, back.controller, back.duration, back.save_dt) == (
        "kneading",
        "sitting",
        "B",
        2.5,
        0.02,
    )


def test_scenario_of_run_applies_the_recorded_overrides(tmp_path):
    """Oracle: the override and duration written into the record reach the rebuilt scenario."""
    record = RunRecord("pressing", "lying", "A", 1.5, None, (("tissue.stiffness", 6e3), ("human.mass", 35)))
    folder = _folder(tmp_path, {})
    record.write_into(folder / "report.json")
    scenario = scenario_of_run(folder)
    assert scenario.config["tissue"].stiffness == 6e3 and scenario.config["human"].mass == 35.0
    assert scenario.t_span == (0.0, 1.5) and scenario.task == "pressing"


def test_an_override_that_is_not_plain_is_kept_but_not_rebuilt(tmp_path):
    record = RunRecord("pressing", "lying", "A", 1.0, None, (("human.surface", Sphere(0.2)),))
    folder = _folder(tmp_path, {})
    record.write_into(folder / "report.json")
    stored = json.loads((folder / "report.json").read_text())["run"]["overrides"][0]
    assert stored[0] == "human.surface" and "Sphere" in stored[1]["repr"]
    with pytest.raises(ParameterError, match="`human.surface`"):
        scenario_of_run(folder)


def test_old_report_without_record_warns_and_uses_defaults(tmp_path):
    folder = _folder(
        tmp_path, {"task": "pressing", "scenario": "lying", "controller": "A", "duration_s": 2.0}
    )
    with pytest.warns(PHMassageWarning, match="no `run` record"):
        record = read_run_record(folder)
    assert record == RunRecord("pressing", "lying", "A", 2.0)


def test_errors_name_the_folder_or_the_key(tmp_path):
    with pytest.raises(ResourceError, match="`folder`"):  # a file that cannot be read (exit code 4)
        read_run_record(tmp_path)
    with pytest.raises(FileFormatError, match="names no task"):  # a file not what it should be (4)
        read_run_record(_folder(tmp_path, {"task": "pressing"}))
    with pytest.raises(FileFormatError, match="report.json'?: the key `run` is malformed"):
        read_run_record(_folder(tmp_path, {"run": {"task": "pressing"}}))
    with pytest.raises(FileFormatError, match="not a JSON object"):
        read_run_record(_folder(tmp_path, ["run"]))
    (tmp_path / "report.json").write_text("{not json")
    with pytest.raises(FileFormatError, match="not JSON"):
        read_run_record(tmp_path)


@pytest.mark.parametrize("env", ["numba", "python"])
def test_the_kernel_kind_the_environment_chose_is_recorded(tmp_path, monkeypatch, env):
    """``PHMASSAGE_KERNELS`` picks the kernels without an override: report.json["run"]["kernels"]
    still says which. Oracle: phmassage.kernels.resolve_kind("auto") under that environment."""
    from phmassage.kernels import numba_available
    from phmassage.tasks.run import run_task

    if env == "numba" and not numba_available():
        pytest.skip("numba not installed")
    monkeypatch.setenv("PHMASSAGE_KERNELS", env)
    run_task(duration=0.3, out=tmp_path / "run", plots=False)
    run = json.loads((tmp_path / "run" / "report.json").read_text())["run"]
    assert run["overrides"] == [] and run["kernels"] == env
    assert read_run_record(tmp_path / "run").kernels == env
