"""The inputs of a network with interconnection elements or feed-through loops, by causal plans.

A network joined by pairwise connections only, with no feed-through to feed-through connection,
forms its inputs by index arrays (:mod:`.wiring`, ``U = sign · Y[src]``).  Any other network
(junctions, transformers, gyrators, Dirac structures, resistive loops) forms them by the causal
plan of its mode (:mod:`.causality`), resolved at build: the outputs of the components without
feed-through, then per step ``U[new] = M · Y[known]``, the outputs of the feed-through components
whose inputs are all known, and at most one loop solved at the end (:func:`.causality.loop_solve`).
No reduction or look-up per call.  :meth:`GeneralInputs.tangents` differentiates the same steps
for the network Jacobian.
"""

from __future__ import annotations

from itertools import product

import numpy as np

from ..errors import PortError
from ..system import make_context
from .causality import (
    DetermineStep,
    EvaluateStep,
    LoopStep,
    PortRef,
    checked_rows,
    interconnection_rows,
    loop_solve,
    plan_mode,
)
from .declaration import owner

__all__ = ["GeneralInputs", "needs_general"]


def needs_general(components, power, elements) -> bool:
    """Whether a network needs causal plans: elements, or a feed-through to feed-through pair."""
    if elements:
        return True
    return any(
        components[owner(a)[0]].has_feedthrough and components[owner(b)[0]].has_feedthrough for a, b in power
    )


def _block_diagonal(blocks, n: int) -> np.ndarray:
    D = np.zeros((n, n))
    j = 0
    for B in blocks:
        k = B.shape[0]
        D[j : j + k, j : j + k] = B
        j += k
    return D


