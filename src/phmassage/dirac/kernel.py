"""Constant Dirac structures in kernel representation (docs/physics.md §1; paper §II.B.1 with erratum 1).

A Dirac structure on the flow space ℝⁿ is the subspace

    D = {(f, e) ∈ ℝⁿ × ℝⁿ : F f + E e = 0}

of flows f and efforts e, given by ``m × n`` matrices ``E``, ``F`` (``m ≥ n``) with

    E Fᵀ + F Eᵀ = 0,        rank [F | E] = n,

so that ``eᵀf = 0`` for every ``(f, e) ∈ D`` (power continuity) and ``dim D = n``.

Ports: the n flow (and effort) entries are grouped into named ports by ``port_dims``; the power
``eᵀf`` summed over all ports is zero.  :func:`join` and :func:`compose` join structures over
shared ports with the pairing of docs/conventions.md, ``f₁ = f₂``, ``e₁ = −e₂`` (each port's
``eᵀf`` is the power into its own structure, so what enters one leaves the other): the same rule
as a network connection.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy.linalg import null_space

from .._validation import as_matrix, as_vector
from ..errors import DiracError, ParameterError, PortError

__all__ = ["KernelDirac", "compose", "join", "default_tolerance"]

_EPS = np.finfo(float).eps


def default_tolerance(E: np.ndarray, F: np.ndarray) -> float:
    """Tolerance of the check ``max |EFᵀ + FEᵀ| ≤ tol``: ``16 · n · eps · ‖E‖_F ‖F‖_F``.

    Each entry of ``EFᵀ`` is a sum of n products, so its rounding error is below
    ``n · eps · ‖E‖ ‖F‖``; the factor 16 leaves room for matrices that were themselves computed.
    """
    n = max(1, E.shape[1])
    return float(16.0 * n * _EPS * max(np.linalg.norm(E) * np.linalg.norm(F), np.finfo(float).tiny))


def _normalize_ports(port_dims, n: int) -> dict[str, int]:
    if port_dims is None:
        return {"0": n} if n else {}
    if isinstance(port_dims, Mapping):
        items = [(str(k), v) for k, v in port_dims.items()]
    elif isinstance(port_dims, Sequence) and not isinstance(port_dims, str):
        items = []
        for i, p in enumerate(port_dims):
            if isinstance(p, tuple) and len(p) == 2:
                items.append((str(p[0]), p[1]))
            else:
                items.append((str(i), p))
    else:
        raise ParameterError(
            f"`port_dims` must be a mapping name → dim or a sequence of dims; got {port_dims!r}."
        )
    out: dict[str, int] = {}
    for name, d in items:
        if isinstance(d, bool) or not isinstance(d, int | np.integer) or d <= 0:
            raise ParameterError(f"`port_dims` entry `{name}` must be a positive integer; got {d!r}.")
        if name in out:
            raise ParameterError(f"`port_dims` names port `{name}` twice.")
        out[name] = int(d)
    if sum(out.values()) != n:
        raise ParameterError(
            f"`port_dims` must add up to the {n} columns of E and F; got {sum(out.values())} "
            f"({', '.join(f'{k} {v}' for k, v in out.items())})."
        )
    return out


class KernelDirac:
    """A constant Dirac structure ``{(f, e) : F f + E e = 0}``, checked at construction.

    Parameters
    ----------
    E, F : array_like (m, n)
        Kernel matrices acting on the efforts and on the flows, ``m ≥ n``.
    port_dims : mapping str → int, or sequence of int, optional
        Grouping of the n flow/effort entries into ports, in order; default one port ``"0"``.
        A sequence ``(6, 6, 4, 4)`` names the ports ``"0"``, ``"1"``, …
    tol : float, optional
        Absolute tolerance on ``max |EFᵀ + FEᵀ|``; default :func:`default_tolerance`.

    Raises
    ------
    ParameterError
        E and F of different shapes, fewer rows than columns' worth of rank, bad ``port_dims``.
    DiracError
        ``EFᵀ + FEᵀ ≠ 0`` beyond `tol`, or ``rank [F|E] < n``; the message says by how much.

    Notes
    -----
    docs/physics.md §1 (kernel form ``F f + E e = 0``); paper §II.B.1 with erratum 1 (flows in F,
    efforts in F*).  The rank is the numerical rank of ``[F|E]`` with the threshold
    ``max(m, 2n) · eps · σ_max``.

    Examples
    --------
    The junction ``f₁ = f₂``, ``e₁ = −e₂`` of two 1-D ports:

    >>> F = np.array([[1.0, -1.0], [0.0, 0.0]])
    >>> E = np.array([[0.0, 0.0], [1.0, 1.0]])
    >>> d = KernelDirac(E, F, port_dims={"a": 1, "b": 1})
    >>> d.contains(np.array([2.0, -2.0]), np.array([0.5, 0.5]))
    True
    >>> d.power_residual(np.array([2.0, -2.0]), np.array([0.5, 0.5]))
    0.0
    """

    def __init__(self, E, F, *, port_dims=None, tol: float | None = None):
        E = as_matrix("E", E)
        F = as_matrix("F", F)
        if E.shape != F.shape:
            raise ParameterError(f"`E` and `F` must have the same shape; got {E.shape} and {F.shape}.")
        m, n = E.shape
        self.E = E
        self.F = F
        self.n = n
        self.ports = _normalize_ports(port_dims, n)
        offsets, i = {}, 0
        for name, d in self.ports.items():
            offsets[name] = slice(i, i + d)
            i += d
        self._slices = offsets
        if tol is not None:
            tol = float(tol)
            if not tol >= 0:
                raise ParameterError(f"`tol` must be non-negative; got {tol!r}.")
        self.tol = default_tolerance(E, F) if tol is None else tol
        self._norm_FE = float(np.linalg.norm(np.hstack([F, E]), 2)) if E.size else 0.0
        self.check()

    # ------------------------------------------------------------------ checks
    def check(self) -> None:
        """Raise DiracError unless ``EFᵀ + FEᵀ = 0`` (to ``tol``) and ``rank [F|E] = n``."""
        E, F, n = self.E, self.F, self.n
        S = E @ F.T + F @ E.T
        err = float(np.max(np.abs(S))) if S.size else 0.0
        if err > self.tol:
            raise DiracError(
                f"E and F do not define a Dirac structure: max |EFᵀ + FEᵀ| = {err:.1e} "
                f"(tolerance {self.tol:.2g})."
            )
        if n == 0:
            return
        M = np.hstack([F, E])
        sv = np.linalg.svd(M, compute_uv=False)
        thresh = max(M.shape) * _EPS * (sv[0] if sv.size else 0.0)
        rank = int(np.sum(sv > thresh))
        if rank != n:
            smallest = sv[n - 1] if sv.size >= n else 0.0
            raise DiracError(
                f"E and F do not define a Dirac structure: rank [F|E] = {rank}, expected {n} "
                f"(singular value {n} is {smallest:.1e}, threshold {thresh:.1e})."
            )

    def slice(self, port: str) -> slice:
        """Slice of `port` in the stacked flows (and efforts)."""
        try:
            return self._slices[str(port)]
        except KeyError:
            raise PortError(f"unknown port `{port}`; this structure has {', '.join(self.ports)}.") from None

    # ------------------------------------------------------------------ membership
    def power_residual(self, e, f) -> float:
        """Total power ``eᵀf`` of a pair (zero for members), W."""
        e = as_vector("e", e, self.n)
        f = as_vector("f", f, self.n)
        return float(e @ f)

    def contains(self, e, f, *, rtol: float = 1e-10) -> bool:
        """Whether ``‖F f + E e‖ ≤ rtol · ‖[F|E]‖₂ · ‖(f, e)‖`` (membership up to rounding)."""
        e = as_vector("e", e, self.n)
        f = as_vector("f", f, self.n)
        r = float(np.linalg.norm(self.F @ f + self.E @ e))
        scale = self._norm_FE * float(np.hypot(np.linalg.norm(f), np.linalg.norm(e)))
        return bool(r <= rtol * scale)

    def image_basis(self) -> tuple[np.ndarray, np.ndarray]:
        """A basis of D in image representation: columns of ``(f_basis, e_basis)``, each (n, n).

        Every ``(f_basis @ c, e_basis @ c)`` lies in D; the basis is orthonormal in ℝ²ⁿ
        (``scipy.linalg.null_space`` of ``[F|E]``).

        Examples
        --------
        >>> d = KernelDirac(np.array([[0.0, 0.0], [1.0, 1.0]]), np.array([[1.0, -1.0], [0.0, 0.0]]))
        >>> fb, eb = d.image_basis()
        >>> float(np.abs(eb.T @ fb + fb.T @ eb).max()) < 1e-15
        True
        """
        N = null_space(np.hstack([self.F, self.E]))
        return N[: self.n].copy(), N[self.n :].copy()

    def kernel_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """``(E, F)`` with exactly n rows spanning the same row space (orthonormal rows of [F|E])."""
        M = np.hstack([self.F, self.E])
        U, s, Vt = np.linalg.svd(M, full_matrices=False)
        rows = Vt[: self.n]
        return rows[:, self.n :].copy(), rows[:, : self.n].copy()

    def __repr__(self) -> str:
        ports = ", ".join(f"{k}: {v}" for k, v in self.ports.items())
        return f"KernelDirac(n={self.n}, rows={self.E.shape[0]}, ports={{{ports}}})"


def join(structures: Mapping[str, KernelDirac], bonds) -> KernelDirac:
    """One Dirac structure from named structures whose ports are joined pairwise by `bonds`.

    Parameters
    ----------
    structures : mapping name → KernelDirac
        The structures; their ports are named ``"name.port"`` here.
    bonds : sequence of (str, str)
        Pairs of ports ``("a.p", "b.q")`` (of the same or of different structures, equal dims)
        joined by the pairing of docs/conventions.md, ``f₁ = f₂``, ``e₁ = −e₂``; each port at
        most once.

    Returns
    -------
    KernelDirac
        On the ports left open, named ``"name.port"``, in the order of `structures` and of their
        ports.

    Raises
    ------
    PortError
        An unknown port, a port bonded twice, dimensions that differ.
    DiracError
        The result fails the checks (only through rounding: a composition of Dirac structures is
        Dirac).

    Notes
    -----
    With ``(f_s, e_s) := (f₁, e₁)`` on each bond the rows of all structures read

        F_open f + E_open e + M (f_s; e_s) = 0,   M = [F₁ₛ + F₂ₛ,  E₁ₛ − E₂ₛ] per bond,

    and the shared variables are eliminated by the left null space L of M: ``(L E_open, L F_open)``
    is Dirac (Cervera, van der Schaft, Baños 2007).

    Examples
    --------
    A lever of ratio 2 (``f₁ = 2f₀``, ``e₀ = −2e₁``) joined to a gear of ratio 1.5 is a lever of 3:

    >>> lever = KernelDirac([[1.0, 2.0], [0.0, 0.0]], [[0.0, 0.0], [-2.0, 1.0]], port_dims=[1, 1])
    >>> gear = KernelDirac([[1.0, 1.5], [0.0, 0.0]], [[0.0, 0.0], [-1.5, 1.0]], port_dims=[1, 1])
    >>> both = join({"lever": lever, "gear": gear}, [("lever.1", "gear.0")])
    >>> list(both.ports), both.contains(np.array([-3.0, 1.0]), np.array([1.0, 3.0]))
    (['lever.0', 'gear.1'], True)
    """
    items = []
    for name, d in structures.items():
        if not isinstance(d, KernelDirac):
            raise ParameterError(f"structure `{name}` must be a KernelDirac; got {type(d).__name__}.")
        items.append((str(name), d))
    where: dict[str, tuple[int, slice, int]] = {}  # full port -> (structure index, columns, dim)
    for k, (name, d) in enumerate(items):
        for p, dim in d.ports.items():
            where[f"{name}.{p}"] = (k, d.slice(p), dim)
    bonded: dict[str, str] = {}
    for a, b in bonds:
        for p in (a, b):
            if p not in where:
                raise PortError(f"unknown port `{p}` in bond ({a}, {b}); ports: {', '.join(where)}.")
            if p in bonded:
                raise PortError(f"port `{p}` is bonded twice (to `{bonded[p]}` and in ({a}, {b})).")
        if a == b:
            raise PortError(f"cannot bond port `{a}` to itself.")
        if where[a][2] != where[b][2]:
            raise PortError(
                f"cannot bond `{a}` (dim {where[a][2]}) to `{b}` (dim {where[b][2]}): dimensions differ."
            )
        bonded[a], bonded[b] = b, a
    offsets, m = [], 0
    for _, d in items:
        offsets.append(m)
        m += d.E.shape[0]
    open_ports = [(p, w) for p, w in where.items() if p not in bonded]
    n_open = sum(w[2] for _, w in open_ports)
    F_open, E_open = np.zeros((m, n_open)), np.zeros((m, n_open))
    j = 0
    for _, (k, cols, dim) in open_ports:
        d, r = items[k][1], offsets[k]
        F_open[r : r + d.E.shape[0], j : j + dim] = d.F[:, cols]
        E_open[r : r + d.E.shape[0], j : j + dim] = d.E[:, cols]
        j += dim
    n_shared = sum(where[a][2] for a, _ in bonds)
    M = np.zeros((m, 2 * n_shared))
    j = 0
    for a, b in bonds:
        dim = where[a][2]
        for p, sign in ((a, 1.0), (b, -1.0)):  # f_b = f_a, e_b = −e_a
            k, cols, _ = where[p]
            d, r = items[k][1], offsets[k]
            rows = slice(r, r + d.E.shape[0])
            M[rows, j : j + dim] += d.F[:, cols]
            M[rows, n_shared + j : n_shared + j + dim] += sign * d.E[:, cols]
        j += dim
    L = null_space(M.T).T if n_shared else np.eye(m)
    F, E = L @ F_open, L @ E_open
    # L is orthonormal: the rounding scales with the operands' norms
    tol = max([d.tol for _, d in items] + [default_tolerance(E, F)])
    names = {p: w[2] for p, w in open_ports}
    return KernelDirac(E, F, port_dims=names or None, tol=tol)


def _shared_pairs(d1: KernelDirac, d2: KernelDirac, shared) -> list[tuple[str, str]]:
    if isinstance(shared, str):
        shared = [shared]
    pairs = []
    for item in shared:
        if isinstance(item, tuple | list) and len(item) == 2:
            a, b = str(item[0]), str(item[1])
        else:
            a = b = str(item)
        for d, p, which in ((d1, a, "d1"), (d2, b, "d2")):
            if p not in d.ports:
                raise PortError(f"shared port `{p}` is not a port of `{which}`; it has {', '.join(d.ports)}.")
        if d1.ports[a] != d2.ports[b]:
            raise PortError(
                f"cannot share `{a}` of d1 (dim {d1.ports[a]}) with `{b}` of d2 (dim {d2.ports[b]}): "
                "dimensions differ."
            )
        pairs.append((a, b))
    for k, idx in ((0, "d1"), (1, "d2")):
        names = [p[k] for p in pairs]
        if len(set(names)) != len(names):
            raise PortError(f"a port of `{idx}` is shared twice in {pairs}.")
    return pairs


def compose(d1: KernelDirac, d2: KernelDirac, shared) -> KernelDirac:
    """Compose two Dirac structures over shared ports: ``f₁ = f₂``, ``e₁ = −e₂`` on each.

    The pairing of docs/conventions.md (the same as :meth:`NetworkBuilder.connect
    <phmassage.network.NetworkBuilder.connect>` and the network's interconnection elements):
    what one structure's port variables carry into it, the other's carry out of it.

    Parameters
    ----------
    d1, d2 : KernelDirac
    shared : sequence
        Shared ports: names present in both, or pairs ``(port of d1, port of d2)``.

    Returns
    -------
    KernelDirac
        On the remaining ports of d1 then of d2 (names kept; a name left in both becomes
        ``"d1.name"`` and ``"d2.name"``).

    Notes
    -----
    :func:`join` of ``{"d1": d1, "d2": d2}`` over the shared pairs, ports renamed.

    Examples
    --------
    Two junctions ``f_a = f_b``, ``e_a = −e_b`` in series are the same junction:

    >>> F = np.array([[1.0, -1.0], [0.0, 0.0]]); E = np.array([[0.0, 0.0], [1.0, 1.0]])
    >>> a = KernelDirac(E, F, port_dims={"x": 1, "s": 1})
    >>> b = KernelDirac(E, F, port_dims={"s": 1, "y": 1})
    >>> c = compose(a, b, ["s"])
    >>> list(c.ports), c.contains(np.array([1.0, -1.0]), np.array([2.0, 2.0]))
    (['x', 'y'], True)
    """
    if not isinstance(d1, KernelDirac) or not isinstance(d2, KernelDirac):
        raise ParameterError("`d1` and `d2` must be KernelDirac instances.")
    pairs = _shared_pairs(d1, d2, shared)
    joined = join({"d1": d1, "d2": d2}, [(f"d1.{a}", f"d2.{b}") for a, b in pairs])
    r1 = [p for p in d1.ports if p not in {a for a, _ in pairs}]
    r2 = [p for p in d2.ports if p not in {b for _, b in pairs}]
    clash = set(r1) & set(r2)
    names = {}
    for full, dim in joined.ports.items():
        which, p = full.split(".", 1)
        names[full if p in clash else p] = dim
    return KernelDirac(joined.E, joined.F, port_dims=names or None, tol=joined.tol)
