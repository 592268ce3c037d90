"""Figures of a massage run (matplotlib's object-oriented API, imported lazily, no pyplot).

Each function takes a :class:`~phmassage.tasks.report.TaskAnalysis` (the per-sample quantities
of a run) and a path, draws one figure and saves it: :func:`plot_forces` (the paper's Figs. 6–7:
normal and tangential contact force and the six components a wrist force/torque sensor reads),
:func:`plot_energy` (storages, dissipation, setpoint work and the ledger residual) and
:func:`plot_contact` (the signed distance Δ and the contact timeline).

The figures are :class:`matplotlib.figure.Figure` objects drawn by the Agg canvas
(:class:`~matplotlib.backends.backend_agg.FigureCanvasAgg`): ``matplotlib.pyplot`` is never
imported, so the process's matplotlib back end (a notebook's inline one, say) is left as it was
and no figure stays registered with pyplot. The layout is fixed (``subplots_adjust``; the left
margin widened to the measured y tick labels, so that none is cut) rather than computed by
constrained layout, which for these figures cost about as much as drawing them.

A run draws its figures in a helper process (:class:`FigureProcess`): started before the run's
imports (``phmassage run``) or with the run, it imports matplotlib and loads its fonts while the
run imports, builds and simulates (on the other core of a two-core machine); it draws the energy
figure from the ledger while the run analyses, then gets the other figures' data
(:class:`FigureData`, arrays and labels) and draws them in two processes (a fork) while the run
writes its data files. A process that has imported matplotlib itself (a notebook, a script with
its own ``rcParams``) draws in-process, with its settings. The files are the same, byte for byte,
either way: the same drawing code on the same data. The lines are not decimated: 1001 points a
line cost little next to the text and ticks of a figure.
"""

from __future__ import annotations

import io
import os
import pickle
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple, final

from .errors import ResourceError

if TYPE_CHECKING:  # numpy is not imported before the figure helper starts (phmassage run)
    import numpy as np

__all__ = [
    "plot_forces",
    "plot_energy",
    "plot_contact",
    "save_all",
    "agg_figure",
    "DPI",
    "FigureData",
    "FigureProcess",
]

#: resolution of the written PNG files: 800 × 800 pixels for the 8 × 8 in figures
DPI = 100


class _Margins(NamedTuple):
    """Fixed subplot parameters (fractions of the figure), as for ``Figure.subplots_adjust``;
    the left one is the least: :func:`_fit_left` widens it to the y tick labels drawn."""

    left: float
    right: float
    bottom: float
    top: float
    hspace: float


#: the three-panel figures (8 × 8 in)
_TALL = _Margins(left=0.09, right=0.975, bottom=0.065, top=0.962, hspace=0.12)
#: the contact figure (8 × 5 in)
_WIDE = _Margins(left=0.09, right=0.975, bottom=0.095, top=0.94, hspace=0.12)
#: points left of the y label and between the y tick labels and the axis (pad + tick length)
_EDGE_PT, _TICK_PT = 4.0, 7.0


