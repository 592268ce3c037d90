"""Equilibria and small-signal analysis of networks: linearization, PH form, modes (docs/physics.md §1).

:func:`linearize` gives the input–state–output linearization of a network about a state,

    δẋ = A δx + B δu,     δy = C δx + D δu,

over its exported ports (``u`` their inputs, ``y`` their outputs, in the order of
``network.exported``), all four matrices from the network's composed Jacobian
(:meth:`phmassage.network.Network.jacobian`): A directly, and B, C, D from the Jacobian of the
network closed by a *probe*, a component that holds the exported inputs as states ``s``
(``ṡ = 0``) and integrates the exported outputs (``ż = y``), so that ``∂ż/∂x = C`` and
``∂ẋ/∂s = B`` are ordinary columns and rows of a network Jacobian.  Beside them, the PH form
``A = (J − R)Q`` with ``Q = ∂²H/∂x²`` the Hessian of the total storage (second central
differences of ``network.storages``) and ``g = B``: at an equilibrium of a system with constant
J, R, g it is the PH structure of the linearization, and ``R ⪰ 0`` says that the linearization
is passive with respect to ``½δxᵀQδx``.

:func:`find_equilibrium` solves ``rhs(t, x, mode) = 0`` for x at a frozen time t, with the
network Jacobian, and :func:`modes` gives the natural frequencies and damping ratios of A.

Examples
--------
A mass on a spring and a damper to the wall (m = 2 kg, k = 200 N/m, c = 4 N·s/m):

>>> from phmassage.components.linear import Damper, Mass, Spring
>>> from phmassage.network import NetworkBuilder
>>> b = NetworkBuilder()
>>> b.add("spring", Spring(200.0, ports=("end",)))
>>> b.add("damper", Damper(4.0, ports=("end",)))
>>> b.add("mass", Mass(2.0, ports=("a", "b", "push")))
>>> b.connect("mass.a", "spring.end"); b.connect("mass.b", "damper.end")
>>> b.export("mass.push")                     # a force input, the velocity as output
>>> lin = linearize(b.build(), np.zeros(2))
>>> lin.A.tolist(), lin.B.tolist(), lin.C.tolist(), lin.D.tolist()
([[0.0, 0.5], [-200.0, -2.0]], [[0.0], [1.0]], [[0.0, 0.5]], [[0.0]])
>>> np.round(lin.Q, 6).tolist(), (np.round(lin.R, 6) + 0.0).tolist()  # Q = diag(k, 1/m), R = diag(0, c)
([[200.0, 0.0], [0.0, 0.5]], [[0.0, 0.0], [0.0, 4.0]])
>>> m = modes(lin)
>>> np.round(m.frequencies, 6), np.round(m.damping_ratios, 6)
(array([10., 10.]), array([0.1, 0.1]))
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._validation import require_finite_entries
from .errors import ParameterError, SimulationError
from .linearization import LocalJacobian
from .ports import EFFORT_OUT, FLOW_OUT, PowerPort
from .system import AbstractPHSystem

__all__ = ["Linearization", "Equilibrium", "Modes", "linearize", "find_equilibrium", "modes"]

_EPS = float(np.finfo(float).eps)
_H4 = _EPS**0.25  # step of the second differences of the storage (≈ 1.2e-4 relative)


@dataclass(frozen=True, eq=False)
class Linearization:
    """The linearization of a network about ``(t, x, mode)`` (see the module docstring).

    Attributes
    ----------
    A, B, C, D : ndarray
        (n, n), (n, m), (m, n), (m, m) over the exported ports' inputs and outputs.
    Q : ndarray (n, n)
        Hessian of the total storage, ``∂²H/∂x²``.
    J, R : ndarray (n, n) or None
        Skew and (minus the) symmetric part of ``A Q⁻¹``, None when Q is singular.
    g : ndarray (n, m)
        ``B``.
    t : float
    x : ndarray (n,)
    mode : tuple of int
    residual : float
        ``max |ẋ|`` at x: the PH form describes the linearization at an equilibrium (≈ 0).
    state_names, input_names, output_names : tuple of str
        ``"arm.q[0]"``; the exported ports' entries (``"mass.push"``, ``"s2.right[0]"``).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Q: np.ndarray
    J: np.ndarray | None
    R: np.ndarray | None
    g: np.ndarray
    t: float
    x: np.ndarray
    mode: tuple
    residual: float
    state_names: tuple = field(default=())
    input_names: tuple = field(default=())
    output_names: tuple = field(default=())

    @property
    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A, sorted by their magnitude."""
        lam = np.linalg.eigvals(self.A)
        return lam[np.argsort(np.abs(lam), kind="stable")]

    @property
    def is_stable(self) -> bool:
        """True if every eigenvalue of A has a negative real part."""
        return bool(np.all(self.eigenvalues.real < 0))

    @property
    def is_passive(self) -> bool:
        """True if the PH form exists with ``Q ⪰ 0`` and ``R ⪰ 0`` (to 1e-9 of their scale)."""
        if self.R is None:
            return False
        return _min_eig(self.Q) >= -1e-9 * _scale(self.Q) and _min_eig(self.R) >= -1e-9 * _scale(self.R)


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """A state where the network's right-hand side vanishes, found by :func:`find_equilibrium`.

    Attributes
    ----------
    x : ndarray (n,)
    t : float
        The frozen time, s.
    mode : tuple of int
    residual : float
        ``max |rhs(t, x, mode)|`` at x.
    n_evaluations : int
        Right-hand sides evaluated.
    inputs : dict
        The exported inputs held during the solve, by port.
    """

    x: np.ndarray
    t: float
    mode: tuple
    residual: float
    n_evaluations: int
    inputs: dict = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class Modes:
    """Eigen-decomposition of A in the terms of vibration analysis (as ``control.damp``).

    Attributes
    ----------
    eigenvalues : ndarray (n,) complex
        Sorted by natural frequency (complex pairs adjacent).
    frequencies : ndarray (n,)
        Natural frequencies ``ω_n = |λ|``, rad/s.
    damping_ratios : ndarray (n,)
        ``ζ = −Re λ / |λ|`` (1 for a real negative λ, −1 for a real positive one, nan for λ = 0).
    vectors : ndarray (n, n) complex
        Eigenvectors, column k for eigenvalue k.
    """

    eigenvalues: np.ndarray
    frequencies: np.ndarray
    damping_ratios: np.ndarray
    vectors: np.ndarray

    @property
    def frequencies_hz(self) -> np.ndarray:
        """``ω_n / 2π``, Hz."""
        return self.frequencies / (2.0 * np.pi)


def _scale(M) -> float:
    return max(1.0, float(np.max(np.abs(M)))) if np.size(M) else 1.0


def _min_eig(M) -> float:
    return float(np.linalg.eigvalsh(0.5 * (M + M.T))[0]) if np.size(M) else 0.0


# ------------------------------------------------------------------------------------------ the probe
class _PortProbe(AbstractPHSystem):
    """Holds the exported inputs as states s (ṡ = 0) and integrates the exported outputs (ż = y).

    One port per exported port, of complementary causality: for a ``flow_out`` port p (effort in)
    the probe is ``effort_out``, its input is p's flow output and it returns ``−s`` (so that p
    receives ``s``); for an ``effort_out`` p it is ``flow_out``, its input is ``−y_p`` and it returns
    ``s``.  Not a physical element: no storage, no powers; used for Jacobians only.
    """

    def __init__(self, exported_ports):
        self.ports = tuple(
            PowerPort(f"p{k}", p.dim, EFFORT_OUT if p.causality == FLOW_OUT else FLOW_OUT)
            for k, p in enumerate(exported_ports)
        )
        sign = []
        for p in exported_ports:
            sign += [1.0 if p.causality == FLOW_OUT else -1.0] * p.dim
        self._sigma = np.array(sign)
        m = self._sigma.size
        self._m = m
        self.state_layout = (("s", m), ("z", m))

    def hamiltonian(self, x, ctx=None) -> float:
        return 0.0

    def grad_hamiltonian(self, x, ctx=None):
        return np.zeros(2 * self._m)

    def structure(self, x, ctx=None):
        n = 2 * self._m
        return np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, self._m))

    def outputs(self, x, u=None, ctx=None):
        return -self._sigma * x[: self._m]

    def state_derivative(self, x, u, ctx=None):
        return np.concatenate([np.zeros(self._m), self._sigma * u])

    def local_jacobian(self, x, u, ctx=None, signal_tangents=None) -> LocalJacobian:
        m = self._m
        fx, fu = np.zeros((2 * m, 2 * m)), np.zeros((2 * m, m))
        fu[m:] = np.diag(self._sigma)
        yx = np.zeros((m, 2 * m))
        yx[:, :m] = -np.diag(self._sigma)
        return LocalJacobian(fx, fu, yx, np.zeros((m, m)), {}, {}, np.zeros((3, 2 * m)), np.zeros((3, m)), {})


def _probed(network):
    """``(network closed by a _PortProbe, probe name)``; the original states come first."""
    from .network import NetworkBuilder

    b = NetworkBuilder()
    b.include(network, sources=False)  # its parts, elements and wiring; the exports left open
    ports = []
    for full in network.exported:
        comp, _, port = full.rpartition(".")
        ports.append(network.components[comp].port(port))
    probe_name = "probe"
    while probe_name in network.components:
        probe_name += "_"
    b.add(probe_name, _PortProbe(ports))
    for k, full in enumerate(network.exported):
        b.connect(full, f"{probe_name}.p{k}")
    return b.build(), probe_name


def _port_entries(network) -> tuple[str, ...]:
    out = []
    for full in network.exported:
        comp, _, port = full.rpartition(".")
        dim = network.components[comp].port(port).dim
        out.extend([full] if dim == 1 else [f"{full}[{k}]" for k in range(dim)])
    return tuple(out)


def _exported_inputs(network, t, x, mode, inputs) -> np.ndarray:
    """The stacked exported inputs: their sources at t, overridden by `inputs` (port → vector)."""
    values = network.port_values(t, x, mode, network.exported) if network.exported else {}
    given = dict(inputs or {})
    unknown = set(given) - set(network.exported)
    if unknown:
        raise ParameterError(
            f"`inputs` names {', '.join(f'`{p}`' for p in sorted(unknown))}, not exported ports of the "
            f"network; exported: {', '.join(network.exported) or '(none)'}."
        )
    parts = []
    for p in network.exported:
        u = values[p][0]
        if p in given:
            v = np.asarray(given[p], dtype=float).reshape(-1)
            if v.shape != u.shape:
                raise ParameterError(f"`inputs[{p!r}]` must have shape {u.shape}; got {v.shape}.")
            require_finite_entries(f"inputs[{p!r}]", v)
            u = v
        parts.append(u)
    return np.concatenate(parts) if parts else np.zeros(0)


def _check(network, x, t, mode, name="x"):
    x = np.array(x, dtype=float).reshape(-1)
    if x.shape != (network.n_states,):
        raise ParameterError(
            f"`{name}` must have shape ({network.n_states},) for this network; got {x.shape}."
        )
    require_finite_entries(name, x, network.layout.entry_names())
    mode = network.initial_mode(x, t) if mode is None else tuple(int(m) for m in mode)
    return x, float(t), mode


# ------------------------------------------------------------------------------------------ Hessian
def storage_hessian(network, x, t=0.0, mode=()) -> np.ndarray:
    """``∂²H/∂x²`` of the network's total storage at x, by second central differences of ``storages``.

    Steps ``ε^(1/4) · max(|x_i|, 1)`` (≈ 1.2e-4 in SI units): large enough that the round-off of a
    second difference, ``ε H / h²``, stays near 1e-8 · H, small against the curvature of the
    storages here (contact penetrations of millimetres, angles of radians); the result is
    symmetric by construction.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    h = _H4 * np.maximum(np.abs(x), 1.0)

    def H(dx):
        return float(np.sum(network.storages(t, x + dx, mode)))

    Q = np.zeros((n, n))
    H0 = H(np.zeros(n))
    for i in range(n):
        ei = np.zeros(n)
        ei[i] = h[i]
        Q[i, i] = (H(ei) - 2.0 * H0 + H(-ei)) / (h[i] * h[i])
        for j in range(i):
            ej = np.zeros(n)
            ej[j] = h[j]
            v = (H(ei + ej) - H(ei - ej) - H(-ei + ej) + H(-ei - ej)) / (4.0 * h[i] * h[j])
            Q[i, j] = Q[j, i] = v
    return Q


