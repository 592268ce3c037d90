"""Every CLI failure: one line on stderr, the exit code of its kind, a traceback only with --debug.

Oracle: the exit codes of :data:`phmassage.cli.EXIT_CODES` (module docstring of
:mod:`phmassage.cli`) and the message naming the parameter; nothing written where nothing ran.
"""

from __future__ import annotations

import contextlib
import signal
import subprocess
import sys
import time

import pytest

import phmassage.tasks.run as run_module
from phmassage.cli import EXIT_CODES, main
from phmassage.errors import SimulationError

BAD, FAILED, IO = EXIT_CODES["bad_input"], EXIT_CODES["run_failed"], EXIT_CODES["io"]


def _cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "phmassage.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=120
    )


def _one_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


@pytest.mark.parametrize(
    ("args", "code", "match"),
    [
        (["--set", "site.compensate=disabled"], BAD, "`site.compensate` must be true or false"),
        (["--set", "human.mass=true"], BAD, "`human.mass` must be a number"),
        (["--set", "motion.frequency=1e6"], BAD, r"`motion.frequency` = 1e\+06 Hz"),
        (["--set", "sim.save_dt=10"], BAD, "`sim.save_dt` = 10 s leaves"),
        (["--set", "sim.max_step=1e-8"], BAD, "`sim.max_step` = 1e-08 s"),
        (["--set", "sim.save_dt=1e-7"], BAD, "`sim.save_dt` = 1e-07 s"),
        (["--set", "arm.stiffness=1,2,3"], BAD, "`arm.stiffness` must have 4 entries"),
        (["--set", "human.mass=30", "--set", "human.mass=40"], BAD, "`human.mass` is set twice"),
        (["--duration", "1e9"], BAD, r"`sim.duration` = 1e\+09 s.*1e\+11 solver steps"),
        (["--duration", "abc"], BAD, "argument --duration: invalid float value"),
        (["--set", "site.offset_x=0.5"], BAD, "out of the arm's reach.*`site.offset_x` = 0.5 m"),
        (["--out", "/proc/phmassage-cli"], IO, "cannot write into '/proc'"),
        (["--all", "--task", "kneading"], BAD, r"`--all` runs every task.*\(got --task kneading\)"),
        (["--all", "--scenario", "sitting"], BAD, r"takes no `--task` or `--scenario`"),
        (
            ["--allow-implausible", "--set", "sim.allow_implausible=off"],
            BAD,
            r"`--allow-implausible` and `--set sim.allow_implausible=false` disagree",
        ),
        (["--kernels", "python", "--set", "sim.kernels=numba"], BAD, r"`--kernels python` and `--set"),
    ],
)
def test_bad_input_is_one_line_with_its_code(tmp_path, monkeypatch, capsys, args, code, match):
    import re

    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) if "abc" in args else _nothing() as stop:
        assert main(["run", *args]) == code
    if stop is not None:
        assert stop.value.code == code
    line = _one_line(capsys.readouterr().err)
    assert line.startswith("phmassage") and re.search(match, line), line
    assert list(tmp_path.iterdir()) == []


@contextlib.contextmanager
def _nothing():
    yield None


def test_the_installed_entry_point_prints_one_line(tmp_path):
    """The same through a fresh interpreter (no traceback from the entry point itself)."""
    p = _cli("run", "--set", "site.compensate=disabled", cwd=tmp_path)
    assert p.returncode == BAD
    assert "`site.compensate` must be true or false" in _one_line(p.stderr)