def agg_figure(figsize):
    """A :class:`matplotlib.figure.Figure` of `figsize` (inches) on an Agg canvas, without pyplot.

    ``savefig`` writes it; nothing keeps it alive but its references (pyplot's figure manager is
    not involved, and the process's back end is left as it is). The sweep figures
    (:mod:`phmassage.sweep_plots`) are made with it too. In a notebook it shows as a PNG like
    any figure once the inline back end is on (``%matplotlib inline``, or ``import
    matplotlib.pyplot`` in Jupyter).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=DPI, layout=None)
    FigureCanvasAgg(fig)
    return fig


def _figure(n_rows: int, figsize, margins: _Margins, **gridspec):
    """A figure with `n_rows` axes sharing x, laid out by `margins`."""
    fig = agg_figure(figsize)
    axes = fig.subplots(n_rows, 1, sharex=True, gridspec_kw=gridspec or None)
    fig.subplots_adjust(**margins._asdict())
    return fig, axes


def _fit_left(fig, axes) -> None:
    """Widen the left margin to the widest y tick label and y label of `axes`.

    The labels are the strings the axes' formatters give for their locators' ticks, measured by
    the Agg renderer's font metrics: one text measurement per label, where constrained layout
    would lay out and measure every artist of the figure, twice.
    """
    from matplotlib import rcParams
    from matplotlib.font_manager import FontProperties

    renderer = fig.canvas.get_renderer()
    tick_font = FontProperties(size=rcParams["ytick.labelsize"])
    label_font = FontProperties(size=rcParams["axes.labelsize"])
    points = renderer.points_to_pixels(1.0)
    widest = 0.0
    for ax in axes:
        axis = ax.yaxis
        for label in axis.get_major_formatter().format_ticks(axis.get_majorticklocs()):
            widest = max(widest, renderer.get_text_width_height_descent(label, tick_font, ismath=False)[0])
    label_height = renderer.get_text_width_height_descent("(Ag)", label_font, ismath=False)[1]
    pad = (_EDGE_PT + rcParams["axes.labelpad"] + _TICK_PT) * points
    left = (widest + label_height + pad) / (fig.get_figwidth() * fig.dpi)
    if left > fig.subplotpars.left:
        fig.subplots_adjust(left=left)


def _title(ax, text: str) -> None:
    """`text` above `ax` at a fixed height: matplotlib's automatic title position (lifted over
    any tick labels on top, which these axes do not have) measures every tick label at each draw."""
    ax.set_title(text, y=1.0)


def _shade_ramp(ax, analysis):
    ax.axvspan(0.0, analysis.ramp_time, color="0.9", zorder=0, lw=0)


def _sensor_panel(ax, analysis, first: int, names, ylabel: str) -> None:
    """Three components of the wrist sensor's wrench, from column `first`, on one axis."""
    _shade_ramp(ax, analysis)
    for k, name in enumerate(names):
        ax.plot(analysis.t, analysis.sensor_wrench[:, first + k], label=name)
    ax.set_ylabel(ylabel)
    ax.legend(loc="upper right", ncol=3)
    ax.grid(alpha=0.3)


def _png(fig, axes) -> bytes:
    """Fit the left margin to `axes`, draw `fig` once into PNG bytes (:data:`DPI`, zlib level 3:
    half the encoding time of the default 6 for 4 % more bytes); no pyplot holds the figure, so
    it is freed with its last reference."""
    _fit_left(fig, axes)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, pil_kwargs={"compress_level": 3})
    return buffer.getvalue()


def plot_forces(analysis, path) -> Path:
    """Contact forces (top) and the wrist sensor's six components (bottom)."""
    return _draw("forces.png", analysis, path)


def _forces(analysis, axes) -> None:
    t = analysis.t
    ax = axes[0]
    _shade_ramp(ax, analysis)
    ax.plot(t, analysis.normal_force, label="normal $f_n$", color="C0")
    ax.plot(t, analysis.tangential_force, label="tangential $|f_t|$", color="C1")
    ax.set_ylabel("contact force (N)")
    _title(ax, f"{analysis.task} — {analysis.scenario} (controller {analysis.controller})")
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    _sensor_panel(axes[1], analysis, 0, ("$f_x$", "$f_y$", "$f_z$"), "sensor force (N)")
    _sensor_panel(axes[2], analysis, 3, ("$τ_x$", "$τ_y$", "$τ_z$"), "sensor torque (N·m)")
    axes[2].set_xlabel("time (s)")


def plot_energy(analysis, path) -> Path:
    """Storages per component, cumulative dissipation and setpoint work, ledger residual."""
    return _draw("energy.png", analysis, path)


def _energy(analysis, axes) -> None:
    led = analysis.ledger
    t = led.t
    ax = axes[0]
    for name, values in led.storage.items():
        ax.plot(t, values - values[0], label=f"H {name} − H(0)")
    ax.set_ylabel("stored energy (J)")
    _title(ax, "energy ledger")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    ax = axes[1]
    for kind in ("dissipated", "reset"):
        for name, values in led.lines_of(kind).items():
            if values.size and abs(values[-1]) > 0:
                ax.plot(t, values, label=f"{kind} {name}")
    for kind in ("time", "supplied", "nonpassive"):
        for name, values in led.lines_of(kind).items():
            if values.size and float(abs(values).max()) > 0:
                ax.plot(t, values, ls="--", label=f"{kind} {name}")
    ax.set_ylabel("cumulative energy (J)")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    ax = axes[2]
    ax.plot(t, led.residual, color="k")
    ax.set_ylabel("ledger residual (J)")
    ax.set_xlabel("time (s)")
    ax.grid(alpha=0.3)


