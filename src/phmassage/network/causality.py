"""Causality on the port level: which port variables determine which, worked out once per mode.

The interconnection of a network (its elements and pairwise connections) is one Dirac structure
on the component ports (:func:`interconnection_rows`, composed by
:func:`phmassage.dirac.kernel.join`), in the component-side variables ``(f_p, e_p)``, the power
``e_pᵀf_p`` into each component (docs/conventions.md):

    R_u u + R_y y = 0,

``u`` the ports' inputs and ``y`` their outputs (for a ``flow_out`` port ``u = e``, ``y = f``;
for an ``effort_out`` port the reverse).  A component without feed-through gives its outputs
from its state alone; one with feed-through reads its inputs.  The bond-graph causality
assignment (Karnopp, Margolis & Rosenberg, *System Dynamics*, ch. 5), done numerically on these
rows, gives a sequence of steps (:func:`plan_mode`):

1. the outputs of the components without feed-through are known;
2. every input that the rows fix from the known outputs alone is **determined**:
   ``u[new] = M · y[known]`` (M from the pseudo-inverse of the rows' unknown columns);
3. a feed-through component whose inputs are all determined is **evaluated**, and its outputs
   become known; back to 2 (a feed-through chain that is not a loop is a sequence of these);
4. when nothing more is determined, the remaining feed-through components form an algebraic
   **loop** (resistive loops: two dampers in series at a massless node): with their affine
   outputs ``y = y₀(x) + (S + P)u`` the remaining rows are a square linear system, solved once
   at build when every feed-through in it is constant (``has_constant_feedthrough``), else by one
   small linear solve per call (:class:`LoopStep`).

At every step, a combination of the rows that involves known outputs only is a **causal
conflict**: outputs that the components fix by themselves are constrained by the interconnection
(two inertias forced to one velocity, two springs forced to one force: dependent storages).  It
is refused, naming the ports, the storages and the remedy (:class:`CausalConflict`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.linalg import null_space

from ..dirac.kernel import KernelDirac, join
from ..errors import DiracError, PortError
from ..ports import FLOW_OUT

__all__ = [
    "PortRef",
    "DetermineStep",
    "EvaluateStep",
    "LoopStep",
    "CausalPlan",
    "interconnection_rows",
    "plan_mode",
    "loop_solve",
]

#: Relative threshold below which a row (of the null space, of a constraint) counts as zero.
_ZERO = 1e-9


class PortRef(NamedTuple):
    """A component port as the analysis sees it.

    ``full`` its name, ``owner`` its component, ``slot`` the component's index, ``start`` its
    first index in ``U`` and ``Y``, ``dim``, ``causality``, ``feedthrough`` (of the owner),
    ``stores`` (the owner has states), ``exported``.
    """

    full: str
    owner: str
    slot: int
    start: int
    dim: int
    causality: str
    feedthrough: bool
    stores: bool
    exported: bool


class DetermineStep(NamedTuple):
    """``U[u_idx] = M @ Y[y_idx]``: inputs fixed by known outputs."""

    u_idx: np.ndarray
    y_idx: np.ndarray
    M: np.ndarray


class EvaluateStep(NamedTuple):
    """The feed-through components (slot indices) whose inputs are all determined."""

    slots: tuple


@dataclass(frozen=True, eq=False)
class LoopStep:
    """An algebraic loop: the remaining inputs from one square linear system (module docstring).

    With ``y_L = y₀ + D u_L`` for the loop's components (``D`` block diagonal, ``(S + P)`` of
    each, rows and columns in the order of ``idx``, the loop components' port ranges) and T the
    rows of the interconnection left after the determined inputs::

        (TR_uX + TR_yL D[r, x_pos] at x_order) u_X
            = −TR_uD U[d_idx] − TR_yK Y[y_idx] − TR_yL (y₀[r] + D[r, k_pos] U[idx[k_pos]]),
        Y[idx] = y₀ + D U[idx].

    Attributes
    ----------
    slots : tuple of int
        The loop's components.
    blocks : tuple of slice
        Each one's range within ``idx``.
    idx : ndarray
        The loop components' port indices in ``U`` and ``Y``, concatenated.
    x_idx, d_idx, y_idx : ndarray
        Unknown inputs, determined inputs, known outputs (indices into U, U, Y).
    x_pos, x_order, k_pos, r : ndarray
        Positions in ``idx`` of the unknown inputs (and their place in ``x_idx``), of the known
        inputs, of the outputs the interconnection sees.
    TRuX, TRuD, TRyK, TRyL : ndarray
        The rows' blocks.
    gain : ndarray or None
        For a constant D: ``u_X = gain @ [U[d_idx], Y[y_idx], y₀[r], U[idx[k_pos]]]``.
    D : ndarray or None
        The constant D.
    """

    slots: tuple
    blocks: tuple
    idx: np.ndarray
    x_idx: np.ndarray
    d_idx: np.ndarray
    y_idx: np.ndarray
    x_pos: np.ndarray
    x_order: np.ndarray
    k_pos: np.ndarray
    r: np.ndarray
    TRuX: np.ndarray
    TRuD: np.ndarray
    TRyK: np.ndarray
    TRyL: np.ndarray
    gain: np.ndarray | None = None
    D: np.ndarray | None = None

    def matrix(self, D: np.ndarray) -> np.ndarray:
        """The loop's square matrix for the feed-through D."""
        K = self.TRuX.copy()
        K[:, self.x_order] += self.TRyL @ D[np.ix_(self.r, self.x_pos)]
        return K


