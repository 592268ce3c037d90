"""Switched Dirac structures and the contact Dirac structure (docs/physics.md §7, erratum 10).

* :class:`SwitchedDirac` — one checked :class:`~phmassage.dirac.kernel.KernelDirac` per mode.
* :func:`contact_dirac` — the corrected contact structure of docs/physics.md §7 on the ports
  ``(W_hum, V_hum)``, ``(W_head, V_head)`` (ℝ⁶, one frame A) and ``(w_stor, V_stor)``,
  ``(w_diss, V_diss)`` (ℝ⁴, contact frame C), with ``G = P Ad_{T_CA}`` (4×6).
* :func:`paper_contact_dirac` — the E, F printed in the paper (§V.C.1); not Dirac for s = 0.
* :class:`ContactJunction` — the constant core of the contact structure, in contact-frame
  coordinates, reduced once per mode; :meth:`ContactJunction.apply` is the run-time map.

Switch: ``s = 1`` separated (Δ > 0), ``s = 0`` contact (docs/physics.md §1, erratum 9).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .._validation import as_matrix, require_finite
from ..errors import DiracError, ParameterError
from . import explicit as _explicit
from .kernel import KernelDirac

__all__ = [
    "SwitchedDirac",
    "contact_dirac",
    "contact_matrices",
    "paper_contact_dirac",
    "ContactJunction",
    "CONTACT_PORTS",
]

#: Rows 1, 2, 3, 6 of I₆: ξ = P V = (v_x, v_y, v_z, ω_z) (= lie.split.CONTACT_PROJECTION).
_P = np.eye(6)[[0, 1, 2, 5]]
_P.setflags(write=False)

#: Port names and dims of the contact structure, in order.
CONTACT_PORTS = {"hum": 6, "head": 6, "stor": 4, "diss": 4}


class SwitchedDirac:
    """One Dirac structure per discrete mode, all on the same ports, each checked.

    Parameters
    ----------
    modes : mapping name → KernelDirac, or sequence of KernelDirac
        The structures; a sequence gets the mode names ``"0"``, ``"1"``, …

    Raises
    ------
    ParameterError
        No modes, or an entry that is not a KernelDirac.
    DiracError
        A mode fails the kernel checks, or the modes have different ports.

    Examples
    --------
    >>> G = np.eye(6)[[0, 1, 2, 5]]
    >>> sd = SwitchedDirac({"separated": contact_dirac(1.0, G), "contact": contact_dirac(0.0, G)})
    >>> sd.modes, sd["contact"].n
    (('separated', 'contact'), 20)
    """

    def __init__(self, modes):
        if isinstance(modes, Mapping):
            items = [(str(k), v) for k, v in modes.items()]
        elif isinstance(modes, Sequence):
            items = [(str(i), v) for i, v in enumerate(modes)]
        else:
            raise ParameterError(f"`modes` must be a mapping or a sequence of KernelDirac; got {modes!r}.")
        if not items:
            raise ParameterError("`modes` must contain at least one Dirac structure.")
        for name, d in items:
            if not isinstance(d, KernelDirac):
                raise ParameterError(f"mode `{name}` must be a KernelDirac; got {type(d).__name__}.")
            try:
                d.check()
            except DiracError as exc:
                raise DiracError(f"mode `{name}`: {exc}") from None
        ports0 = items[0][1].ports
        for name, d in items[1:]:
            if d.ports != ports0:
                raise DiracError(
                    f"mode `{name}` has ports {d.ports}, mode `{items[0][0]}` has {ports0}; "
                    "every mode must act on the same ports."
                )
        self.modes = tuple(n for n, _ in items)
        self._diracs = tuple(d for _, d in items)
        self.ports = dict(ports0)

    def __len__(self) -> int:
        return len(self._diracs)

    def __getitem__(self, mode) -> KernelDirac:
        if isinstance(mode, str):
            if mode not in self.modes:
                raise ParameterError(f"unknown mode `{mode}`; modes are {self.modes}.")
            return self._diracs[self.modes.index(mode)]
        i = int(mode)
        if not 0 <= i < len(self._diracs):
            raise ParameterError(f"mode index {i} out of range; there are {len(self._diracs)} modes.")
        return self._diracs[i]

    def reduce(self, n_states: int, inputs=None, *, resistive=None) -> tuple:
        """:func:`~phmassage.dirac.explicit.reduce_to_explicit` of every mode (call once, keep the result)."""
        return tuple(
            _explicit.reduce_to_explicit(d, n_states, inputs, resistive=resistive) for d in self._diracs
        )

    def __repr__(self) -> str:
        return f"SwitchedDirac(modes={self.modes}, n={self._diracs[0].n})"


# ---------------------------------------------------------------------------------------------- contact
def contact_matrices(s: float, G: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The E, F of docs/physics.md §7 for any k×q coupling G (G = P Ad_{T_CA} is 4×6); no checks.

    Rows ``(W_hum, W_head)`` then ``(V_stor, V_diss)``; columns in the order of
    ``e = (W_hum, W_head, w_stor, w_diss)``, ``f = (V_hum, V_head, V_stor, V_diss)``.
    """
    k, q = G.shape
    n = 2 * q + 2 * k
    E = np.zeros((n, n))
    F = np.zeros((n, n))
    a, b, c = q, 2 * q, 2 * q + k
    E[:a, :a] = np.eye(q)
    E[a:b, a:b] = np.eye(q)
    E[:a, b:c] = (s - 1.0) * G.T
    E[:a, c:] = (s - 1.0) * G.T
    E[a:b, b:c] = (1.0 - s) * G.T
    E[a:b, c:] = (1.0 - s) * G.T
    for r in (slice(b, c), slice(c, n)):
        F[r, :a] = (s - 1.0) * G
        F[r, a:b] = (1.0 - s) * G
    F[b:c, b:c] = -np.eye(k)
    F[c:, c:] = -np.eye(k)
    return E, F