def test_out_under_a_file_and_a_folder_named_like_a_result(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x")
    short = ["--duration", "0.3", "--set", "site.ramp_time=0.1"]  # 21 samples after the ramp: no warning
    assert main(["run", "--out", "afile/run", *short]) == IO
    assert "lies under the file" in _one_line(capsys.readouterr().err)
    (tmp_path / "run" / "result.npz").mkdir(parents=True)
    assert main(["run", "--out", "run", *short]) == IO
    assert "holds a folder 'result.npz'" in _one_line(capsys.readouterr().err)
    assert [p.name for p in (tmp_path / "run").iterdir()] == ["result.npz"]


def test_warning_is_one_line_and_the_flag_silences_it(tmp_path, capsys):
    argv = [
        "run",
        "--set",
        "human.mass=500",
        "--duration",
        "0.3",
        "--set",
        "site.ramp_time=0.1",
        "--no-plots",
    ]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err
    assert err.startswith("phmassage: warning: `human.mass` = 500 kg") and err.count("\n") == 1
    assert main([*argv, "--out", str(tmp_path / "b"), "--allow-implausible"]) == 0
    assert capsys.readouterr().err == ""


def test_simulation_failure_internal_error_and_debug(tmp_path, monkeypatch, capsys):
    def failing(*args, **kwargs):
        raise SimulationError("integration failed at t = 0.1 s in mode 'contact'")

    monkeypatch.setattr(run_module, "run_task", failing)
    assert main(["run", "--out", str(tmp_path / "x")]) == FAILED
    assert _one_line(capsys.readouterr().err) == (
        "phmassage: error: integration failed at t = 0.1 s in mode 'contact'"
    )

    def bug(*args, **kwargs):
        raise TypeError("unsupported operand")

    monkeypatch.setattr(run_module, "run_task", bug)
    assert main(["run"]) == EXIT_CODES["internal"]
    line = _one_line(capsys.readouterr().err)
    assert line.startswith("phmassage: internal error: TypeError: unsupported operand") and "--debug" in line
    assert main(["run", "--debug"]) == EXIT_CODES["internal"]
    assert "Traceback (most recent call last)" in capsys.readouterr().err
    assert main(["--debug", "run"]) == EXIT_CODES["internal"]
    assert "Traceback (most recent call last)" in capsys.readouterr().err


def test_run_all_exit_codes(tmp_path, monkeypatch, capsys):
    """A bad --set fails before the first run (code 2); failed runs give code 3 after the table."""
    assert main(["run", "--all", "--set", "tissue.stiffness=-1", "--out", str(tmp_path / "a")]) == BAD
    assert "`tissue.stiffness`" in _one_line(capsys.readouterr().err)
    assert not (tmp_path / "a").exists()

    def failing(task, scenario, **kwargs):
        raise SimulationError(f"{task}-{scenario} failed")

    monkeypatch.setattr(run_module, "run_task", failing)
    assert main(["run", "--all", "--out", str(tmp_path / "b")]) == FAILED
    captured = capsys.readouterr()
    assert _one_line(captured.err) == "phmassage: error: 10 of 10 runs failed (see the table)"
    assert "error: pressing-lying failed" in captured.out
    assert (tmp_path / "b" / "summary.json").is_file()


def test_run_all_rows_name_the_timeout_option(tmp_path, monkeypatch, capsys):
    """Oracle: the options of --help. A row of `run --all` names `--timeout`, as a single run's
    message does, in the printed table and in summary.md / summary.json (before: `timeout_s`)."""

    def slow(task, scenario, **kwargs):
        raise SimulationError("stopped by `timeout_s` = 2 s. Hint: raise `timeout_s` or shorten the run.")

    monkeypatch.setattr(run_module, "run_task", slow)
    assert main(["run", "--all", "--timeout", "2", "--out", str(tmp_path / "b")]) == FAILED
    out = capsys.readouterr().out
    assert "error: stopped by `--timeout` = 2 s. Hint: raise `--timeout`" in out and "timeout_s" not in out
    for name in ("summary.md", "summary.json"):
        text = (tmp_path / "b" / name).read_text()
        assert "`--timeout` = 2 s" in text and "timeout_s" not in text


def _start(tmp_path, *argv):
    """A CLI process that prints 'ready' once main() runs (signals before it would hit the imports)."""
    code = f"import sys, phmassage.cli as c; print('ready', flush=True); sys.exit(c.main({list(argv)!r}))"
    proc = subprocess.Popen(
        [sys.executable, "-c", code], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert proc.stdout.readline().strip() == "ready"
    return proc


@pytest.mark.parametrize(
    ("sig", "code", "word"),
    [(signal.SIGINT, EXIT_CODES["interrupted"], "interrupted"), (signal.SIGTERM, 143, "terminated")],
)
def test_interrupt_is_clean_and_writes_nothing(tmp_path, sig, code, word):
    # 60 s of pressing: the build and the simulation last from ~1 s to ~4.5 s after 'ready' here
    # (a 20-s run was over after 2.5 s, and a signal at 3 s met the interpreter's shutdown)
    proc = _start(tmp_path, "run", "--duration", "60", "--out", "run")
    time.sleep(3.0)  # inside the build or the simulation
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert _one_line(err) == f"phmassage: {word}"
    assert list(tmp_path.iterdir()) == []


def test_a_signal_during_an_extension_import_is_reported_as_the_signal():
    """pybind11 modules turn an exception raised while they initialize into ``ImportError
    ("initialization failed")`` raised from it: the CLI follows the chain to the signal (seen
    under load: SIGTERM during ``import pinocchio`` was reported as an internal error)."""
    from phmassage import cli

    for signal_exc, word in ((cli._Terminated(), "terminated"), (KeyboardInterrupt(), "interrupted")):
        try:
            try:
                raise signal_exc
            except BaseException as inner:
                raise ImportError("initialization failed") from inner
        except ImportError as exc:
            assert cli._stopped_by_signal(exc) == (word, word)
    assert cli._stopped_by_signal(ImportError("no module named x")) is None


def test_a_flag_and_its_override_given_alike_are_one_setting(tmp_path, monkeypatch):
    """Oracle: --help: `--allow-implausible` is `--set sim.allow_implausible=true`, `--kernels K` is
    `--set sim.kernels=K`; the same value both ways reaches the run once (no "set twice")."""
    seen = []
    monkeypatch.setattr(run_module, "run_task", lambda *a, **k: seen.append(k["overrides"]) or _Done())
    argv = ["run", "--no-plots", "--allow-implausible", "--set", "sim.allow_implausible=true"]
    assert main([*argv, "--kernels", "python", "--set", "sim.kernels=python"]) == 0
    assert seen == [["sim.allow_implausible=true", "sim.kernels=python"]]


class _Done:
    def summary_text(self):
        return "done"


def test_cli_messages_name_the_option_and_animate_takes_debug(monkeypatch, capsys, tmp_path):
    """Oracle: the options of --help. A timeout names `--timeout` (the library's `timeout_s`);
    `animate --debug` is accepted as `run --debug` is (a traceback, then the one line)."""

    def slow(*args, **kwargs):
        raise SimulationError("stopped by `timeout_s` = 2 s. Hint: raise `timeout_s` or shorten the run.")

    monkeypatch.setattr(run_module, "run_task", slow)
    assert main(["run", "--timeout", "2", "--no-plots", "--out", str(tmp_path / "x")]) == FAILED
    line = _one_line(capsys.readouterr().err)
    assert "`--timeout` = 2 s" in line and "raise `--timeout`" in line and "timeout_s" not in line
    assert main(["animate", "--debug", str(tmp_path / "missing")]) == IO
    assert "Traceback (most recent call last)" in capsys.readouterr().err
