"""Reduction of an implicit PH system in kernel form to the explicit input–state–output form.

The implicit PH system (paper §II.B.2 with docs/errata.md errata 1–2) is

    (f, e) = (−ẋ, f_b, ∂H/∂x, e_b) ∈ D,     D = {F f + E e = 0},

with the first ``n_states`` flow/effort entries the storage port.  For a split of the boundary
ports into effort-input ports b1 (u = e_b1, y = f_b1) and flow-input ports b2 (u = f_b2,
y = e_b2), swapping the b2 columns of E and F gives

    F̃ = (F_x  F_b1  E_b2),   Ẽ = (E_x  E_b1  F_b2),   F̃ (−ẋ; y) + Ẽ (∂H/∂x; u) = 0,

``F̃Ẽᵀ + ẼF̃ᵀ = 0``; if F̃ is invertible the split is admissible and ``K = F̃⁻¹Ẽ`` is skew,

    K = [[J, g], [−gᵀ, −S]]   ⇒   ẋ = J ∂H/∂x + g u,   y = gᵀ ∂H/∂x + S u

(erratum 2: the lower-left block is −gᵀ).  Resistive ports closed by ``u_r = −R_r y_r``
(``R_r ⪰ 0``; the resistor absorbs ``−u_rᵀy_r = y_rᵀR_r y_r ≥ 0``) add dissipation; the general
result is the PH form with feedthrough (van der Schaft & Jeltsema 2014, §4.1)

    ẋ = (J − R) ∂H/∂x + (g − G_c) u,     y = (g + G_c)ᵀ ∂H/∂x + (S + P) u,
    [[R, G_c], [G_cᵀ, P]] ⪰ 0,

``G_c`` (``cross``) being nonzero only when a resistor couples the states to an open port.
Then ``Ḣ = yᵀu − [∂H; u]ᵀ [[R, G_c], [G_cᵀ, P]] [∂H; u]``.

Sign of P: with ``uᵀy`` the power *into* the system (docs/conventions.md) a resistive
feedthrough enters as ``+P u`` with ``P ⪰ 0`` (a damper's ``y = c v``); written ``(S − P)u`` the
same P would be ⪯ 0.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .._validation import as_matrix, require_psd
from ..errors import DiracError, ParameterError, PortError
from .kernel import KernelDirac

__all__ = [
    "ExplicitPH",
    "KernelForm",
    "reduce_to_explicit",
    "close_resistive_ports",
    "explicit_to_kernel",
]

_EPS = np.finfo(float).eps


@dataclass(frozen=True, eq=False)
class ExplicitPH:
    """An explicit PH system ``ẋ = (J − R)e + (g − cross)u``, ``y = (g + cross)ᵀe + (S + P)u``.

    Attributes
    ----------
    J : ndarray (n, n)
        Skew-symmetric interconnection.
    R : ndarray (n, n)
        Symmetric PSD dissipation.
    g : ndarray (n, m)
        Input matrix.
    S : ndarray (m, m)
        Skew-symmetric (lossless) feedthrough.
    P : ndarray (m, m)
        Symmetric PSD (resistive) feedthrough.
    cross : ndarray (n, m)
        Resistive state–input coupling ``G_c`` (zero unless a resistor joins states and ports).
    inputs : tuple of (str, str, int)
        The input ports in order: ``(port, "effort" | "flow", dim)``.
    """

    J: np.ndarray
    R: np.ndarray
    g: np.ndarray
    S: np.ndarray
    P: np.ndarray
    cross: np.ndarray
    inputs: tuple = ()

    @property
    def n_states(self) -> int:
        return self.J.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.g.shape[1]

    def input_slice(self, port: str) -> slice:
        """Slice of input port `port` in ``u`` (and ``y``)."""
        i = 0
        for name, _, d in self.inputs:
            if name == port:
                return slice(i, i + d)
            i += d
        raise PortError(f"unknown input port `{port}`; inputs are {', '.join(p for p, _, _ in self.inputs)}.")

    def state_derivative(self, e: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``ẋ = (J − R)e + (g − cross)u`` for the effort ``e = ∂H/∂x``."""
        return (self.J - self.R) @ e + (self.g - self.cross) @ u

    def output(self, e: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``y = (g + cross)ᵀe + (S + P)u``."""
        return (self.g + self.cross).T @ e + (self.S + self.P) @ u

    def dissipation_matrix(self) -> np.ndarray:
        """``[[R, cross], [crossᵀ, P]]`` (⪰ 0); ``Ḣ = yᵀu − [e; u]ᵀ(this)[e; u]``."""
        return np.block([[self.R, self.cross], [self.cross.T, self.P]])


@dataclass(frozen=True)
class KernelForm:
    """An explicit system written as a Dirac structure plus resistive closures.

    ``reduce_to_explicit(kf.dirac, kf.n_states, inputs=kf.inputs, resistive=kf.resistive)``
    gives back the explicit system.
    """

    dirac: KernelDirac
    n_states: int
    inputs: dict
    resistive: dict


# ---------------------------------------------------------------------------------------------- helpers
def _boundary_ports(dirac: KernelDirac, n_states: int) -> list[str]:
    out = []
    for name in dirac.ports:
        sl = dirac.slice(name)
        if sl.start < n_states < sl.stop:
            raise ParameterError(
                f"`n_states` = {n_states} splits port `{name}` (entries {sl.start}..{sl.stop - 1}); "
                "the storage entries must be whole leading ports."
            )
        if sl.start >= n_states:
            out.append(name)
    return out


def _input_kinds(inputs, boundary: list[str]) -> dict[str, str]:
    if inputs is None or isinstance(inputs, str):
        kind = "effort" if inputs is None else inputs
        kinds = dict.fromkeys(boundary, kind)
    elif isinstance(inputs, Mapping):
        kinds = {}
        for k, v in inputs.items():
            if str(k) not in boundary:
                raise PortError(f"`inputs` names `{k}`, which is not a boundary port; they are {boundary}.")
            kinds[str(k)] = v
        missing = [b for b in boundary if b not in kinds]
        if missing:
            raise PortError(
                "`inputs` must give the input ('effort' or 'flow') of every boundary port; "
                f"missing {missing}."
            )
    else:
        seq = list(inputs)
        if len(seq) != len(boundary):
            raise PortError(f"`inputs` must have one entry per boundary port {boundary}; got {len(seq)}.")
        kinds = dict(zip(boundary, seq))
    for k, v in kinds.items():
        if v not in ("effort", "flow"):
            raise ParameterError(f"`inputs` of port `{k}` must be 'effort' or 'flow'; got {v!r}.")
    return kinds


def _skew(A):
    return 0.5 * (A - A.T)


def _sym(A):
    return 0.5 * (A + A.T)


# ---------------------------------------------------------------------------------------------- reduction
def reduce_to_explicit(dirac: KernelDirac, n_states: int, inputs=None, *, resistive=None) -> ExplicitPH:
    """Explicit PH form of the implicit system ``(−ẋ, f_b, ∂H/∂x, e_b) ∈ D``.

    Parameters
    ----------
    dirac : KernelDirac
        The structure; its first ``n_states`` entries (whole ports) are the storage port.
    n_states : int
        Number of states n.
    inputs : None, str, mapping or sequence
        The input of every boundary port: ``"effort"`` (b1: u = e, y = f) or ``"flow"``
        (b2: u = f, y = e); a single string for all; default all ``"effort"``.
    resistive : mapping port → resistance, optional
        Boundary ports closed by resistors ``u_r = −R_r y_r`` (R_r a PSD matrix of the port's
        dim, or a non-negative scalar); they disappear from the inputs (see
        :func:`close_resistive_ports`).

    Returns
    -------
    ExplicitPH

    Raises
    ------
    DiracError
        The split is inadmissible: ``F̃ = (F_x F_b1 E_b2)`` is singular.
    ParameterError, PortError
        Bad ``n_states`` or ``inputs``.

    Notes
    -----
    Paper §II.B.2 with docs/errata.md errata 1–2; see the module docstring.  A representation with
    more rows than n is first compressed to n orthonormal rows (:meth:`KernelDirac.kernel_rows`).

    Examples
    --------
    A mass (state p) with one force port: ``f_x = −ṗ``, ``ṗ = e_b``, ``f_b = ∂H/∂p``:

    >>> F = np.eye(2); E = np.array([[0.0, 1.0], [-1.0, 0.0]])
    >>> d = KernelDirac(E, F, port_dims={"x": 1, "b": 1})
    >>> ph = reduce_to_explicit(d, 1)
    >>> ph.J, ph.g
    (array([[0.]]), array([[1.]]))
    """
    if not isinstance(dirac, KernelDirac):
        raise ParameterError(f"`dirac` must be a KernelDirac; got {type(dirac).__name__}.")
    if (
        isinstance(n_states, bool)
        or not isinstance(n_states, int | np.integer)
        or not 0 <= n_states <= dirac.n
    ):
        raise ParameterError(f"`n_states` must be an integer in [0, {dirac.n}]; got {n_states!r}.")
    n_states = int(n_states)
    boundary = _boundary_ports(dirac, n_states)
    kinds = _input_kinds(inputs, boundary)
    E, F = dirac.kernel_rows() if dirac.E.shape[0] != dirac.n else (dirac.E, dirac.F)
    Ft = F.copy()
    Et = E.copy()
    for name in boundary:
        if kinds[name] == "flow":
            sl = dirac.slice(name)
            Ft[:, sl] = E[:, sl]
            Et[:, sl] = F[:, sl]
    sv = np.linalg.svd(Ft, compute_uv=False) if dirac.n else np.zeros(0)
    if dirac.n and sv[-1] <= 100 * dirac.n * _EPS * sv[0]:
        flows = [b for b in boundary if kinds[b] == "flow"]
        efforts = [b for b in boundary if kinds[b] == "effort"]
        raise DiracError(
            f"inadmissible port split: F̃ = (F_x F_b1 E_b2) is singular (σ_min/σ_max = {sv[-1] / sv[0]:.1e}) "
            f"with effort inputs {efforts or 'none'} and flow inputs {flows or 'none'}. "
            "Hint: change the causality (input) of a boundary port."
        )
    K = np.linalg.solve(Ft, Et) if dirac.n else np.zeros((0, 0))
    n = n_states
    J = _skew(K[:n, :n])
    g = 0.5 * (K[:n, n:] - K[n:, :n].T)
    S = -_skew(K[n:, n:])
    m = dirac.n - n
    dims = [(b, kinds[b], dirac.ports[b]) for b in boundary]
    ph = ExplicitPH(J, np.zeros((n, n)), g, S, np.zeros((m, m)), np.zeros((n, m)), tuple(dims))
    if resistive:
        ph = close_resistive_ports(ph, resistive)
    return ph


def close_resistive_ports(ph: ExplicitPH, resistive) -> ExplicitPH:
    """Close input ports of `ph` with resistors ``u_r = −R_r y_r``.

    Parameters
    ----------
    ph : ExplicitPH
    resistive : mapping port → resistance
        ``R_r``: a symmetric PSD matrix of the port's dim, or a non-negative scalar (times I).

    Returns
    -------
    ExplicitPH
        Without the closed ports; ``R``, ``P`` and ``cross`` carry the added dissipation.

    Notes
    -----
    With ``ẋ = A e + B u``, ``y = C e + D u`` split into resistive (r) and open (o) inputs:
    ``y_r = W(C_r e + D_ro u_o)``, ``W = (I + D_rr R_r)⁻¹`` (invertible because ``sym D ⪰ 0``,
    ``R_r ⪰ 0``), ``u_r = −R_r y_r``; then ``A' = A − B_r R_r W C_r`` etc., and the new
    ``J, R, g, cross, S, P`` are the skew and symmetric parts.  Power: the resistor absorbs
    ``y_rᵀR_r y_r ≥ 0``.

    Examples
    --------
    >>> ph = ExplicitPH(np.zeros((1, 1)), np.zeros((1, 1)), np.array([[1.0]]), np.zeros((1, 1)),
    ...                 np.zeros((1, 1)), np.zeros((1, 1)), (("r", "effort", 1),))
    >>> close_resistive_ports(ph, {"r": 2.0}).R
    array([[2.]])
    """
    if not isinstance(resistive, Mapping):
        raise ParameterError(
            f"`resistive` must be a mapping port → resistance; got {type(resistive).__name__}."
        )
    r_idx, blocks = [], []
    for port, Rr in resistive.items():
        sl = ph.input_slice(str(port))
        d = sl.stop - sl.start
        if np.ndim(Rr) == 0:
            v = float(Rr)
            if not (np.isfinite(v) and v >= 0):
                raise ParameterError(
                    f"resistance of port `{port}` must be non-negative and finite; got {Rr!r}."
                )
            Rr = v * np.eye(d)
        else:
            Rr = require_psd(f"resistive['{port}']", Rr, d)
        r_idx.extend(range(sl.start, sl.stop))
        blocks.append(Rr)
    m = ph.n_inputs
    r = np.array(r_idx, dtype=int)
    o = np.array([i for i in range(m) if i not in set(r_idx)], dtype=int)
    Rr = np.zeros((r.size, r.size))
    i = 0
    for b in blocks:
        Rr[i : i + b.shape[0], i : i + b.shape[0]] = b
        i += b.shape[0]
    A = ph.J - ph.R
    B = ph.g - ph.cross
    C = (ph.g + ph.cross).T
    D = ph.S + ph.P
    W = np.linalg.inv(np.eye(r.size) + D[np.ix_(r, r)] @ Rr)
    Q = Rr @ W
    A2 = A - B[:, r] @ Q @ C[r]
    B2 = B[:, o] - B[:, r] @ Q @ D[np.ix_(r, o)]
    C2 = C[o] - D[np.ix_(o, r)] @ Q @ C[r]
    D2 = D[np.ix_(o, o)] - D[np.ix_(o, r)] @ Q @ D[np.ix_(r, o)]
    closed = {str(p) for p in resistive}
    inputs = tuple(p for p in ph.inputs if p[0] not in closed)
    return ExplicitPH(
        _skew(A2),
        -_sym(A2),
        0.5 * (B2 + C2.T),
        _skew(D2),
        _sym(D2),
        0.5 * (C2.T - B2),
        inputs,
    )


def explicit_to_kernel(J, R, g, *, mix=None) -> KernelForm:
    """Write ``ẋ = (J − R)e + g u``, ``y = gᵀe`` as a Dirac structure with a resistive port.

    Parameters
    ----------
    J : array_like (n, n)
        Skew-symmetric.
    R : array_like (n, n) or None
        Symmetric PSD; None or zero for a lossless system (no resistive port).
    g : array_like (n, m)
    mix : array_like, optional
        An invertible matrix premultiplying E and F (another kernel representation of the same
        structure; tests use a random one).

    Returns
    -------
    KernelForm
        Ports ``"x"`` (n), ``"resistive"`` (n, if R ≠ 0), ``"input"`` (m, if m > 0); inputs
        ``"effort"``; ``resistive = {"resistive": R}``.

    Notes
    -----
    The lossless core ``ẋ = J e + u_r + g u``, ``y_r = e``, ``y = gᵀe`` has ``F = I``,
    ``E = K = [[J, I, g], [−I, 0, 0], [−gᵀ, 0, 0]]`` (skew, so ``EFᵀ + FEᵀ = K + Kᵀ = 0``);
    closing ``u_r = −R y_r`` gives ``−R e``.

    Examples
    --------
    >>> kf = explicit_to_kernel([[0.0, 1.0], [-1.0, 0.0]], np.diag([0.0, 0.3]), [[0.0], [1.0]])
    >>> ph = reduce_to_explicit(kf.dirac, kf.n_states, inputs=kf.inputs, resistive=kf.resistive)
    >>> bool(np.allclose(ph.R, np.diag([0.0, 0.3])))
    True
    """
    J = as_matrix("J", J)
    n = J.shape[0]
    if J.shape != (n, n) or np.max(np.abs(J + J.T), initial=0.0) > 1e-12 * max(
        1.0, np.max(np.abs(J), initial=0)
    ):
        raise ParameterError("`J` must be square and skew-symmetric.")
    g = as_matrix("g", g, (n, None))
    m = g.shape[1]
    has_r = R is not None and np.any(np.asarray(R, dtype=float) != 0)
    Rm = require_psd("R", R, n) if has_r else None
    nr = n if has_r else 0
    N = n + nr + m
    K = np.zeros((N, N))
    K[:n, :n] = J
    if has_r:
        K[:n, n : n + nr] = np.eye(n)
        K[n : n + nr, :n] = -np.eye(n)
    K[:n, n + nr :] = g
    K[n + nr :, :n] = -g.T
    F = np.eye(N)
    E = K
    if mix is not None:
        M = as_matrix("mix", mix, (N, N))
        if np.linalg.cond(M) > 1e12:
            raise ParameterError("`mix` must be invertible (condition number below 1e12).")
        F, E = M @ F, M @ E
    ports = {"x": n} if n else {}
    if has_r:
        ports["resistive"] = nr
    if m:
        ports["input"] = m
    d = KernelDirac(E, F, port_dims=ports or None)
    inputs = {p: "effort" for p in ports if p != "x"}
    return KernelForm(d, n, inputs, {"resistive": Rm} if has_r else {})
