"""Right-hand-side cost of symbolic components against hand-written ones (one JSON line).

Two networks, each built twice, with hand-written and with :class:`phmassage.symbolic.SymbolicComponent`
elements, timed on the same states (``Network.rhs_and_powers_stacked``, the solver's hot path; the
fastest of `--repeat` passes over `--points` states):

* the chain wall–spring–mass–damper–mass–spring driven at its right end (``phmassage.components.linear``
  ``Spring``, ``Mass``, ``Damper`` against their symbolic declarations);
* a damped pendulum with a torque port: a hand-written component (the five contract members, the
  state derivative and outputs written out in numpy) against the symbolic one.

``ratio`` = symbolic / hand-written (the acceptance bound is 1.5).  Usage::

    .venv/bin/python benchmarks/bench_symbolic.py [--points 2000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import sympy as sp

from phmassage.components.linear import Damper, Mass, Spring
from phmassage.network import NetworkBuilder
from phmassage.ports import EFFORT_OUT, FLOW_OUT, PortKind, PowerPort
from phmassage.symbolic import SymbolicComponent
from phmassage.system import AbstractPHSystem

K1, M1, C, M2, K2 = 100.0, 2.0, 3.0, 1.0, 50.0
M_P, L_P, G_P, D_P = 1.2, 0.7, 9.81, 0.15
TR = PortKind.TRANSLATIONAL


def _ports(causality, names=("left", "right")):
    return [PowerPort(n, 1, causality, TR) for n in names]


def symbolic_chain_elements():
    x, p = sp.symbols("x p")
    return {
        "spring": lambda k: SymbolicComponent([x], k * x**2 / 2, g=[[-1, 1]], ports=_ports(EFFORT_OUT)),
        "mass": lambda m: SymbolicComponent([p], p**2 / (2 * m), g=[[1, 1]], ports=_ports(FLOW_OUT)),
        "damper": lambda c: SymbolicComponent(
            [], 0, ports=_ports(EFFORT_OUT), feedthrough=(None, [[c, -c], [-c, c]])
        ),
    }


def chain(spring, mass, damper):
    b = NetworkBuilder()
    b.add("s1", spring(K1))
    b.add("m1", mass(M1))
    b.add("d", damper(C))
    b.add("m2", mass(M2))
    b.add("s2", spring(K2))
    b.connect("s1.right", "m1.left")
    b.connect("m1.right", "d.left")
    b.connect("d.right", "m2.left")
    b.connect("m2.right", "s2.left")
    b.export("s1.left")
    b.export("s2.right", source=lambda t: np.array([0.2 * np.sin(3.0 * t)]))
    return b.build()


class HandPendulum(AbstractPHSystem):
    """H = p²/(2ml²) + mgl(1 − cos θ), J canonical, R = diag(0, d), torque port at the pivot."""

    _J = np.array([[0.0, 1.0], [-1.0, 0.0]])
    _R = np.array([[0.0, 0.0], [0.0, D_P]])
    _g = np.array([[0.0], [1.0]])
    _ports = (PowerPort("pivot", 1, FLOW_OUT, PortKind.ROTATIONAL),)

    @property
    def state_layout(self):
        return (("theta", 1), ("p", 1))

    @property
    def ports(self):
        return self._ports

    def hamiltonian(self, x, ctx=None):
        return float(x[1] ** 2 / (2 * M_P * L_P**2) + M_P * G_P * L_P * (1 - np.cos(x[0])))

    def grad_hamiltonian(self, x, ctx=None):
        return np.array([M_P * G_P * L_P * np.sin(x[0]), x[1] / (M_P * L_P**2)])

    def structure(self, x, ctx=None):
        return self._J, self._R, self._g

    def outputs(self, x, u=None, ctx=None):
        return np.array([x[1] / (M_P * L_P**2)])

    def state_derivative(self, x, u, ctx=None):
        w = x[1] / (M_P * L_P**2)
        return np.array([w, -M_P * G_P * L_P * np.sin(x[0]) - D_P * w + u[0]])

    def dissipated_power(self, x, u, ctx=None):
        w = x[1] / (M_P * L_P**2)
        return D_P * w * w


def symbolic_pendulum():
    theta, p = sp.symbols("theta p")
    return SymbolicComponent(
        [theta, p],
        p**2 / (2 * M_P * L_P**2) + M_P * G_P * L_P * (1 - sp.cos(theta)),
        [[0, 1], [-1, 0]],
        [[0, 0], [0, D_P]],
        [[0], [1]],
        ports=[PowerPort("pivot", 1, FLOW_OUT, PortKind.ROTATIONAL)],
    )


def pendulum_network(component):
    b = NetworkBuilder()
    b.add("pendulum", component)
    b.export("pendulum.pivot", source=lambda t: np.array([0.1 * np.cos(t)]))
    return b.build()


def _best(net, points, repeat) -> float:
    fn = net.rhs_and_powers_stacked
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for t, x in points:
            fn(t, x, ())
        best = min(best, time.perf_counter() - t0)
    return 1e6 * best / len(points)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=2000, help="states per pass")
    ap.add_argument("--repeat", type=int, default=5, help="passes; the fastest is reported")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    sym = symbolic_chain_elements()
    hand_chain = chain(Spring, Mass, Damper)
    sym_chain = chain(sym["spring"], sym["mass"], sym["damper"])
    points = [(float(rng.uniform(0, 10)), rng.normal(size=4)) for _ in range(args.points)]
    for t, x in points[:20]:  # same network, same numbers
        a, b = hand_chain.rhs_and_powers_stacked(t, x, ()), sym_chain.rhs_and_powers_stacked(t, x, ())
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12)
    hand_pend, sym_pend = pendulum_network(HandPendulum()), pendulum_network(symbolic_pendulum())
    ppoints = [(t, x[:2]) for t, x in points]
    row = {}
    for name, (hand, symb, pts) in {
        "chain": (hand_chain, sym_chain, points),
        "pendulum": (hand_pend, sym_pend, ppoints),
    }.items():
        h_us, s_us = _best(hand, pts, args.repeat), _best(symb, pts, args.repeat)
        row[f"{name}_hand_us"] = round(h_us, 2)
        row[f"{name}_symbolic_us"] = round(s_us, 2)
        row[f"{name}_ratio"] = round(s_us / h_us, 3)
    print(json.dumps(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