def plot_contact(analysis, path) -> Path:
    """Signed distance Δ (mm) and the contact timeline."""
    return _draw("contact.png", analysis, path)


def _contact(analysis, axes) -> None:
    t = analysis.t
    ax = axes[0]
    _shade_ramp(ax, analysis)
    ax.plot(t, 1e3 * analysis.delta, color="C2")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylabel("signed distance Δ (mm)")
    _title(ax, "contact: Δ > 0 separated, Δ < 0 penetration")
    ax.grid(alpha=0.3)
    ax = axes[1]
    ax.fill_between(t, 0, analysis.in_contact.astype(float), step="post", color="C3", alpha=0.6)
    ax.set_yticks([0, 1], ["separated", "contact"])
    ax.set_xlabel("time (s)")


#: each figure: its drawing, and its axes (rows, size in inches, margins, gridspec keywords)
_KINDS = {
    "forces.png": (_forces, 3, (8, 8), _TALL, {}),
    "energy.png": (_energy, 3, (8, 8), _TALL, {}),
    "contact.png": (_contact, 2, (8, 5), _WIDE, {"height_ratios": [3, 1]}),
}


def _blank(name: str):
    """(figure, axes) of the figure `name`, laid out and empty."""
    _, n_rows, figsize, margins, gridspec = _KINDS[name]
    return _figure(n_rows, figsize, margins, **gridspec)


def _render(name: str, analysis, blank=None) -> bytes:
    """The PNG bytes of the figure `name` of `analysis`, drawn on `blank` (made by
    :func:`_blank`; default a new one)."""
    fig, axes = blank if blank is not None else _blank(name)
    _KINDS[name][0](analysis, axes)
    return _png(fig, axes)


def _draw(name: str, analysis, path, blank=None) -> Path:
    """Draw the figure `name` of `analysis` (:func:`_render`) into the file `path`."""
    path = Path(path)
    path.write_bytes(_render(name, analysis, blank))
    return path


#: the run's figures, in the order :func:`save_all` writes them
FIGURE_FILES = ("forces.png", "energy.png", "contact.png")


