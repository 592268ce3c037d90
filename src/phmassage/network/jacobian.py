"""The network Jacobian, composed from the components' local Jacobians by the chain rule.

Each component is the map ``(x, u, σ) ↦ (ẋ, y, P)`` (:mod:`phmassage.linearization`); the network
evaluates outputs without feed-through, then outputs with feed-through (whose inputs are earlier
outputs), then the state derivatives, with ``U = sign · Y[src]`` (:mod:`.wiring`).  Differentiating
in the same order:

    dY[plain] = yx (+ ys),    dY[ft] = yu · sign · dY[src] + yx (+ ys),    dU = sign · dY[src],
    J = fu · dU + fx (+ fs),  ∂P/∂x = pu · dU + px (+ ps),

where the signal terms enter along each publisher's tangent directions ``∂σ/∂x_pub`` (columns of
the publisher's state).  :class:`JacobianPlan` is the state-independent part, built with the
network; :func:`compose_jacobian` does the rest at a point.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..linearization import fd_power_jacobian

__all__ = ["JacobianPlan", "PlanEntry", "compose_jacobian"]


class PlanEntry(NamedTuple):
    """Per component: its slot, slices, signal keys, and where its inputs come from."""

    slot: object  # Slot
    i: int
    xs: slice
    us: slice
    n_x: int
    sig_keys: tuple  # (input name, (publisher index, published name))
    src: np.ndarray  # Y indices of its inputs
    sign: np.ndarray | None  # (n_u, 1) signs of its inputs, None when all +1


@dataclass(frozen=True, eq=False)
class JacobianPlan:
    """The state-independent data of :func:`compose_jacobian` (built once, with the network).

    Attributes
    ----------
    entries : tuple of PlanEntry
        Every component, in order.
    plain, feedthrough : tuple of PlanEntry
        The components with inputs and without / with feed-through.
    owners : tuple of PlanEntry
        The components with states.
    publishers : tuple of Slot
        The components that publish wired signals.
    exports : tuple of slice
        The exported ports' slices in ``U`` and ``Y``.
    src : ndarray
        ``U = sign · Y[src]``.
    sign : ndarray or None
        ``sign[:, None]``, None when all +1.
    ny, n_states, n_components : int
    """

    entries: tuple
    plain: tuple
    feedthrough: tuple
    owners: tuple
    publishers: tuple
    exports: tuple
    src: np.ndarray
    sign: np.ndarray | None
    ny: int
    n_states: int
    n_components: int

    @classmethod
    def build(cls, slots, wiring, exported_slices, n_states: int) -> JacobianPlan:
        """The plan of a network's `slots` and :class:`~.wiring.Wiring`."""
        src, sign = wiring.src, wiring.sign

        def signs(sl):
            sg = sign[sl]
            return None if np.all(sg == 1.0) else sg[:, None].copy()

        entries = []
        for s in slots:
            n_x = s.xs.stop - s.xs.start
            sig_keys = tuple((iname, (j, on)) for iname, j, on in s.sig_in)
            entries.append(PlanEntry(s, s.index, s.xs, s.us, n_x, sig_keys, src[s.us].copy(), signs(s.us)))
        return cls(
            entries=tuple(entries),
            plain=tuple(e for e in entries if not e.slot.feedthrough and e.slot.n_u),
            feedthrough=tuple(e for e in entries if e.slot.feedthrough and e.slot.n_u),
            owners=tuple(e for e in entries if e.n_x),
            publishers=tuple(s for s in slots if s.publishes),
            exports=tuple(exported_slices),
            src=src,
            sign=signs(slice(None)),
            ny=wiring.ny,
            n_states=n_states,
            n_components=len(slots),
        )


def _signal_tangents(plan, x, ctxs) -> dict:
    """``{(publisher, name): (∂σ/∂x restricted to its live columns, those global columns)}``.

    The columns are a slice when contiguous, as they mostly are.
    """
    tangents: dict[tuple[int, str], tuple[np.ndarray, object]] = {}
    for s in plan.publishers:
        i, xs = s.index, s.xs
        n_xs = xs.stop - xs.start
        for name, S in s.comp.signal_jacobians(x[xs], ctxs[i]).items():
            S = np.asarray(S, dtype=float)
            S = S.reshape(S.shape[0], -1) if S.ndim > 1 else S.reshape(-1, n_xs)
            live = np.flatnonzero(S.any(axis=0))
            nl = live.size
            if nl == n_xs:
                tangents[(i, name)] = (S, xs)
                continue
            if nl and live[-1] - live[0] + 1 == nl:
                a = xs.start + int(live[0])
                tangents[(i, name)] = (S[:, live[0] : live[-1] + 1], slice(a, a + nl))
            else:
                tangents[(i, name)] = (S[:, live], live + xs.start)
    return tangents


