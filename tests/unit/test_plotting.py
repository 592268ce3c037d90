"""The run's figures (plotting.py) and the sweep's (sweep_plots.py): drawn without pyplot, the
fixed layout cuts nothing, the size is figsize × DPI.

Oracles: ``sys.modules`` and ``matplotlib.get_backend()`` of a fresh interpreter after
``phmassage run`` (a subprocess, so that this session's imports do not count); for "nothing cut",
the PNG itself: a label running over the figure's edge leaves ink on the outermost rows or
columns of pixels, which are otherwise the white figure background; the size in pixels is the
figure size in inches times :data:`phmassage.plotting.DPI`.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from phmassage.plotting import DPI, save_all
from phmassage.simulate.ledger import EnergyLedger

SRC = str(Path(__file__).resolve().parents[2] / "src")
FIGURES = {"forces.png": (8, 8), "energy.png": (8, 8), "contact.png": (8, 5)}


def _python(code: str) -> subprocess.CompletedProcess:
    """`code` in a fresh interpreter on this tree's sources (no MPLBACKEND); it must succeed."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([SRC, os.environ.get("PYTHONPATH", "")])}
    env.pop("MPLBACKEND", None)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=False)
    assert p.returncode == 0, p.stderr
    return p


def _frame_ink(path: Path) -> tuple[tuple[int, int], int]:
    """(width, height) of the PNG and the number of its edge pixels that are not white."""
    from PIL import Image

    with Image.open(path) as im:
        rgb = np.asarray(im.convert("RGB")).astype(int)
    edge = np.concatenate([rgb[0], rgb[-1], rgb[:, 0], rgb[:, -1]])
    return (rgb.shape[1], rgb.shape[0]), int(np.count_nonzero((edge < 250).any(axis=1)))


def _check_figures(folder: Path) -> None:
    for name, (w, h) in FIGURES.items():
        size, ink = _frame_ink(folder / name)
        assert size == (w * DPI, h * DPI), name
        assert ink == 0, f"{name}: {ink} edge pixels drawn on (a label cut by the fixed layout)"


def test_run_draws_its_figures_without_pyplot(tmp_path):
    """``phmassage run`` (cli.main) in a fresh interpreter whose back end was set to "pdf" before:
    pyplot never imported, the back end unchanged, the three figures written and uncut."""
    out = tmp_path / "run"
    code = (
        "import sys, json, matplotlib\nmatplotlib.use('pdf')\n"
        "from phmassage.cli import main\n"
        f"code = main(['run', '--duration', '0.4', '--out', {str(out)!r}])\n"
        "print(json.dumps([code, 'matplotlib.pyplot' in sys.modules, matplotlib.get_backend()]))"
    )
    p = _python(code)
    code, has_pyplot, backend = json.loads(p.stdout.strip().splitlines()[-1])
    assert code == 0 and has_pyplot is False and backend == "pdf"
    assert json.loads((out / "report.json").read_text())["timing"]["plots_s"] > 0.0
    _check_figures(out)


@dataclass(frozen=True)
class _WideAnalysis:
    """The members of a TaskAnalysis the figures read, with values whose tick labels are wide
    (six-digit forces, torques of 1e-4 N·m, energies of thousands of J)."""

    t: np.ndarray
    normal_force: np.ndarray
    tangential_force: np.ndarray
    sensor_wrench: np.ndarray
    delta: np.ndarray
    in_contact: np.ndarray
    ledger: EnergyLedger
    ramp_time: float = 1.0
    task: str = "kneading"
    scenario: str = "sitting"
    controller: str = "cartesian"


def _wide_analysis() -> _WideAnalysis:
    t = np.linspace(0.0, 10.0, 201)
    s = np.sin(2.0 * np.pi * t / 3.0)
    wrench = np.column_stack([-150000.0 * s, 1200.5 * s, 99999.0 * s, -3.5e-4 * s, 1.25e-4 * s, -9.9e-5 * s])
    lines = {
        "storage.arm": 1234.5 + 1000.0 * s,
        "storage.controller": -0.001 * s,
        "dissipated.controller": 250.0 * t,
        "dissipated.contact": 1e-3 * t,
        "time.controller": -999.0 * s,
        "supplied.setpoint": 1e-6 * s,
    }
    led = EnergyLedger(t, lines)
    return _WideAnalysis(
        t=t,
        normal_force=150000.0 * (1.0 + s),
        tangential_force=2.5e4 * (1.0 + s),
        sensor_wrench=wrench,
        delta=-0.123 * (1.0 + s) + 0.01,
        in_contact=s > -0.9,
        ledger=led,
    )


