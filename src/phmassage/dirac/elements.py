"""The Dirac structures of the interconnection elements: junctions, transformers, gyrators.

Each is a constant :class:`~phmassage.dirac.kernel.KernelDirac` on ports ``"0"``, ``"1"``, …,
whose variables ``(f, e)`` carry ``eᵀf`` into the element (docs/conventions.md):

* 1-junction (common flow): ``f_i = s_i f``, ``Σ s_i e_i = 0``;
* 0-junction (common effort): ``e_i = s_i e``, ``Σ s_i f_i = 0``;
* transformer ``N`` (d₁ × d₀): ``f₁ = N f₀``, ``e₀ = −Nᵀ e₁``;
* gyrator ``G`` (d₁ × d₀): ``e₁ = G f₀``, ``e₀ = −Gᵀ f₁``.

:mod:`phmassage.network.elements` makes network elements of them
(``NetworkBuilder.one_junction``, ``.transformer``, …).
"""

from __future__ import annotations

import numpy as np

from .._validation import as_matrix, require_finite
from ..errors import ParameterError
from .kernel import KernelDirac

__all__ = ["junction_dirac", "transformer_dirac", "gyrator_dirac", "as_ratio"]


def junction_dirac(common: str, n_ports: int, dim: int = 1, signs=None) -> KernelDirac:
    """The Dirac structure of a 1-junction (``common="flow"``) or a 0-junction (``"effort"``).

    Parameters
    ----------
    common : {"flow", "effort"}
        The variable all ports share (up to their sign).
    n_ports : int
        Number of ports (≥ 2), named ``"0"``, ``"1"``, …
    dim : int
        Dimension of every port.
    signs : sequence of ±1, optional
        Orientation ``s_i`` of each port; default all +1.

    Returns
    -------
    KernelDirac
        1-junction: rows ``s₀f₀ − s_i f_i = 0`` (i ≥ 1) and ``Σ s_i e_i = 0``; a 0-junction
        swaps f and e.

    Examples
    --------
    >>> d = junction_dirac("flow", 3, signs=(1, -1, 1))
    >>> d.contains(np.array([1.0, 3.0, 2.0]), np.array([2.0, -2.0, 2.0]))
    True
    """
    if common not in ("flow", "effort"):
        raise ParameterError(f"`common` must be 'flow' or 'effort'; got {common!r}.")
    if isinstance(n_ports, bool) or not isinstance(n_ports, int | np.integer) or n_ports < 2:
        raise ParameterError(f"`n_ports` must be an integer ≥ 2 (a junction joins ports); got {n_ports!r}.")
    if isinstance(dim, bool) or not isinstance(dim, int | np.integer) or dim < 1:
        raise ParameterError(f"`dim` must be a positive integer; got {dim!r}.")
    n_ports, dim = int(n_ports), int(dim)
    if signs is None:
        s = np.ones(n_ports)
    else:
        s = np.array(signs, dtype=float).reshape(-1)
        if s.shape != (n_ports,) or not np.all(np.abs(s) == 1.0):
            raise ParameterError(
                f"`signs` must be {n_ports} entries, each +1 or -1 (the orientation of each port); "
                f"got {signs!r}."
            )
    n = n_ports * dim
    shared = np.zeros((n, n))  # rows on the common variable: s0 v0 − s_i v_i = 0
    balance = np.zeros((n, n))  # rows on the other: Σ s_i w_i = 0
    eye = np.eye(dim)
    for i in range(1, n_ports):
        rows = slice((i - 1) * dim, i * dim)
        shared[rows, :dim] = s[0] * eye
        shared[rows, i * dim : (i + 1) * dim] = -s[i] * eye
    last = slice((n_ports - 1) * dim, n)
    for i in range(n_ports):
        balance[last, i * dim : (i + 1) * dim] = s[i] * eye
    F, E = (shared, balance) if common == "flow" else (balance, shared)
    return KernelDirac(E, F, port_dims=[dim] * n_ports)


def as_ratio(name: str, value) -> np.ndarray:
    """`value` as a matrix: a nonzero finite scalar as 1 × 1, or a finite matrix that is not zero."""
    if np.ndim(value) == 0:
        v = require_finite(name, value)
        if v == 0.0:
            raise ParameterError(f"`{name}` must be nonzero (a zero {name} disconnects the ports); got 0.")
        return np.array([[v]])
    M = as_matrix(name, value)
    if not np.any(M):
        raise ParameterError(
            f"`{name}` must be a nonzero matrix (a zero {name} disconnects the ports); got zeros of "
            f"shape {M.shape}."
        )
    return M


def _two_port(M):
    """Zero ``(E, F)`` (n × n, n = d₀ + d₁) of a two-port coupled by the d₁ × d₀ matrix `M`, and d₀, d₁."""
    d1, d0 = M.shape
    n = d0 + d1
    return np.zeros((n, n)), np.zeros((n, n)), d0, d1


def transformer_dirac(ratio) -> KernelDirac:
    """``f₁ = N f₀``, ``e₀ = −Nᵀ e₁`` on ports ``"0"`` (dim d₀) and ``"1"`` (dim d₁), N d₁ × d₀.

    Examples
    --------
    >>> transformer_dirac(2.0).contains(np.array([-4.0, 2.0]), np.array([1.0, 2.0]))
    True
    """
    N = as_ratio("ratio", ratio)
    E, F, d0, d1 = _two_port(N)
    F[:d1, :d0] = -N  # f₁ − N f₀ = 0
    F[:d1, d0:] = np.eye(d1)
    E[d1:, :d0] = np.eye(d0)  # e₀ + Nᵀ e₁ = 0
    E[d1:, d0:] = N.T
    return KernelDirac(E, F, port_dims=[d0, d1])


def gyrator_dirac(modulus) -> KernelDirac:
    """``e₁ = G f₀``, ``e₀ = −Gᵀ f₁`` on ports ``"0"`` (dim d₀) and ``"1"`` (dim d₁), G d₁ × d₀.

    Examples
    --------
    >>> gyrator_dirac(3.0).contains(np.array([-6.0, 3.0]), np.array([1.0, 2.0]))
    True
    """
    G = as_ratio("modulus", modulus)
    E, F, d0, d1 = _two_port(G)
    F[:d1, :d0] = -G  # e₁ − G f₀ = 0
    E[:d1, d0:] = np.eye(d1)
    F[d1:, d0:] = G.T  # e₀ + Gᵀ f₁ = 0
    E[d1:, :d0] = np.eye(d0)
    return KernelDirac(E, F, port_dims=[d0, d1])