def contact_dirac(s: float, G) -> KernelDirac:
    """The corrected contact Dirac structure of docs/physics.md §7 (20 × 20), checked.

    Parameters
    ----------
    s : float
        Switch: 1 separated, 0 in contact (any real value gives a Dirac structure).
    G : array_like (4, 6)
        ``P Ad_{T_CA}``: maps twists in frame A to ``(v_x, v_y, v_z, ω_z)`` in the contact frame.

    Returns
    -------
    KernelDirac
        Ports ``hum`` (6), ``head`` (6), ``stor`` (4), ``diss`` (4); efforts
        ``(W_hum, W_head, w_stor, w_diss)``, flows ``(V_hum, V_head, V_stor, V_diss)``.

    Notes
    -----
    ``E e + F f = 0`` ⇔ ``V_stor = V_diss = (1 − s)G(V_head − V_hum)``,
    ``W_hum = (1 − s)Gᵀw_c``, ``W_head = −(1 − s)Gᵀw_c``, ``w_c = w_stor + w_diss``
    (docs/physics.md §7; erratum 10: one common ``Ad_{T_CA}``, F's second block column negated).

    Examples
    --------
    >>> d = contact_dirac(0.0, np.eye(6)[[0, 1, 2, 5]])
    >>> d.n, list(d.ports)
    (20, ['hum', 'head', 'stor', 'diss'])
    """
    s = require_finite("s", s)
    G = as_matrix("G", G, (4, 6))
    E, F = contact_matrices(s, G)
    return KernelDirac(E, F, port_dims=CONTACT_PORTS)