# ------------------------------------------------------------------------------------------ API
def linearize(network, x, t: float = 0.0, mode=None, *, inputs=None) -> Linearization:
    """The linearization ``(A, B, C, D)`` of `network` about `x` and its PH form ``(J, R, Q, g)``.

    Parameters
    ----------
    network : Network
    x : ndarray (n,)
        The state; an equilibrium for the PH form to describe the linearization (see
        :func:`find_equilibrium`).
    t : float
        Time, s (the exported sources and any moving setpoint are evaluated there).
    mode : tuple of int, optional
        Default ``network.initial_mode(x, t)``.
    inputs : mapping port → ndarray, optional
        Exported inputs to linearize at, instead of the sources' values at t.

    Raises
    ------
    ParameterError
        `x` of the wrong shape or not finite (the entry named), an input of `inputs` likewise.

    Returns
    -------
    Linearization
        A from ``network.jacobian(t, x, mode)``; B, C, D from the Jacobian of the network closed
        by the input probe (module docstring); Q by second differences of the storages; ``J − R =
        A Q⁻¹`` (None when Q is singular, ``cond(Q) > 1e12``).
    """
    x, t, mode = _check(network, x, t, mode)
    n = network.n_states
    u0 = _exported_inputs(network, t, x, mode, inputs)
    m = u0.size
    if inputs:
        aug, _ = _probed(network)
        full = aug.jacobian(t, np.concatenate([x, u0, np.zeros(m)]), mode)
        A = full[:n, :n]
        residual = float(
            np.max(np.abs(aug.rhs(t, np.concatenate([x, u0, np.zeros(m)]), mode)[:n]), initial=0.0)
        )
    else:
        A = network.jacobian(t, x, mode)
        residual = float(np.max(np.abs(network.rhs(t, x, mode)), initial=0.0))
        full = None
    if m:
        if full is None:
            aug, _ = _probed(network)
            full = aug.jacobian(t, np.concatenate([x, u0, np.zeros(m)]), mode)
        B, C, D = full[:n, n : n + m], full[n + m :, :n], full[n + m :, n : n + m]
    else:
        B, C, D = np.zeros((n, 0)), np.zeros((0, n)), np.zeros((0, 0))
    Q = storage_hessian(network, x, t, mode)
    J = R = None
    if n and np.linalg.cond(Q) < 1e12:
        JR = np.linalg.solve(Q.T, A.T).T  # A Q⁻¹ (Q symmetric)
        J, R = 0.5 * (JR - JR.T), -0.5 * (JR + JR.T)
    names = _port_entries(network)
    return Linearization(
        A, B, C, D, Q, J, R, B.copy(), t, x, mode, residual, tuple(network.layout.entry_names()), names, names
    )


