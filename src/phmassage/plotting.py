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
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

__all__ = ["plot_forces", "plot_energy", "plot_contact", "save_all", "agg_figure", "DPI"]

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


def _save(fig, axes, path) -> Path:
    """Fit the left margin to `axes`, draw `fig` once into `path` (PNG, :data:`DPI`, zlib level 3:
    half the encoding time of the default 6 for 4 % more bytes); no pyplot holds the figure, so
    it is freed with its last reference."""
    _fit_left(fig, axes)
    path = Path(path)
    fig.savefig(path, dpi=DPI, pil_kwargs={"compress_level": 3})
    return path


def plot_forces(analysis, path) -> Path:
    """Contact forces (top) and the wrist sensor's six components (bottom)."""
    t = analysis.t
    fig, axes = _figure(3, (8, 8), _TALL)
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
    return _save(fig, axes, path)


def plot_energy(analysis, path) -> Path:
    """Storages per component, cumulative dissipation and setpoint work, ledger residual."""
    led = analysis.ledger
    t = led.t
    fig, axes = _figure(3, (8, 8), _TALL)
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
    return _save(fig, axes, path)


def plot_contact(analysis, path) -> Path:
    """Signed distance Δ (mm) and the contact timeline."""
    t = analysis.t
    fig, axes = _figure(2, (8, 5), _WIDE, height_ratios=[3, 1])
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
    return _save(fig, axes, path)


def save_all(analysis, folder) -> list[Path]:
    """forces.png, energy.png and contact.png in `folder` (created with its parents if missing)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return [
        plot_forces(analysis, folder / "forces.png"),
        plot_energy(analysis, folder / "energy.png"),
        plot_contact(analysis, folder / "contact.png"),
    ]
