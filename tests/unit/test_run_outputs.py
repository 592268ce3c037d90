"""Atomic outputs of a run: checked before the simulation, moved in as a set, nothing half-written.

Oracle: the folder's listing and file bytes before and after (a failure leaves both as they were;
a success leaves exactly the new set), and no temporary folder left beside `out`.
"""

from __future__ import annotations

import dataclasses

import pytest

import phmassage.tasks.run as run_module
from phmassage.errors import ResourceError, SimulationError
from phmassage.tasks.run import RESULT_FILES, check_output_folder, publish, run_task

DURATION = 0.3  # s: builds, simulates and writes in about a second


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _siblings(path):
    return sorted(p.name for p in path.parent.iterdir())


@pytest.fixture(scope="module")
def previous(tmp_path_factory):
    """A finished run with figures: what later failures must leave untouched."""
    out = tmp_path_factory.mktemp("prev") / "run"
    run_task(duration=DURATION, out=out)
    return out


def test_stale_figures_go_and_other_files_stay(tmp_path, previous):
    out = tmp_path / "run"
    out.mkdir()
    for name, data in _snapshot(previous).items():
        (out / name).write_bytes(data)
    run_task(duration=DURATION, out=out, plots=False)
    assert sorted(p.name for p in out.iterdir()) == sorted(
        set(RESULT_FILES) - {"forces.png", "energy.png", "contact.png"}
    )
    (out / "notes.txt").write_text("mine")
    run_task(duration=DURATION, out=out, plots=True)
    assert sorted(p.name for p in out.iterdir()) == sorted({*RESULT_FILES, "notes.txt"})
    assert "Figures: `forces.png`, `energy.png`, `contact.png`." in (out / "report.md").read_text()
    run_task(duration=DURATION, out=out, plots=False)
    assert not (out / "forces.png").exists() and (out / "notes.txt").read_text() == "mine"
    assert "Figures: none (plots were off)." in (out / "report.md").read_text()  # lists what is there
    assert _siblings(out) == ["run"]  # no temporary folder left


def test_list_parameters_shows_the_preload_a_run_uses():
    """Oracle: the preload of the configuration a run is built from (scenarios.configure), which
    site.target_force sets unless motion.preload is given; the other values are the defaults."""
    from phmassage.tasks.run import list_parameters
    from phmassage.tasks.scenarios import configure, scenario_config

    for task in ("pressing", "kneading", "rolling"):
        lines = dict(line.split(" = ", 1) for line in list_parameters("lying", task).splitlines())
        used = configure("lying", task)["motion"].preload
        assert lines["motion.preload"].startswith(f"{used!r}  (from site.target_force unless set")
        assert used != scenario_config("lying", task)["motion"].preload
        assert lines["site.target_force"] == repr(scenario_config("lying", task)["site"].target_force)
    assert "motion.preload" not in list_parameters("lying", "tapping")  # a stroke from above: none


def test_result_name_taken_by_a_folder_is_refused_before_the_run(tmp_path, monkeypatch):
    out = tmp_path / "run"
    (out / "result.npz").mkdir(parents=True)
    (out / "report.json").write_text("old")
    monkeypatch.setattr(run_module, "simulate_scenario", _must_not_run)
    with pytest.raises(ResourceError, match=r"holds a folder 'result.npz'"):
        run_task(duration=DURATION, out=out)
    assert sorted(p.name for p in out.iterdir()) == ["report.json", "result.npz"]
    assert (out / "report.json").read_text() == "old"


def _must_not_run(*args, **kwargs):
    raise AssertionError("the simulation ran before the output folder was checked")


