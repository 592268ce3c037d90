"""One segment on SUNDIALS CVODE (scikit-sundae): ``simulate(..., method="CVODE")``.

:func:`integrate_cvode` is what :func:`~.integrate.integrate_segment` calls for ``method="CVODE"``;
it integrates ``y' = fun(t, y)``, ``y = (x, q)`` with the ledger's energy quadratures ``q``
(:mod:`.plant`), over one segment (one mode) and returns the fields of scipy's ``OdeResult``
that the run reads (:class:`CVODESegment`).  Each segment is a fresh CVODE solve from the
segment's start (the reset state after a contact event), so the multistep history never spans
a switch.

* **Method**: variable-order BDF (orders 1–5) with Newton iterations on a dense direct linear
  solver; the run's ``rtol``, the per-entry ``atol`` of ``y`` (the state's, then
  ``energy_atol`` for each quadrature) and ``max_step``; as scipy's solvers, a step below ten
  float spacings of the time fails.
* **Tolerances**: CVODE's error test is a weighted RMS norm over the ``m`` entries of ``y``,
  scipy's a weighted max norm, and an RMS norm ≤ 1 lets one entry's error reach ``√m`` times
  its weight ``rtol |y_i| + atol_i``.  CVODE is therefore given ``rtol/√m`` and ``atol/√m``:
  its test then implies the max-norm bound, entry by entry, so ``rtol`` and ``atol`` mean
  the same for every method (docs/howto.md, "Long runs with CVODE").
* **Jacobian**: the ``jac`` of the options (``make_jacobian`` of :mod:`.plant`: the network's
  Jacobian of the whole ``y`` with the ledger's power rows); without one (``jacobian="solver"``)
  CVODE's own difference quotients.
* **Events**: the terminal guards are CVODE's root functions (``CVodeRootInit``) with their
  ``direction`` (``CVodeSetRootDirection``), evaluated together (``events.values(t, y)`` when
  the events offer it: the network's guards from one ``switching_functions`` call); the
  segment stops at the first root, located by CVODE's Illinois iteration to
  ``100 u (|t| + |h|)``, on the side where the sign has changed.
  A guard exactly zero at the segment start is not a root there (CVODE deactivates it until it
  leaves zero); the run's restart rule arms it first anyway.
* **Output**: `save`, the run's save points (None: every step), in one ``solve`` call.  With
  save points inside the segment, CVODE is asked for the state at each (``CV_NORMAL``: its own
  interpolating polynomial of the current order, no extra step or right-hand side) and ``t``,
  ``y`` are the start, those save points and the end; without any, every internal step is
  returned (``CV_ONE_STEP``) and ``t``, ``y`` are the accepted steps.  ``sol`` returns the
  recorded states at those times (so ``check_structure=True`` checks at these output times).
* **Failures**: a negative CVODE flag gives ``status = -1`` and a ``message`` naming the flag
  with SUNDIALS' own detail (step size, time) when it gave one; exceptions of ``fun`` (the
  plant's non-finite and limit checks) propagate unchanged.

scikit-sundae is imported at the first CVODE segment only (``pip install phmassage[cvode]``);
:func:`require_sksundae` is the check at the boundary.  It does not expose CVODE's count of
linear-solver setups: ``nlu`` is reported as 0.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import math
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import final

import numpy as np

from ..errors import ParameterError

__all__ = ["integrate_cvode", "require_sksundae", "CVODESegment", "SavedStates", "CVODE_FLAGS"]

#: CVODE's return flags (``cvode.h``) as the reason a message gives.
CVODE_FLAGS = {
    -1: "CV_TOO_MUCH_WORK: too many internal steps before the output time",
    -2: "CV_TOO_MUCH_ACC: the accuracy asked for is below float precision (raise `rtol`, `atol`)",
    -3: "CV_ERR_FAILURE: the local error test failed repeatedly or with |h| = hmin",
    -4: "CV_CONV_FAILURE: Newton iterations failed to converge repeatedly or with |h| = hmin",
    -5: "CV_LINIT_FAIL: the linear solver's initialisation failed",
    -6: "CV_LSETUP_FAIL: the linear solver's setup (Jacobian, LU) failed",
    -7: "CV_LSOLVE_FAIL: the linear solve failed",
    -8: "CV_RHSFUNC_FAIL: the right-hand side failed",
    -9: "CV_FIRST_RHSFUNC_ERR: the right-hand side failed at the first call",
    -10: "CV_REPTD_RHSFUNC_ERR: repeated recoverable right-hand-side errors",
    -11: "CV_UNREC_RHSFUNC_ERR: an unrecoverable right-hand-side error",
    -12: "CV_RTFUNC_FAIL: the root (event) function failed",
}

#: CV_ROOT_RETURN (``cvode.h``)
_ROOT = 2
#: internal steps allowed per output call (CVODE's default is 500); the run's own limits
#: (``max_rhs_calls``, ``timeout_s``) bound the work
_MAX_NUM_STEPS = 10**9
_SUNDIALS_LINE = re.compile(r"^\[(\w+), Error: (-?\d+)\] (.*)$")


def require_sksundae() -> None:
    """Raise a ParameterError naming `method` if scikit-sundae is not installed (nothing imported).

    Raises
    ------
    ParameterError
        scikit-sundae is missing: the hint is ``pip install phmassage[cvode]``.
    """
    try:
        found = importlib.util.find_spec("sksundae") is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        raise ParameterError(
            "`method` = 'CVODE' needs SUNDIALS through scikit-sundae, which is not installed. "
            "Hint: `pip install phmassage[cvode]`, or use a scipy method (method='LSODA')."
        )


@final
@dataclass(frozen=True)
class SavedStates:
    """``sol`` of a :class:`CVODESegment`: the states CVODE returned, looked up by time.

    Parameters
    ----------
    t, y : ndarray
        The segment's :attr:`CVODESegment.t` (increasing) and :attr:`CVODESegment.y`.

    Examples
    --------
    >>> s = SavedStates(np.array([0.0, 0.5, 1.0]), np.array([[1.0, 2.0, 3.0]]))
    >>> s(np.array([0.5, 1.0]))
    array([[2., 3.]])
    """

    t: np.ndarray
    y: np.ndarray

    def __call__(self, times) -> np.ndarray:
        """The states at `times` (each one of :attr:`t`), shape ``(m, len(times))``.

        Raises
        ------
        ParameterError
            A time that CVODE was not asked for.
        """
        times = np.atleast_1d(np.asarray(times, dtype=float))
        idx = np.searchsorted(self.t, times)
        ok = (idx < self.t.size) & (self.t[np.minimum(idx, self.t.size - 1)] == times)
        if not np.all(ok):
            bad = times[~ok][0]
            raise ParameterError(f"`times`: CVODE gave no output at t = {bad!r} s in this segment.")
        return self.y[:, idx]


@final
@dataclass(frozen=True)
class CVODESegment:
    """The fields of scipy's ``OdeResult`` that the run reads, for one CVODE segment.

    Attributes
    ----------
    t : ndarray, shape (k,)
        Output times: the start, the save points reached (or every step) and the end, s.
    y : ndarray, shape (m, k)
        The states there (scipy's layout).
    sol : SavedStates
    t_events : list of ndarray
        Per event function, the time it fired (at most one, the segment's end).
    y_events : list of ndarray
        Per event function, shape ``(0 or 1, m)``.
    status : int
        0 end reached, 1 an event fired, -1 failed.
    message : str
    nfev, njev, nlu : int
        CVODE's right-hand sides and Jacobians; ``nlu`` is 0 (not exposed by scikit-sundae).
    """

    t: np.ndarray
    y: np.ndarray
    sol: SavedStates
    t_events: list
    y_events: list
    status: int
    message: str
    nfev: int
    njev: int
    nlu: int = 0


def integrate_cvode(fun: Callable, t_span, y0, *, events, options: dict, save=None) -> CVODESegment:
    """Integrate one segment with CVODE's BDF (module docstring).

    The parameters are those of :func:`~.integrate.integrate_segment` without `method` and
    `driver`: `events` are terminal event functions ``g(t, y)`` with a ``direction`` attribute
    (when the sequence has ``values(t, y)``, all of them at once, that is called instead);
    `options` holds ``rtol``, ``atol`` (scalar or per entry), ``max_step`` and optionally ``jac``
    (``jac(t, y) -> (m, m)``); output is at the save points inside the segment (None: at every
    step).

    Returns
    -------
    CVODESegment
    """
    from sksundae.cvode import CVODE

    t0, t1 = float(t_span[0]), float(t_span[1])
    y0 = np.array(y0, dtype=float)
    events = events if events else ()
    if t1 - t0 <= 4 * np.spacing(max(abs(t0), abs(t1))):
        # closer than CVODE accepts (CV_TOO_CLOSE): nothing moves in a few float spacings
        t, y = np.array([t0, t1]), np.stack([y0, y0], axis=1)
        empty = [np.zeros(0) for _ in events], [np.zeros((0, y0.size)) for _ in events]
        return CVODESegment(t, y, SavedStates(t, y), *empty, 0, "The segment is a few float spacings.", 0, 0)
    solver = CVODE(_rhs(fun), **_cvode_options(y0.size, t0, t1, events, options))
    tspan = [t0, t1]  # two times: output at every internal step (CV_ONE_STEP)
    if save is not None:
        save = np.asarray(save, dtype=float)
        tspan = [t0, *save[(save > t0) & (save < t1)], t1]  # more: CV_NORMAL at each
    with _SundialsMessages() as printed:
        out = solver.solve(tspan, y0)
    return _segment(out, len(events), t1, printed.last)


def _rhs(fun):
    def rhsfn(t, y, yp):
        # a copy: y is CVODE's own vector, which it overwrites in place
        yp[:] = fun(t, np.array(y))

    return rhsfn


def _cvode_options(m: int, t0: float, t1: float, events: list, options: dict) -> dict:
    # the tolerances divided by √m: CVODE's weighted RMS test then implies the weighted max-norm
    # bound of scipy's solvers, entry by entry (module docstring, "Tolerances")
    scale = 1.0 / math.sqrt(m)
    atol = scale * np.broadcast_to(np.asarray(options["atol"], dtype=float), (m,))
    max_step = float(options.get("max_step", np.inf))
    out = dict(
        method="BDF",
        rtol=scale * float(options["rtol"]),
        atol=atol,
        max_step=max_step,  # inf: no limit (CVODE stores 1/hmax)
        linsolver="dense",
        max_num_steps=_MAX_NUM_STEPS,
        # as scipy's solvers: a step below ten float spacings of the time fails (CV_ERR_FAILURE)
        min_step=10 * float(np.spacing(max(abs(t0), abs(t1), 1.0))),
    )
    jac = options.get("jac")
    if jac is not None:

        def jacfn(t, y, yp, JJ):
            JJ[:, :] = jac(t, np.array(y))

        out["jacfn"] = jacfn
    if events:
        values = getattr(events, "values", None)
        if values is not None:

            def eventsfn(t, y, g):
                g[:] = values(t, np.array(y))

        else:

            def eventsfn(t, y, g):
                y = np.array(y)
                for i, e in enumerate(events):
                    g[i] = e(t, y)

        eventsfn.terminal = [True] * len(events)
        eventsfn.direction = [int(np.sign(getattr(e, "direction", 0))) for e in events]
        out["eventsfn"] = eventsfn
        out["num_events"] = len(events)
    return out


def _segment(out, n_events: int, t1: float, detail: str) -> CVODESegment:
    """The CVODESegment of a finished ``solver.solve`` (`out`: its result)."""
    t, y = np.array(out.t, dtype=float), np.array(out.y, dtype=float).T
    status, message = 0, "The solver successfully reached the end of the integration interval."
    t_events = [np.zeros(0) for _ in range(n_events)]
    y_events = [np.zeros((0, y.shape[0])) for _ in range(n_events)]
    if out.status < 0:
        status = -1
        message = CVODE_FLAGS.get(out.status, f"CVODE flag {out.status}: {out.message}")
        if detail:
            message = f"{message}; SUNDIALS: {detail.rstrip('.')}"
    elif out.status == _ROOT:  # the root is the last output
        status, message = 1, "A termination event occurred."
        for i in np.flatnonzero(np.atleast_2d(out.i_events)[-1]):
            t_events[i] = t[-1:].copy()
            y_events[i] = y[:, -1][None, :].copy()
    else:  # CVODE stops at tstop itself; make the end exactly the segment's end
        t[-1] = t1
    return CVODESegment(
        t, y, SavedStates(t, y), t_events, y_events, status, message, int(out.nfev), int(out.njev)
    )


@final
class _SundialsMessages:
    """Capture stdout during a solve: scikit-sundae prints SUNDIALS' error messages there.

    :attr:`last` is the last SUNDIALS message (empty if none); any other output is passed on to
    the real stdout on exit.
    """

    def __init__(self):
        self.last = ""
        self._buffer = io.StringIO()
        self._redirect = contextlib.redirect_stdout(self._buffer)

    def __enter__(self):
        self._redirect.__enter__()
        return self

    def __exit__(self, *exc):
        self._redirect.__exit__(*exc)
        rest = []
        for line in self._buffer.getvalue().splitlines():
            match = _SUNDIALS_LINE.match(line.strip())
            if match:
                self.last = match.group(3)
            elif line:
                rest.append(line)
        if rest:
            sys.stdout.write("\n".join(rest) + "\n")
        return False