def loop_solve(loop: LoopStep, U, Y, base, D) -> None:
    """Solve `loop` in place: ``U[x_idx]`` and ``Y[idx]`` from ``Y[idx] = base + D U[idx]``.

    The same function differentiates: with ``U, Y`` the tangents ``dU, dY`` (arrays (·, n)),
    ``base`` the outputs' tangents at fixed inputs and ``D`` the local ``∂y/∂u``.
    """
    if loop.gain is not None and D is loop.D:
        v = np.concatenate([U[loop.d_idx], Y[loop.y_idx], base[loop.r], U[loop.idx[loop.k_pos]]])
        U[loop.x_idx] = loop.gain @ v
    else:
        known = base[loop.r] + D[np.ix_(loop.r, loop.k_pos)] @ U[loop.idx[loop.k_pos]]
        rhs = -(loop.TRuD @ U[loop.d_idx]) - loop.TRyK @ Y[loop.y_idx] - loop.TRyL @ known
        U[loop.x_idx] = np.linalg.solve(loop.matrix(D), rhs)
    Y[loop.idx] = base + D @ U[loop.idx]


@dataclass(frozen=True, eq=False)
class CausalPlan:
    """The steps of one mode (module docstring), and what they say, for ``describe``."""

    steps: tuple
    lines: tuple


# ---------------------------------------------------------------------------------------------- rows
def interconnection_rows(ports, pairs, elements: Mapping, bonds, modes) -> tuple[np.ndarray, np.ndarray]:
    """``(F, E)``: the interconnection's rows on the component-side variables of `ports`.

    Parameters
    ----------
    ports : sequence of PortRef
        The component ports it joins (none exported), in column order.
    pairs : sequence of (str, str)
        Component-to-component connections: rows ``f_a − f_b = 0``, ``e_a + e_b = 0``.
    elements : mapping name → AbstractElement
    bonds : sequence of (str, str)
        Connections with at least one element port (``"element.port"``).
    modes : mapping
        Mode index of each switched element (the others: 0).

    Notes
    -----
    The elements are joined over their element-to-element bonds (:func:`join`); a component
    port ``c`` bonded to an element port ``p`` sees ``(f_c, e_c) = (f_p, −e_p)``.
    """
    col: dict[str, int] = {}
    n = 0
    for p in ports:
        col[p.full] = n
        n += p.dim
    rows_F, rows_E = [], []
    dims = {p.full: p.dim for p in ports}
    for a, b in pairs:
        ia, ib, d = col[a], col[b], dims[a]
        eye = np.eye(d)
        F = np.zeros((2 * d, n))
        E = np.zeros((2 * d, n))
        F[:d, ia : ia + d] = eye
        F[:d, ib : ib + d] = -eye
        E[d:, ia : ia + d] = eye
        E[d:, ib : ib + d] = eye
        rows_F.append(F)
        rows_E.append(E)
    if elements:
        element_names = set(elements)
        internal, attached = [], {}
        for a, b in bonds:
            ea, eb = a.rsplit(".", 1)[0] in element_names, b.rsplit(".", 1)[0] in element_names
            if ea and eb:
                internal.append((a, b))
            else:
                el, comp = (a, b) if ea else (b, a)
                attached[el] = comp
        structures = {name: el.dirac(modes.get(name, 0)) for name, el in elements.items()}
        total = join(structures, internal)
        F = np.zeros((total.E.shape[0], n))
        E = np.zeros((total.E.shape[0], n))
        for p, dim in total.ports.items():
            sl = total.slice(p)
            c = col[attached[p]]
            F[:, c : c + dim] = total.F[:, sl]
            E[:, c : c + dim] = -total.E[:, sl]
        rows_F.append(F)
        rows_E.append(E)
    if not rows_F:
        return np.zeros((0, n)), np.zeros((0, n))
    return np.vstack(rows_F), np.vstack(rows_E)


