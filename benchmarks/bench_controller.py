"""Per-call cost of the impedance controller on the states of a run (replayed), per variant.

    python benchmarks/bench_controller.py                 # A, B, C, cartesian and A with a tank
    python benchmarks/bench_controller.py --kernels python

A 10-s pressing run of each variant records the controller's evaluation points (state, time,
joint state; a right-hand-side point or a save point's storage) in the order the run made them;
they are then replayed (the solver reset, so it sees the same sequence of problems) through the
controller's public hot-path methods, each point with a fresh cache as the network gives it:
``outputs`` + ``state_derivative_and_powers`` at a right-hand-side point, ``hamiltonian`` at a save
point.  Printed: µs per point of each kind (per point the fastest of `--repeat` replays, the noise of a shared
machine filtered).  For an A/B comparison with another tree, record once and replay the same points
there: ``--points DIR`` saves each case's points to ``DIR/<case>.pkl`` when missing and replays
them when present (then nothing is simulated, so a tree from before the component contract,
whose controller has no ``terms``, replays them too), e.g.::

    PYTHONPATH=src python benchmarks/bench_controller.py --points /tmp/pts
    PYTHONPATH=/other/src python benchmarks/bench_controller.py --points /tmp/pts
"""

from __future__ import annotations

import argparse
import os
import pathlib
import pickle
import time

import numpy as np

from phmassage.components.controller import ImpedanceController
from phmassage.system import Context
from phmassage.tasks.run import simulate_scenario
from phmassage.tasks.scenarios import build_scenario

CASES = {
    "A": ("A", ()),
    "B": ("B", ()),
    "C": ("C", ()),
    "cartesian": ("cartesian", ()),
    "A+tank": ("A", (("tank.enabled", True),)),
}


def record(variant: str, overrides, duration: float):
    """The scenario and its controller's evaluation points: (kind, x, t, joint_state)."""
    points = []
    orig_terms = ImpedanceController.terms
    orig_h = ImpedanceController.hamiltonian
    in_storage = [False]

    def point(kind, x, ctx):
        points.append(
            (kind, np.array(x, dtype=float), ctx.t, np.array(ctx.signals["joint_state"], dtype=float))
        )

    def terms(self, x, ctx):
        if not in_storage[0] and (ctx.cache is None or "terms" not in ctx.cache):
            point("rhs", x, ctx)
        return orig_terms(self, x, ctx)

    def hamiltonian(self, x, ctx=None):
        if ctx.cache is None or "terms" not in ctx.cache:
            point("storage", x, ctx)
        in_storage[0] = True
        try:
            return orig_h(self, x, ctx)
        finally:
            in_storage[0] = False

    ImpedanceController.terms, ImpedanceController.hamiltonian = terms, hamiltonian
    try:
        sc = build_scenario("lying", "pressing", controller=variant, overrides=overrides, duration=duration)
        simulate_scenario(sc)
    finally:
        ImpedanceController.terms, ImpedanceController.hamiltonian = orig_terms, orig_h
    return sc, points


def _reset(ctrl) -> None:
    """Forget the solver's workspace (a tree before the component contract: the controller's memos)."""
    if hasattr(ctrl, "solver"):
        ctrl.solver.reset()
        return
    ctrl._memo = ctrl._ref_memo = ctrl._kq_memo = None
    for name in ("_last", "_chord", "_warm"):
        getattr(ctrl, name).clear()


_HAS_CACHE = "cache" in getattr(Context, "__dataclass_fields__", {})


def replay(ctrl, points) -> np.ndarray:
    """Seconds spent at each point, one pass over `points` from a reset solver."""
    _reset(ctrl)
    spent = np.empty(len(points))
    clock = time.perf_counter
    for i, (kind, x, t, js) in enumerate(points):
        ctx = Context(t, 0, {"joint_state": js}, {}) if _HAS_CACHE else Context(t, 0, {"joint_state": js})
        if kind == "rhs":
            t0 = clock()
            ctrl.outputs(x, None, ctx)
            ctrl.state_derivative_and_powers(x, None, ctx)
        else:
            t0 = clock()
            ctrl.hamiltonian(x, ctx)
        spent[i] = clock() - t0
    return spent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument(
        "--kernels", default="auto", help="auto, numba or python (ignored by a tree without kernels)"
    )
    ap.add_argument("--points", default=None, help="directory of recorded points (saved when missing)")
    a = ap.parse_args()
    for case in a.cases.split(","):
        variant, overrides = CASES[case]
        saved = pathlib.Path(a.points, f"{case}.pkl") if a.points else None
        if saved is not None and saved.exists():
            sc = build_scenario(
                "lying", "pressing", controller=variant, overrides=overrides, duration=a.duration
            )
            points = pickle.loads(saved.read_bytes())
        else:
            sc, points = record(variant, overrides, a.duration)
            if saved is not None:
                saved.parent.mkdir(parents=True, exist_ok=True)
                saved.write_bytes(pickle.dumps(points))
        ctrl = sc.network.components["controller"]
        kind = "-"
        if hasattr(ctrl, "bind_kernels"):
            from phmassage.kernels import resolve_kind

            kind = resolve_kind(a.kernels)
            ctrl.bind_kernels(kind)
        replay(ctrl, points)  # warm-up (compiles)
        # per point the fastest of the replays: what the call costs without the other processes
        # of a shared machine
        best = np.min([replay(ctrl, points) for _ in range(a.repeat)], axis=0)
        kinds = np.array([p[0] for p in points])
        n = {k: int(np.sum(kinds == k)) for k in ("rhs", "storage")}
        us = {k: 1e6 * float(best[kinds == k].sum()) / max(n[k], 1) for k in n}
        tree = os.environ.get("PYTHONPATH", "")
        print(
            f"{case:10s} kernels={kind:6s} rhs_points={n['rhs']:5d} rhs_us={us['rhs']:7.2f} "
            f"storage_points={n['storage']:5d} storage_us={us['storage']:7.2f}  [{tree}]",
            flush=True,
        )


if __name__ == "__main__":
    main()
