"""The energy ledger of a run (docs/physics.md §6, "Ledger identity").

The dissipated, time, non-passive and supplied powers are integrated by the solver itself, as
extra quadrature states beside ``x`` (its accuracy, no trapezoid rule afterwards; they are not
in ``result.x``); the energy before and after every mode switch is recorded.

Lines (cumulative energies in J, sampled at the result's save points)::

    storage.<c>      H_c(t) of every component (the residual uses H_c(t) − H_c(0))
    dissipated.<c>   ∫ P_diss,c dt   (quadrature state, integrated by the solver)
    time.<c>         ∫ ∂H_c/∂t dt    (moving setpoints; quadrature state)
    nonpassive.<c>   ∫ P_nonpassive,c dt (quadrature state)
    supplied.<p>     ∫ P_supplied,p dt, work done through exported port p (quadrature state)
    reset.<c>        Σ E_removed at discrete resets of component c (step function of t)
    dwell.<c>        energy that vanished at mode switches delayed by the dwell rule, beyond the
                         reset's own E_removed (H_before − H_after − E_removed at those switches)

Residual (docs/physics.md §6)::

    r(t) = ΣH(t) − ΣH(0) + Σ∫P_diss + ΣE_reset + ΣE_dwell − Σ∫P_supplied − Σ∫P_time − Σ∫P_nonpassive

which vanishes, up to the integration error, for a network that keeps its books.
"""

from __future__ import annotations

import numpy as np

from .._validation import require_nonnegative
from ..errors import EnergyBalanceError

__all__ = ["EnergyLedger", "LINE_SIGNS"]

#: Sign with which each kind of line enters the residual.
LINE_SIGNS = {
    "storage": +1.0,
    "dissipated": +1.0,
    "reset": +1.0,
    "dwell": +1.0,
    "supplied": -1.0,
    "time": -1.0,
    "nonpassive": -1.0,
}


def _kind(line: str) -> str:
    return line.split(".", 1)[0]