def checked_rows(F, E, ports, label: str):
    """The rows as n orthonormal rows of a checked KernelDirac; DiracError naming `label`."""
    try:
        d = KernelDirac(E, F, port_dims={p.full: p.dim for p in ports} or None)
    except DiracError as exc:
        raise DiracError(f"the interconnection{label} is not a Dirac structure: {exc}") from None
    if d.n == 0:
        return np.zeros((0, 0)), np.zeros((0, 0))
    E_n, F_n = d.kernel_rows()
    return F_n, E_n


# ---------------------------------------------------------------------------------------------- plan
class _Columns(NamedTuple):
    """Scalar columns of the rows: global index, port, whether an output is known at the start."""

    g: np.ndarray
    port: np.ndarray
    plain: np.ndarray


def _columns(ports) -> _Columns:
    g, port, plain = [], [], []
    for k, p in enumerate(ports):
        for j in range(p.dim):
            g.append(p.start + j)
            port.append(k)
            plain.append(not p.feedthrough)
    return _Columns(np.array(g, dtype=np.intp), np.array(port, dtype=np.intp), np.array(plain, dtype=bool))


def _split(F, E, ports):
    """``(R_u, R_y)``: the rows' input and output columns."""
    Ru, Ry = F.copy(), E.copy()
    j = 0
    for p in ports:
        if p.causality == FLOW_OUT:  # u = e, y = f
            Ru[:, j : j + p.dim], Ry[:, j : j + p.dim] = E[:, j : j + p.dim], F[:, j : j + p.dim]
        j += p.dim
    return Ru, Ry


class CausalConflict(NamedTuple):
    """Known outputs constrained by the interconnection: the ports, their coefficients, the step."""

    columns: np.ndarray
    coefficients: np.ndarray
    stage: int


def _constraint(V, Ry_known, scale):
    """The largest combination of rows that leaves only known outputs, or None."""
    if V.shape[0] == 0 or Ry_known.shape[1] == 0:
        return None
    W = null_space(V.T).T if V.shape[1] else np.eye(V.shape[0])
    if W.shape[0] == 0:
        return None
    C = W @ Ry_known
    worst = int(np.argmax(np.max(np.abs(C), axis=1)))
    if np.max(np.abs(C[worst])) <= _ZERO * scale:
        return None
    return C[worst]