def save_all(analysis, folder, names=FIGURE_FILES) -> list[Path]:
    """forces.png, energy.png and contact.png in `folder` (created with its parents if missing);
    `names` picks some of them (in this order)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return [_draw(name, analysis, folder / name) for name in FIGURE_FILES if name in names]


@final
@dataclass(frozen=True)
class LedgerLines:
    """The lines of an :class:`~phmassage.simulate.ledger.EnergyLedger` that :func:`plot_energy`
    draws, as plain arrays (picklable: they go to a helper process)."""

    t: np.ndarray
    storage: dict  # H(t) per component, as EnergyLedger.storage
    lines: dict  # kind -> {short name: cumulative energy}, as EnergyLedger.lines_of(kind)
    residual: np.ndarray

    #: the kinds of line the energy figure draws
    KINDS = ("dissipated", "reset", "time", "supplied", "nonpassive")

    @classmethod
    def of(cls, ledger) -> LedgerLines:
        lines = {kind: dict(ledger.lines_of(kind)) for kind in cls.KINDS}
        return cls(ledger.t, dict(ledger.storage), lines, ledger.residual)

    def lines_of(self, kind: str) -> dict:
        """The lines of `kind` by short name (as EnergyLedger.lines_of)."""
        return self.lines.get(kind, {})


@final
@dataclass(frozen=True)
class FigureData:
    """What the figures of a run draw: the members of a
    :class:`~phmassage.tasks.report.TaskAnalysis` that :func:`plot_forces`, :func:`plot_energy`
    and :func:`plot_contact` read, the same arrays, with the ledger as :class:`LedgerLines`."""

    task: str
    scenario: str
    controller: str
    ramp_time: float
    t: np.ndarray
    normal_force: np.ndarray
    tangential_force: np.ndarray
    sensor_wrench: np.ndarray
    delta: np.ndarray
    in_contact: np.ndarray
    ledger: LedgerLines

    @classmethod
    def of(cls, analysis) -> FigureData:
        a = analysis
        return cls(
            a.task,
            a.scenario,
            a.controller,
            a.ramp_time,
            a.t,
            a.normal_force,
            a.tangential_force,
            a.sensor_wrench,
            a.delta,
            a.in_contact,
            LedgerLines.of(a.ledger),
        )


#: what each of the two drawing processes draws (about the same time each)
_SHARES = (("forces.png",), ("energy.png", "contact.png"))


@final
class FigureProcess:
    """A helper process that draws a run's figures (module docstring).

    :meth:`start` launches it: it imports matplotlib, draws a throw-away figure (loading the
    fonts, mathtext, the PNG writer) and makes the three empty figures, then waits.
    :meth:`send_ledger` (optional, after the simulation) lets it draw the energy figure while
    the run analyses. :meth:`send` gives it the data and the folder: it forks (where the system
    can), so that two processes draw side by side, forces in one, energy and contact in the
    other. :meth:`wait` returns the paths once every file is written, or raises the error met
    (the drawing's own exception: an ``OSError`` for a full disk, say). :meth:`close` ends
    whatever still runs.
    """

    def __init__(self, process: subprocess.Popen):
        self._process = process
        self._closed = False

    @classmethod
    def start(cls, *, unless_imported: bool = True) -> FigureProcess | None:
        """Start the helper; None where figures are better drawn in-process: matplotlib already
        imported here (its ``rcParams`` and back end apply; `unless_imported` False starts the
        helper anyway), or no process could be started."""
        if unless_imported and "matplotlib" in sys.modules:
            return None
        src = str(Path(__file__).resolve().parents[1])  # this phmassage, whatever sys.path says
        path = os.pathsep.join(filter(None, (src, os.environ.get("PYTHONPATH"))))
        code = "from phmassage.plotting import FigureProcess; FigureProcess.serve()"
        try:
            process = subprocess.Popen(
                [sys.executable, "-c", code],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                env={**os.environ, "PYTHONPATH": path},
                start_new_session=hasattr(os, "killpg"),  # its own group: close() ends the fork too
            )
        except (OSError, ValueError):  # no interpreter to start (embedded), no process left
            return None
        return cls(process)

    def send_ledger(self, ledger) -> None:
        """Give the helper the run's energy ledger: it draws the energy figure (into memory)
        before the rest of the data comes (:meth:`send`: the same ledger)."""
        self._post(("ledger", LedgerLines.of(ledger)), last=False)

    def send(self, analysis, folder) -> None:
        """Give the helper the figures' data (:class:`FigureData`) and `folder`; it draws now."""
        self._post(("figures", FigureData.of(analysis), str(folder)), last=True)

    def _post(self, message: tuple, *, last: bool) -> None:
        if self._closed:
            return
        try:
            pickle.dump(message, self._process.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            self._process.stdin.flush()
            if last:
                self._process.stdin.close()
        except OSError:  # the helper died: wait() says so
            pass

    def wait(self) -> list[Path]:
        """The written figures in :data:`FIGURE_FILES` order; raises what the drawing raised.

        Raises
        ------
        ResourceError
            If the helper ended without an answer (killed, out of memory).
        """
        status, value = "error", None
        if not self._closed:
            try:
                status, value = pickle.load(self._process.stdout)
            except (EOFError, OSError, pickle.UnpicklingError):
                pass
        self.close()
        if status != "ok":
            raise value if value is not None else _ended(self._process.returncode)
        return [Path(v) for v in value]

    def close(self) -> None:
        """End the helper and its fork if still running (waiting for data, or drawing into a
        folder the run is about to remove); idempotent."""
        if self._closed:
            return
        self._closed = True
        p = self._process
        try:  # before the helper is reaped, so that its process group is still its own
            if hasattr(os, "killpg"):
                os.killpg(p.pid, signal.SIGKILL)
            else:
                p.kill()
        except OSError:  # already gone
            pass
        for stream in (p.stdin, p.stdout):
            if stream is not None:
                stream.close()
        p.wait()

    @staticmethod
    def serve() -> None:
        """The helper's main: warm up, read one job from stdin, draw it, answer on stdout."""
        reply = os.fdopen(os.dup(1), "wb")
        os.dup2(2, 1)  # stray prints go to stderr, the answer alone to the parent
        blank = _attempt(_ready)  # the empty figures, or what failed (matplotlib missing, say)
        drawn = {}  # figures drawn before their folder was known: name -> PNG bytes or exception
        try:
            message = pickle.load(sys.stdin.buffer)
            if message[0] == "ledger":
                if not isinstance(blank, BaseException):
                    ledger = _LedgerOnly(message[1])
                    drawn["energy.png"] = _attempt(_render, "energy.png", ledger, blank["energy.png"])
                message = pickle.load(sys.stdin.buffer)
            _, data, folder = message
        except (EOFError, OSError, pickle.UnpicklingError):  # the run ended without figures
            os._exit(0)
        if isinstance(blank, BaseException):
            answers = [("error", _picklable(blank))]
        elif hasattr(os, "fork") and (os.cpu_count() or 1) >= 2:
            answers = _draw_forked(data, folder, blank, drawn)
        else:
            answers = [_draw_share(data, folder, FIGURE_FILES, blank, drawn)]
        errors = [value for status, value in answers if status != "ok"]
        answer = ("error", errors[0]) if errors else ("ok", [p for _, paths in answers for p in paths])
        reply.write(pickle.dumps(answer))
        reply.flush()
        os._exit(0)  # no interpreter teardown: the parent waits for this exit


def _ended(code) -> ResourceError:
    return ResourceError(f"the process drawing the figures ended (exit code {code}) without writing them.")


@final
@dataclass(frozen=True)
class _LedgerOnly:
    """What the energy figure reads of an analysis: its ledger."""

    ledger: LedgerLines


def _attempt(function, *args):
    """``function(*args)``, or the exception it raised."""
    try:
        return function(*args)
    except Exception as exc:
        return exc


def _draw_share(data, folder, names, blank, drawn) -> tuple:
    """("ok", [paths]) or ("error", exception) of drawing `names` into `folder` (those in
    `drawn` already drawn: written); the exception picklable."""
    try:
        if not Path(folder).is_dir():  # never re-create a run's removed temporary folder
            raise FileNotFoundError(2, "No such folder", folder)
        paths = []
        for name in names:
            path = Path(folder) / name
            if name in drawn:
                if isinstance(drawn[name], BaseException):
                    raise drawn[name]
                path.write_bytes(drawn[name])
            else:
                _draw(name, data, path, blank[name])
            paths.append(str(path))
        return "ok", paths
    except BaseException as exc:
        return "error", _picklable(exc)


def _picklable(exc: BaseException) -> BaseException:
    """`exc`, or a RuntimeError with its type and message where it cannot be pickled."""
    try:
        pickle.dumps(exc)
    except Exception:
        return RuntimeError(f"{type(exc).__name__}: {exc}")
    return exc


def _draw_forked(data, folder, blank, drawn) -> list:
    """The two shares of :data:`_SHARES`, the first drawn by a fork of this process."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the fork: draw, answer through the pipe, end without teardown
        os.close(r)
        with os.fdopen(w, "wb") as out:
            out.write(pickle.dumps(_draw_share(data, folder, _SHARES[0], blank, drawn)))
        os._exit(0)
    os.close(w)
    mine = _draw_share(data, folder, _SHARES[1], blank, drawn)
    with os.fdopen(r, "rb") as inp:
        theirs = inp.read()
    _, status = os.waitpid(pid, 0)
    return [pickle.loads(theirs) if theirs else ("error", _ended(status)), mine]


def _ready() -> dict:
    """Warm up (:func:`_warm_up`), then the three empty figures by name."""
    _warm_up()
    return {name: _blank(name) for name in FIGURE_FILES}


def _warm_up() -> None:
    """Import what drawing needs and draw a small figure into memory (fonts, mathtext, PNG)."""
    fig = agg_figure((1, 1))
    ax = fig.subplots()
    ax.plot([0.0, 1.0], [0.0, 1.0], label="$f_n$ Δ")
    ax.legend()
    ax.set_title("—")
    fig.savefig(io.BytesIO(), dpi=DPI, format="png")
