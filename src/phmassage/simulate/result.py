"""SimulationResult: what :func:`phmassage.simulate.simulate` returns (docs/conventions.md, "Arrays").

A result is an object with named fields, never a bare tuple.  Arrays are time-first: ``t`` (N,),
``x`` (N, n), ``mode`` (N, k) with one integer per switched component.  At an event the time
appears twice: the last sample of the old segment (state before the reset, old mode) and the
first of the new one (state after the reset, new mode).
"""

from __future__ import annotations

import json
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, ParameterError
from ..system import StateLayout
from .ledger import EnergyLedger
from .resultfile import read_result, result_path, writing

__all__ = ["SimulationResult", "Event", "SimulationStats"]

#: Status codes, as in scipy: 0 reached the end of ``t_span``, 1 stopped by a stop guard, -1 failed.
STATUS_TEXT = {0: "success", 1: "stopped", -1: "failed"}

_INDEXED = re.compile(r"(.+)\[([^\[\]]*)\]")  # "arm.q[3]", "arm.q[1:3]" (the CSV column names)


@dataclass(frozen=True)
class Event:
    """One discrete event of a run.

    Attributes
    ----------
    time : float
        Event time, s.
    guard : str
        Name of the guard that fired (``"contact.make"``, ``"contact.break"``, …); ``"dwell"``-delayed
        switches are marked by ``delayed``.
    mode_before, mode_after : tuple of int
        Discrete mode before and after.
    E_removed : dict[str, float]
        Energy removed by each component's reset, J (booked on the ``reset.<c>`` lines).
    storage_before, storage_after : float
        ΣH just before and just after the reset, J.
    delayed : bool
        True if the dwell rule suppressed this switch until ``time`` (the mismatch is booked on
        the ``dwell.<c>`` line).
    """

    time: float
    guard: str
    mode_before: tuple
    mode_after: tuple
    E_removed: dict = field(default_factory=dict)
    storage_before: float = float("nan")
    storage_after: float = float("nan")
    delayed: bool = False

    @property
    def mismatch(self) -> float:
        """ΣH before − ΣH after − ΣE_removed, J: zero for a switch at the true crossing."""
        return float(self.storage_before - self.storage_after - sum(self.E_removed.values()))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["mode_before"] = list(self.mode_before)
        d["mode_after"] = list(self.mode_after)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> Event:
        d = dict(d)
        d["mode_before"] = tuple(d["mode_before"])
        d["mode_after"] = tuple(d["mode_after"])
        return cls(**d)


@dataclass
class SimulationStats:
    """Counters of a run: solver ``nfev``, ``njev``, ``nlu`` summed over segments, ``rhs_calls``
    (every right-hand-side evaluation, finite-difference Jacobians included), ``jac_calls``,
    ``segments``, ``n_events``, ``wall_time`` (s)."""

    nfev: int = 0
    njev: int = 0
    nlu: int = 0
    rhs_calls: int = 0
    jac_calls: int = 0
    segments: int = 0
    n_events: int = 0
    wall_time: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)


