"""Linear port-Hamiltonian components, for tests and examples (docs/physics.md §1).

* :class:`LinearPHSystem` — the generic quadratic system ``H = ½xᵀQx``,
  ``ẋ = (J − R)Qx + g u``, ``y = gᵀQx``.
* :class:`Mass`, :class:`Spring`, :class:`Damper` — one-dimensional mechanical elements with
  translational ports, to build chains (wall–spring–mass–damper–mass–spring) whose right-hand side
  can be written by hand.

Port signs follow docs/conventions.md: a port ``(e, f)`` carries ``eᵀf`` *into* the element; a
mass port is (force applied on the mass, its velocity) with causality ``flow_out``; a spring or
damper port is (force the element needs at that end, velocity of that end) with causality
``effort_out``.  Connecting a mass port to a spring port is the junction ``f_a = f_b``,
``e_a = −e_b``: the mass feels minus the force the spring needs, i.e. the spring's reaction.
"""

from __future__ import annotations

import numpy as np

from .._validation import as_matrix, require_positive, require_psd
from ..errors import ParameterError
from ..ports import EFFORT_OUT, FLOW_OUT, PortKind, PowerPort
from ..system import AbstractPHSystem, StateLayout

__all__ = ["LinearPHSystem", "Mass", "Spring", "Damper"]

_ZERO_1 = np.zeros((1, 1))
_ZERO_1.setflags(write=False)


def _port_names(ports, allowed: tuple[int, ...]) -> tuple[str, ...]:
    if isinstance(ports, str):
        ports = (ports,)
    try:
        names = tuple(ports)
    except TypeError:
        raise ParameterError(f"`ports` must be a sequence of port names; got {ports!r}.") from None
    if len(names) not in allowed:
        raise ParameterError(
            f"`ports` must name {' or '.join(str(a) for a in allowed)} ports; got {len(names)} ({names})."
        )
    if len(set(names)) != len(names):
        raise ParameterError(f"`ports` must be distinct; got {names}.")
    return names


class LinearPHSystem(AbstractPHSystem):
    """The quadratic PH system ``H = ½xᵀQx``, ``ẋ = (J − R)Qx + g u``, ``y = gᵀQx``.

    Parameters
    ----------
    J : array_like (n, n)
        Interconnection matrix, skew-symmetric.
    R : array_like (n, n)
        Dissipation matrix, symmetric positive semidefinite.
    g : array_like (n, m)
        Input matrix.
    Q : array_like (n, n)
        Energy matrix, symmetric positive semidefinite (H = ½xᵀQx ≥ 0).
    ports : sequence of PowerPort or of (name, dim), optional
        Power ports whose stacked inputs make up ``u`` (dims summing to m); default one generic
        ``flow_out`` port ``"u"`` of dim m.  ``(name, dim)`` pairs become generic ``flow_out`` ports.
    state_names : sequence of (name, size), optional
        State layout; default ``(("x", n),)``.

    Raises
    ------
    ParameterError
        Shapes that do not fit, J not skew, R or Q not symmetric PSD, port dims not adding up to m,
        `state_names` not distinct ``(name, size)`` pairs with non-negative sizes adding up to n.

    Notes
    -----
    docs/physics.md §1: ``Ḣ = −(Qx)ᵀR(Qx) + yᵀu``.

    Examples
    --------
    >>> osc = LinearPHSystem([[0, 1], [-1, 0]], np.zeros((2, 2)), [[0], [1]], np.eye(2))
    >>> osc.state_derivative(np.array([1.0, 0.0]), np.array([0.5]))
    array([ 0. , -0.5])
    """

    def __init__(self, J, R, g, Q, *, ports=None, state_names=None):
        J = as_matrix("J", J)
        n = J.shape[0]
        if J.shape != (n, n):
            raise ParameterError(f"`J` must be square; got {J.shape}.")
        scale = max(1.0, float(np.max(np.abs(J)))) if n else 1.0
        if n and np.max(np.abs(J + J.T)) > 1e-12 * scale:
            raise ParameterError(
                f"`J` must be skew-symmetric; got max |J + Jᵀ| = {np.max(np.abs(J + J.T)):.1e}."
            )
        R = require_psd("R", R, n) if n else np.zeros((0, 0))
        Q = require_psd("Q", Q, n) if n else np.zeros((0, 0))
        g = as_matrix("g", g, (n, None))
        m = g.shape[1]
        if ports is None:
            port_list = (PowerPort("u", m, FLOW_OUT),) if m else ()
        else:
            port_list = []
            for p in ports:
                if isinstance(p, PowerPort):
                    port_list.append(p)
                else:
                    name, dim = p
                    port_list.append(PowerPort(name, int(dim), FLOW_OUT))
            port_list = tuple(port_list)
        if sum(p.dim for p in port_list) != m:
            raise ParameterError(
                f"`ports` must have dims adding up to g's {m} columns; got "
                f"{sum(p.dim for p in port_list)} ({', '.join(f'{p.name} {p.dim}' for p in port_list)})."
            )
        if state_names is None:
            layout = (("x", n),)
        else:
            layout = StateLayout(state_names, what="state_names").entries
            if sum(b for _, b in layout) != n:
                raise ParameterError(f"`state_names` must have sizes adding up to {n}; got {layout}.")
        self.J, self.R, self.g, self.Q = J, R, g, Q
        self.ports = port_list
        self.state_layout = layout
        self._A = (J - R) @ Q
        self._C = g.T @ Q
        self._RQ = R @ Q

    def hamiltonian(self, x, ctx=None) -> float:
        return 0.5 * float(x @ self.Q @ x)

    def grad_hamiltonian(self, x, ctx=None):
        return self.Q @ x

    def structure(self, x, ctx=None):
        return self.J, self.R, self.g

    def outputs(self, x, u=None, ctx=None):
        return self._C @ x

    def state_derivative(self, x, u, ctx=None):
        return self._A @ x + self.g @ u

    def dissipated_power(self, x, u=None, ctx=None) -> float:
        e = self.Q @ x
        return float(e @ self.R @ e)

    def __repr__(self) -> str:
        return f"LinearPHSystem(n={self.J.shape[0]}, ports={[p.name for p in self.ports]})"


