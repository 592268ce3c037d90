"""Start-up of ``phmassage run``: the ``timing`` object of report.json, and the import profile.

Runs the default command (``phmassage run``: 10 s of pressing, lying, controller A, with its
figures) `--runs` times in fresh subprocesses after one warm-up run (warm caches: bytecode,
numba's cache, the file system), prints each run's ``timing`` (report.json; docs/howto.md,
"Timing of a run"), the wall time of the subprocess as measured outside it, the medians and
the ratio ``total_s / simulate_s`` (issue 16 asks ≤ 2.5 once the compiled kernels land), then
the top entries of ``python -X importtime`` for the run machinery's imports (``import
phmassage.cli, phmassage.tasks.run``): by cumulative time the packages phmassage imports, by
self time the modules.

"Warm cache" includes the bytecode: the subprocesses run without ``PYTHONDONTWRITEBYTECODE``
(an environment that sets it recompiles every phmassage module at every start, about 0.2 s),
so the warm-up run writes the ``__pycache__`` files an installed package has.

Usage::

    .venv/bin/python benchmarks/bench_startup.py [--runs 3] [--top 12] [-- extra run arguments]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

KEYS = ("import_s", "build_s", "simulate_s", "analyze_s", "plots_s", "total_s")
#: the subprocesses' environment: bytecode written and read, as for an installed package
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def _one_run(folder: Path, extra: list[str]) -> dict:
    cmd = [sys.executable, "-m", "phmassage.cli", "run", "--out", str(folder), *extra]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, text=True, env=ENV)
    wall = time.perf_counter() - t0
    timing = json.loads((folder / "report.json").read_text())["timing"]
    return {**timing, "process_wall_s": wall}


def _import_profile(top: int) -> tuple[list, list]:
    """(cumulative µs, module) of the first-level imports of phmassage modules that are not
    phmassage, and (self µs, module) of every module; the largest `top` of each."""
    code = "import phmassage.cli, phmassage.tasks.run"
    cmd = [sys.executable, "-X", "importtime", "-c", code]
    p = subprocess.run(cmd, capture_output=True, text=True, env=ENV)
    rows = []
    for line in p.stderr.splitlines():
        m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|( *)(\S+)", line)
        if m:
            rows.append((int(m[1]), int(m[2]), len(m[3]), m[4]))
    # a module's children are printed before it, one level deeper: walk back from each parent
    external = {}
    for i, (_, _, depth, name) in enumerate(rows):
        if not name.startswith("phmassage"):
            continue
        j = i - 1
        while j >= 0 and rows[j][2] > depth:
            if rows[j][2] == depth + 2 and not rows[j][3].startswith("phmassage"):
                external[rows[j][3]] = rows[j][1]
            j -= 1
    by_cumulative = sorted(((us, name) for name, us in external.items()), reverse=True)[:top]
    by_self = sorted(((s, name) for s, _, _, name in rows), reverse=True)[:top]
    own = sum(s for s, _, _, name in rows if name.startswith("phmassage"))
    total = sum(s for s, *_ in rows)
    by_self.insert(0, (own, f"(all phmassage modules, of {total / 1e3:.0f} ms in all)"))
    return by_cumulative, by_self


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="timed runs after one warm-up")
    ap.add_argument("--top", type=int, default=12, help="entries of the import profile")
    ap.add_argument("extra", nargs="*", help="further `phmassage run` arguments (after --)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench-startup-") as tmp:
        _one_run(Path(tmp) / "warm-up", args.extra)
        runs = [_one_run(Path(tmp) / f"run{i}", args.extra) for i in range(args.runs)]
    print("phmassage run " + " ".join(args.extra) + f" ({args.runs} runs after a warm-up), seconds:")
    print("  " + " ".join(f"{k:>10s}" for k in (*KEYS, "process_wall_s")))
    for r in runs:
        print("  " + " ".join(f"{r[k]:10.3f}" for k in (*KEYS, "process_wall_s")))
    median = {k: statistics.median(r[k] for r in runs) for k in (*KEYS, "process_wall_s")}
    print("  " + " ".join(f"{median[k]:10.3f}" for k in (*KEYS, "process_wall_s")) + "   (median)")
    ratio = median["total_s"] / median["simulate_s"]
    print(f"total_s / simulate_s = {ratio:.2f} (median run; issue 16 asks <= 2.5)")
    by_cumulative, by_self = _import_profile(args.top)
    print("imports of the run machinery (python -X importtime), packages phmassage imports, cumulative ms:")
    for us, name in by_cumulative:
        print(f"  {us / 1e3:8.1f}  {name}")
    print("modules by self time, ms:")
    for us, name in by_self:
        print(f"  {us / 1e3:8.1f}  {name}")
    print(json.dumps({"median": median, "total_over_simulate": ratio}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
