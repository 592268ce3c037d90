"""The save points of a run as it goes (:class:`Samples`) and the result built from them.

:func:`assemble_result` turns the samples into a :class:`~phmassage.simulate.SimulationResult`:
the state and mode arrays, and the :class:`~phmassage.simulate.EnergyLedger` with its lines in
booking order: ``storage.<c>`` (``network.storages`` at every sample), the quadratures (in
``power_labels`` order), then ``reset.<c>`` and ``dwell.<c>`` for every switched component
(step functions of t), then resets booked by unswitched components, if any.
"""

from __future__ import annotations

import contextlib
from typing import final

import numpy as np

from .ledger import EnergyLedger
from .result import SimulationResult

__all__ = ["Samples", "assemble_result"]


@final
class Samples:
    """The samples of a run: ``(t, y, mode)`` and the reset and dwell books at each.

    ``y = (x, q)`` includes the quadratures.  The books (:attr:`reset_lines`,
    :attr:`dwell_lines`, cumulative J per component) are copied into every sample, so the ledger
    shows a reset as a step at its event time.
    """

    def __init__(self, switched: tuple[str, ...]):
        self.reset_lines = {c: 0.0 for c in switched}
        self.dwell_lines = {c: 0.0 for c in switched}
        self.t: list[float] = []
        self.y: list[np.ndarray] = []
        self.mode: list[tuple] = []
        self.reset: list[dict] = []
        self.dwell: list[dict] = []

    def record(self, t, y, mode) -> None:
        """Append one sample (``y`` is copied)."""
        self.t.append(float(t))
        self.y.append(np.array(y, dtype=float))
        self.mode.append(tuple(mode))
        self.reset.append(dict(self.reset_lines))
        self.dwell.append(dict(self.dwell_lines))

    def book_reset(self, removed: dict[str, float]) -> None:
        """Add each component's energy removed at a reset, J, to its ``reset`` line."""
        for c, e in removed.items():
            self.reset_lines[c] = self.reset_lines.get(c, 0.0) + e

    def book_dwell(self, component: str, energy: float) -> None:
        """Add the energy that vanished at a dwell-delayed switch, J, to ``dwell.<component>``."""
        self.dwell_lines[component] = self.dwell_lines.get(component, 0.0) + energy


def _ledger_lines(network, samples: Samples, T, X, Q, labels, switched, failed) -> dict:
    names = list(network.components)
    storage = {c: np.zeros(T.size) for c in names}
    with np.errstate(all="ignore") if failed else contextlib.nullcontext():
        if T.size:
            storages = network.storages
            modes = [tuple(m) for m in np.asarray(samples.mode).tolist()]  # hashable: the plan's lookup
            S = np.array([storages(T[k], X[k], modes[k]) for k in range(T.size)], dtype=float)
            for j, c in enumerate(names[: S.shape[1]]):
                storage[c] = S[:, j].copy()
    lines = {f"storage.{c}": v for c, v in storage.items()}
    for j, label in enumerate(labels):
        lines[label] = Q[:, j]
    for c in switched:
        lines[f"reset.{c}"] = np.array([s.get(c, 0.0) for s in samples.reset])
        lines[f"dwell.{c}"] = np.array([s.get(c, 0.0) for s in samples.dwell])
    extra = {c for s in samples.reset for c in s} - set(switched)
    for c in sorted(extra):  # resets booked by components that are not switched (unusual)
        lines[f"reset.{c}"] = np.array([r.get(c, 0.0) for r in samples.reset])
    return lines


def assemble_result(
    network, samples: Samples, events, labels, *, stats, status, message, method, failed
) -> SimulationResult:
    """The :class:`SimulationResult` of a run from its samples (module docstring).

    Parameters
    ----------
    network : SimulableNetwork
    samples : Samples
    events : list of Event
    labels : tuple of str
        The quadrature lines of ``y[n:]``.
    stats : SimulationStats
    status : int
    message : str
    method : str
    failed : bool
        The run failed: storages at its last samples may overflow (floating-point warnings
        are silenced).
    """
    n = int(network.n_states)
    switched = tuple(network.switched_components)
    T = np.array(samples.t)
    Y = np.array(samples.y)
    X = Y[:, :n]
    Q = Y[:, n:]
    M = np.array(samples.mode, dtype=int).reshape(T.size, len(switched))
    ledger = EnergyLedger(T, _ledger_lines(network, samples, T, X, Q, labels, switched, failed), events)
    return SimulationResult(
        t=T,
        x=X,
        mode=M,
        events=events,
        stats=stats,
        status=status,
        message=message,
        ledger=ledger,
        layout=tuple((str(a), int(b)) for a, b in network.layout.entries),
        switched_components=switched,
        mode_names={c: tuple(network.components[c].modes) for c in switched},
        method=method,
        network=network,
    )