def _local_blocks(plan, x, U, ctxs, tangents, with_powers):
    """Each component's LocalJacobian (None where nothing depends on it) and signal columns."""
    n = plan.n_components
    local = [None] * n
    sig_cols = [()] * n  # per component: its signal inputs that have tangents, as (name, columns)
    for s, i, xs, us, n_x, sig_keys, _, _ in plan.entries:
        if n_x == 0 and s.n_u == 0 and not (with_powers and sig_keys):
            continue
        sig = {}
        if sig_keys:
            cols = []
            for iname, key in sig_keys:
                tg = tangents.get(key)
                if tg is not None:
                    sig[iname] = tg[0]
                    cols.append((iname, tg[1]))
            sig_cols[i] = cols
        xi, ui = x[xs], U[us]
        L = s.comp.local_jacobian(xi, ui, ctxs[i], sig)
        if not all(
            type(b) is np.ndarray and b.dtype == np.float64 for b in (L.fu, L.yu, L.pu) if b is not None
        ):
            # the in-place products below need float arrays: a component may return lists or ints
            L = dataclasses.replace(
                L,
                **{
                    k: np.asarray(getattr(L, k), dtype=float)
                    for k in ("fu", "yu", "pu")
                    if getattr(L, k) is not None
                },
            )
        if with_powers and (L.px is None or L.pu is None or (sig and L.ps is None)):
            px, pu, ps = fd_power_jacobian(s.comp, xi, ui, ctxs[i], sig)
            L = dataclasses.replace(L, px=px, pu=pu, ps=ps)
        local[i] = L
    return local, sig_cols


def compose_jacobian(plan: JacobianPlan, x, U, Y, ctxs, with_powers: bool, tangents=None):
    """``(J, JP)``: ∂ẋ/∂x and (if `with_powers`, else None) ∂(powers)/∂x at one point.

    `U`, `Y` and `ctxs` are the network's inputs, outputs and contexts at ``x``; the rows of
    ``JP`` are those of ``Network.rhs_and_powers``' power vector.  Products are written in place
    into the rows of ``dY``, ``J`` and ``JP``.  `tangents`, for a network formed by causal plans
    (:mod:`.general`), is ``tangents(local, sig_cols, add_signals) -> (dY, dU)``; without it the
    outputs' and inputs' tangents follow the index arrays of the plan.
    """
    N = plan.n_states
    local, sig_cols = _local_blocks(plan, x, U, ctxs, _signal_tangents(plan, x, ctxs), with_powers)

    def add_signals(block, i, blocks):
        if blocks:
            for iname, cols in sig_cols[i]:
                d = blocks.get(iname)
                if d is not None:
                    block[:, cols] += d

    if tangents is not None:
        dY, dU = tangents(local, sig_cols, add_signals)
        return _assemble(plan, local, sig_cols, add_signals, dY, dU, U, Y, with_powers)
    dY = np.zeros((plan.ny, N))
    for _, i, xs, us, _, _, _, _ in plan.plain:
        L = local[i]
        dY[us, xs] = L.yx
        if sig_cols[i]:
            add_signals(dY[us], i, L.ys)
    for _, i, xs, us, _, _, src_s, sign_s in plan.feedthrough:
        L = local[i]
        dU_s = dY[src_s]
        if sign_s is not None:
            dU_s *= sign_s
        block = dY[us]
        L.yu.dot(dU_s, out=block)
        block[:, xs] += L.yx
        if sig_cols[i]:
            add_signals(block, i, L.ys)
    dU = dY[plan.src]
    if plan.sign is not None:
        dU *= plan.sign
    return _assemble(plan, local, sig_cols, add_signals, dY, dU, U, Y, with_powers)


def _assemble(plan, local, sig_cols, add_signals, dY, dU, U, Y, with_powers):
    """J (and JP) from the inputs' tangents ``dU`` (and the outputs' ``dY``)."""
    N = plan.n_states
    J = np.empty((N, N))
    for s, i, xs, us, _, _, _, _ in plan.owners:
        L = local[i]
        block = J[xs]
        if s.n_u:
            L.fu.dot(dU[us], out=block)
        else:
            block[:] = 0.0
        block[:, xs] += L.fx
        if sig_cols[i]:
            add_signals(block, i, L.fs)
    if not with_powers:
        return J, None
    nc = plan.n_components
    JP = np.empty((3 * nc + len(plan.exports), N))
    rows3 = JP[: 3 * nc].reshape(3, nc, N)
    for s, i, xs, us, _, _, _, _ in plan.entries:
        L = local[i]
        rows = rows3[:, i]
        if L is None:
            rows[:] = 0.0
            continue
        if s.n_u:
            rows[:] = L.pu.dot(dU[us])
        else:
            rows[:] = 0.0
        rows[:, xs] += L.px
        if sig_cols[i]:
            add_signals(rows, i, L.ps)
    for j, sl in enumerate(plan.exports):
        JP[3 * nc + j] = U[sl].dot(dY[sl]) + Y[sl].dot(dU[sl])
    return J, JP
