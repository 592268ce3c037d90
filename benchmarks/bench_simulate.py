"""Benchmark simulate() on the default pressing scenario, one JSON line per solver.

Scenario: ``phmassage.tasks.scenarios.build_scenario("lying", "pressing", controller="A")`` (bundled
4-DOF arm, lying human, Hunt–Crossley contact with friction, impedance controller variant A), 10 s,
with the scenario's own rtol, atol and max_step.  If a piece is missing the script prints one JSON
line ``{"missing": ...}`` and exits 0.

Each row runs twice on fresh scenarios with the same settings: ``wall_s``, ``wall_over_sim`` and
``cpu_over_sim`` come from a run of the network itself (no timer anywhere: what a user's run
costs), every other key from the second run through a timing proxy (per-call timers and the
Pinocchio recording below add their own cost to that run, not to the wall figures).

Keys: ``solver``, ``wall_s`` (s), ``sim_s`` (simulated s), ``wall_over_sim``, ``cpu_over_sim``
(process CPU time over simulated time: equal to ``wall_over_sim`` on an idle machine, smaller
when other processes compete; a VM whose own speed drifts moves both), ``rhs_calls``,
``rhs_us`` (µs inside the network's RHS per call during the run), ``pinocchio_us_per_rhs`` (µs of
the Pinocchio calls one RHS makes, in the same run: one RHS in ten has its Pinocchio calls
recorded, which are replayed alone and timed after the run, so no wrapper inflates either
side), ``rhs_over_pinocchio`` (their ratio), and the same timed in place instead
(``pinocchio_us_per_rhs_in_situ``, ``rhs_over_pinocchio_in_situ``: another RHS in ten with each
Pinocchio call timed where it runs, the timer's overhead — calibrated on a no-op — subtracted;
replayed calls run with warm caches, so the replay gives the smaller Pinocchio time and the
larger, conservative ratio),
``ledger_residual_rel``, plus ``jacobian`` (``network``: the composed
closed-form Jacobian, ``fd``: whole-network differences, ``solver``: the solver's own),
``jac_calls``, ``jac_us`` (µs per network Jacobian), ``nfev``, ``njev``, ``nlu``, ``events`` and
``status``.  Timings are printed, never asserted.

Usage::

    .venv/bin/python benchmarks/bench_simulate.py [--duration 10] [--solvers LSODA,RK45,...]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

#: The rows printed by default: the scenario's own settings (compiled kernels, per-mode plans,
#: the lean driver), the same on SUNDIALS CVODE, and today's path before issue 16 (plain-Python
#: kernels, the generic network evaluation, scipy's solve_ivp driver, LSODA).
DEFAULT_SOLVERS = ("default", "CVODE", "python-lsoda")
#: Other rows by name: a scipy method, with '+fd' / '+solver' for the Jacobian source.
OTHER_SOLVERS = ("LSODA", "BDF", "Radau", "RK45", "DOP853", "LSODA+fd", "BDF+fd", "LSODA+solver")
_PIN_NAMES = (
    "crba",
    "computeCoriolisMatrix",
    "computeGeneralizedGravity",
    "computeGeneralizedGravityDerivatives",
    "computePotentialEnergy",
    "getFrameJacobian",
    "computeFrameJacobian",
    "updateFramePlacement",
    "forwardKinematics",
    "computeJointJacobians",
    "aba",
    "rnea",
)


# module-level aliases of Pinocchio functions in components/arm.py (its hot path)
_ARM_ALIASES = (
    "_crba",
    "_chol_decompose",
    "_chol_solve",
    "_coriolis",
    "_gravity",
    "_frame_jacobian",
    "_frame_placement",
    "_potential",
    "_forward_kinematics",
)

#: One right-hand side in this many is recorded for the Pinocchio share (see _TimedNetwork).
SAMPLE_EVERY = 10


class _Clock:
    """Accumulates the time spent in wrapped calls (and counts them)."""

    def __init__(self):
        self.total = 0.0
        self.calls = 0

    def wrap(self, fn):
        clock = self
        perf = time.perf_counter

        def timed(*args, **kwargs):
            t0 = perf()
            try:
                return fn(*args, **kwargs)
            finally:
                clock.total += perf() - t0
                clock.calls += 1

        timed.__wrapped__ = fn
        return timed


def _wrap_pinocchio(make_wrapper):
    """Replace the Pinocchio entry points (module functions and the arm's aliases) by
    ``make_wrapper(fn)``; returns the function that restores them."""
    import pinocchio as pin

    import phmassage.components.arm as arm_module

    originals = {}
    targets = [(pin, n) for n in _PIN_NAMES] + [(arm_module, n) for n in _ARM_ALIASES]
    targets += [(pin.cholesky, n) for n in ("decompose", "solve", "computeMinv")]
    for target, name in targets:
        if hasattr(target, name):
            originals[(target, name)] = getattr(target, name)
            setattr(target, name, make_wrapper(getattr(target, name)))

    def restore():
        for (target, name), fn in originals.items():
            setattr(target, name, fn)

    return restore


def _record_pinocchio(log):
    """Append ``(function, arguments)`` (arrays copied) of every Pinocchio call to `log`."""
    import numpy as np

    def recording(fn):
        def rec(*args):
            log.append((fn, tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args)))
            return fn(*args)

        return rec

    return _wrap_pinocchio(recording)


def _time_pinocchio(clock):
    """Time every Pinocchio call in place (``clock.total`` s over ``clock.calls`` calls)."""
    return _wrap_pinocchio(clock.wrap)


def _timer_overhead() -> float:
    """Seconds a `_Clock` wrapper adds to the interval it measures (a no-op call, median of 21)."""
    clock = _Clock()
    noop = clock.wrap(lambda *a: None)
    runs = []
    for _ in range(21):
        clock.total, clock.calls = 0.0, 0
        for _ in range(2000):
            noop(0)
        runs.append(clock.total / clock.calls)
    runs.sort()
    return runs[10]


class _TimedNetwork:
    """A proxy of a Network whose ``rhs_and_powers_stacked`` (simulate's right-hand side) and
    Jacobians are timed (one wrapper each).

    One right-hand side in ``SAMPLE_EVERY`` is *recorded* instead of timed: the Pinocchio entry
    points are wrapped for the duration of that call only, and the calls it makes (function and
    copied arguments) are kept, to be replayed alone after the run (:meth:`pinocchio_us`).
    Another one in ``SAMPLE_EVERY`` has its Pinocchio calls *timed in place* (each interval less
    the timer's own overhead, calibrated on a no-op: :meth:`pinocchio_us_in_situ`).  The other
    calls give ``rhs_us``; so neither side of a ratio carries a wrapper.
    """

    def __init__(self, network):
        self._network = network
        self._rhs = network.rhs_and_powers_stacked
        self.rhs_total, self.rhs_timed, self.calls = 0.0, 0, 0
        self.log, self.n_recorded = [], 0
        self.pin_clock, self.n_in_situ = _Clock(), 0
        self.jac_clock = _Clock()
        self.jacobian = self.jac_clock.wrap(network.jacobian)
        self.jacobian_and_powers = self.jac_clock.wrap(network.jacobian_and_powers)

    def rhs_and_powers_stacked(self, t, x, mode):
        self.calls += 1
        phase = self.calls % SAMPLE_EVERY
        if phase == 0:
            restore = _record_pinocchio(self.log)
            try:
                return self._rhs(t, x, mode)
            finally:
                restore()
                self.n_recorded += 1
        if phase == SAMPLE_EVERY // 2:
            restore = _time_pinocchio(self.pin_clock)
            try:
                return self._rhs(t, x, mode)
            finally:
                restore()
                self.n_in_situ += 1
        t0 = time.perf_counter()
        out = self._rhs(t, x, mode)
        self.rhs_total += time.perf_counter() - t0
        self.rhs_timed += 1
        return out

    def rhs_us(self) -> float:
        return 1e6 * self.rhs_total / max(self.rhs_timed, 1)

    def pinocchio_us(self) -> float:
        """µs of the recorded Pinocchio calls per recorded right-hand side, replayed alone."""
        if not self.n_recorded:
            return 0.0
        t0 = time.perf_counter()
        for fn, args in self.log:
            fn(*args)
        return 1e6 * (time.perf_counter() - t0) / self.n_recorded

    def pinocchio_us_in_situ(self) -> float:
        """µs of Pinocchio per in-place-timed right-hand side, the timer overhead subtracted."""
        if not self.n_in_situ:
            return 0.0
        clock = self.pin_clock
        return 1e6 * (clock.total - clock.calls * _timer_overhead()) / self.n_in_situ

    def __getattr__(self, name):
        return getattr(self._network, name)


def _missing(what, exc):
    print(json.dumps({"missing": what, "error": f"{type(exc).__name__}: {exc}"}))
    return 0


def _row_settings(spec: str, sim) -> dict:
    """How row `spec` runs: label, method, jacobian, kernels, plan, driver."""
    if spec == "default":  # the scenario's own settings: what `phmassage run` uses
        return dict(
            label=f"default ({sim.method})",
            method=sim.method,
            jacobian=sim.jacobian,
            kernels="auto",
            plan=True,
            driver=None,
        )
    if spec == "python-lsoda":  # today's path before issue 16
        return dict(
            label=spec, method="LSODA", jacobian="network", kernels="python", plan=False, driver="solve_ivp"
        )
    method, _, jac = spec.partition("+")
    jac = jac or ("network" if method in ("LSODA", "BDF", "Radau", "CVODE") else "")
    return dict(label=spec, method=method, jacobian=jac or None, kernels="auto", plan=True, driver=None)


def _run_row(row: dict, args, simulate, build_scenario, analyze):
    """One timed run of `row` on a fresh scenario; returns (line dict, normal force, wall)."""
    import inspect

    import numpy as np

    kw = {"kernels": row["kernels"]} if "kernels" in inspect.signature(build_scenario).parameters else {}
    # a fresh scenario per run, built with the row's kernel kind (simulate itself forgets the
    # warm starts of an earlier run: Network.reset_workspace)
    sc = build_scenario(args.scenario, args.task, controller=args.controller, duration=args.duration, **kw)
    sim = sc.sim
    extra = {}
    if row["driver"] is not None and "driver" in inspect.signature(simulate).parameters:
        extra["driver"] = row["driver"]

    def run(network, plan_of):
        if hasattr(plan_of, "plan"):
            plan_of.plan = row["plan"]
        return simulate(
            network,
            sc.t_span,
            sc.x0,
            mode0=plan_of.initial_mode(sc.x0, sc.t_span[0]),
            method=row["method"],
            rtol=sim.rtol,
            atol=sim.atol,
            max_step=sim.max_step,
            save_dt=sim.save_dt,
            jacobian=row["jacobian"],
            progress=False,
            throw=False,
            **extra,
        )

    # the wall and CPU times from a run of the network itself (no timer in any call), then the
    # per-call figures from a run of the same settings on a fresh scenario through _TimedNetwork
    t0 = time.perf_counter()
    c0 = time.process_time()
    run(sc.network, sc.network)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    sc = build_scenario(args.scenario, args.task, controller=args.controller, duration=args.duration, **kw)
    net = _TimedNetwork(sc.network)
    res = run(net, sc.network)
    sim_s = float(res.t[-1] - res.t[0])
    fn = np.asarray(analyze(sc, res).normal_force, dtype=float)
    rhs_us, pin_us, pin_situ = net.rhs_us(), net.pinocchio_us(), net.pinocchio_us_in_situ()
    jac_clock = net.jac_clock
    line = {
        "solver": row["label"],
        "kernels": getattr(sc.network, "kernels", "python"),
        "jacobian": row["jacobian"] or "-",
        "wall_s": round(wall, 4),
        "sim_s": round(sim_s, 4),
        "wall_over_sim": round(wall / sim_s, 5) if sim_s > 0 else None,
        "cpu_over_sim": round(cpu / sim_s, 5) if sim_s > 0 else None,
        "rhs_calls": res.stats.rhs_calls,
        "rhs_us": round(rhs_us, 2),
        "pinocchio_us_per_rhs": round(pin_us, 2),
        "rhs_over_pinocchio": round(rhs_us / pin_us, 2) if pin_us > 0 else None,
        "pinocchio_us_per_rhs_in_situ": round(pin_situ, 2),
        "rhs_over_pinocchio_in_situ": round(rhs_us / pin_situ, 2) if pin_situ > 0 else None,
        "ledger_residual_rel": float(f"{res.ledger.residual_rel:.3e}"),
        "jac_calls": res.stats.jac_calls,
        "jac_us": round(1e6 * jac_clock.total / jac_clock.calls, 1) if jac_clock.calls else None,
        "nfev": res.stats.nfev,
        "njev": res.stats.njev,
        "nlu": res.stats.nlu,
        "events": len(res.events),
        "status": res.status,
    }
    return line, fn, wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated time, s")
    ap.add_argument(
        "--solvers",
        default=",".join(DEFAULT_SOLVERS),
        help="comma-separated rows: 'default' (the scenario's own settings), 'CVODE', 'python-lsoda' "
        f"(today's path before issue 16), or one of {', '.join(OTHER_SOLVERS)} ('+fd' / '+solver' "
        "pick `jacobian`)",
    )
    ap.add_argument("--task", default="pressing")
    ap.add_argument("--scenario", default="lying")
    ap.add_argument("--controller", default="A")
    ap.add_argument(
        "--repeat", type=int, default=1, help="runs per row, rows interleaved; the fastest run is printed"
    )
    args = ap.parse_args(argv)
    try:
        from phmassage.simulate import simulate
        from phmassage.tasks.report import analyze
        from phmassage.tasks.scenarios import build_scenario
    except ImportError as exc:
        return _missing("phmassage.simulate / phmassage.tasks", exc)
    try:
        sim = build_scenario(args.scenario, args.task, controller=args.controller, duration=args.duration).sim
    except Exception as exc:  # a component not written yet, or a broken one
        return _missing("a component of the scenario", exc)
    rows = [_row_settings(spec, sim) for spec in args.solvers.split(",")]
    # warm-up (not timed): the first run of a process imports scipy.integrate (~0.4 s) and
    # compiles the plans' generated code; no row should carry that
    warm = build_scenario(
        args.scenario,
        args.task,
        controller=args.controller,
        duration=0.2,
        overrides=[("sim.allow_implausible", True)],  # a short run on purpose: no warning
    )
    mode0 = warm.network.initial_mode(warm.x0, warm.t_span[0])
    simulate(warm.network, warm.t_span, warm.x0, mode0=mode0, method=sim.method, progress=False, throw=False)
    best: dict[int, tuple] = {}
    for _ in range(max(1, args.repeat)):
        for k, row in enumerate(rows):
            try:
                out = _run_row(row, args, simulate, build_scenario, analyze)
            except Exception as exc:  # e.g. CVODE without scikit-sundae
                out = ({"solver": row["label"], "missing": f"{type(exc).__name__}: {exc}"}, None, None)
            if k not in best or (out[2] is not None and best[k][2] is not None and out[2] < best[k][2]):
                best[k] = out
    ref = next((best[k] for k, r in enumerate(rows) if r["label"] == "python-lsoda"), None)
    for k in range(len(rows)):
        line, fn, _ = best[k]
        if ref is not None and ref[1] is not None and fn is not None and "wall_over_sim" in line:
            rl = ref[0]
            line["wall_over_sim_over_python_lsoda"] = round(line["wall_over_sim"] / rl["wall_over_sim"], 4)
            line["rhs_us_over_python_lsoda"] = (
                round(line["rhs_us"] / rl["rhs_us"], 4) if rl["rhs_us"] else None
            )
            if fn.shape == ref[1].shape:
                peak = float(abs(ref[1]).max()) or 1.0
                line["normal_force_diff_rel"] = float(f"{float(abs(fn - ref[1]).max()) / peak:.3e}")
        line.update(task=args.task, scenario=args.scenario, controller=args.controller, repeat=args.repeat)
        print(json.dumps(line))
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