def test_fixed_layout_cuts_no_wide_label(tmp_path):
    """The fixed margins hold wide tick labels (``−150000``, ``−0.00035``)."""
    paths = save_all(_wide_analysis(), tmp_path / "new" / "folder")
    assert [p.name for p in paths] == list(FIGURES)
    _check_figures(tmp_path / "new" / "folder")


def test_sweep_figures_use_no_pyplot(tmp_path):
    """plot_sweep (heat map, sampled scatter, line) in a fresh interpreter: pyplot not imported,
    each figure written (PNG signature)."""
    code = textwrap.dedent(
        f"""
        import json, os, sys
        from phmassage.sweep_plots import plot_sweep
        def row(a, b, stable):
            return {{"a": a, "b": b, "coupled_stable": stable, "peak_normal_force_N": a * b, "error": ""}}
        grid = [row(a, b, (a + b) % 2 == 0) for a in (1.0, 2.0, 3.0) for b in (10, 20)]
        scattered = [row(0.1 * k, 0.37 * k, True) for k in range(5)]
        out = {str(tmp_path)!r}
        for d in ("grid", "scatter", "line"):
            os.mkdir(os.path.join(out, d))
        paths = plot_sweep(grid, out + "/grid", parameters=("a", "b"))
        paths += plot_sweep(scattered, out + "/scatter", parameters=("a", "b"))
        paths += plot_sweep(grid, out + "/line", parameters=("a",))
        print(json.dumps(["matplotlib.pyplot" in sys.modules, [str(p) for p in paths]]))
        """
    )
    p = _python(code)
    has_pyplot, paths = json.loads(p.stdout.strip().splitlines()[-1])
    assert has_pyplot is False and len(paths) == 6
    for path in paths:
        assert Path(path).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("name", list(FIGURES))
def test_each_figure_function_writes_one_file(tmp_path, name):
    """plot_forces / plot_energy / plot_contact: the path they return is the file written."""
    from phmassage import plotting

    fn = {"forces.png": plotting.plot_forces, "energy.png": plotting.plot_energy}.get(
        name, plotting.plot_contact
    )
    path = fn(_wide_analysis(), tmp_path / name)
    assert path == tmp_path / name and sorted(os.listdir(tmp_path)) == [name]


def test_agg_figure_displays_as_png_in_a_notebook():
    """A figure from ``agg_figure`` (no pyplot) is shown as a PNG by IPython's display once the
    inline back end is on (``%matplotlib inline``, what Jupyter runs); oracle: the MIME types of
    IPython's display formatter, in a fresh interpreter (the shell is a process-wide singleton)."""
    pytest.importorskip("IPython")
    pytest.importorskip("matplotlib_inline")
    code = textwrap.dedent(
        """
        import json
        from IPython.core.interactiveshell import InteractiveShell
        from phmassage.plotting import agg_figure
        shell = InteractiveShell.instance()
        shell.enable_gui = lambda gui=None: None  # a terminal-less shell, as ipykernel's kernel
        fig = agg_figure((3, 2))
        fig.subplots().plot([0, 1], [1, 0])
        shell.run_line_magic("matplotlib", "inline")
        print(json.dumps(sorted(shell.display_formatter.format(fig)[0])))
        """
    )
    p = _python(code)
    assert "image/png" in json.loads(p.stdout.strip().splitlines()[-1])


def _bytes(folder: Path) -> dict:
    return {name: (folder / name).read_bytes() for name in FIGURES}