def plan_mode(F, E, ports, ft_slots: Mapping, describe_port, label: str, constant=None) -> CausalPlan:
    """The causal steps of one mode (module docstring).

    Parameters
    ----------
    F, E : ndarray (N, N)
        The interconnection's rows (:func:`checked_rows`) on `ports`.
    ports : sequence of PortRef
        The non-exported component ports, in column order.
    ft_slots : mapping slot → (component name, its port range in U/Y as a slice)
        The feed-through components with inputs.
    describe_port : callable
        ``describe_port(PortRef) -> str`` for messages.
    label : str
        ``" in mode …"`` or ``""``, for messages.
    constant : callable, optional
        ``constant(slots) -> D or None``: the constant feed-through of a loop's components.

    Raises
    ------
    PortError
        A causal conflict (dependent storages, over-determined outputs) or a loop that does not
        close, naming ports, storages and the remedy.
    """
    Ru, Ry = _split(F, E, ports)
    cols = _columns(ports)
    N = cols.g.size
    scale = max(1.0, float(np.max(np.abs(np.hstack([Ru, Ry])), initial=0.0)))
    known = cols.plain.copy()
    det = np.zeros(N, dtype=bool)
    remaining = dict(ft_slots)
    ft_cols = {
        s: np.flatnonzero(np.isin(cols.g, np.arange(sl.start, sl.stop))) for s, (_, sl) in ft_slots.items()
    }
    steps, lines = [], []
    stage = 0
    while True:
        V = np.hstack([Ru, Ry[:, ~known]])
        bad = _constraint(V, Ry[:, known], scale)
        if bad is not None:
            _conflict(CausalConflict(np.flatnonzero(known), bad, stage), cols, ports, describe_port, label)
        Nv = null_space(V) if V.size else np.zeros((V.shape[1], 0))
        free = np.linalg.norm(Nv[:N], axis=1) > _ZERO if Nv.shape[1] else np.zeros(N, dtype=bool)
        new = ~free & ~det
        if np.any(new):
            M = -(np.linalg.pinv(V)[:N][new]) @ Ry[:, known]
            M[np.abs(M) <= 1e-14 * max(1.0, float(np.max(np.abs(M), initial=0.0)))] = 0.0
            used = np.any(M != 0.0, axis=0)
            steps.append(DetermineStep(cols.g[new], cols.g[known][used], M[:, used]))
            lines.append(
                "inputs of "
                + ", ".join(_names(cols.port[new], ports))
                + " from "
                + (", ".join(_names(cols.port[known][used], ports)) or "nothing (zero)")
            )
            det |= new
        ready = tuple(s for s in remaining if det[ft_cols[s]].all())
        if ready:
            steps.append(EvaluateStep(ready))
            lines.append("outputs of " + ", ".join(f"`{remaining[s][0]}`" for s in ready) + " (feed-through)")
            for s in ready:
                known[ft_cols[s]] = True
                del remaining[s]
            stage += 1
            continue
        if det.all():
            break
        if not remaining:  # unreachable: the constraint check catches an under-determined system
            raise PortError(f"the interconnection{label} leaves inputs undetermined.")
        loop = _loop(Ru, Ry, cols, det, known, remaining, ft_cols, constant, describe_port, ports, label)
        steps.append(loop)
        lines.append("loop through " + ", ".join(f"`{remaining[s][0]}`" for s in loop.slots) + " (solved)")
        break
    return CausalPlan(tuple(steps), tuple(lines))


def _names(port_idx, ports) -> list[str]:
    seen = []
    for k in port_idx:
        name = f"`{ports[int(k)].full}`"
        if name not in seen:
            seen.append(name)
    return seen


def _loop(Ru, Ry, cols, det, known, remaining, ft_cols, constant, describe_port, ports, label) -> LoopStep:
    """The loop of the remaining feed-through components (module docstring, :class:`LoopStep`)."""
    N = cols.g.size
    slots = tuple(remaining)
    blocks, idx, j = [], [], 0
    for s in slots:
        sl = remaining[s][1]
        blocks.append(slice(j, j + sl.stop - sl.start))
        idx.extend(range(sl.start, sl.stop))
        j += sl.stop - sl.start
    idx = np.array(idx, dtype=np.intp)
    loop_cols = np.concatenate([ft_cols[s] for s in slots])
    V = np.hstack([Ru, Ry[:, loop_cols]])
    W = np.linalg.pinv(V)[:N][det]
    T = null_space(W).T if W.shape[0] else np.eye(N)
    x_cols = np.flatnonzero(~det)
    pos_of = {int(g): k for k, g in enumerate(idx)}
    x_pos = np.array([pos_of.get(int(g), -1) for g in cols.g[x_cols]], dtype=np.intp)
    inside = x_pos >= 0
    x_order = np.flatnonzero(inside)
    x_pos = x_pos[inside]
    k_pos = np.array(
        [k for k, g in enumerate(idx) if int(g) not in set(cols.g[x_cols].tolist())], dtype=np.intp
    )
    r = np.array([pos_of[int(g)] for g in cols.g[loop_cols]], dtype=np.intp)
    known_only = known.copy()
    known_only[loop_cols] = False
    step = LoopStep(
        slots=slots,
        blocks=tuple(blocks),
        idx=idx,
        x_idx=cols.g[x_cols],
        d_idx=cols.g[det],
        y_idx=cols.g[known_only],
        x_pos=x_pos,
        x_order=x_order,
        k_pos=k_pos,
        r=r,
        TRuX=T @ Ru[:, x_cols],
        TRuD=T @ Ru[:, det],
        TRyK=T @ Ry[:, known_only],
        TRyL=T @ Ry[:, loop_cols],
    )
    if step.TRuX.shape[0] != step.TRuX.shape[1]:
        names = ", ".join(f"`{remaining[s][0]}`" for s in slots)
        raise PortError(
            f"the algebraic loop{label} through {names} is not square ({step.TRuX.shape[0]} rows "
            f"for {step.TRuX.shape[1]} inputs); the interconnection does not determine its inputs."
        )
    D = constant(slots) if constant is not None else None
    if D is not None:
        K = step.matrix(D)
        _require_invertible(K, slots, remaining, label)
        Kinv = np.linalg.inv(K)
        B = np.hstack([step.TRuD, step.TRyK, step.TRyL, step.TRyL @ D[np.ix_(r, k_pos)]])
        step = LoopStep(**{**step.__dict__, "gain": -Kinv @ B, "D": D})
    return step


