"""Benchmark simulate() on the default pressing scenario, one JSON line per solver.

Scenario: ``phmassage.tasks.scenarios.build_scenario("lying", "pressing", controller="A")`` (bundled
4-DOF arm, lying human, Hunt–Crossley contact with friction, impedance controller variant A), 10 s,
with the scenario's own rtol, atol and max_step.  If a piece is missing the script prints one JSON
line ``{"missing": ...}`` and exits 0.

Keys: ``solver``, ``wall_s`` (s), ``sim_s`` (simulated s), ``wall_over_sim``, ``rhs_calls``,
``rhs_us`` (µs inside the network's RHS per call), ``pinocchio_us_per_rhs`` (µs of Pinocchio calls
per RHS, timed in the same run by wrapping the Pinocchio functions the arm uses),
``rhs_over_pinocchio``, ``ledger_residual_rel``, plus ``jacobian`` (``network``: the composed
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

DEFAULT_SOLVERS = (
    "default",
    "LSODA",
    "BDF",
    "Radau",
    "RK45",
    "DOP853",
    "LSODA+fd",
    "BDF+fd",
    "LSODA+solver",
)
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
)


class _Clock:
    """Accumulates the time spent in wrapped calls while ``active`` (and counts them)."""

    def __init__(self, active=True):
        self.total = 0.0
        self.calls = 0
        self.active = active

    def wrap(self, fn):
        clock = self
        perf = time.perf_counter

        def timed(*args, **kwargs):
            if not clock.active:
                return fn(*args, **kwargs)
            t0 = perf()
            try:
                return fn(*args, **kwargs)
            finally:
                clock.total += perf() - t0
                clock.calls += 1

        timed.__wrapped__ = fn
        return timed


def _instrument_pinocchio(clock):
    """Wrap the Pinocchio entry points (module functions and the arm's aliases) with a clock."""
    import pinocchio as pin

    import phmassage.components.arm as arm_module

    originals = {}
    for name in _PIN_NAMES:
        if hasattr(pin, name):
            originals[("pin", name)] = getattr(pin, name)
            setattr(pin, name, clock.wrap(getattr(pin, name)))
    for name in ("decompose", "solve"):
        if hasattr(pin, "cholesky") and hasattr(pin.cholesky, name):
            originals[("chol", name)] = getattr(pin.cholesky, name)
            setattr(pin.cholesky, name, clock.wrap(getattr(pin.cholesky, name)))
    for name in _ARM_ALIASES:
        if hasattr(arm_module, name):
            originals[("arm", name)] = getattr(arm_module, name)
            setattr(arm_module, name, clock.wrap(getattr(arm_module, name)))

    def restore():
        for (where, name), fn in originals.items():
            target = {"pin": pin, "chol": getattr(pin, "cholesky", None), "arm": arm_module}[where]
            setattr(target, name, fn)

    return restore


class _TimedNetwork:
    """A proxy of a Network whose ``rhs_and_powers`` and ``jacobian`` are timed.

    The Pinocchio clock runs only inside ``rhs_and_powers`` (so ``pinocchio_us_per_rhs`` counts
    the Pinocchio calls of one right-hand side, not those of the Jacobians).
    """

    def __init__(self, network, clock, pin_clock, jac_clock):
        self._network = network
        rhs = clock.wrap(network.rhs_and_powers)

        def rhs_and_powers(*args):
            pin_clock.active = True
            try:
                return rhs(*args)
            finally:
                pin_clock.active = False

        self.rhs_and_powers = rhs_and_powers
        self.jacobian = jac_clock.wrap(network.jacobian)
        self.jacobian_and_powers = jac_clock.wrap(network.jacobian_and_powers)

    def __getattr__(self, name):
        return getattr(self._network, name)


def _missing(what, exc):
    print(json.dumps({"missing": what, "error": f"{type(exc).__name__}: {exc}"}))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated time, s")
    ap.add_argument(
        "--solvers",
        default=",".join(DEFAULT_SOLVERS),
        help="comma-separated; '+fd' / '+solver' pick `jacobian`; 'default' = the scenario's own settings",
    )
    args = ap.parse_args(argv)
    try:
        from phmassage.simulate import simulate
    except ImportError as exc:
        return _missing("phmassage.simulate", exc)
    try:
        from phmassage.tasks.scenarios import build_scenario
    except ImportError as exc:
        return _missing("phmassage.tasks.scenarios (default pressing scenario)", exc)
    try:
        sc = build_scenario("lying", "pressing", controller="A", duration=args.duration)
    except Exception as exc:  # a component not written yet, or a broken one
        return _missing("a component of the pressing scenario", exc)
    sim = sc.sim
    for spec in args.solvers.split(","):
        method, _, jac = spec.partition("+")
        label = method
        if method == "default":  # the scenario's own settings: what `phmassage run` uses
            method = sim.method
            jac = sim.jacobian
            label = f"default ({method})"
        jac = jac or ("network" if method in ("LSODA", "BDF", "Radau") else "")
        rhs_clock, pin_clock, jac_clock = _Clock(), _Clock(active=False), _Clock()
        restore = _instrument_pinocchio(pin_clock)
        try:
            net = _TimedNetwork(sc.network, rhs_clock, pin_clock, jac_clock)
            t0 = time.perf_counter()
            res = simulate(
                net,
                sc.t_span,
                sc.x0,
                mode0=sc.network.initial_mode(sc.x0, sc.t_span[0]),
                method=method,
                rtol=sim.rtol,
                atol=sim.atol,
                max_step=sim.max_step,
                save_dt=sim.save_dt,
                jacobian=jac or None,
                progress=False,
                throw=False,
            )
            wall = time.perf_counter() - t0
        finally:
            restore()
        calls = max(res.stats.rhs_calls, 1)
        sim_s = float(res.t[-1] - res.t[0])
        rhs_us = 1e6 * rhs_clock.total / calls
        pin_us = 1e6 * pin_clock.total / calls
        print(
            json.dumps(
                {
                    "solver": label,
                    "jacobian": jac or "-",
                    "wall_s": round(wall, 4),
                    "sim_s": round(sim_s, 4),
                    "wall_over_sim": round(wall / sim_s, 5) if sim_s > 0 else None,
                    "rhs_calls": res.stats.rhs_calls,
                    "rhs_us": round(rhs_us, 2),
                    "pinocchio_us_per_rhs": round(pin_us, 2),
                    "rhs_over_pinocchio": round(rhs_us / pin_us, 2) if pin_us > 0 else None,
                    "ledger_residual_rel": float(f"{res.ledger.residual_rel:.3e}"),
                    "jac_calls": res.stats.jac_calls,
                    "jac_us": round(1e6 * jac_clock.total / jac_clock.calls, 1) if jac_clock.calls else None,
                    "nfev": res.stats.nfev,
                    "njev": res.stats.njev,
                    "nlu": res.stats.nlu,
                    "events": len(res.events),
                    "status": res.status,
                }
            )
        )
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
