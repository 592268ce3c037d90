"""Port-Hamiltonian components declared in sympy: storage and structure in, everything else derived.

A :class:`SymbolicComponent` is given its states (sympy symbols), its storage ``H(x)`` (a sympy
expression), its structure ``J(x)``, ``R(x)``, ``g(x)`` (sympy matrices) and, for a resistive or
gyrating element, its feed-through ``(S(x), P(x))``.  From these it derives symbolically, as in
docs/physics.md §1,

    ∂H/∂x,   ẋ = (J − R) ∂H/∂x + g u,   y = gᵀ ∂H/∂x + (S + P) u,
    P_diss = ∂Hᵀ R ∂H + uᵀ P u,

and the exact local Jacobian (∂ẋ/∂x, ∂ẋ/∂u, ∂y/∂x, ∂y/∂u and the rows of the ledger powers,
:class:`phmassage.linearization.LocalJacobian`).  At construction it proves ``J = −Jᵀ`` and
``S = −Sᵀ`` symbolically (``simplify(J + Jᵀ) == 0``), proves ``R`` and ``P`` symmetric, checks
``R ⪰ 0`` and ``P ⪰ 0`` at sampled states, and compiles every expression once into a plain
Python function on floats (``sympy.lambdify`` with common subexpressions eliminated, ``math``
module): the network's hot path then costs about what a hand-written component costs
(``benchmarks/bench_symbolic.py``).

It is an ordinary component of the five-member contract of :mod:`phmassage.system` and runs in any
network.  Parameters (a mapping symbol → value) are substituted before compiling and kept as
symbols in :attr:`SymbolicComponent.symbolic`, the record of the derived expressions.
:meth:`SymbolicComponent.from_lagrangian` builds a mechanical system from ``L = T − V``
(Legendre transform, canonical J).

Examples
--------
A pendulum with viscous damping at the pivot and a torque port (``H = p²/(2ml²) + mgl(1 − cos θ)``):

>>> import sympy as sp
>>> theta, p, m, l, grav, d = sp.symbols("theta p m l g d")
>>> pendulum = SymbolicComponent(
...     [theta, p],
...     p**2 / (2 * m * l**2) + m * grav * l * (1 - sp.cos(theta)),
...     J=[[0, 1], [-1, 0]], R=[[0, 0], [0, d]], g=[[0], [1]],
...     ports=[PowerPort("pivot", 1, kind=PortKind.ROTATIONAL)],
...     parameters={m: 1.0, l: 0.5, grav: 9.81, d: 0.1},
... )
>>> pendulum.layout.names, pendulum.symbolic.grad.T
(('theta', 'p'), Matrix([[g*l*m*sin(theta), p/(l**2*m)]]))
>>> pendulum.state_derivative(np.array([0.0, 0.5]), np.array([0.0]))
array([ 2. , -0.2])
>>> SymbolicComponent([theta, p], p**2 / 2, J=[[0, 1], [1, 0]])
Traceback (most recent call last):
...
phmassage.errors.ParameterError: `J` must be skew-symmetric: J[0, 1] + J[1, 0] = 2 ≠ 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ._validation import require_finite
from .errors import ParameterError
from .linearization import LocalJacobian
from .ports import FLOW_OUT, PortKind, PowerPort
from .system import AbstractPHSystem

__all__ = ["SymbolicComponent", "SymbolicForm"]

_N_SAMPLES = 8  # random states (besides x = 0) at which R ⪰ 0 and P ⪰ 0 are checked
_PSD_TOL = 1e-12  # relative to the matrix's largest entry (at least 1)


@dataclass(frozen=True, eq=False)
class SymbolicForm:
    """The expressions of a :class:`SymbolicComponent`, with its parameters kept as symbols.

    Attributes
    ----------
    states, inputs : tuple of sympy.Symbol
        The state symbols in layout order; the input symbols, one per port entry
        (``u_<port>`` or ``u_<port>_<k>``).
    parameters : dict
        Symbol → value substituted before compiling.
    hamiltonian : sympy.Expr
        H.
    J, R, g, S, P : sympy.Matrix
        Structure (n × n, n × n, n × m) and feed-through (m × m each; zero if none was declared).
    grad, state_derivative, outputs : sympy.Matrix
        ``∂H/∂x`` (n × 1), ``ẋ`` (n × 1), ``y`` (m × 1), functions of states and inputs.
    dissipated_power : sympy.Expr
        ``∂HᵀR∂H + uᵀPu``.
    """

    states: tuple
    inputs: tuple
    parameters: dict
    hamiltonian: sp.Expr
    J: sp.Matrix
    R: sp.Matrix
    g: sp.Matrix
    S: sp.Matrix
    P: sp.Matrix
    grad: sp.Matrix
    state_derivative: sp.Matrix
    outputs: sp.Matrix
    dissipated_power: sp.Expr = field(repr=False)

    def numeric(self, expr):
        """`expr` with the parameter values substituted."""
        return sp.sympify(expr).xreplace(self.parameters)


# --------------------------------------------------------------------------------------- declaration
def _parse_states(states) -> tuple[tuple, tuple]:
    """``(layout, symbols)`` from symbols or ``(name, symbol or symbols)`` pairs."""
    if isinstance(states, sp.Symbol) or isinstance(states, str):
        states = [states]
    layout, symbols = [], []
    for item in states:
        if isinstance(item, sp.Symbol):
            name, syms = item.name, [item]
        elif isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], str):
            name, syms = item[0], item[1]
            syms = [syms] if isinstance(syms, sp.Symbol) else list(syms)
        else:
            raise ParameterError(
                "`states` must be sympy symbols or (name, symbols) pairs; got "
                f"{item!r} ({type(item).__name__})."
            )
        if not syms or not all(isinstance(s, sp.Symbol) for s in syms):
            raise ParameterError(
                f"`states` entry `{name}` must hold one or more sympy symbols; got {syms!r}."
            )
        layout.append((name, len(syms)))
        symbols.extend(syms)
    if len(set(symbols)) != len(symbols):
        raise ParameterError(f"`states` must be distinct symbols; got {symbols}.")
    if len({n for n, _ in layout}) != len(layout):
        raise ParameterError(f"`states` must have distinct names; got {[n for n, _ in layout]}.")
    return tuple(layout), tuple(symbols)


def _matrix(name: str, value, rows: int, cols: int | None) -> sp.Matrix:
    """`value` as a sympy Matrix of shape (rows, cols) (zeros for None), or ParameterError."""
    if value is None:
        return sp.zeros(rows, cols or 0)
    try:
        M = sp.Matrix(value)
    except (TypeError, ValueError, sp.SympifyError) as exc:
        raise ParameterError(f"`{name}` must be a sympy Matrix (or nested lists); got {value!r}.") from exc
    if M.shape == (0, 0) and rows == 0:
        M = sp.zeros(0, cols or 0)
    if M.rows != rows or (cols is not None and M.cols != cols):
        want = f"({rows}, {cols if cols is not None else 'm'})"
        raise ParameterError(f"`{name}` must have shape {want}; got {M.shape}.")
    return M


def _parse_ports(ports, m: int | None) -> tuple[PowerPort, ...]:
    if ports is None:
        return (PowerPort("u", m, FLOW_OUT),) if m else ()
    out = []
    for p in [ports] if isinstance(ports, PowerPort) else ports:
        if isinstance(p, PowerPort):
            out.append(p)
        elif isinstance(p, tuple) and len(p) == 2:
            out.append(PowerPort(str(p[0]), int(p[1]), FLOW_OUT))
        else:
            raise ParameterError(f"`ports` must be PowerPorts or (name, dim) pairs; got {p!r}.")
    if len({p.name for p in out}) != len(out):
        raise ParameterError(f"`ports` must have distinct names; got {[p.name for p in out]}.")
    return tuple(out)


def _input_symbols(ports, taken) -> tuple:
    names = {s.name for s in taken}
    syms = []
    for p in ports:
        for k in range(p.dim):
            name = f"u_{p.name}" if p.dim == 1 else f"u_{p.name}_{k}"
            if name in names:
                raise ParameterError(
                    f"the input symbol `{name}` of port `{p.name}` clashes with a state or parameter "
                    "of the same name; rename one of them."
                )
            syms.append(sp.Symbol(name, real=True))
    return tuple(syms)


def _parse_parameters(parameters) -> dict:
    out = {}
    for key, value in (parameters or {}).items():
        sym = sp.Symbol(key) if isinstance(key, str) else key
        if not isinstance(sym, sp.Symbol):
            raise ParameterError(f"`parameters` keys must be sympy symbols (or names); got {key!r}.")
        out[sym] = sp.Float(require_finite(f"parameters[{sym}]", value))
    return out


def _match_parameter_names(parameters: dict, exprs) -> dict:
    """Re-key parameters given by name to the symbols of the same name in `exprs` (assumptions differ)."""
    free = set().union(*(sp.sympify(e).free_symbols for e in exprs))
    by_name = {s.name: s for s in free}
    return {by_name.get(k.name, k): v for k, v in parameters.items()}


def _state_parameters(parameters, exprs, states, what: str = "a state") -> dict:
    """The parameters (:func:`_parse_parameters`, matched by name in `exprs`); a state among them is refused.

    A state given a value would be substituted like a parameter and frozen: its equation would
    still be integrated, but H and the structure would no longer read it.
    """
    params = _match_parameter_names(_parse_parameters(parameters), exprs)
    names = {k.name for k in params}
    for s in states:
        if s in params or s.name in names:
            raise ParameterError(f"`{s}` is {what}; it cannot be a parameter (remove it from `parameters`).")
    return params


def _scalar_expression(name: str, value) -> sp.Expr:
    """`value` as one scalar sympy expression, or ParameterError naming `name`."""
    try:
        expr = sp.sympify(value)
    except sp.SympifyError as exc:
        raise ParameterError(f"`{name}` must be a scalar sympy expression; got {value!r}.") from exc
    if isinstance(expr, sp.MatrixBase | sp.MatrixExpr):
        raise ParameterError(
            f"`{name}` must be a scalar sympy expression; got a matrix of shape {expr.shape} "
            "(for a 1 × 1 matrix, pass its entry)."
        )
    if not isinstance(expr, sp.Expr):
        raise ParameterError(
            f"`{name}` must be a scalar sympy expression; got {value!r} ({type(value).__name__})."
        )
    return expr


def _check_free_symbols(what: str, expr, allowed: set) -> None:
    extra = sorted((s for s in sp.sympify(expr).free_symbols if s not in allowed), key=str)
    if extra:
        names = ", ".join(f"`{s}`" for s in extra)
        raise ParameterError(
            f"`{what}` depends on {names}, neither a state nor a parameter; give its value in `parameters`."
        )


# --------------------------------------------------------------------------------------- checks
def _prove_skew(name: str, M: sp.Matrix) -> None:
    """``simplify(M + Mᵀ) == 0`` entry by entry, else ParameterError naming the entry."""
    for i in range(M.rows):
        for j in range(i, M.cols):
            s = M[i, j] + M[j, i]
            if s != 0 and sp.simplify(s) != 0:
                raise ParameterError(
                    f"`{name}` must be skew-symmetric: {name}[{i}, {j}] + {name}[{j}, {i}] = "
                    f"{sp.simplify(s)} ≠ 0."
                )


def _prove_symmetric(name: str, M: sp.Matrix) -> None:
    for i in range(M.rows):
        for j in range(i + 1, M.cols):
            s = M[i, j] - M[j, i]
            if s != 0 and sp.simplify(s) != 0:
                raise ParameterError(
                    f"`{name}` must be symmetric: {name}[{i}, {j}] − {name}[{j}, {i}] = {sp.simplify(s)} ≠ 0."
                )


def _numeric_values(fn, x) -> np.ndarray | None:
    """``fn(*x)`` as a float array, or None where it is undefined (domain error, complex, non-finite)."""
    try:
        with np.errstate(all="ignore"):
            values = fn(*x)
    except (ValueError, ZeroDivisionError, OverflowError):
        return None
    if any(isinstance(v, complex) for v in values):
        return None
    arr = np.array(values, dtype=float)
    return arr if np.all(np.isfinite(arr)) else None


def _check_psd_at_samples(name: str, fn, size: int, samples, state_names) -> None:
    """``M(x) ⪰ 0`` at every sample where M is defined; ParameterError naming the entry/eigenvalue."""
    for x in samples:
        vals = _numeric_values(fn, x)
        if vals is None:
            continue
        M = vals.reshape(size, size)
        scale = max(1.0, float(np.max(np.abs(M))))
        lam, vec = np.linalg.eigh(0.5 * (M + M.T))
        if lam[0] < -_PSD_TOL * scale:
            at = ", ".join(f"{s} = {v:.6g}" for s, v in zip(state_names, x))
            i = int(np.argmin(np.diag(M)))
            entry = (
                f"; its entry {name}[{i}, {i}] = {M[i, i]:.6g} < 0"
                if M[i, i] < 0
                else f"; eigenvector {np.round(vec[:, 0], 6).tolist()}"
            )
            raise ParameterError(
                f"`{name}` must be positive semidefinite (dissipation ≥ 0): at the sampled state "
                f"({at or 'no states'}) it has the eigenvalue {lam[0]:.6g}{entry}."
            )


def _check_mass_matrix(M: sp.Matrix, coordinates, samples) -> None:
    """``M(q) ≻ 0`` at every sample configuration where M is defined (one sample when M is constant).

    `M` has its parameter values substituted; one that still depends on other symbols is left to
    the constructor (which names them).  A singular or indefinite M has no Legendre transform: H
    would hold ``zoo`` or a negative kinetic energy.
    """
    if not M.rows or M.free_symbols - set(coordinates):
        return
    fn = _compile(coordinates, _flat(M))
    for q in samples[:1] if not M.free_symbols else samples:
        vals = _numeric_values(fn, q)
        if vals is None:
            continue
        Mq = vals.reshape(M.shape)
        lam = float(np.linalg.eigvalsh(0.5 * (Mq + Mq.T))[0])
        if lam <= _PSD_TOL * max(1.0, float(np.max(np.abs(Mq)))):
            at = ", ".join(f"{s} = {v:.6g}" for s, v in zip(coordinates, q))
            where = f"at the sampled configuration ({at}) " if M.free_symbols else ""
            raise ParameterError(
                "`lagrangian`: the mass matrix M = ∂²L/∂q̇² must be positive definite (kinetic "
                f"energy ½q̇ᵀMq̇ > 0 for every q̇ ≠ 0); {where}it is {np.round(Mq, 6).tolist()}, "
                f"smallest eigenvalue {lam:.6g}. Check the signs of L's kinetic terms and the "
                "values in `parameters`."
            )


def _samples(n: int, sample_states) -> list[list[float]]:
    if sample_states is not None:
        arr = np.atleast_2d(np.asarray(sample_states, dtype=float))
        if arr.shape[1] != n:
            raise ParameterError(f"`sample_states` must have {n} columns (one per state); got {arr.shape}.")
        return arr.tolist()
    rng = np.random.default_rng(0)
    return [[0.0] * n, *rng.normal(size=(_N_SAMPLES, n)).tolist()]


def _compile(args, exprs):
    """One Python function on floats returning the flat list `exprs` (lambdify, cse, math module)."""
    return sp.lambdify(
        list(args), [sp.sympify(e) for e in exprs], modules="math", cse=True, docstring_limit=0
    )


def _flat(M: sp.Matrix) -> list:
    return list(M) if M.rows * M.cols else []


def _constant(M: sp.Matrix) -> np.ndarray | None:
    """`M` as a read-only float array when it depends on no symbol, else None."""
    if M.free_symbols:
        return None
    arr = np.array(M.tolist() if M.rows else np.zeros(M.shape), dtype=float).reshape(M.shape)
    arr.setflags(write=False)
    return arr


def _floats(v) -> list:
    return v.tolist() if type(v) is np.ndarray else np.asarray(v, dtype=float).ravel().tolist()


def _trial(functions, samples, m: int) -> None:
    """Call every compiled function once, so that a function the math module lacks fails now."""
    for x in samples:
        try:
            for fn, with_u in functions:
                fn(*x, *([0.0] * m if with_u else []))
        except NameError as exc:
            raise ParameterError(
                f"an expression uses {exc.name or exc}, which Python's math module does not provide; "
                "write it with elementary functions, Abs, Max/Min or Piecewise."
            ) from None
        except (ValueError, ZeroDivisionError, OverflowError, TypeError):
            continue
        return


# --------------------------------------------------------------------------------------- component
class SymbolicComponent(AbstractPHSystem):
    """A PH component from sympy expressions: H, J, R, g (and a feed-through) in, the rest derived.

    Parameters
    ----------
    states : sequence
        State symbols (each its own layout entry, named after the symbol) or ``(name, symbols)``
        pairs for vector entries (``("q", [q1, q2])`` gives the layout entry ``q`` of size 2).
    hamiltonian : sympy expression
        The storage H(x), J (docs/physics.md §1).
    J, R : sympy Matrix or nested lists (n, n), optional
        Interconnection (skew, proven symbolically) and dissipation (symmetric, proven; ⪰ 0
        checked at sampled states); state dependent allowed; default zero.
    g : sympy Matrix or nested lists (n, m), optional
        Input matrix; default zero.
    ports : sequence of PowerPort or (name, dim), optional
        Power ports whose inputs are stacked into u (dims adding up to m); default one generic
        ``flow_out`` port ``"u"`` of dim m.  ``(name, dim)`` pairs become generic ``flow_out`` ports.
    parameters : mapping, optional
        Symbol (or its name) → value, substituted before compiling.
    feedthrough : (S, P), optional
        Direct feed-through ``y = gᵀ∂H/∂x + (S + P)u`` (m, m each, functions of the state; either
        may be None): S skew (proven), P symmetric (proven) and ⪰ 0 (sampled).  Declaring it
        makes :attr:`has_feedthrough` True.
    sample_states : array_like (k, n), optional
        States at which R ⪰ 0 and P ⪰ 0 are checked; default x = 0 and eight seeded standard
        normal draws (samples where a matrix is undefined, e.g. a real power of a negative
        number, are skipped).

    Raises
    ------
    ParameterError
        A `hamiltonian` that is not one scalar expression, a state among `parameters` (it would
        be frozen), shapes that do not fit, free symbols that are neither states nor parameters, J or S not
        skew (naming the entry), R or P not symmetric (the entry) or indefinite (the eigenvalue
        and the sampled state), a function the compiled code cannot evaluate.

    Notes
    -----
    The compiled functions take and return plain floats (``math`` module); ``outputs``,
    ``state_derivative``, ``dissipated_power``, ``state_derivative_and_powers`` and
    ``local_jacobian`` override the contract's defaults with them (a test compares both).
    Unlike hand-written classes, whose feed-through is declared by defining ``feedthrough``,
    here it is declared by the constructor argument: :attr:`has_feedthrough` reads it, and
    :meth:`feedthrough` returns zero matrices for a component that declared none.
    """

    def __init__(
        self,
        states,
        hamiltonian,
        J=None,
        R=None,
        g=None,
        *,
        ports=None,
        parameters=None,
        feedthrough=None,
        sample_states=None,
    ):
        layout, xs = _parse_states(states)
        n = len(xs)
        H = _scalar_expression("hamiltonian", hamiltonian)
        given = None if ports is None else _parse_ports(ports, None)
        if given is not None:
            m = sum(p.dim for p in given)
        elif g is not None and n:
            m = sp.Matrix(g).cols
        elif feedthrough is not None:
            m = next((sp.Matrix(M).rows for M in feedthrough if M is not None), 0)
        else:
            m = 0
        port_list = given if given is not None else _parse_ports(None, m)
        Jm, Rm, gm = _matrix("J", J, n, n), _matrix("R", R, n, n), _matrix("g", g, n, m)
        if feedthrough is not None and (not isinstance(feedthrough, tuple | list) or len(feedthrough) != 2):
            raise ParameterError(f"`feedthrough` must be a pair (S, P); got {feedthrough!r}.")
        S_in, P_in = feedthrough if feedthrough is not None else (None, None)
        Sm, Pm = _matrix("S", S_in, m, m), _matrix("P", P_in, m, m)
        params = _state_parameters(parameters, [H, Jm, Rm, gm, Sm, Pm], xs)
        allowed = set(xs) | set(params)
        for what, e in (("hamiltonian", H), ("J", Jm), ("R", Rm), ("g", gm), ("S", Sm), ("P", Pm)):
            _check_free_symbols(what, e, allowed)
        us = _input_symbols(port_list, (*xs, *params))

        grad = sp.Matrix([sp.diff(H, s) for s in xs]) if n else sp.zeros(0, 1)
        u = sp.Matrix(us) if m else sp.zeros(0, 1)
        xdot = (Jm - Rm) * grad + gm * u if n else sp.zeros(0, 1)
        y = (gm.T * grad if n else sp.zeros(m, 1)) + (Sm + Pm) * u
        p_diss = (grad.T * Rm * grad)[0] if n else sp.Integer(0)
        p_diss += (u.T * Pm * u)[0] if m else 0
        self.symbolic = SymbolicForm(xs, us, params, H, Jm, Rm, gm, Sm, Pm, grad, xdot, y, p_diss)
        num = self.symbolic.numeric
        _prove_skew("J", num(Jm))
        _prove_symmetric("R", num(Rm))
        _prove_skew("S", num(Sm))
        _prove_symmetric("P", num(Pm))

        self.state_layout = layout
        self.ports = port_list
        self._n, self._m = n, m
        self._has_ft = feedthrough is not None
        self._compile_all(xs, us, num, grad, xdot, y, p_diss)
        samples = _samples(n, sample_states)
        for name, M in (("R", Rm), ("P", Pm)):
            if M.rows:
                _check_psd_at_samples(
                    name, _compile(xs, _flat(num(M))), M.rows, samples, [str(s) for s in xs]
                )
        fns = [(self._f_H, False), (self._f_grad, False), (self._f_sdp, True), (self._f_y, self._has_ft)]
        _trial(fns + [(self._f_jac, True)], samples, m)

    def _compile_all(self, xs, us, num, grad, xdot, y, p_diss) -> None:
        """The compiled functions of the hot path, the structure and the local Jacobian."""
        sf = self.symbolic
        n, m = self._n, self._m
        xu = (*xs, *us)
        self._f_H = _compile(xs, [num(sf.hamiltonian)])
        self._f_grad = _compile(xs, _flat(num(grad)))
        self._f_sdp = _compile(xu, [*_flat(num(xdot)), num(p_diss)])
        self._f_y = _compile(xu if self._has_ft else xs, _flat(num(y)))
        structure = [num(sf.J), num(sf.R), num(sf.g), num(sf.S), num(sf.P)]
        self._const = [_constant(M) for M in structure]
        self._f_struct = _compile(xs, [e for M in structure for e in _flat(M)])
        self._shapes = [M.shape for M in structure]
        fx = num(xdot).jacobian(sp.Matrix(xs)) if n else sp.zeros(0, 0)
        yx = num(y).jacobian(sp.Matrix(xs)) if n else sp.zeros(m, 0)
        p_n = num(p_diss)
        px = [sp.diff(p_n, s) for s in xs]
        pu = [sp.diff(p_n, s) for s in us]
        blocks = [fx, num(sf.g), yx, num(sf.S + sf.P)]
        self._f_jac = _compile(xu, [*(e for B in blocks for e in _flat(B)), *px, *pu])

    @classmethod
    def from_lagrangian(
        cls,
        coordinates,
        velocities,
        lagrangian,
        *,
        momenta=None,
        damping=None,
        input_matrix=None,
        ports=None,
        parameters=None,
        names=("q", "p"),
        sample_states=None,
    ):
        """A mechanical system from its Lagrangian ``L = ½q̇ᵀM(q)q̇ − V(q)`` (Legendre transform).

        ``p = ∂L/∂q̇ = M(q)q̇``, ``H = ½pᵀM(q)⁻¹p + V(q)`` with ``M = ∂²L/∂q̇²`` and ``V = −L(q, 0)``;
        canonical ``J = [[0, I], [−I, 0]]``, ``R = blkdiag(0, D)`` (D acts on ``q̇ = ∂H/∂p``),
        ``g = [0; B]``.

        Parameters
        ----------
        coordinates, velocities : sequence of sympy.Symbol
            q and q̇ (n each), the symbols L is written in.
        lagrangian : sympy expression
            L, quadratic in q̇ without linear terms (no gyroscopic forces), J.
        momenta : sequence of sympy.Symbol, optional
            Names of p; default ``p_<coordinate>``.
        damping : sympy Matrix (n, n), optional
            D ⪰ 0 on the velocities (joint viscous friction); default zero.
        input_matrix : sympy Matrix (n, k), optional
            B, the generalized forces of the port inputs; default I with one ``flow_out`` joint
            port ``"tau"`` of dim n (torques in, velocities q̇ out).
        ports, parameters, sample_states
            As for :class:`SymbolicComponent`.
        names : (str, str)
            Layout names of the coordinates and the momenta.

        Raises
        ------
        ParameterError
            L not quadratic in q̇, or with terms linear in q̇; a mass matrix ``M = ∂²L/∂q̇²`` that
            is not positive definite (singular or indefinite; checked where it is constant, else
            at the sample configurations: q = 0 and seeded draws, or the q part of
            `sample_states`); a coordinate or velocity among `parameters`; the other errors of
            the constructor.
        """
        q, qd = list(coordinates), list(velocities)
        n = len(q)
        if len(qd) != n or not all(isinstance(s, sp.Symbol) for s in q + qd):
            raise ParameterError("`coordinates` and `velocities` must be sympy symbols, as many of each.")
        L = _scalar_expression("lagrangian", lagrangian)
        M = sp.hessian(L, qd).applyfunc(sp.trigsimp)
        if M.free_symbols & set(qd):
            raise ParameterError(
                "`lagrangian` must be quadratic in the velocities (M = ∂²L/∂q̇² constant in q̇)."
            )
        at_rest = dict.fromkeys(qd, 0)
        for v in qd:
            if sp.simplify(sp.diff(L, v).subs(at_rest)) != 0:
                raise ParameterError(
                    f"`lagrangian` has terms linear in the velocity `{v}` (gyroscopic forces); "
                    "write them into J of a SymbolicComponent instead."
                )
        params = _state_parameters(parameters, [L], q)
        _state_parameters(parameters, [L], qd, "a velocity")
        samples = [x[:n] for x in _samples(2 * n, sample_states)]
        _check_mass_matrix(M.xreplace(params), q, samples)
        V = -L.subs(at_rest)
        p = list(momenta) if momenta is not None else [sp.Symbol(f"p_{s.name}", real=True) for s in q]
        pv = sp.Matrix(p)
        M_inv = M.adjugate() / sp.factor(M.det()) if n <= 3 else M.inv()
        H = (pv.T * M_inv * pv)[0] / 2 + V
        eye, zero = sp.eye(n), sp.zeros(n, n)
        J = sp.BlockMatrix([[zero, eye], [-eye, zero]]).as_explicit()
        D = zero if damping is None else _matrix("damping", damping, n, n)
        R = sp.BlockMatrix([[zero, zero], [zero, D]]).as_explicit()
        B = eye if input_matrix is None else _matrix("input_matrix", input_matrix, n, None)
        if ports is None and input_matrix is None:
            ports = (PowerPort("tau", n, FLOW_OUT, PortKind.JOINT, "joint"),)
        g = sp.BlockMatrix([[sp.zeros(n, B.cols)], [B]]).as_explicit()
        return cls(
            [(names[0], q), (names[1], p)],
            H,
            J,
            R,
            g,
            ports=ports,
            parameters=parameters,
            sample_states=sample_states,
        )

    # ------------------------------------------------------------------ declaration
    @property
    def has_feedthrough(self) -> bool:
        """True when the component was given a ``feedthrough`` (its outputs read its inputs)."""
        return self._has_ft

    def __repr__(self) -> str:
        states = ", ".join(f"{n}" if s == 1 else f"{n}[{s}]" for n, s in self.state_layout)
        ports = ", ".join(p.name for p in self.ports)
        return f"SymbolicComponent(states=({states}), ports=({ports}), H={self.symbolic.hamiltonian})"

    # ------------------------------------------------------------------ PH structure
    def hamiltonian(self, x, ctx=None) -> float:
        return float(self._f_H(*_floats(x))[0])

    def grad_hamiltonian(self, x, ctx=None) -> np.ndarray:
        return np.array(self._f_grad(*_floats(x)), dtype=float)

    def _matrices(self, x):
        """``[J, R, g, S, P]`` at `x` (the constant ones precomputed)."""
        if all(c is not None for c in self._const):
            return self._const
        flat = self._f_struct(*_floats(x))
        out, i = [], 0
        for c, (r, k) in zip(self._const, self._shapes):
            out.append(c if c is not None else np.array(flat[i : i + r * k], dtype=float).reshape(r, k))
            i += r * k
        return out

    def structure(self, x, ctx=None):
        J, R, g, _, _ = self._matrices(x)
        return J, R, g

    def feedthrough(self, x, ctx=None):
        """``(S, P)`` at `x`; zero matrices when no feed-through was declared."""
        _, _, _, S, P = self._matrices(x)
        return S, P

    # ------------------------------------------------------------------ compiled evaluation
    def outputs(self, x, u=None, ctx=None) -> np.ndarray:
        if self._has_ft:
            ul = [0.0] * self._m if u is None else _floats(u)
            return np.array(self._f_y(*_floats(x), *ul), dtype=float)
        return np.array(self._f_y(*_floats(x)), dtype=float)

    def _sdp(self, x, u):
        ul = _floats(u) if self._m else []
        return np.array(self._f_sdp(*_floats(x), *ul), dtype=float)

    def state_derivative(self, x, u, ctx=None) -> np.ndarray:
        return self._sdp(x, u)[: self._n]

    def dissipated_power(self, x, u, ctx=None) -> float:
        return float(self._sdp(x, u)[self._n])

    def state_derivative_and_powers(self, x, u, ctx=None):
        """``(ẋ, P_diss, 0, 0)`` from one compiled call (the network's hot path)."""
        v = self._sdp(x, u)
        n = self._n
        return (v[:n] if n else None), float(v[n]), 0.0, 0.0

    def local_jacobian(self, x, u, ctx=None, signal_tangents=None) -> LocalJacobian:
        """The exact :class:`~phmassage.linearization.LocalJacobian` (symbolic), power rows included."""
        n, m = self._n, self._m
        v = np.array(self._f_jac(*_floats(x), *(_floats(u) if m else [])), dtype=float)
        i = 0
        blocks = []
        for r, k in ((n, n), (n, m), (m, n), (m, m)):
            blocks.append(v[i : i + r * k].reshape(r, k))
            i += r * k
        px, pu = np.zeros((3, n)), np.zeros((3, m))
        px[0] = v[i : i + n]
        pu[0] = v[i + n : i + n + m]
        return LocalJacobian(*blocks, {}, {}, px, pu, {})