class GeneralInputs:
    """The causal plans of a network, one per combination of its switched elements' modes.

    Parameters
    ----------
    slots : tuple of Slot
    port_index : mapping full port name → (slice, PowerPort)
    wiring : Wiring
        For the exported ports' sources (``src``).
    declaration : Declaration
    switched : tuple of str
        The network's switched components (the order of a network mode).

    Attributes
    ----------
    plans : dict
        Element-mode tuple → :class:`~.causality.CausalPlan`.
    rows : dict
        Element-mode tuple → the interconnection's rows ``(F, E)`` on :attr:`ports`.
    element_modes : tuple of int
        Positions of the switched elements in a network mode.
    """

    def __init__(self, slots, port_index, wiring, declaration, switched):
        self._slots = slots
        by_name = {s.name: s for s in slots}
        exported = set(declaration.exports)
        ports, all_ports = [], []
        for full, (sl, port) in port_index.items():
            s = by_name[owner(full)[0]]
            ref = PortRef(
                full,
                s.name,
                s.index,
                sl.start,
                port.dim,
                port.causality,
                s.feedthrough,
                s.xs.stop > s.xs.start,
                full in exported,
            )
            all_ports.append(ref)
            if not ref.exported:
                ports.append(ref)
        self.ports = tuple(ports)
        exp = [np.arange(p.start, p.start + p.dim) for p in all_ports if p.exported]
        self.exp_u = np.concatenate(exp) if exp else np.zeros(0, dtype=np.intp)
        self.exp_src = wiring.src[self.exp_u].copy()
        self.n_u = sum(p.dim for p in all_ports)
        self.ny = wiring.ny
        self.zero_pad = wiring.zero_pad
        self.sources = wiring.sources
        self._plain = tuple((s.comp.outputs, s.index, s.us) for s in slots if not s.feedthrough and s.n_u)
        self._attached = _attachments(declaration)
        elements = declaration.elements
        switched_elements = [n for n in elements if elements[n].modes]
        self.element_modes = tuple(switched.index(n) for n in switched_elements)
        ft = {s.index: (s.name, s.us) for s in slots if s.feedthrough and s.n_u}
        self.plans, self._tables, self.rows = {}, {}, {}
        for combo in product(*(range(len(elements[n].modes)) for n in switched_elements)):
            modes = dict(zip(switched_elements, combo))
            label = (
                " in mode " + ", ".join(f"{n}={elements[n].modes[m]}" for n, m in modes.items())
                if modes
                else ""
            )
            F, E = interconnection_rows(self.ports, declaration.power, elements, declaration.bonds, modes)
            F, E = checked_rows(F, E, self.ports, label)
            plan = plan_mode(F, E, self.ports, ft, self.describe_port, label, self._constant)
            self.plans[combo] = plan
            self._tables[combo] = self._table(plan)
            self.rows[combo] = (F, E)

    # ------------------------------------------------------------------ build
    def describe_port(self, port: PortRef) -> str:
        """Where `port` is joined, for messages: ``"1-junction `j`"`` or ``""`` (pairwise)."""
        return self._attached.get(port.full, "")

    def _constant(self, slots):
        """The loop's constant feed-through D, or None when one of its components does not declare it."""
        comps = [self._slots[i].comp for i in slots]
        if not all(getattr(c, "has_constant_feedthrough", False) for c in comps):
            return None
        blocks = []
        for c in comps:
            ctx = make_context(0.0, 0, {}, None)
            S, P = c.feedthrough(c.default_state(), ctx)
            blocks.append(np.asarray(S, dtype=float) + np.asarray(P, dtype=float))
        return _block_diagonal(blocks, sum(b.shape[0] for b in blocks))

    def _table(self, plan) -> tuple:
        """The run-time steps: ``(0, u_idx, y_idx, M)``, ``(1, calls)``, ``(2, loop, calls)``."""
        table = []
        for step in plan.steps:
            if isinstance(step, DetermineStep):
                table.append((0, step.u_idx, step.y_idx, step.M))
            elif isinstance(step, EvaluateStep):
                calls = tuple((self._slots[i].comp.outputs, i, self._slots[i].us) for i in step.slots)
                table.append((1, calls))
            else:
                calls = tuple((self._slots[i].comp, i, self._slots[i].n_u) for i in step.slots)
                table.append((2, step, calls))
        return tuple(table)

    def plan(self, mode):
        """The causal plan of network mode `mode`."""
        return self.plans[tuple(mode[i] for i in self.element_modes)]

    # ------------------------------------------------------------------ run time
    def inputs(self, t, mode, xv, ctxs):
        """``(U, Y)`` at one point (the module docstring's steps)."""
        Y = np.empty(self.ny)
        if self.zero_pad:
            Y[-1] = 0.0
        for sl, fn in self.sources:
            Y[sl] = fn(t)
        for out, i, ys in self._plain:
            Y[ys] = out(xv[i], None, ctxs[i])
        U = np.empty(self.n_u)
        U[self.exp_u] = Y[self.exp_src]
        for step in self._tables[tuple(mode[i] for i in self.element_modes)]:
            tag = step[0]
            if tag == 0:
                U[step[1]] = step[3] @ Y[step[2]]
            elif tag == 1:
                for out, i, us in step[1]:
                    Y[us] = out(xv[i], U[us], ctxs[i])
            else:
                loop, calls = step[1], step[2]
                base = np.concatenate([c.outputs(xv[i], np.zeros(n), ctxs[i]) for c, i, n in calls])
                D = loop.D if loop.D is not None else _feedthrough(calls, xv, ctxs, loop.idx.size)
                loop_solve(loop, U, Y, base, D)
        return U, Y

    def tangents(self, mode, local, sig_cols, add_signals, n_states):
        """``(dY, dU)``: the steps of :meth:`inputs` differentiated along the states (n_states columns).

        `local` holds each component's LocalJacobian, `sig_cols` its signal columns and
        `add_signals(block, i, blocks)` adds its signal terms (:mod:`.jacobian`).
        """
        slots = self._slots
        dY = np.zeros((self.ny, n_states))
        dU = np.zeros((self.n_u, n_states))
        for _, i, us in self._plain:
            L = local[i]
            dY[us, slots[i].xs] = L.yx
            if sig_cols[i]:
                add_signals(dY[us], i, L.ys)
        for step in self.plan(mode).steps:
            if isinstance(step, DetermineStep):
                dU[step.u_idx] = step.M @ dY[step.y_idx]
            elif isinstance(step, EvaluateStep):
                for i in step.slots:
                    L, s = local[i], slots[i]
                    block = L.yu @ dU[s.us]
                    block[:, s.xs] += L.yx
                    if sig_cols[i]:
                        add_signals(block, i, L.ys)
                    dY[s.us] = block
            else:
                base = np.zeros((step.idx.size, n_states))
                blocks = []
                for i, bl in zip(step.slots, step.blocks):
                    L = local[i]
                    base[bl, slots[i].xs] = L.yx
                    if sig_cols[i]:
                        add_signals(base[bl], i, L.ys)
                    blocks.append(np.asarray(L.yu, dtype=float))
                loop_solve(step, dU, dY, base, _block_diagonal(blocks, step.idx.size))
        return dY, dU

    def check_loops(self, mode, xv, ctxs, rng) -> None:
        """Refuse a loop of `mode`'s plan whose components are not affine or whose matrix is singular.

        Each loop component's outputs at a random input must equal ``y(0) + (S + P)u`` (to 1e-9
        relative): a loop is solved through affine feed-through only.
        """
        for step in self.plan(mode).steps:
            if not isinstance(step, LoopStep):
                continue
            names = ", ".join(f"`{self._slots[i].name}`" for i in step.slots)
            blocks = []
            for i in step.slots:
                s = self._slots[i]
                S, P = s.comp.feedthrough(xv[i], ctxs[i])
                D = np.asarray(S, dtype=float) + np.asarray(P, dtype=float)
                u = rng.standard_normal(s.n_u)
                y0 = np.asarray(s.comp.outputs(xv[i], np.zeros(s.n_u), ctxs[i]), dtype=float)
                y = np.asarray(s.comp.outputs(xv[i], u, ctxs[i]), dtype=float)
                err = float(np.max(np.abs(y - y0 - D @ u), initial=0.0))
                if err > 1e-9 * max(1.0, float(np.max(np.abs(y), initial=0.0))):
                    raise PortError(
                        f"component `{s.name}` is in an algebraic loop (through {names}) but its outputs "
                        f"are not affine in its inputs (|y(u) − y(0) − (S + P)u| = {err:.2e} at a sample): "
                        "a loop is solved through affine feed-through only. Remedy: put a storage "
                        "element (a mass, a spring) between it and the rest of the loop."
                    )
                blocks.append(D)
            K = step.matrix(_block_diagonal(blocks, step.idx.size))
            sv = np.linalg.svd(K, compute_uv=False) if K.size else np.ones(1)
            if sv[-1] <= 1e-12 * max(1.0, sv[0]):
                raise PortError(
                    f"causal conflict: the algebraic loop through {names} has no unique solution at the "
                    f"initial state (σ_min/σ_max = {sv[-1] / max(sv[0], 1e-300):.1e}). Remedy: add a "
                    "storage (a mass or a spring) in the loop."
                )

    def describe(self) -> list[str]:
        """The steps of every mode, as text."""
        lines = []
        for combo, plan in self.plans.items():
            head = "causality" + (f" (element modes {combo})" if combo else "") + ":"
            lines.append(head)
            lines.extend(f"  {k + 1}. {line}" for k, line in enumerate(plan.lines))
        return lines


def _feedthrough(calls, xv, ctxs, n: int) -> np.ndarray:
    """The loop's D = blockdiag(S + P) at the point."""
    blocks = []
    for c, i, _ in calls:
        S, P = c.feedthrough(xv[i], ctxs[i])
        blocks.append(np.asarray(S, dtype=float) + np.asarray(P, dtype=float))
    return _block_diagonal(blocks, n)


def _attachments(declaration) -> dict:
    """Component port → ``"<kind> `element`"`` for the ports bonded to an element."""
    out = {}
    for a, b in declaration.bonds:
        for p, q in ((a, b), (b, a)):
            el = declaration.elements.get(owner(q)[0])
            if el is not None and owner(p)[0] not in declaration.elements:
                out[p] = f"{el.kind.split(',')[0]} `{owner(q)[0]}`"
    return out
