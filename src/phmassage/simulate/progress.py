"""The optional progress bar of a run (tqdm, when installed), advanced by simulated time."""

from __future__ import annotations

import math
import sys
from typing import final

__all__ = ["Progress"]


@final
class Progress:
    """A tqdm bar over ``(t0, t1)`` s, updated at most 200 times; inert when disabled.

    ``next_t`` is the time after which the right-hand side should call :meth:`update` (``inf``
    when there is no bar, so the hot path pays one comparison).

    >>> bar = Progress(False, 0.0, 1.0)
    >>> bar.bar is None, bar.next_t
    (True, inf)
    """

    def __init__(self, enabled: bool, t0: float, t1: float):
        self.bar = None
        self.next_t = math.inf
        if not enabled:
            return
        try:
            from tqdm import tqdm
        except ImportError:  # pragma: no cover - tqdm is optional
            return
        self.t0, self.t1 = t0, t1
        self.done = t0
        self.step = (t1 - t0) / 200.0
        self.bar = tqdm(total=t1 - t0, unit="s", desc="simulate", delay=0.5, leave=False, file=sys.stderr)
        self.next_t = t0 + self.step

    @staticmethod
    def wanted(progress: bool | None) -> bool:
        """`progress`, or (None) whether stderr is a terminal."""
        return progress if progress is not None else bool(getattr(sys.stderr, "isatty", lambda: False)())

    def update(self, t: float) -> None:
        """Advance the bar to simulated time `t`, s."""
        if self.bar is None:
            return
        t = min(t, self.t1)
        if t > self.done:
            self.bar.update(t - self.done)
            self.done = t
        self.next_t = t + self.step

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