def find_equilibrium(
    network,
    x_guess,
    t: float = 0.0,
    mode=None,
    inputs=None,
    *,
    tol: float = 1e-10,
    max_evaluations: int = 200,
) -> Equilibrium:
    """A state x with ``rhs(t, x, mode) = 0`` near `x_guess`, at the frozen time `t`.

    Parameters
    ----------
    network : Network
    x_guess : ndarray (n,)
        Where to start (e.g. the last state of a run that has settled).
    t : float
        The frozen time, s.  Sources and setpoints keep their values at t: the root is the
        equilibrium the network would rest at if they stopped there.  A moving setpoint enters
        the right-hand side through its value only (its rate is booked as setpoint power), so the
        root is exact for any t; choose a t where the motion is stationary (the pressing
        reference ``z = −d₀ − A(1 − cos 2πft)/2`` at t = k/f, e.g. the end of a 10 s run) when the
        equilibrium should also be one of the moving system.
    mode : tuple of int, optional
        Held fixed during the solve; default ``network.initial_mode(x_guess, t)``.
    inputs : mapping port → ndarray, optional
        Exported inputs held during the solve, instead of the sources' values at t.
    tol : float
        Required ``max |rhs|`` at the root (absolute, in the state derivative's units).
    max_evaluations : int
        Budget of right-hand sides of the solver.

    Returns
    -------
    Equilibrium

    Raises
    ------
    ParameterError
        `x_guess` of the wrong shape or not finite, an input of `inputs` likewise.
    SimulationError
        When no root with ``max |rhs| ≤ tol`` is found (with the best residual, the state entry
        where it is largest and a hint), or when the root lies outside `mode` (its switching
        functions give another mode).

    Notes
    -----
    Levenberg–Marquardt (``scipy.optimize.least_squares``, method ``"lm"``) on ``rhs`` with the
    composed network Jacobian, then Newton steps with the same Jacobian while they reduce the
    residual.
    """
    from scipy.optimize import least_squares

    x0, t, mode = _check(network, x_guess, t, mode, "x_guess")
    n = network.n_states
    if inputs:
        aug, _ = _probed(network)
        u0 = _exported_inputs(network, t, x0, mode, inputs)
        tail = np.concatenate([u0, np.zeros(u0.size)])

        def f(x):
            return aug.rhs(t, np.concatenate([x, tail]), mode)[:n]

        def jac(x):
            return aug.jacobian(t, np.concatenate([x, tail]), mode)[:n, :n]

        held = {p: v for p, v in zip(network.exported, np.split(u0, np.cumsum(_dims(network))[:-1]))}
    else:

        def f(x):
            return network.rhs(t, x, mode)

        def jac(x):
            return network.jacobian(t, x, mode)

        held = {}
    sol = least_squares(
        f, x0, jac=jac, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=max_evaluations
    )
    x, r, n_newton = _polish(f, jac, sol.x)
    evaluations = int(sol.nfev) + n_newton
    worst = float(np.max(np.abs(r), initial=0.0))
    if not worst <= tol:
        k = int(np.argmax(np.abs(r)))
        raise SimulationError(
            f"no equilibrium found near `x_guess` at t = {t:g} s in mode {mode}: the best state leaves "
            f"max |rhs| = {worst:.3e} (tolerance {tol:.1e}), largest at `{network.layout.entry_names()[k]}`. "
            f"scipy: {sol.message}",
            t=t,
            x=x,
            mode=mode,
            hint="start closer (e.g. the end of a settled run), or check that the inputs admit a rest state.",
        )
    reached = network.initial_mode(x, t)
    if reached != mode:
        raise SimulationError(
            f"the equilibrium found in mode {mode} lies where the switching functions give mode {reached}; "
            "it is not an equilibrium of the switched network.",
            t=t,
            x=x,
            mode=mode,
        )
    return Equilibrium(x, t, mode, worst, evaluations, held)