def _require_invertible(K, slots, remaining, label) -> None:
    """Refuse a loop whose matrix is singular (no unique solution)."""
    if K.size == 0:
        return
    sv = np.linalg.svd(K, compute_uv=False)
    if sv[-1] <= 1e-12 * max(1.0, sv[0]):
        names = ", ".join(f"`{remaining[s][0]}`" for s in slots)
        raise PortError(
            f"causal conflict{label}: the algebraic loop through {names} has no unique solution "
            f"(its matrix is singular, σ_min/σ_max = {sv[-1] / max(sv[0], 1e-300):.1e}): the "
            "feed-through elements cannot fix each other's inputs. Remedy: add a storage (a mass "
            "or a spring) in the loop, or a resistor that does not close it."
        )


def _conflict(conflict: CausalConflict, cols, ports, describe_port, label) -> None:
    """Raise the PortError of a causal conflict (module docstring)."""
    c = conflict.coefficients
    big = np.abs(c) > _ZERO * max(1.0, float(np.max(np.abs(c))))
    cs = conflict.columns[big]
    coef = c[big] / c[big][np.argmax(np.abs(c[big]) > 0)]  # the first term positive
    coef = coef / np.max(np.abs(coef))
    involved = [ports[int(cols.port[k])] for k in cs]
    terms = []
    for k, a in zip(cs, coef):
        p = ports[int(cols.port[k])]
        var = "f" if p.causality == FLOW_OUT else "e"
        j = int(cols.g[k]) - p.start
        entry = f"{var}({p.full}[{j}])" if p.dim > 1 else f"{var}({p.full})"
        size = "" if abs(abs(a) - 1.0) < 1e-12 else f"{abs(a):.3g}·"
        terms.append(("+ " if a > 0 else "− ") + size + entry)
    relation = " ".join(terms).removeprefix("+ ") + " = 0"
    names = list(dict.fromkeys(p.full for p in involved))
    owners = list(dict.fromkeys(p.owner for p in involved))
    storages = [o for o in owners if any(p.stores for p in involved if p.owner == o)]
    where = ", ".join(dict.fromkeys(d for d in (describe_port(p) for p in involved) if d))
    if storages and len(storages) == len(owners):
        if all(p.causality == FLOW_OUT for p in involved):
            what = "inertias forced to one velocity"
            remedy = (
                "merge them into one inertia (one mass of their sum), or put a compliance (a spring) "
                "between them"
            )
        elif not any(p.causality == FLOW_OUT for p in involved):
            what = "springs forced to one force"
            remedy = (
                "merge them into one spring (of their combined stiffness), or put an inertia (a mass) "
                "between them"
            )
        else:
            what = "storages whose outputs are tied"
            remedy = "merge the storages, or add compliance or inertia between them"
        head = f"dependent storages ({what}): {', '.join(f'`{s}`' for s in storages)}"
    else:
        head = "outputs fixed twice (over-determined)"
        remedy = "give one of these ports the other causality, or put a storage element between them"
    raise PortError(
        f"causal conflict{label}: {head}; the interconnection{(' (' + where + ')') if where else ''} "
        f"constrains the outputs of {', '.join(f'`{n}`' for n in names)}: {relation}. Remedy: {remedy}."
    )
