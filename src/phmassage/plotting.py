"""Figures of a massage run (matplotlib, imported lazily, Agg backend).

Each function takes a :class:`~phmassage.tasks.report.TaskAnalysis` (the per-sample quantities
of a run) and a path, draws one figure and saves it: :func:`plot_forces` (the paper's Figs. 6–7:
normal and tangential contact force and the six components a wrist force/torque sensor reads),
:func:`plot_energy` (storages, dissipation, setpoint work and the ledger residual) and
:func:`plot_contact` (the signed distance Δ and the contact timeline).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["plot_forces", "plot_energy", "plot_contact", "save_all"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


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


def _save(plt, fig, path) -> Path:
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_forces(analysis, path) -> Path:
    """Contact forces (top) and the wrist sensor's six components (bottom)."""
    plt = _pyplot()
    t = analysis.t
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True, constrained_layout=True)
    ax = axes[0]
    _shade_ramp(ax, analysis)
    ax.plot(t, analysis.normal_force, label="normal $f_n$", color="C0")
    ax.plot(t, analysis.tangential_force, label="tangential $|f_t|$", color="C1")
    ax.set_ylabel("contact force (N)")
    ax.set_title(f"{analysis.task} — {analysis.scenario} (controller {analysis.controller})")
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    _sensor_panel(axes[1], analysis, 0, ("$f_x$", "$f_y$", "$f_z$"), "sensor force (N)")
    _sensor_panel(axes[2], analysis, 3, ("$τ_x$", "$τ_y$", "$τ_z$"), "sensor torque (N·m)")
    axes[2].set_xlabel("time (s)")
    return _save(plt, fig, path)


def plot_energy(analysis, path) -> Path:
    """Storages per component, cumulative dissipation and setpoint work, ledger residual."""
    plt = _pyplot()
    led = analysis.ledger
    t = led.t
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True, constrained_layout=True)
    ax = axes[0]
    for name, values in led.storage.items():
        ax.plot(t, values - values[0], label=f"H {name} − H(0)")
    ax.set_ylabel("stored energy (J)")
    ax.set_title("energy ledger")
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
    return _save(plt, fig, path)


def plot_contact(analysis, path) -> Path:
    """Signed distance Δ (mm) and the contact timeline."""
    plt = _pyplot()
    t = analysis.t
    fig, axes = plt.subplots(
        2, 1, figsize=(8, 5), sharex=True, constrained_layout=True, gridspec_kw={"height_ratios": [3, 1]}
    )
    ax = axes[0]
    _shade_ramp(ax, analysis)
    ax.plot(t, 1e3 * analysis.delta, color="C2")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylabel("signed distance Δ (mm)")
    ax.set_title("contact: Δ > 0 separated, Δ < 0 penetration")
    ax.grid(alpha=0.3)
    ax = axes[1]
    ax.fill_between(t, 0, analysis.in_contact.astype(float), step="post", color="C3", alpha=0.6)
    ax.set_yticks([0, 1], ["separated", "contact"])
    ax.set_xlabel("time (s)")
    return _save(plt, fig, path)


def save_all(analysis, folder) -> list[Path]:
    """forces.png, energy.png and contact.png in `folder` (created with its parents if missing)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return [
        plot_forces(analysis, folder / "forces.png"),
        plot_energy(analysis, folder / "energy.png"),
        plot_contact(analysis, folder / "contact.png"),
    ]