class Mass(AbstractPHSystem):
    """A point mass on a line: state momentum p, ``H = p²/(2m)``, one force port per attachment.

    Parameters
    ----------
    m : float
        Mass, kg (positive).
    ports : sequence of str
        Names of its ``flow_out`` translational ports (force applied on the mass in, its velocity
        out); default ``("left", "right")``.

    Notes
    -----
    ``ṗ = Σ_i F_i``, ``y_i = p/m`` (docs/physics.md §1: g = (1, …, 1), J = R = 0).

    Examples
    --------
    >>> Mass(2.0).state_derivative(np.array([4.0]), np.array([1.0, -3.0]))
    array([-2.])
    """

    state_layout = (("p", 1),)

    def __init__(self, m: float, *, ports=("left", "right")):
        self.m = require_positive("m", m, scalar=True)
        names = _port_names(ports, (1, 2, 3, 4))
        self.ports = tuple(PowerPort(n, 1, FLOW_OUT, PortKind.TRANSLATIONAL) for n in names)
        self._k = len(names)
        self._g = np.ones((1, self._k))

    def hamiltonian(self, x, ctx=None) -> float:
        return 0.5 * float(x[0] * x[0]) / self.m

    def grad_hamiltonian(self, x, ctx=None):
        return x / self.m

    def structure(self, x, ctx=None):
        return _ZERO_1, _ZERO_1, self._g

    def __repr__(self) -> str:
        return f"Mass(m={self.m})"


class Spring(AbstractPHSystem):
    """A linear spring: state elongation x, ``H = ½kx²``.

    Parameters
    ----------
    k : float
        Stiffness, N/m (positive).
    ports : sequence of str
        One or two names of its ``effort_out`` translational ports (velocity of that end in,
        force the spring needs there out); default ``("left", "right")``.  With two ports
        ``ẋ = v_right − v_left``, outputs ``(−kx, kx)``; with one, ``ẋ = v``, output ``kx``.

    Examples
    --------
    >>> Spring(100.0).outputs(np.array([0.01]))
    array([-1.,  1.])
    """

    state_layout = (("x", 1),)

    def __init__(self, k: float, *, ports=("left", "right")):
        self.k = require_positive("k", k, scalar=True)
        names = _port_names(ports, (1, 2))
        self.ports = tuple(PowerPort(n, 1, EFFORT_OUT, PortKind.TRANSLATIONAL) for n in names)
        self._g = np.array([[-1.0, 1.0]]) if len(names) == 2 else np.ones((1, 1))

    def hamiltonian(self, x, ctx=None) -> float:
        return 0.5 * self.k * float(x[0] * x[0])

    def grad_hamiltonian(self, x, ctx=None):
        return self.k * x

    def structure(self, x, ctx=None):
        return _ZERO_1, _ZERO_1, self._g

    def __repr__(self) -> str:
        return f"Spring(k={self.k})"


class Damper(AbstractPHSystem):
    """A linear viscous damper: no state, feedthrough ``y = c d dᵀ u`` (``d = (−1, 1)``).

    Parameters
    ----------
    c : float
        Damping coefficient, N·s/m (positive).
    ports : sequence of str
        One or two names of its ``effort_out`` translational ports (velocity in, force the
        damper needs out); default ``("left", "right")``.  With two ports the outputs are
        ``(c(v_l − v_r), c(v_r − v_l))``; with one, ``c v``.

    Notes
    -----
    Dissipated power ``uᵀy = c(v_r − v_l)² ≥ 0`` (docs/physics.md §1, a resistive port closed by c).

    Examples
    --------
    >>> Damper(3.0).outputs(np.zeros(0), np.array([1.0, 0.5]))
    array([ 1.5, -1.5])
    """

    #: Its (S, P) depend on nothing: a network solves a loop through it once, at build.
    has_constant_feedthrough = True

    state_layout = ()

    def __init__(self, c: float, *, ports=("left", "right")):
        self.c = require_positive("c", c, scalar=True)
        names = _port_names(ports, (1, 2))
        self.ports = tuple(PowerPort(n, 1, EFFORT_OUT, PortKind.TRANSLATIONAL) for n in names)
        d = np.array([-1.0, 1.0]) if len(names) == 2 else np.ones(1)
        self._S = np.zeros((len(names), len(names)))
        self._P = self.c * np.outer(d, d)

    def feedthrough(self, x, ctx=None):
        return self._S, self._P

    def __repr__(self) -> str:
        return f"Damper(c={self.c})"