class SimulationResult:
    """The outcome of :func:`~phmassage.simulate.simulate`.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times, s.
    x : ndarray, shape (N, n)
        States (the ledger's quadratures are not included).
    mode : ndarray of int, shape (N, k)
        Discrete mode per sample, one column per switched component: the index into that
        component's modes (`mode_names`); for a contact ``("separated", "contact")``, so 1 is in
        contact, 0 separated (the opposite of the Dirac switch s, docs/conventions.md "Contact").
    events : list of Event
    stats : SimulationStats
    status : int
        0 end reached, 1 stopped by a stop guard, -1 failed.
    message : str
    ledger : EnergyLedger
    layout : tuple of (name, size)
        The network's state layout.
    switched_components : tuple of str
    mode_names : dict[str, tuple of str]
        Mode names per switched component.
    method : str
    network : Network or None
        The network that produced the run (``None`` after :meth:`load`).
    """

    def __init__(
        self,
        *,
        t,
        x,
        mode,
        events,
        stats,
        status,
        message,
        ledger,
        layout,
        switched_components=(),
        mode_names=None,
        method="",
        network=None,
    ):
        self.t = np.asarray(t, dtype=float)
        self.x = np.asarray(x, dtype=float)
        self.mode = np.asarray(mode, dtype=int).reshape(self.t.size, -1)
        self.events = list(events)
        self.stats = stats
        self.status = int(status)
        self.message = str(message)
        self.ledger = ledger
        self.layout = tuple((str(n), int(s)) for n, s in layout)
        self.switched_components = tuple(switched_components)
        self.mode_names = dict(mode_names or {})
        self.method = method
        self.network = network
        self._state_layout = StateLayout(self.layout)

    # ------------------------------------------------------------------ access
    @property
    def success(self) -> bool:
        """True unless the run failed."""
        return self.status >= 0

    def state(self, name: str) -> np.ndarray:
        """The samples of state entry `name`, as the CSV columns are named.

        ``"arm.q"`` (a layout name) gives shape (N, size); ``"arm.q[3]"`` one entry, shape (N,)
        (the CSV column ``arm.q[3]``); ``"arm.q[1:3]"`` a slice of the entry, shape (N, 2).

        Raises
        ------
        ParameterError
            For an unknown name (the message lists the known ones) or an index outside the entry.
        """
        match = _INDEXED.fullmatch(name) if name.endswith("]") else None
        if match is None:
            return self.x[:, self._state_layout.slice(name)]
        base, index = match.group(1), match.group(2)
        sl = self._state_layout.slice(base)
        size = sl.stop - sl.start
        parts = index.split(":")
        try:
            bounds = [int(p) if p.strip() else None for p in parts]
        except ValueError:
            bounds = []
        if len(parts) == 1 and bounds and 0 <= bounds[0] < size:
            return self.x[:, sl.start + bounds[0]]
        if len(parts) == 2 and len(bounds) == 2:
            lo, hi = bounds
            lo, hi = 0 if lo is None else lo, size if hi is None else hi
            if 0 <= lo < hi <= size:
                return self.x[:, sl.start + lo : sl.start + hi]
        raise ParameterError(
            f"`{name}`: index [{index}] does not select entries of `{base}` (size {size}); "
            f"write `{base}[k]` with 0 ≤ k < {size} or `{base}[a:b]` with 0 ≤ a < b ≤ {size}."
        )

    def mode_label(self, i: int) -> str:
        """The mode of sample `i` as text (``'contact'``, or ``'a=contact, b=separated'``)."""
        labels = []
        for j, name in enumerate(self.switched_components):
            names = self.mode_names.get(name, ())
            m = int(self.mode[i, j])
            labels.append(names[m] if m < len(names) else str(m))
        if len(labels) == 1:
            return labels[0]
        return ", ".join(f"{n}={lab}" for n, lab in zip(self.switched_components, labels)) or "unswitched"

    def contact_intervals(self, component: str | None = None) -> list[tuple[float, float]]:
        """Time intervals ``(t_make, t_break)`` spent in contact by one switched component.

        Parameters
        ----------
        component : str, optional
            Name of the switched component (default: the only one).

        Returns
        -------
        list of (float, float)
            Closed intervals, s; an interval still open at the end closes at ``t[-1]``.
        """
        if component is None:
            if len(self.switched_components) != 1:
                raise ParameterError(
                    "`component` is required when the network has "
                    f"{len(self.switched_components)} switched components; "
                    f"choose one of {', '.join(self.switched_components) or '(none)'}."
                )
            component = self.switched_components[0]
        if component not in self.switched_components:
            raise ParameterError(
                f"unknown switched component `{component}`; known: "
                f"{', '.join(self.switched_components) or '(none)'}."
            )
        j = self.switched_components.index(component)
        names = self.mode_names.get(component, ())
        contact_index = names.index("contact") if "contact" in names else 1
        in_contact = self.mode[:, j] == contact_index
        intervals = []
        start = None
        for i in range(self.t.size):
            if in_contact[i] and start is None:
                start = float(self.t[i])
            elif not in_contact[i] and start is not None:
                intervals.append((start, float(self.t[i])))
                start = None
        if start is not None:
            intervals.append((start, float(self.t[-1])))
        return intervals

    def evaluate(self, network=None) -> dict[str, np.ndarray]:
        """Recompute per-sample quantities through ``network.evaluate`` (forces, wrenches, Δ, powers).

        Parameters
        ----------
        network : Network, optional
            Defaults to the network of the run (required after :meth:`load`).

        Returns
        -------
        dict[str, ndarray]
            One array of shape (N, …) per quantity, named ``"<field>.<key>"`` after the fields of
            the NetworkEvaluation (``"storage.arm"``, ``"port_power.contact.head"``, …) plus
            ``"switching.<component>"`` (Δ for a contact).
        """
        network = network if network is not None else self.network
        if network is None:
            raise ParameterError("`network` is required: this result was loaded from a file.")
        rows: dict[str, list] = {}
        for i in range(self.t.size):
            mode = tuple(int(m) for m in self.mode[i])
            ev = network.evaluate(self.t[i], self.x[i], mode)
            flat = _flatten(ev)
            if self.switched_components:
                s = np.atleast_1d(network.switching_functions(self.t[i], self.x[i], mode))
                for j, name in enumerate(self.switched_components):
                    flat[f"switching.{name}"] = np.float64(s[j])
            for k, v in flat.items():
                rows.setdefault(k, []).append(v)
        return {k: np.asarray(v) for k, v in rows.items() if len(v) == self.t.size}

    # ------------------------------------------------------------------ persistence
    def save(self, path) -> Path:
        """Write the result to ``path`` (an ``.npz`` archive, :mod:`.resultfile`); :meth:`load`
        reads it back from the same `path` (without the network).

        `path` ends in ``.npz``, or has no suffix (``.npz`` is then added, as numpy does); missing
        parent folders are created (as the CLI's ``--out`` does).  Returns the path written.

        Raises
        ------
        ParameterError
            A `path` with another suffix (``"r.csv"``: :meth:`to_csv` writes a CSV table).
        ResourceError
            If the file or its folder cannot be written.
        """
        target = result_path(path)
        names, arr = self.ledger.to_arrays()
        meta = {
            "layout": [list(e) for e in self.layout],
            "switched_components": list(self.switched_components),
            "mode_names": {k: list(v) for k, v in self.mode_names.items()},
            "events": [e.to_dict() for e in self.events],
            "stats": self.stats.to_dict(),
            "status": self.status,
            "message": self.message,
            "method": self.method,
            "ledger_lines": names,
        }
        with writing(target, "result"), open(target, "wb") as fh:  # exactly this file (savez would add .npz)
            np.savez(
                fh,
                t=self.t,
                x=self.x,
                mode=self.mode,
                ledger=arr,
                residual=self.ledger.residual,
                meta=np.array(json.dumps(meta)),
            )
        return target

    @classmethod
    def load(cls, path) -> SimulationResult:
        """Read and verify a result written by :meth:`save` to the same `path`
        (:func:`.resultfile.read_result`).

        Raises
        ------
        ParameterError
            A `path` whose suffix is neither ``.npz`` nor absent.
        FileFormatError
            For a file that is not a valid result: not an archive or truncated, pickled objects
            (never loaded), shapes that disagree with the layout, non-finite or decreasing times,
            a ledger whose recomputed residual differs from the stored one, …
        ResourceError
            If the file cannot be opened.
        """
        data = read_result(path)
        meta = data.meta
        try:
            events = [Event.from_dict(e) for e in meta["events"]]
            stats = SimulationStats(**meta["stats"])
        except (TypeError, KeyError, ValueError) as exc:
            raise FileFormatError(f"`{path}` is not a valid phmassage result: bad `meta` ({exc}).") from None
        lines = {n: data.ledger[:, i] for i, n in enumerate(meta["ledger_lines"])}
        t = data.t
        return cls(
            t=t,
            x=data.x,
            mode=data.mode,
            events=events,
            stats=stats,
            status=meta["status"],
            message=meta["message"],
            ledger=EnergyLedger(t, lines, events),
            layout=[tuple(e) for e in meta["layout"]],
            switched_components=meta["switched_components"],
            mode_names={k: tuple(v) for k, v in meta["mode_names"].items()},
            method=meta["method"],
        )

    def to_csv(self, path) -> Path:
        """Write a tidy table to `path`: one row per sample; columns ``t``, ``mode.<c>`` (the mode
        index: 1 in contact, 0 separated for a contact), every state entry, every ledger line and
        ``residual`` (SI units, J for energies).  Missing parent folders are created, as
        :meth:`save` does.  Returns the path written.

        Raises
        ------
        ResourceError
            If the file or its folder cannot be written.
        """
        cols = ["t"] + [f"mode.{c}" for c in self.switched_components]
        for name, size in self.layout:
            cols += [name] if size == 1 else [f"{name}[{k}]" for k in range(size)]
        names, arr = self.ledger.to_arrays()
        cols += [f"ledger.{n}" for n in names] + ["residual"]
        table = np.column_stack([self.t, self.mode, self.x, arr, self.ledger.residual])
        fmt = ["%.17g"] + ["%d"] * self.mode.shape[1] + ["%.17g"] * (table.shape[1] - 1 - self.mode.shape[1])
        with writing(path, "table") as target:
            np.savetxt(target, table, delimiter=",", header=",".join(cols), comments="", fmt=fmt)
        return target

    def __repr__(self) -> str:
        return (
            f"SimulationResult(status={self.status} ({STATUS_TEXT.get(self.status, '?')}), "
            f"{self.t.size} samples, t = [{self.t[0] if self.t.size else float('nan'):.4g}, "
            f"{self.t[-1] if self.t.size else float('nan'):.4g}] s, {len(self.events)} events, "
            f"method={self.method!r})"
        )


def _flatten(ev) -> dict:
    """Flatten a NetworkEvaluation (dataclass, namedtuple, mapping or plain object) to arrays."""
    if isinstance(ev, dict):
        items = ev.items()
    elif hasattr(ev, "__dataclass_fields__"):
        items = ((f, getattr(ev, f)) for f in ev.__dataclass_fields__)
    elif hasattr(ev, "_asdict"):
        items = ev._asdict().items()
    else:
        items = vars(ev).items()
    out = {}
    for key, value in items:
        if key.startswith("_"):
            continue
        if isinstance(value, dict):
            for k, v in value.items():
                try:
                    out[f"{key}.{k}"] = np.asarray(v, dtype=float)
                except (TypeError, ValueError):
                    continue
        else:
            try:
                out[key] = np.asarray(value, dtype=float)
            except (TypeError, ValueError):
                continue
    return out
