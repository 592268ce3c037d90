"""Figures of a parameter sweep: a heat map over two parameters or a line over one.

matplotlib is imported inside the functions, and only its object-oriented part (a
:class:`~matplotlib.figure.Figure` on an Agg canvas, :func:`phmassage.plotting.agg_figure`; no
pyplot, the process's back end left as it is), so importing this module costs nothing. The
functions take the rows of a sweep table (a list of dicts, e.g.
:attr:`phmassage.tasks.sweep.SweepResult.rows` or :func:`phmassage.tasks.sweep.read_table`);
failed points (non-empty ``error``) and missing values are left blank. When more parameters were
swept than are plotted, the rows falling on one cell (or one abscissa) are averaged; for the
boolean ``coupled_stable`` that is the fraction of coupled-stable runs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .errors import ParameterError
from .plotting import agg_figure

__all__ = ["plot_sweep", "heat_map", "line_plot", "DEFAULT_METRICS"]

#: metrics drawn when none is chosen
DEFAULT_METRICS = ("coupled_stable", "peak_normal_force_N")


def _value(row: dict, metric: str) -> float:
    v = row.get(metric)
    if row.get("error") or v is None:
        return math.nan
    return float(v)


def _axis(rows: Sequence[dict], name: str):
    """Sorted distinct values of a parameter and, for non-numbers, their labels."""
    values = [r[name] for r in rows]
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    distinct = sorted(set(values), key=(float if numeric else str))
    return distinct, numeric


def _check(rows: Sequence[dict], metric: str, names: Sequence[str]) -> None:
    if not rows:
        raise ParameterError("`rows` is empty: nothing to plot.")
    for arg, name in zip(("metric", "x", "y"), (metric, *names)):
        if name not in rows[0]:
            known = ", ".join(k for k in rows[0] if k not in ("task", "scenario", "controller"))
            raise ParameterError(f"`{arg}` = {name!r} is not a column of the sweep table; columns: {known}.")


def _save(fig, path) -> Path:
    """Lay `fig` out and write it to `path` (PNG by its suffix, 120 dpi)."""
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    return path


def heat_map(rows: Sequence[dict], metric: str, x: str, y: str, path) -> Path:
    """Heat map of `metric` over parameters `x` and `y`, saved to `path`.

    Parameters
    ----------
    rows : sequence of dict
        Rows of a sweep table.
    metric, x, y : str
        Column names: the colour, the abscissa, the ordinate.
    path : path-like
        Image file to write (PNG by its suffix).

    Returns
    -------
    Path

    Raises
    ------
    ParameterError
        For an empty table or a name that is not a column.
    """
    _check(rows, metric, (x, y))
    xs, x_numeric = _axis(rows, x)
    ys, y_numeric = _axis(rows, y)
    if len(xs) * len(ys) > len(rows) and x_numeric and y_numeric:
        return _scatter(rows, metric, x, y, path)  # sampled points: no grid to fill
    total = np.zeros((len(ys), len(xs)))
    count = np.zeros((len(ys), len(xs)))
    for r in rows:
        v = _value(r, metric)
        if math.isfinite(v):
            i, j = ys.index(r[y]), xs.index(r[x])
            total[i, j] += v
            count[i, j] += 1
    with np.errstate(invalid="ignore", divide="ignore"):
        grid = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    from matplotlib import colormaps

    fig = agg_figure((1.2 + 0.9 * max(len(xs), 4), 1.0 + 0.6 * max(len(ys), 4)))
    ax = fig.subplots()
    cmap = colormaps["RdYlGn" if metric == "coupled_stable" else "viridis"].with_extremes(bad="lightgrey")
    kw = {"vmin": 0.0, "vmax": 1.0} if metric == "coupled_stable" else {}
    im = ax.imshow(np.ma.masked_invalid(grid), origin="lower", aspect="auto", cmap=cmap, **kw)
    ax.set_xticks(range(len(xs)), [f"{v:.4g}" if isinstance(v, float) else str(v) for v in xs])
    ax.set_yticks(range(len(ys)), [f"{v:.4g}" if isinstance(v, float) else str(v) for v in ys])
    if len(xs) * len(ys) <= 100:
        for i in range(len(ys)):
            for j in range(len(xs)):
                text = "×" if not math.isfinite(grid[i, j]) else f"{grid[i, j]:.3g}"
                ax.text(j, i, text, ha="center", va="center", fontsize=7)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    label = "fraction coupled stable" if metric == "coupled_stable" else metric
    fig.colorbar(im, ax=ax, label=label)
    ax.set_title(f"{metric} (grey ×: failed run)")
    return _save(fig, path)


def _scatter(rows, metric, x, y, path) -> Path:
    ok = [r for r in rows if math.isfinite(_value(r, metric))]
    bad = [r for r in rows if not math.isfinite(_value(r, metric))]
    fig = agg_figure((6.5, 5.0))
    ax = fig.subplots()
    kw = {"vmin": 0.0, "vmax": 1.0, "cmap": "RdYlGn"} if metric == "coupled_stable" else {}
    sc = ax.scatter([r[x] for r in ok], [r[y] for r in ok], c=[_value(r, metric) for r in ok], **kw)
    if bad:
        ax.scatter([r[x] for r in bad], [r[y] for r in bad], marker="x", c="grey", label="failed run")
        ax.legend()
    fig.colorbar(sc, ax=ax, label=metric)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(metric)
    return _save(fig, path)


def line_plot(rows: Sequence[dict], metric: str, x: str, path) -> Path:
    """`metric` against parameter `x` (mean over any other swept parameters), saved to `path`.

    Raises
    ------
    ParameterError
        For an empty table or a name that is not a column.
    """
    _check(rows, metric, (x,))
    xs, numeric = _axis(rows, x)
    means = []
    for xv in xs:
        vals = [_value(r, metric) for r in rows if r[x] == xv]
        vals = [v for v in vals if math.isfinite(v)]
        means.append(float(np.mean(vals)) if vals else math.nan)
    pos = [float(v) for v in xs] if numeric else list(range(len(xs)))
    fig = agg_figure((6.0, 4.0))
    ax = fig.subplots()
    ax.plot(pos, means, "o-")
    failed = [p for p, m in zip(pos, means) if not math.isfinite(m)]
    if failed:
        ax.plot(failed, [0.0] * len(failed), "rx", label="failed run")
        ax.legend()
    if not numeric:
        ax.set_xticks(pos, [str(v) for v in xs])
    ax.set_xlabel(x)
    ax.set_ylabel("fraction coupled stable" if metric == "coupled_stable" else metric)
    ax.grid(True, alpha=0.3)
    return _save(fig, path)


def plot_sweep(rows: Sequence[dict], folder, *, parameters: Sequence[str], metric=None, x=None, y=None):
    """The sweep's figures in `folder`: ``<metric>.png`` per metric.

    Parameters
    ----------
    rows : sequence of dict
        Rows of a sweep table.
    folder : path-like
        Where the PNG files go.
    parameters : sequence of str
        The swept parameters; `x` and `y` default to the first two.
    metric : str or None
        Column to draw; None draws :data:`DEFAULT_METRICS`.
    x, y : str or None
        Parameters on the axes; a heat map when there are two, a line plot for one.

    Returns
    -------
    list of Path
    """
    x = x if x is not None else parameters[0]
    if y is None and len(parameters) > 1:
        y = next(p for p in parameters if p != x)
    metrics = DEFAULT_METRICS if metric is None else (metric,)
    folder = Path(folder)
    out = []
    for m in metrics:
        path = folder / f"{m}.png"
        out.append(line_plot(rows, m, x, path) if y is None else heat_map(rows, m, x, y, path))
    return out