def test_out_under_a_file_and_unwritable_folder(tmp_path, monkeypatch):
    monkeypatch.setattr(run_module, "simulate_scenario", _must_not_run)
    (tmp_path / "file").write_text("x")
    with pytest.raises(ResourceError, match="lies under the file"):
        run_task(duration=DURATION, out=tmp_path / "file" / "sub" / "run")
    with pytest.raises(ResourceError, match="exists and is not a folder"):
        run_task(duration=DURATION, out=tmp_path / "file")
    with pytest.raises(ResourceError, match="cannot write into '/proc'"):
        run_task(duration=DURATION, out="/proc/phmassage-run")  # read-only even for root
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_failure_while_writing_leaves_the_previous_results(tmp_path, previous, monkeypatch):
    out = tmp_path / "run"
    out.mkdir()
    for name, data in _snapshot(previous).items():
        (out / name).write_bytes(data)
    before = _snapshot(out)

    def broken_plots(analysis, folder):
        (folder / "forces.png").write_bytes(b"half")
        raise OSError(28, "No space left on device")

    import matplotlib  # noqa: F401  (imported here: the run draws in this process, with save_all)

    import phmassage.plotting

    monkeypatch.setattr(phmassage.plotting, "save_all", broken_plots)
    with pytest.raises(ResourceError, match="No space left"):
        run_task(duration=DURATION, out=out)
    assert _snapshot(out) == before and _siblings(out) == ["run"]


def test_failure_of_the_figure_process_leaves_the_previous_results(tmp_path, previous, monkeypatch):
    """A drawing that fails in the helper process (its data broken here: a sensor wrench one
    sample short) fails the run with the helper's exception; `out` keeps what it held."""
    import phmassage.plotting as plotting

    out = tmp_path / "run"
    out.mkdir()
    for name, data in _snapshot(previous).items():
        (out / name).write_bytes(data)
    before = _snapshot(out)
    real = plotting.FigureData.of

    def broken(analysis):
        data = real(analysis)
        return dataclasses.replace(data, sensor_wrench=data.sensor_wrench[:-1])

    monkeypatch.setattr(plotting.FigureData, "of", broken)
    helper = plotting.FigureProcess.start(unless_imported=False)
    with pytest.raises(ValueError):
        run_task(duration=DURATION, out=out, figures=helper)
    assert _snapshot(out) == before and _siblings(out) == ["run"]


def test_simulation_failure_writes_nothing(tmp_path, monkeypatch):
    def failing(*args, **kwargs):
        raise SimulationError("integration failed at t = 0.1 s")

    monkeypatch.setattr(run_module, "simulate_scenario", failing)
    with pytest.raises(SimulationError):
        run_task(duration=DURATION, out=tmp_path / "a" / "b" / "run")
    assert list(tmp_path.iterdir()) == []


def test_publish_removes_the_parents_it_made_on_failure(tmp_path):
    def write(tmp):
        (tmp / "report.json").write_text("{}")
        raise OSError(5, "Input/output error")

    with pytest.raises(ResourceError, match="Input/output error"):
        publish(tmp_path / "a" / "b" / "run", write)
    assert list(tmp_path.iterdir()) == []
    check_output_folder(tmp_path / "new" / "run")  # a folder that does not exist yet is fine
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau"])
def test_a_method_given_to_simulate_scenario_takes_its_own_default_jacobian(monkeypatch, method):
    """``simulate_scenario(sc, method=...)`` without `jacobian`: the scenario's jacobian goes with an
    implicit method only. Oracle: simulate's rule (`jacobian` has no effect with an explicit method,
    refused), so an explicit method gets None, an implicit one the scenario's ``sim.jacobian``;
    a `jacobian` given with it is passed as given."""
    from phmassage.simulate.policies import IMPLICIT
    from phmassage.tasks.scenarios import build_scenario

    seen = []
    monkeypatch.setattr(run_module, "simulate", lambda *a, **options: seen.append(options))
    sc = build_scenario("lying", "pressing", duration=DURATION)
    run_module.simulate_scenario(sc, method=method)
    assert seen[-1]["method"] == method
    assert seen[-1]["jacobian"] == (sc.sim.jacobian if method in IMPLICIT else None)
    run_module.simulate_scenario(sc, method=method, jacobian="fd")
    assert seen[-1]["jacobian"] == "fd"
