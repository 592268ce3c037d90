"""Print (or compare) the report figures of every task × scenario × controller variant.

    python benchmarks/report_figures.py --out figures.json          # record
    python benchmarks/report_figures.py --compare figures.json      # max relative change per figure

The figures are those a refactoring must keep: peak and mean normal force, energy dissipated,
contact fraction, and the ledger residual relative to the dissipated energy.
"""

from __future__ import annotations

import argparse
import json
import time

from phmassage.tasks.report import analyze
from phmassage.tasks.run import simulate_scenario
from phmassage.tasks.scenarios import build_scenario

KEYS = ("peak_normal_force_N", "mean_normal_force_N", "energy_dissipated_J", "contact_fraction")


def figures(duration: float | None) -> dict:
    out = {}
    for controller in ("A", "B", "C", "cartesian"):
        for scenario in ("lying", "sitting"):
            for task in ("pressing", "kneading", "plucking"):
                t0 = time.perf_counter()
                sc = build_scenario(scenario, task, controller=controller, duration=duration)
                res = simulate_scenario(sc)
                m = analyze(sc, res).metrics
                row = {k: m[k] for k in KEYS}
                row["ledger_residual_rel"] = m["ledger_residual_rel"]
                row["wall_s"] = time.perf_counter() - t0
                key = f"{task}/{scenario}/{controller}"
                out[key] = row
                print(key, " ".join(f"{k}={v:.12g}" for k, v in row.items()), flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out")
    ap.add_argument("--compare")
    ap.add_argument("--duration", type=float, default=None)
    a = ap.parse_args()
    now = figures(a.duration)
    if a.out:
        with open(a.out, "w") as fh:
            json.dump(now, fh, indent=1)
    if a.compare:
        with open(a.compare) as fh:
            before = json.load(fh)
        worst = 0.0
        for key, row in now.items():
            for k in KEYS:
                b, n = before[key][k], row[k]
                rel = abs(n - b) / max(abs(b), 1e-300)
                worst = max(worst, rel)
                print(f"{key:28s} {k:22s} before {b:.12g} after {n:.12g} rel {rel:.2e}")
        print(f"worst relative change: {worst:.3e}")


if __name__ == "__main__":
    main()