def _dims(network) -> list[int]:
    out = []
    for full in network.exported:
        comp, _, port = full.rpartition(".")
        out.append(network.components[comp].port(port).dim)
    return out


def _polish(f, jac, x, steps: int = 8):
    """Newton steps with the exact Jacobian while they reduce ``max |f|`` (to the round-off floor).

    Returns ``(x, f(x), evaluations of f)``.
    """
    r = np.asarray(f(x), dtype=float)
    count = 1
    for _ in range(steps):
        try:
            dx = np.linalg.lstsq(jac(x), -r, rcond=None)[0]
        except np.linalg.LinAlgError:
            break
        x_new = x + dx
        r_new = np.asarray(f(x_new), dtype=float)
        count += 1
        if not np.max(np.abs(r_new), initial=0.0) < np.max(np.abs(r), initial=0.0):
            break
        x, r = x_new, r_new
    return x, r, count


def modes(system, x=None, t: float = 0.0, mode=None) -> Modes:
    """Natural frequencies and damping ratios of a linearization (``ω_n = |λ|``, ``ζ = −Re λ/|λ|``).

    Parameters
    ----------
    system : Linearization, Network or ndarray (n, n)
        A linearization, a network (linearized at `x`, `t`, `mode`) or a matrix A.

    Returns
    -------
    Modes
        Sorted by natural frequency.
    """
    if isinstance(system, Linearization):
        A = system.A
    elif hasattr(system, "jacobian") and hasattr(system, "layout"):
        if x is None:
            raise ParameterError("`x` is required to linearize a network.")
        A = linearize(system, x, t, mode).A
    else:
        A = np.asarray(system, dtype=float)
        if A.ndim != 2 or A.shape[0] != A.shape[1]:
            raise ParameterError(f"`system` must be a square matrix A; got shape {A.shape}.")
    lam, vec = np.linalg.eig(A)
    wn = np.abs(lam)
    order = np.lexsort((lam.imag, wn))
    lam, vec, wn = lam[order], vec[:, order], wn[order]
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(wn > 0, -lam.real / np.where(wn > 0, wn, 1.0), np.nan)
    return Modes(lam, wn, zeta, vec)
