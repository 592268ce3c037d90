"""The process's start on the :func:`time.perf_counter` clock (for the ``timing`` of a run).

On Linux the start is read from ``/proc/self/stat`` (field 22, ``starttime``: clock ticks after
boot, 10 ms resolution with the usual 100 ticks a second) against the boot-time clock; elsewhere,
or when that fails, it falls back to the moment ``import phmassage`` began (this module is the
package's first import), which leaves the interpreter's own start-up out.
"""

from __future__ import annotations

import os
import time

__all__ = ["PACKAGE_IMPORT_STARTED", "process_start", "claim_process_start"]

#: perf_counter reading when ``import phmassage`` began (the fallback of :func:`process_start`)
PACKAGE_IMPORT_STARTED = time.perf_counter()

_claimed = [False]  # whether the process's start-up was claimed by a run (claim_process_start)


def _linux_process_age() -> float | None:
    """Seconds since this process started, from ``/proc/self/stat``; None where unavailable."""
    try:
        with open("/proc/self/stat", "rb") as f:
            stat = f.read().decode()
        # the command name (field 2) is in parentheses and may hold spaces: split after it
        fields = stat[stat.rindex(")") + 2 :].split()
        start_ticks = int(fields[19])  # field 22 of the whole line
        ticks = os.sysconf("SC_CLK_TCK")
        now = time.clock_gettime(time.CLOCK_BOOTTIME)
    except (OSError, ValueError, IndexError, AttributeError):
        return None
    age = now - start_ticks / ticks
    return age if age >= 0.0 else None


def process_start() -> float:
    """The process's start as a :func:`time.perf_counter` reading (module docstring)."""
    age = _linux_process_age()
    now = time.perf_counter()
    if age is None:
        return PACKAGE_IMPORT_STARTED
    return min(now - age, PACKAGE_IMPORT_STARTED)


def claim_process_start() -> float | None:
    """:func:`process_start` the first time it is called in a process, None afterwards.

    The first run of a process (``phmassage run``) counts its time from the process start and
    carries the imports; the later runs of the same process (``run --all``) count from their own
    start.
    """
    if _claimed[0]:
        return None
    _claimed[0] = True
    return process_start()