@pytest.mark.parametrize("early_ledger", [False, True])
def test_helper_process_draws_the_files_drawn_in_process(tmp_path, early_ledger):
    """FigureProcess (matplotlib imported in a helper, forked to draw two shares side by side;
    with `send_ledger`, the energy figure drawn before the rest of the data comes) writes the same
    PNG files, byte for byte, as save_all in this process on the same data."""
    from phmassage.plotting import FigureProcess

    save_all(_wide_analysis(), tmp_path / "here")
    helper = FigureProcess.start(unless_imported=False)
    assert helper is not None
    (tmp_path / "helper").mkdir()
    if early_ledger:
        helper.send_ledger(_wide_analysis().ledger)
    helper.send(_wide_analysis(), tmp_path / "helper")
    paths = helper.wait()
    assert [p.name for p in paths] == list(FIGURES) and all(p.parent == tmp_path / "helper" for p in paths)
    assert _bytes(tmp_path / "helper") == _bytes(tmp_path / "here")
    helper.close()  # idempotent


def test_helper_process_raises_the_drawing_error(tmp_path):
    """A drawing that fails in the helper raises its own exception here (a sensor wrench of the
    wrong length: matplotlib's ValueError, as in-process); a folder that does not exist is never
    created (FileNotFoundError)."""
    from phmassage.plotting import FigureProcess

    bad = _wide_analysis()
    bad = _WideAnalysis(**{**bad.__dict__, "sensor_wrench": bad.sensor_wrench[:-1]})
    with pytest.raises(ValueError):
        save_all(bad, tmp_path / "here")
    helper = FigureProcess.start(unless_imported=False)
    (tmp_path / "helper").mkdir()
    helper.send(bad, tmp_path / "helper")
    with pytest.raises(ValueError):
        helper.wait()
    helper = FigureProcess.start(unless_imported=False)
    helper.send_ledger(_wide_analysis().ledger)
    helper.send(_wide_analysis(), tmp_path / "gone")
    with pytest.raises(FileNotFoundError):
        helper.wait()
    assert not (tmp_path / "gone").exists()


def test_closed_helper_process_draws_nothing(tmp_path):
    """A helper ended before it got its data (a run that failed) answers with ResourceError."""
    from phmassage.errors import ResourceError
    from phmassage.plotting import FigureProcess

    helper = FigureProcess.start(unless_imported=False)
    helper.close()
    helper.send(_wide_analysis(), tmp_path)
    with pytest.raises(ResourceError, match="ended"):
        helper.wait()
    assert list(tmp_path.iterdir()) == []


def test_run_in_a_fresh_process_draws_in_the_helper(tmp_path):
    """``phmassage run`` in a fresh interpreter: matplotlib never imported in the run's process
    (a helper drew the figures), the figures uncut and equal, byte for byte, to those the same
    run draws in-process (a second interpreter that imports matplotlib first)."""
    runs = {}
    for where, first in (("helper", ""), ("here", "import matplotlib\n")):
        out = tmp_path / where
        code = (
            f"import sys, json\n{first}from phmassage.cli import main\n"
            f"code = main(['run', '--duration', '0.4', '--out', {str(out)!r}])\n"
            "print(json.dumps([code, 'matplotlib' in sys.modules]))"
        )
        runs[where] = json.loads(_python(code).stdout.strip().splitlines()[-1])
    assert runs == {"helper": [0, False], "here": [0, True]}
    _check_figures(tmp_path / "helper")
    assert _bytes(tmp_path / "helper") == _bytes(tmp_path / "here")


def test_helper_without_matplotlib_raises_its_import_error(tmp_path, monkeypatch):
    """A helper whose matplotlib cannot be imported (a stand-in package on its path that raises
    ImportError) answers with that ImportError, raised here as an in-process drawing would; it
    writes nothing."""
    from phmassage.plotting import FigureProcess

    fake = tmp_path / "fake" / "matplotlib"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('no matplotlib in this environment')\n")
    monkeypatch.setenv("PYTHONPATH", str(tmp_path / "fake"))
    helper = FigureProcess.start(unless_imported=False)
    (tmp_path / "out").mkdir()
    helper.send_ledger(_wide_analysis().ledger)
    helper.send(_wide_analysis(), tmp_path / "out")
    with pytest.raises(ImportError, match="no matplotlib in this environment"):
        helper.wait()
    assert list((tmp_path / "out").iterdir()) == []
