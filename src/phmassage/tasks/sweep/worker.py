"""The worker of every back end: build, simulate and analyse one sweep point into one flat row."""

from __future__ import annotations

import contextlib
import signal
import threading
import time
import warnings

import numpy as np

from ...errors import SimulationError
from .rows import METRIC_COLUMNS, plain_value

__all__ = ["run_point", "PointTimeout", "failed_row"]


class PointTimeout(SimulationError):
    """A sweep point ran longer than its ``point_timeout``."""


@contextlib.contextmanager
def _time_limit(point: int, timeout_s):
    """Raise :class:`PointTimeout` in this thread after `timeout_s` seconds (SIGALRM; main thread only).

    Elsewhere (a Dask worker's thread) nothing is armed here; the ``processes`` back end also
    stops a worker that overruns from outside (:mod:`.pool`).
    """
    usable = (
        timeout_s is not None
        and hasattr(signal, "setitimer")
        and threading.current_thread() is threading.main_thread()
    )
    if not usable:
        yield
        return

    def expire(signum, frame):
        raise PointTimeout(
            f"point {point} ran longer than `point_timeout` = {timeout_s:g} s",
            hint="raise `point_timeout`, or shorten the runs (`duration`)",
        )

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, float(timeout_s))
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def _remaining(point: int, timeout_s, start: float) -> float | None:
    """What is left of the point's `timeout_s` for its simulation (a Dask thread has no alarm)."""
    if timeout_s is None:
        return None
    left = float(timeout_s) - (time.perf_counter() - start)
    if left <= 0.0:
        raise PointTimeout(f"point {point} ran longer than `point_timeout` = {timeout_s:g} s")
    return left


def failed_row(point: int, overrides, task: str, scenario: str, controller: str, error: str) -> dict:
    """The row of a point that gave no result: its values, ``error``, and None for the metrics."""
    row: dict = {"point": int(point)}
    for name, value in overrides:
        row[name] = plain_value(value)
    row.update(dict.fromkeys(METRIC_COLUMNS))
    row.update(task=task, scenario=scenario, controller=controller, error=error, warnings="")
    return row


_WARM: list[bool] = []  # [True] once this process has loaded its compiled kernels


def _warm_up_once(scenario, task, controller, overrides, duration) -> None:
    """Before the first point of a process that runs compiled kernels: build the point once more
    and evaluate it in every mode (:meth:`~phmassage.network.Network.warm_up`), so that loading (or
    compiling) the numba kernels is not charged to the point's clock and `point_timeout`; that
    network is thrown away, so the point's own run is the same as without warm-up. With the plain
    kernels (the default) there is nothing to load: only the configuration is read."""
    if _WARM:
        return
    _WARM.append(True)
    from ...kernels import resolve_kind
    from ..scenarios import build_scenario, configure

    with contextlib.suppress(Exception), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        config = configure(scenario, task, controller=controller, overrides=overrides, duration=duration)
        if resolve_kind(config["sim"].kernels) != "numba":
            return
        built = build_scenario(scenario, task, controller=controller, overrides=overrides, duration=duration)
        if hasattr(built.network, "warm_up"):
            built.network.warm_up(built.t_span[0], built.x0)


def run_point(
    point: int, overrides, task: str, scenario: str, controller: str, duration, timeout_s=None
) -> dict:
    """Build, simulate and analyse one sweep point; return its flat result row.

    Top-level and picklable: this is what every back end ships to its workers. It never raises
    for a failed run: the exception's type and message go to the ``error`` column and the metric
    columns are None. Warnings raised during the run are recorded in the ``warnings`` column
    (and not raised), so every back end sees the same outcome.

    Parameters
    ----------
    point : int
        Point index.
    overrides : list of (str, object)
        Dotted overrides of this point.
    task, scenario, controller : str
    duration : float or None
        Simulated time, s.
    timeout_s : float or None
        Wall-clock limit of the point, s: past it the point is a failed row (``PointTimeout``).
        Armed with SIGALRM when this runs in a main thread (the serial and processes back ends);
        the simulation gets what is left of it as ``simulate(timeout_s=...)`` in any thread.

    Returns
    -------
    dict
        ``point``, each override's value under its dotted name, and :data:`METRIC_COLUMNS`.
    """
    from ..report import analyze
    from ..run import simulate_scenario
    from ..scenarios import build_scenario

    _warm_up_once(scenario, task, controller, overrides, duration)
    start = time.perf_counter()
    row = failed_row(point, overrides, task, scenario, controller, "")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with _time_limit(point, timeout_s):
                built = build_scenario(
                    scenario, task, controller=controller, overrides=overrides, duration=duration
                )
                wall0 = time.perf_counter()
                result = simulate_scenario(built, timeout_s=_remaining(point, timeout_s, start))
                analysis = analyze(built, result)
                wall = time.perf_counter() - wall0
            m = analysis.metrics
            row.update(
                duration_s=float(m["duration_s"]),
                peak_normal_force_N=float(m["peak_normal_force_N"]),
                mean_normal_force_N=float(m["mean_normal_force_N"]),
                contact_fraction=float(m["contact_fraction"]),
                energy_dissipated_J=float(m["energy_dissipated_J"]),
                ledger_residual_max_J=float(m["ledger_residual_max_J"]),
                ledger_residual_rel=float(m["ledger_residual_rel"]),
                coupled_stable=bool(analysis.coupled_stable),
                books_close=bool(analysis.books_close),
                max_penetration_m=float(m["max_penetration_m"]),
                force_ripple_N=float(m["force_ripple_N"]),
                loss_of_contact_count=int(m["loss_of_contact_count"]),
                min_tank_energy_J=_min_tank_energy(built, result),
                solver_status=int(result.status),
                solver_message=str(result.message),
                wall_time_s=wall,
            )
        except Exception as exc:  # a failed run is a row, never the end of the sweep
            row["error"] = f"{type(exc).__name__}: {exc}"
    row["warnings"] = "; ".join(sorted({f"{w.category.__name__}: {w.message}" for w in caught}))
    return row


def _min_tank_energy(built, result) -> float | None:
    ctrl = built.network.components["controller"]
    if getattr(ctrl, "tank", None) is None:
        return None
    return float(np.min(ctrl.tank_energy(result.state("controller.tank"))))