def paper_contact_dirac(s: float, Ad_a, Ad_c) -> tuple[np.ndarray, np.ndarray]:
    """The E, F printed in the paper, §V.C.1 (wrong; for the erratum test), unchecked.

    Parameters
    ----------
    s : float
        The paper's s_Δ.
    Ad_a, Ad_c : array_like (6, 6)
        The adjoints the paper writes ``Ad_{T_a}`` (in F, and in E's second row) and
        ``Ad_{T_c}`` (in E's first row); P projects onto rows 1, 2, 3, 6.

    Returns
    -------
    E, F : ndarray (20, 20)
        ``E = [[I, 0, (s−1)Ad_cᵀPᵀ, (s−1)Ad_cᵀPᵀ], [0, I, (1−s)Ad_aᵀPᵀ, (1−s)Ad_aᵀPᵀ], 0, 0]``,
        ``F = [0, 0, [(s−1)P Ad_a, (s−1)P Ad_a, −I, 0], [(s−1)P Ad_a, (s−1)P Ad_a, 0, −I]]``.

    Notes
    -----
    ``KernelDirac(E, F)`` rejects it for s = 0 (docs/physics.md §7, erratum 10): the (head, stor) block
    of ``EFᵀ + FEᵀ`` is ``2(s − 1)Ad_aᵀPᵀ ≠ 0``, and its flow rows give
    ``V_stor = (s − 1)P Ad_a(V_hum + V_head)``, a sum of twists.
    """
    s = require_finite("s", s)
    Ad_a = as_matrix("Ad_a", Ad_a, (6, 6))
    Ad_c = as_matrix("Ad_c", Ad_c, (6, 6))
    E = np.zeros((20, 20))
    F = np.zeros((20, 20))
    E[:6, :6] = np.eye(6)
    E[6:12, 6:12] = np.eye(6)
    E[:6, 12:16] = (s - 1.0) * Ad_c.T @ _P.T
    E[:6, 16:20] = (s - 1.0) * Ad_c.T @ _P.T
    E[6:12, 12:16] = (1.0 - s) * Ad_a.T @ _P.T
    E[6:12, 16:20] = (1.0 - s) * Ad_a.T @ _P.T
    for r in (slice(12, 16), slice(16, 20)):
        F[r, :6] = (s - 1.0) * _P @ Ad_a
        F[r, 6:12] = (s - 1.0) * _P @ Ad_a
    F[12:16, 12:16] = -np.eye(4)
    F[16:20, 16:20] = -np.eye(4)
    return E, F


