"""The wall-clock ``timing`` of a run, as ``report.json`` records it (docs/howto.md, "Timing of a run").

Seconds on :func:`time.perf_counter`:

* ``import_s``: from the process start to the end of the imports of the run machinery
  (:mod:`phmassage.tasks.run` and what it loads: numpy, scipy's integrators, Pinocchio);
  0 for a run that is not the first of its process (it imported nothing);
* ``build_s``: the scenario build (configuration, the arm's initial and reference inverse
  kinematics, the network) and the check of the output folder;
* ``simulate_s``: :func:`~phmassage.tasks.run.simulate_scenario` (a compile of kernels on first
  use included);
* ``analyze_s``: :func:`~phmassage.tasks.report.analyze`;
* ``plots_s``: the figures: handing their data to the helper process that draws them
  (:class:`~phmassage.plotting.FigureProcess`, which imported matplotlib while the run built
  and simulated) and, after the data files are written, waiting for it; or drawing them in this
  process where it has imported matplotlib (0 with ``--no-plots``);
* ``total_s``: from the process start (the first run of a process) or from the run's own start
  (a later run: ``run --all``) to the moment ``report.json`` is written; it also holds the data
  files and what lies between the phases.

The process start is read from ``/proc/self/stat`` on Linux, else it is the start of ``import
phmassage`` (:mod:`phmassage._clock`).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import final

from .._clock import claim_process_start

__all__ = ["RunTiming", "RunClock", "TIMING_KEY"]

#: the key of the timing object in report.json
TIMING_KEY = "timing"


@final
@dataclass(frozen=True)
class RunTiming:
    """The ``timing`` object of a run's ``report.json`` (module docstring), seconds."""

    import_s: float
    build_s: float
    simulate_s: float
    analyze_s: float
    plots_s: float
    total_s: float

    def to_json(self) -> dict:
        return asdict(self)


@final
class RunClock:
    """Times the phases of one run: ``with clock.phase("build_s"): ...``, then :meth:`timing`.

    Made at the start of the run (:meth:`start`): the first run of a process starts at the
    process start and carries `imports_done − process start` as ``import_s``.
    """

    _PHASES = ("build_s", "simulate_s", "analyze_s", "plots_s")

    def __init__(self, origin: float, import_s: float):
        self.origin = origin
        self.import_s = import_s
        self.phases = dict.fromkeys(self._PHASES, 0.0)

    @classmethod
    def start(cls, imports_done: float) -> RunClock:
        """The clock of a run starting now; `imports_done` is the perf_counter reading at the end
        of the run machinery's imports."""
        now = time.perf_counter()
        process_start = claim_process_start()
        if process_start is None:
            return cls(now, 0.0)
        return cls(process_start, max(imports_done - process_start, 0.0))

    def phase(self, name: str) -> _Phase:
        """A context manager adding its wall time to the phase `name`."""
        return _Phase(self, name)

    def timing(self) -> RunTiming:
        """The timing so far, ``total_s`` up to now."""
        total = time.perf_counter() - self.origin
        return RunTiming(import_s=self.import_s, **self.phases, total_s=total)


@final
class _Phase:
    """The context manager of :meth:`RunClock.phase`."""

    def __init__(self, clock: RunClock, name: str):
        self._clock, self._name = clock, name

    def __enter__(self) -> _Phase:
        self._t0 = time.perf_counter()
        return self

    def __exit__(self, *exc) -> None:
        self._clock.phases[self._name] += time.perf_counter() - self._t0
