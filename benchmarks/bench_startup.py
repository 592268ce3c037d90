"""Start-up of ``phmassage run``: the ``timing`` object of report.json, and the import profile.

Runs the default command (``phmassage run``: 10 s of pressing, lying, controller A, with its
figures) `--runs` times in fresh subprocesses after one warm-up run (warm caches: bytecode,
numba's cache, the file system), prints each run's ``timing`` (report.json; docs/howto.md,
"Timing of a run"), the wall time of the subprocess as measured outside it, the medians and
the ratio ``total_s / simulate_s`` (issue 16 asks ≤ 2.5 once the compiled kernels land), then
the top entries of ``python -X importtime`` for the run machinery's imports (``import
phmassage.cli, phmassage.tasks.run``): by cumulative time the packages phmassage imports, by
self time the modules.

With ``--against SRC`` (another source tree, e.g. ``/work/main/src``) the runs of that tree
are interleaved with this one's (this, other, other, this, ...), in the same sitting, and both
tables and ratios are printed: on a shared machine the load drifts, and only runs made side by
side compare. The figures of a run are drawn by a helper process that imports matplotlib while
the run builds and simulates (``phmassage.plotting.FigureProcess``), so the run's ``plots_s`` is
the wait for it; an idle second core is what makes that overlap pay.

"Warm cache" includes the bytecode: the subprocesses run without ``PYTHONDONTWRITEBYTECODE``
(an environment that sets it recompiles every phmassage module at every start, about 0.2 s),
so the warm-up run writes the ``__pycache__`` files an installed package has.

Usage::

    .venv/bin/python benchmarks/bench_startup.py [--runs 3] [--top 12] [--against SRC] [-- run arguments]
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


def _env(src: str | None) -> dict:
    """The subprocesses' environment; with `src`, that tree's phmassage first on the path."""
    if src is None:
        return ENV
    return {**ENV, "PYTHONPATH": os.pathsep.join(filter(None, (src, ENV.get("PYTHONPATH"))))}


def _one_run(folder: Path, extra: list[str], src: str | None = None) -> dict:
    cmd = [sys.executable, "-m", "phmassage.cli", "run", "--out", str(folder), *extra]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, text=True, env=_env(src))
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
    ap.add_argument("--against", metavar="SRC", help="another source tree, run interleaved with this one")
    ap.add_argument("extra", nargs="*", help="further `phmassage run` arguments (after --)")
    args = ap.parse_args(argv)
    trees = {"this tree": None} | ({f"against {args.against}": args.against} if args.against else {})
    runs = {name: [] for name in trees}
    with tempfile.TemporaryDirectory(prefix="bench-startup-") as tmp:
        for k, src in enumerate(trees.values()):
            _one_run(Path(tmp) / f"warm-up{k}", args.extra, src)
        for i in range(args.runs):
            order = list(trees.items()) if i % 2 == 0 else list(trees.items())[::-1]
            for k, (name, src) in enumerate(order):
                runs[name].append(_one_run(Path(tmp) / f"run{i}-{k}", args.extra, src))
    summary = {}
    for name, rows in runs.items():
        print(f"phmassage run {' '.join(args.extra)} ({name}: {args.runs} runs after a warm-up), seconds:")
        summary[name] = _table(rows)
    median, ratio = summary["this tree"]
    by_cumulative, by_self = _import_profile(args.top)
    print("imports of the run machinery (python -X importtime), packages phmassage imports, cumulative ms:")
    for us, name in by_cumulative:
        print(f"  {us / 1e3:8.1f}  {name}")
    print("modules by self time, ms:")
    for us, name in by_self:
        print(f"  {us / 1e3:8.1f}  {name}")
    out = {"median": median, "total_over_simulate": ratio}
    if args.against:
        out["against"] = dict(
            zip(("median", "total_over_simulate"), summary[f"against {args.against}"], strict=True)
        )
    print(json.dumps(out))
    return 0


def _table(rows: list[dict]) -> tuple[dict, float]:
    """Print the runs' timings, their medians and the ratio; return (medians, ratio)."""
    print("  " + " ".join(f"{k:>10s}" for k in (*KEYS, "process_wall_s")))
    for r in rows:
        print("  " + " ".join(f"{r[k]:10.3f}" for k in (*KEYS, "process_wall_s")))
    median = {k: statistics.median(r[k] for r in rows) for k in (*KEYS, "process_wall_s")}
    print("  " + " ".join(f"{median[k]:10.3f}" for k in (*KEYS, "process_wall_s")) + "   (median)")
    ratio = median["total_s"] / median["simulate_s"]
    runs_ratio = statistics.median(r["total_s"] / r["simulate_s"] for r in rows)
    print(
        f"total_s / simulate_s = {ratio:.2f} (of the medians; median of the runs' ratios {runs_ratio:.2f}; "
        "issue 16 asks <= 2.5)"
    )
    return median, ratio


if __name__ == "__main__":
    sys.exit(main())