class ContactJunction:
    """The contact structure's constant core, reduced once per mode; ``apply`` at run time.

    In contact-frame coordinates (G = I₄) the structure of docs/physics.md §7 is a constant 16 × 16
    Dirac structure per mode on ``(w_hum, ξ_hum)``, ``(w_head, ξ_head)``, ``(w_stor, V_stor)``,
    ``(w_diss, V_diss)``.  At construction each mode's core is checked and reduced
    (:func:`~phmassage.dirac.explicit.reduce_to_explicit`, n_states = 0, flows in for hum and
    head, efforts in for stor and diss) to a lossless map ``y = S u``; the full structure is the
    core composed with the power-preserving transformer ``ξ = G V``, ``W = Gᵀw`` (``wᵀξ = WᵀV``).

    Parameters
    ----------
    modes : sequence of str
        Mode names; default ``("separated", "contact")`` (the ContactInterface's modes).
    s_values : sequence of float
        The switch s of each mode; default ``(1.0, 0.0)``.

    Attributes
    ----------
    switched_dirac : SwitchedDirac
        The per-mode cores (16 × 16).
    maps : tuple of ExplicitPH
        Their reductions, stored once.

    Examples
    --------
    >>> junction = ContactJunction()
    >>> G = np.eye(6)[[0, 1, 2, 5]]
    >>> W_hum, W_head, xi = junction.apply(1, G, np.zeros(6), np.ones(6), np.array([0, 0, -2.0, 0]))
    >>> float(W_hum[2]), float(W_head[2]), xi
    (-2.0, 2.0, array([1., 1., 1., 1.]))
    """

    def __init__(self, modes=("separated", "contact"), s_values=(1.0, 0.0)):
        modes = tuple(str(m) for m in modes)
        s_values = tuple(require_finite("s_values", s) for s in s_values)
        if len(modes) != len(s_values) or not modes:
            raise ParameterError(
                "`modes` and `s_values` must have the same non-zero length; "
                f"got {len(modes)} and {len(s_values)}."
            )
        self.modes = modes
        self.s_values = s_values
        I4 = np.eye(4)
        cores = {}
        for m, s in zip(modes, s_values):
            E, F = contact_matrices(s, I4)
            cores[m] = KernelDirac(E, F, port_dims={"hum": 4, "head": 4, "stor": 4, "diss": 4})
        self.switched_dirac = SwitchedDirac(cores)
        self.maps = self.switched_dirac.reduce(
            0, {"hum": "flow", "head": "flow", "stor": "effort", "diss": "effort"}
        )
        coeffs = []
        for ph, s in zip(self.maps, s_values):
            Y = ph.S + ph.P  # y = (W_hum_c, W_head_c, V_stor, V_diss) = Y u
            blocks = {
                "hum_w": Y[0:4, 8:12],
                "hum_w2": Y[0:4, 12:16],
                "head_w": Y[4:8, 8:12],
                "head_w2": Y[4:8, 12:16],
                "xi_hum": Y[8:12, 0:4],
                "xi_head": Y[8:12, 4:8],
                "xi2_hum": Y[12:16, 0:4],
                "xi2_head": Y[12:16, 4:8],
            }
            scal = {}
            for key, B in blocks.items():
                c = B[0, 0]
                if np.max(np.abs(B - c * I4)) > 1e-12:
                    raise DiracError(f"contact core of mode s = {s}: block {key} is not a multiple of I₄.")
                scal[key] = float(c)
            if (
                not (
                    scal["hum_w"] == scal["hum_w2"]
                    and scal["head_w"] == scal["head_w2"]
                    and scal["xi_hum"] == scal["xi2_hum"]
                    and scal["xi_head"] == scal["xi2_head"]
                )
                or abs(scal["xi_hum"] + scal["xi_head"]) > 1e-12
            ):
                raise DiracError(
                    f"contact core of mode s = {s} does not have the structure of docs/physics.md §7."
                )
            coeffs.append((scal["hum_w"], scal["head_w"], scal["xi_head"]))
        self._coeffs = tuple(coeffs)

    def apply(self, mode: int, G: np.ndarray, V_hum: np.ndarray, V_head: np.ndarray, w_c: np.ndarray):
        """The junction's outputs for the inputs of one instant (no reduction, no checks).

        Parameters
        ----------
        mode : int
            Mode index.
        G : ndarray (4, 6)
            ``P Ad_{T_CA}`` at this instant.
        V_hum, V_head : ndarray (6,)
            Twists of the human and of the head in frame A.
        w_c : ndarray (4,)
            ``w_stor + w_diss`` in C.

        Returns
        -------
        W_hum, W_head : ndarray (6,)
            ``(1 − s)Gᵀw_c`` and ``−(1 − s)Gᵀw_c``: wrenches applied on the human and the head, in A.
        xi : ndarray (4,)
            ``V_stor = V_diss = (1 − s)G(V_head − V_hum)`` in C.
        """
        a_hum, a_head, c = self._coeffs[mode]
        Gw = G.T @ w_c
        return a_hum * Gw, a_head * Gw, c * (G @ (V_head - V_hum))

    def dirac(self, mode: int, G) -> KernelDirac:
        """The full 20 × 20 structure of `mode` at this G (:func:`contact_dirac`), for checks."""
        return contact_dirac(self.s_values[int(mode)], G)

    def __repr__(self) -> str:
        return f"ContactJunction(modes={self.modes}, s_values={self.s_values})"
