"""Cost of the arm's and the contact interface's hot-path calls, python vs numba kernels (µs per call).

Simulates the default pressing scenario for `--duration` s, then replays, at its save points,
what the network asks of the two components at one point, each time with a fresh evaluation
cache: the arm's ``signals`` + ``outputs`` + ``state_derivative_and_powers`` (``arm_rhs_us``) and
``hamiltonian`` (``arm_storage_us``); the contact interface's ``outputs`` +
``state_derivative_and_powers`` at the points in contact (``contact_rhs_us``), ``hamiltonian``
(``contact_storage_us``) and ``switching_function`` (``contact_switching_us``).  The kinds are
bound in turn (``bind_kernels``) and interleaved pass by pass in one process (a tree whose
components have no ``bind_kernels`` is measured as it is, row ``unbound``: run it with that
tree's ``PYTHONPATH`` to compare versions); each figure is the
fastest of `--repeat` passes in CPU time of the process (``time.process_time``: steadier than
wall time on a shared machine); ``ratio`` is numba over python.  Prints one JSON line.

Usage::

    .venv/bin/python benchmarks/bench_component_kernels.py [--duration 3] [--repeat 7]
"""

from __future__ import annotations

import argparse
import json
import time


def _calls(net, result):
    """Per save point, the calls of the arm and the interface (closures over the point)."""
    import numpy as np

    from phmassage.system import make_context

    arm, ci = net.components["arm"], net.components["contact"]
    parts = {
        n: [result.state(f"{n}.{e}") for e, _ in net.components[n].state_layout] for n in ("arm", "contact")
    }
    rhs_arm, h_arm, rhs_ci, h_ci, sw_ci = [], [], [], [], []
    for i in range(len(result.t)):
        t, x, mode = result.t[i], result.x[i], tuple(np.atleast_1d(result.mode[i]))
        ev = net.evaluate(t, x, mode)
        xa = np.concatenate([p[i] for p in parts["arm"]])
        xc = np.concatenate([p[i] for p in parts["contact"]])
        ua = np.concatenate([ev.inputs["arm.motor"], ev.inputs["arm.tool"]])
        uc = np.concatenate([ev.inputs["contact.head"], ev.inputs["contact.hum"]])
        sig = {k: ev.signals[f"{src}.{k}"] for k, src in (("head_pose", "arm"), ("surface_pose", "human"))}
        cmode = mode[net.switched_components.index("contact")]

        def arm_rhs(xa=xa, ua=ua, t=t):
            ctx = make_context(t, 0, {}, {})
            arm.signals(xa, ctx)
            arm.outputs(xa, None, ctx)
            arm.state_derivative_and_powers(xa, ua, ctx)

        rhs_arm.append(arm_rhs)
        h_arm.append(lambda xa=xa, t=t: arm.hamiltonian(xa, make_context(t, 0, {}, {})))
        if cmode == 1:

            def ci_rhs(xc=xc, uc=uc, t=t, sig=sig):
                ctx = make_context(t, 1, sig, {})
                ci.outputs(xc, uc, ctx)
                ci.state_derivative_and_powers(xc, uc, ctx)

            rhs_ci.append(ci_rhs)
        h_ci.append(lambda xc=xc, t=t, m=cmode, s=sig: ci.hamiltonian(xc, make_context(t, m, s, {})))
        sw_ci.append(lambda xc=xc, t=t, m=cmode, s=sig: ci.switching_function(xc, make_context(t, m, s, {})))
    return {
        "arm_rhs_us": rhs_arm,
        "arm_storage_us": h_arm,
        "contact_rhs_us": rhs_ci,
        "contact_storage_us": h_ci,
        "contact_switching_us": sw_ci,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=3.0, help="simulated time, s")
    ap.add_argument("--repeat", type=int, default=7, help="passes per kind; the fastest is reported")
    args = ap.parse_args(argv)
    from phmassage.kernels import numba_available
    from phmassage.tasks.run import simulate_scenario
    from phmassage.tasks.scenarios import build_scenario

    scenario = build_scenario("lying", "pressing", duration=args.duration)
    net = scenario.network
    result = simulate_scenario(scenario)
    calls = _calls(net, result)
    bound = [net.components["arm"], net.components["contact"]]
    kinds = ("python", "numba") if numba_available() else ("python",)
    if not all(hasattr(comp, "bind_kernels") for comp in bound):  # an older tree: as it is
        kinds, bound = ("unbound",), []
    best = {k: {name: float("inf") for name in calls} for k in kinds}
    for kind in kinds:  # warm up (the first numba call compiles or loads the cache)
        for comp in bound:
            comp.bind_kernels(kind)
        for fns in calls.values():
            fns[0]()
    for _ in range(args.repeat):
        for kind in kinds:
            for comp in bound:
                comp.bind_kernels(kind)
            for name, fns in calls.items():
                t0 = time.process_time()
                for fn in fns:
                    fn()
                best[kind][name] = min(best[kind][name], (time.process_time() - t0) / max(len(fns), 1))
    for comp in bound:
        comp.bind_kernels(net.kernels)
    out = {k: {name: round(1e6 * v, 2) for name, v in row.items()} for k, row in best.items()}
    if "numba" in out:
        out["ratio"] = {name: round(out["numba"][name] / out["python"][name], 3) for name in calls}
    out["points"] = {name: len(fns) for name, fns in calls.items()}
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