class EnergyLedger:
    """Energy books of a simulation: storages, integrated powers, discrete resets, residual.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times, s (non-decreasing; an event time appears twice, before and after the reset).
    lines : dict[str, ndarray of shape (N,)]
        Cumulative energy of every line, J; names ``"<kind>.<name>"`` with kind one of
        :data:`LINE_SIGNS`. Storage lines hold H(t) itself.
    events : list, optional
        The run's events (for reports).

    Notes
    -----
    Build it with :func:`phmassage.simulate.simulate`; the constructor only stores arrays.

    Examples
    --------
    >>> t = np.array([0.0, 1.0])
    >>> led = EnergyLedger(t, {"storage.m": np.array([1.0, 0.5]), "dissipated.m": np.array([0.0, 0.5])})
    >>> float(led.residual_max), float(led.energy_dissipated)
    (0.0, 0.5)
    """

    def __init__(self, t, lines: dict, events=None):
        self.t = np.asarray(t, dtype=float)
        self._lines = {}
        for name, values in lines.items():
            kind = _kind(name)
            if kind not in LINE_SIGNS:
                raise ValueError(f"unknown ledger line kind {kind!r} in {name!r}")
            arr = np.asarray(values, dtype=float)
            if arr.shape != self.t.shape:
                raise ValueError(f"ledger line {name!r} has shape {arr.shape}, expected {self.t.shape}")
            self._lines[name] = arr
        self.events = list(events or [])

    # ------------------------------------------------------------------ lines
    @property
    def line_names(self) -> tuple[str, ...]:
        """Names of all lines, in booking order."""
        return tuple(self._lines)

    def line(self, name: str) -> np.ndarray:
        """Cumulative energy of line `name`, J, shape (N,)."""
        try:
            return self._lines[name]
        except KeyError:
            from ..errors import ParameterError

            raise ParameterError(
                f"unknown ledger line `{name}`; known: {', '.join(self._lines) or '(none)'}."
            ) from None

    def lines_of(self, kind: str) -> dict[str, np.ndarray]:
        """All lines of one kind (``"storage"``, ``"dissipated"``, …) by their short name."""
        return {n.split(".", 1)[1]: v for n, v in self._lines.items() if _kind(n) == kind}

    @property
    def storage(self) -> dict[str, np.ndarray]:
        """H(t) per component, J."""
        return self.lines_of("storage")

    def total(self, kind: str) -> np.ndarray:
        """Sum of all lines of one kind, shape (N,) (zeros if there are none)."""
        out = np.zeros_like(self.t)
        for v in self.lines_of(kind).values():
            out = out + v
        return out

    def contribution(self, name: str) -> np.ndarray:
        """The signed term of line `name` in the residual, J (storage relative to t = 0)."""
        v = self.line(name)
        sign = LINE_SIGNS[_kind(name)]
        if _kind(name) == "storage":
            return sign * (v - v[0]) if v.size else v
        return sign * v

    # ------------------------------------------------------------------ balance
    @property
    def residual(self) -> np.ndarray:
        """r(t) of the ledger identity (module docstring), J, shape (N,)."""
        r = np.zeros_like(self.t)
        for name in self._lines:
            r = r + self.contribution(name)
        return r

    @property
    def energy_dissipated(self) -> float:
        """Energy dissipated by the end of the run: Σ∫P_diss + ΣE_reset, J."""
        if self.t.size == 0:
            return 0.0
        return float(self.total("dissipated")[-1] + self.total("reset")[-1])

    @property
    def energy_moved(self) -> float:
        """The largest |contribution| of any line over the run, J (a scale for conservative runs)."""
        m = 0.0
        for name in self._lines:
            c = self.contribution(name)
            if c.size:
                m = max(m, float(np.max(np.abs(c))))
        return m

    @property
    def residual_max(self) -> float:
        """max_t |r(t)|, J."""
        r = self.residual
        return float(np.max(np.abs(r))) if r.size else 0.0

    @property
    def residual_rel(self) -> float:
        """max |r| divided by the energy dissipated (inf if nothing was dissipated but r ≠ 0)."""
        d = self.energy_dissipated
        rm = self.residual_max
        if d > 0:
            return rm / d
        return 0.0 if rm == 0 else float("inf")

    def summary(self) -> dict[str, dict[str, float]]:
        """Per line: ``final`` value, ``change`` over the run, ``max_abs`` of its residual term, J."""
        out = {}
        for name, v in self._lines.items():
            c = self.contribution(name)
            out[name] = {
                "final": float(v[-1]) if v.size else 0.0,
                "change": float(v[-1] - v[0]) if v.size else 0.0,
                "max_abs": float(np.max(np.abs(c))) if c.size else 0.0,
            }
        return out

    def check(self, tol: float | None = None, rel: float = 1e-6) -> float:
        """Raise if the books do not close.

        Parameters
        ----------
        tol : float, optional
            Absolute tolerance on max |r|, J. If omitted, ``rel`` times the energy dissipated
            (or, when nothing was dissipated, times the energy moved by the largest line).
        rel : float
            Relative tolerance used when `tol` is omitted.  Both must be finite and ≥ 0.

        Returns
        -------
        float
            max |r|, J.

        Raises
        ------
        ParameterError
            A negative or non-finite `tol` or `rel`.
        EnergyBalanceError
            Naming the worst time, the sample interval over which r grew fastest (up to that time)
            and the line that moved most over that interval.
        """
        if tol is not None:
            tol = require_nonnegative("tol", tol, scalar=True)
        rel = require_nonnegative("rel", rel, scalar=True)
        r = self.residual
        if r.size == 0:
            return 0.0
        scale = self.energy_dissipated
        what = "dissipated"
        if scale <= 0:
            scale, what = self.energy_moved, "moved"
        bound = tol if tol is not None else rel * scale
        k = int(np.argmax(np.abs(r)))
        worst = float(abs(r[k]))
        if worst <= bound and np.all(np.isfinite(r)):
            return worst
        line, delta, ta, tb = self._mover(k)
        basis = f"{tol:.3g} J" if tol is not None else f"rel {rel:g} of {scale:.4g} J {what}"
        raise EnergyBalanceError(
            f"the energy ledger does not close: max |r| = {worst:.3e} J at t = {self.t[k]:.6g} s "
            f"(tolerance {bound:.3e} J, {basis}); r grew fastest between t = {ta:.6g} and {tb:.6g} s, "
            f"where the line that moved most is `{line}` (by {delta:+.3e} J). "
            "Hint: lower `rtol`/`atol`, or check that component's powers.",
            t=float(self.t[k]),
            residual=float(r[k]),
            line=line,
        )

    def _mover(self, k: int) -> tuple[str, float, float, float]:
        """Where the residual grew fastest up to sample k, and the line that moved most there.

        Returns the line name, its change (J) and the interval ``(t_a, t_b)``.
        """
        r = self.residual[: k + 1]
        if k == 0:
            a = b = 0
        else:
            b = int(np.argmax(np.abs(np.diff(r)))) + 1
            a = b - 1
        best, best_d = "(none)", 0.0
        for name in self._lines:
            c = self.contribution(name)
            d = float(c[b] - c[a])
            if abs(d) > abs(best_d) or best == "(none)":
                best, best_d = name, d
        return best, best_d, float(self.t[a]), float(self.t[b])

    def __repr__(self) -> str:
        return (
            f"EnergyLedger({len(self._lines)} lines, {self.t.size} samples, "
            f"residual_max={self.residual_max:.3e} J, energy_dissipated={self.energy_dissipated:.4g} J)"
        )

    def report(self) -> str:
        """A plain-text table: one line per ledger line, then the residual."""
        rows = [f"{'line':32s} {'final [J]':>14s} {'change [J]':>14s}"]
        for name, s in self.summary().items():
            rows.append(f"{name:32s} {s['final']:14.6e} {s['change']:14.6e}")
        rows.append(
            f"residual max |r| = {self.residual_max:.3e} J; relative to dissipated = {self.residual_rel:.3e}"
        )
        return "\n".join(rows)

    # ------------------------------------------------------------------ persistence
    def to_arrays(self) -> tuple[list[str], np.ndarray]:
        """Line names and a (N, n_lines) array, for saving."""
        names = list(self._lines)
        arr = np.stack([self._lines[n] for n in names], axis=1) if names else np.zeros((self.t.size, 0))
        return names, arr
