"""A ball head in a socket, rolling on the body (docs/physics.md §11, "Rolling head").

The head is a ball of radius r_b held in a socket at the tool point of any arm: a spherical joint
with bearing damping D_b (torque ``−D_b(ω_b − ω_t)`` on the ball, ω_t the tool's angular
velocity), its centre fixed to the tool point and its mass lumped into the last link.  Its
rotation is the one new state: the angular momentum L_b (world axes) of the isotropic inertia
``I_b = 2/5 m_b r_b²``, with ``H_b = |L_b|²/(2I_b)`` and ``ω_b = ∂H_b/∂L_b = L_b/I_b``. Its orientation
does not enter the dynamics; :func:`ball_orientations` integrates it from the saved spin, for
display.

:class:`BallContactInterface` is the ball and its contact with the body in one element.  It wraps
a :class:`~phmassage.components.interface.ContactInterface` (the same Dirac structure and tissue
laws, docs/physics.md §6, §7) and hands it the twist of the *ball*, ``(v_t, ω_b)``, instead of the
tool's ``(v_t, ω_t)``: the tissue elements see the slip of the ball's material point at the
contact relative to the human's.  The contact wrench on the ball ``(f, τ_c)`` (at its centre)
spins the ball, ``L̇_b = τ_c − D_b(ω_b − ω_t)``; the socket passes the force to the arm, with the
bearing torque: the wrench on the arm is ``(f, D_b(ω_b − ω_t))``.  The books close exactly:

    u_headᵀy_head + u_humᵀy_hum = dH_b/dt + dU/dt + Ṗ(g) + P_contact + D_b|ω_b − ω_t|².

**Two rolling models** (``BallParams.rolling``):

* ``"compliant"`` (default): the series spring–slider of docs/physics.md §6 acts between the ball and
  the human.  With a small D_b the ball spins up until the slip is small: rolling emerges, and the
  rolling resistance (bearing damping, Hunt–Crossley damping under the moving contact, slider)
  is booked as dissipation.
* ``"ideal"``: no tangential element; rolling without slipping or spinning is a constraint port
  ``constraint`` (3, flow_out, contact frame): its effort λ = (λ_x, λ_y, λ_τ) is the constraint
  wrench on the ball at the contact point (force ``λ_x x_c + λ_y y_c``, torque ``λ_τ z_c``; the
  opposite on the human), its flow the slip ``c = (x_cᵀv_s, y_cᵀv_s, z_cᵀ(ω_b − ω_h))``, v_s the
  velocity of the ball's material point at the contact relative to the human's.  The port is
  exported and λ is found by :class:`phmassage.network.constraint.ConstrainedNetwork` so that c
  stays zero (van der Schaft & Jeltsema 2014, §2.6): the port's power ``λᵀc`` is the constraint
  power, its own ledger line (``supplied.<contact>.constraint``), zero to solver accuracy.

**Port-Hamiltonian form.**  The bearing is a damper between a state co-energy (ω_b) and a port
flow (ω_t): its dissipation ``D_b|ω_b − ω_t|²`` has a cross term, the off-diagonal block of the
resistive structure, for which the contract's ``(J, R, g, S, P)`` has no slot.  ``structure``
gives ẋ exactly (``R = D_b`` on L_b, ``g = D_b`` from ω_t, the ball–slider coupling in J), and
``outputs`` and ``dissipated_power`` are overridden with the law (as the contact interface does
for its nonlinear normal law); ``feedthrough`` declares the incremental ``∂y/∂u``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, final

import numpy as np

from .._validation import require_choice, require_nonnegative, require_positive
from ..contact.surfaces import AbstractSurface
from ..errors import ParameterError
from ..linearization import LocalJacobian
from ..ports import EFFORT_OUT, FLOW_OUT, PortKind, PowerPort
from ..system import AbstractPHSystem, Context, cached
from .interface import ContactInterface

__all__ = ["BallParams", "BallContactInterface", "BallEvaluation", "ROLLING_MODELS", "ball_orientations"]

#: the rolling models of :class:`BallParams` (module docstring)
ROLLING_MODELS = ("compliant", "ideal")

SEPARATED, CONTACT = 0, 1


@dataclass(frozen=True)
class BallParams:
    """A ball head in a socket (docs/physics.md §11, "Rolling head").

    Examples
    --------
    >>> b = BallParams()
    >>> b.radius, b.mass, b.rolling, round(b.inertia, 10)
    (0.03, 0.16, 'compliant', 5.76e-05)
    """

    radius: float = 0.03  # r_b, m (20–40 mm; a 60 mm massage ball)
    mass: float = 0.16  # m_b, kg (solid POM, 1.41 g/cm³; lumped into the last link)
    bearing_damping: float = 1.0e-3  # D_b, N·m·s/rad (torque −D_b(ω_b − ω_t) on the ball)
    rolling: str = "compliant"  # "compliant" (spring–slider) or "ideal" (no-slip constraint)
    constraint_rate: float = 200.0  # β, 1/s: ideal model, the slip decays as ċ = −βc

    def __post_init__(self):
        for name in ("radius", "mass", "constraint_rate"):
            object.__setattr__(self, name, float(require_positive(name, getattr(self, name), scalar=True)))
        damping = float(require_nonnegative("bearing_damping", self.bearing_damping, scalar=True))
        object.__setattr__(self, "bearing_damping", damping)
        require_choice("rolling", self.rolling, ROLLING_MODELS)

    @property
    def inertia(self) -> float:
        """I_b = 2/5 m_b r_b², kg·m² (a solid ball)."""
        return 0.4 * self.mass * self.radius * self.radius


def ball_orientations(t, spin, R0=None) -> np.ndarray:
    """The ball's orientation R_b at the samples `t`, for display (docs/physics.md §11: ``Ṙ_b = [ω_b]×R_b``).

    The dynamics do not depend on it, so it is not a state: each interval takes the rotation
    ``exp3(ω̄ Δt)`` of the mean spin of its two samples (second order in Δt).

    Parameters
    ----------
    t : ndarray (N,)
        Sample times, s (non-decreasing; a repeated event time gives no rotation).
    spin : ndarray (N, 3)
        ω_b at the samples, rad/s, world axes (``ball.spin`` of the saved states).
    R0 : ndarray (3, 3), optional
        R_b at ``t[0]`` (default the identity).

    Returns
    -------
    ndarray (N, 3, 3)

    Examples
    --------
    >>> R = ball_orientations(np.array([0.0, 0.5, 1.0]), np.tile([0.0, 0.0, np.pi], (3, 1)))
    >>> np.round(R[-1], 12).tolist()         # half a turn about z
    [[-1.0, -0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]
    """
    from ..lie.so3 import exp3

    t = np.asarray(t, dtype=float)
    w = np.asarray(spin, dtype=float).reshape(t.size, 3)
    out = np.empty((t.size, 3, 3))
    out[0] = np.eye(3) if R0 is None else np.asarray(R0, dtype=float)
    for k in range(1, t.size):
        out[k] = exp3(0.5 * (w[k] + w[k - 1]) * (t[k] - t[k - 1])) @ out[k - 1]
    return out


class BallEvaluation(NamedTuple):
    """The input-free part of one evaluation of :class:`BallContactInterface` (its cache entry).

    Everything is affine in the constraint effort λ (ideal model; zero maps otherwise):
    ``y = y0 + Y_λ λ``, ``L̇ = L̇0 + G_L λ``.
    """

    y0: np.ndarray  # outputs at λ = 0 (head 6, hum 6)
    ball_rate0: np.ndarray  # L̇_b at λ = 0, N·m
    tangential_rate: np.ndarray  # q̇ of the inner interface's deformation (3 or 0)
    power: float  # P_contact + D_b|ω_b − ω_t|², W
    bearing_power: float  # D_b|ω_b − ω_t|², W
    Y_lambda: np.ndarray  # ∂y/∂λ (12, 3); zeros when not ideal or separated
    G_L: np.ndarray  # ∂L̇_b/∂λ (3, 3)
    slip: np.ndarray  # c = −Y_λᵀ u + G_Lᵀ ω_b (3): the constraint port's flow


@final
class BallContactInterface(AbstractPHSystem):
    """A ball in a socket on the tool, rolling on the body surface (module docstring).  Final.

    Parameters
    ----------
    surface : AbstractSurface
        The human body surface, in the human's surface frame.
    ball : BallParams
    normal : HuntCrossleyParams, KelvinVoigtParams or a normal law, optional
        The normal tissue law (default §9.2 Hunt–Crossley).
    tangential : TangentialTissueParams, TangentialSpringSlider or "default"
        The compliant model's tangential element (ignored by the ideal model).

    Notes
    -----
    State ``(ball (3) = L_b, tangential (3))`` (compliant) or ``ball`` alone (ideal).  Ports
    ``head`` (6, effort_out, world: the tool twist at the ball centre in, the wrench on the arm
    out as ``y = −W``), ``hum`` (6) as the contact interface's, and ``constraint`` (3, flow_out,
    ideal only).  Signals and modes are the inner interface's.

    Examples
    --------
    >>> from phmassage.contact.surfaces import Plane
    >>> ball = BallContactInterface(Plane(), BallParams())
    >>> [p.name for p in ball.ports], ball.layout.names
    (['head', 'hum'], ('ball', 'tangential'))
    >>> T_h = np.eye(4); T_h[2, 3] = 0.02                  # 10 mm penetration
    >>> ctx = Context(mode=1, signals={"head_pose": T_h.ravel(), "surface_pose": np.eye(4).ravel()})
    >>> x = np.array([0.0, 5.76e-05, 0.0, 0.0, 0.0, 0.0])  # spinning at 1 rad/s about y
    >>> y = ball.outputs(x, np.zeros(12), ctx)
    >>> round(float(-y[2]), 6), round(float(y[4]), 9)      # normal force; bearing torque −D_b ω_b
    (5.0, -0.001)
    """

    def __init__(self, surface, ball: BallParams | None = None, *, normal=None, tangential="default"):
        if not isinstance(surface, AbstractSurface):
            raise ParameterError(f"`surface` must be an AbstractSurface; got {type(surface).__name__}.")
        if ball is None:
            ball = BallParams()
        if not isinstance(ball, BallParams):
            raise ParameterError(f"`ball` must be a BallParams; got {type(ball).__name__}.")
        self.ball = ball
        self.is_ideal = ball.rolling == "ideal"
        self.inner = ContactInterface(
            surface, head_radius=ball.radius, normal=normal, tangential=None if self.is_ideal else tangential
        )
        self.modes = self.inner.modes
        self.is_contact = self.inner.is_contact  # Δ of the ball: the penetration limit applies
        self.signal_inputs = self.inner.signal_inputs
        self._inertia = ball.inertia
        self._damping = ball.bearing_damping
        ports = [
            PowerPort("head", 6, EFFORT_OUT, PortKind.SPATIAL, "world"),
            PowerPort("hum", 6, EFFORT_OUT, PortKind.SPATIAL, "world"),
        ]
        if self.is_ideal:
            ports.append(PowerPort("constraint", 3, FLOW_OUT, PortKind.GENERIC, "contact"))
        self._ports = tuple(ports)
        self._layout = (("ball", 3),) + tuple(self.inner.state_layout)
        self._m = 15 if self.is_ideal else 12

    def __repr__(self) -> str:
        return f"BallContactInterface({self.inner.surface!r}, {self.ball!r}, normal={self.inner.normal!r})"

    # ------------------------------------------------------------------ declaration
    @property
    def state_layout(self):
        return self._layout

    @property
    def ports(self):
        return self._ports

    @property
    def surface(self):
        return self.inner.surface

    @property
    def head_radius(self) -> float:
        return self.ball.radius

    @property
    def normal(self):
        """The normal tissue law (the inner interface's)."""
        return self.inner.normal

    @property
    def tangential(self):
        """The tangential element (None for the ideal model)."""
        return self.inner.tangential

    def spin(self, x) -> np.ndarray:
        """ω_b = L_b / I_b (rad/s, world axes) of a state `x` of this element."""
        return np.asarray(x, dtype=float)[:3] / self._inertia

    def constraint_active(self, mode: int) -> bool:
        """Whether the no-slip constraint holds in `mode` (ideal model, in contact)."""
        return self.is_ideal and mode == CONTACT

    def geometry(self, ctx: Context):
        """The contact geometry of the poses in `ctx` (the inner interface's)."""
        return self.inner.geometry(ctx)

    # ------------------------------------------------------------------ evaluation
    def ball_twist_input(self, x, u) -> np.ndarray:
        """The inner interface's input ``(v_t, ω_b, V_hum)``: `u`'s tool twist with the ball's spin."""
        ui = np.array(u[:12], dtype=float)
        ui[3:6] = np.asarray(x[:3], dtype=float) / self._inertia
        return ui

    def evaluation(self, x, u, ctx: Context) -> BallEvaluation:
        """The λ-free part of the evaluation at ``(x, u)`` (cached as ``"ball"``; see BallEvaluation)."""
        return cached(ctx, "ball", lambda: self._evaluate(x, u, ctx))

    def _evaluate(self, x, u, ctx: Context) -> BallEvaluation:
        x = np.asarray(x, dtype=float)
        u = np.zeros(self._m) if u is None else np.asarray(u, dtype=float)
        q = x[3:]
        ui = self.ball_twist_input(x, u)
        rel = ui[3:6] - u[3:6]  # ω_b − ω_t
        bearing = self._damping * rel
        p_bearing = float(self._damping * (rel @ rel))
        zeros_l = np.zeros((12, 3))
        if ctx.mode == SEPARATED:
            y0 = np.zeros(12)
            y0[3:6] = -bearing
            qd = np.zeros(q.size)
            return BallEvaluation(
                y0, -bearing, qd, p_bearing, p_bearing, zeros_l, np.zeros((3, 3)), np.zeros(3)
            )
        inner = self.inner
        yi = inner.outputs(q, ui, ctx)
        qd, p_inner, _, _ = inner.state_derivative_and_powers(q, ui, ctx)
        y0 = np.array(yi, dtype=float)
        y0[3:6] = -bearing
        ball_rate = -np.asarray(yi[3:6], dtype=float) - bearing
        qd = np.zeros(0) if qd is None else np.asarray(qd, dtype=float)
        Y, G = zeros_l, np.zeros((3, 3))
        slip = np.zeros(3)
        if self.is_ideal:
            Y, G = self._constraint_maps(ctx)
            slip = -Y.T @ u[:12] + G.T @ ui[3:6]
        return BallEvaluation(y0, ball_rate, qd, float(p_inner) + p_bearing, p_bearing, Y, G, slip)

    def _constraint_maps(self, ctx: Context):
        """``(Y_λ, G_L)``: the constraint wrench's outputs (12, 3) and ball torque (3, 3) per λ.

        λ = (λ_x, λ_y, λ_τ) is the wrench on the ball at the contact point p_c in the contact
        frame (x_c, y_c, z_c): force ``F = λ_x x_c + λ_y y_c``, torque ``λ_τ z_c``.  The ball
        takes the torque ``ρ × F + λ_τ z_c`` (ρ = p_c − c the lever from its centre) and passes F
        to the arm (``y_head = −W`` gains ``−F``); the human takes ``−F`` and ``−λ_τ z_c`` at
        p_c, moved to its surface-frame origin s: ``y_hum`` gains ``(F, λ_τ z_c + (p_c − s) × F)``.
        """
        T_wc = cached(ctx, "ball_frame", lambda: self.inner.geometry(ctx).frame)
        xc, yc, zc, pc = T_wc[:3, 0], T_wc[:3, 1], T_wc[:3, 2], T_wc[:3, 3]
        centre = np.asarray(ctx.signals["head_pose"], dtype=float).reshape(4, 4)[:3, 3]
        origin = np.asarray(ctx.signals["surface_pose"], dtype=float).reshape(4, 4)[:3, 3]
        rho, r_s = pc - centre, pc - origin
        F = np.column_stack([xc, yc, np.zeros(3)])  # F per λ
        tau = np.column_stack([np.zeros(3), np.zeros(3), zc])  # λ_τ z_c per λ
        Y = np.zeros((12, 3))
        Y[0:3] = -F
        Y[6:9] = F
        Y[9:12] = tau + np.cross(r_s, F, axis=0)
        G = np.cross(rho, F, axis=0) + tau
        return Y, G

    def outputs(self, x, u=None, ctx: Context | None = None):
        if u is None:  # not the point's input: not cached
            ev = self._evaluate(x, None, ctx.without_cache())
            u = np.zeros(self._m)
        else:
            ev = self.evaluation(x, u, ctx)
        if not self.is_ideal:
            return ev.y0.copy()
        u = np.asarray(u, dtype=float)
        return np.concatenate([ev.y0 + ev.Y_lambda @ u[12:15], ev.slip])

    def state_derivative(self, x, u, ctx: Context | None = None):
        ev = self.evaluation(x, u, ctx)
        rate = ev.ball_rate0
        if self.is_ideal:
            rate = rate + ev.G_L @ np.asarray(u, dtype=float)[12:15]
        return np.concatenate([rate, ev.tangential_rate])

    def dissipated_power(self, x, u, ctx: Context | None = None) -> float:
        return self.evaluation(x, u, ctx).power

    def state_derivative_and_powers(self, x, u, ctx: Context | None = None):
        """``(ẋ, P_contact + P_bearing, 0, 0)`` from one evaluation (the network's hot path)."""
        return self.state_derivative(x, u, ctx), self.evaluation(x, u, ctx).power, 0.0, 0.0

    def contact_state(self, x, u, ctx: Context):
        """The inner interface's :class:`~phmassage.components.interface.ContactState`, ball twist in."""
        x = np.asarray(x, dtype=float)
        return self.inner.contact_state(x[3:], self.ball_twist_input(x, u), ctx)

    # ------------------------------------------------------------------ PH structure
    def hamiltonian(self, x, ctx: Context | None = None) -> float:
        """``H = |L_b|²/(2I_b) + U(d) + P(g)``, J."""
        x = np.asarray(x, dtype=float)
        L = x[:3]
        return float(L @ L) / (2.0 * self._inertia) + self.inner.hamiltonian(x[3:], ctx)

    def grad_hamiltonian(self, x, ctx: Context | None = None):
        """``(ω_b, ∂P/∂g)``."""
        x = np.asarray(x, dtype=float)
        return np.concatenate([x[:3] / self._inertia, self.inner.grad_hamiltonian(x[3:], ctx)])

    def structure(self, x, ctx: Context | None = None):
        """``(J, R, g)`` giving ẋ (module docstring, "Port-Hamiltonian form").

        The inner interface's ``q̇ = −R_q∂P + g_q u'`` with ``u' = (v_t, ω_b, V_hum)``: the ω_b
        columns B of g_q couple the ball to the deformation losslessly (``J = [[0, −Bᵀ], [B, 0]]``);
        ``R = diag(D_b I₃, R_q)``; g takes the tool's and the human's twists and, for the ideal
        model, the constraint effort (``L̇ ⊃ G_L λ``).
        """
        x = np.asarray(x, dtype=float)
        n, m = self.n_states, self._m
        J, R, g = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, m))
        R[:3, :3] = self._damping * np.eye(3)
        g[:3, 3:6] = self._damping * np.eye(3)
        mode = SEPARATED if ctx is None else ctx.mode
        if self.inner.n_states:
            _, Rq, gq = self.inner.structure(x[3:], ctx)
            B = np.asarray(gq, dtype=float)[:, 3:6]
            J[3:, :3], J[:3, 3:] = B, -B.T
            R[3:, 3:] = Rq
            g[3:, :12] = gq
            g[3:, 3:6] = 0.0
        if self.is_ideal and mode == CONTACT:
            g[:3, 12:15] = self._constraint_maps(ctx)[1]
        return J, R, g

    def feedthrough(self, x, ctx: Context | None = None):
        """``(S, P)``: the incremental ``∂y/∂u`` at u = 0, split into skew and symmetric parts.

        The inner interface's (in ``u'``, ``P ⪰ 0``) on the force rows of ``head`` and on ``hum``
        (its torque rows of ``head`` are replaced by the bearing, ``∂y/∂ω_t = D_b``); for the
        ideal model the constraint couples skew: ``∂y/∂λ = Y_λ``, ``∂c/∂u = −Y_λᵀ``.
        """
        m = self._m
        D = np.zeros((m, m))
        D[3:6, 3:6] = self._damping * np.eye(3)
        if ctx is not None and ctx.mode == CONTACT:
            S_i, P_i = self.inner.feedthrough(np.asarray(x, dtype=float)[3:], ctx)
            Di = np.asarray(S_i) + np.asarray(P_i)
            keep = np.r_[0:3, 6:12]
            D[np.ix_(keep, keep)] = Di[np.ix_(keep, keep)]
            if self.is_ideal:
                Y, _ = self._constraint_maps(ctx)
                D[:12, 12:15] = Y
                D[12:15, :12] = -Y.T
        return 0.5 * (D - D.T), 0.5 * (D + D.T)

    # ------------------------------------------------------------------ linearization
    def local_jacobian(self, x, u, ctx: Context | None = None, signal_tangents=None) -> LocalJacobian:
        """The chain rule through the inner interface's closed form (compliant model).

        With ``u' = A u + E ω_b`` (A drops the tool's ω_t, E puts ω_b = L_b/I_b in its place) the
        inner blocks give ``q̇``, the force and ``hum`` rows of y and the torque ``τ_c = −y'_τ``;
        the bearing adds ``−D_b(ω_b − ω_t)`` to the torque rows of y and to L̇ and
        ``D_b|ω_b − ω_t|²`` to the dissipated power.  The ideal model differences (its
        constraint maps depend on the poses only through the contact frame).
        """
        if self.is_ideal:
            return super().local_jacobian(x, u, ctx, signal_tangents)
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        n, inv_i, Db = self.n_states, 1.0 / self._inertia, self._damping
        ui = self.ball_twist_input(x, u)
        if ctx.mode == SEPARATED:
            inner = LocalJacobian(
                np.zeros((3, 3)),
                np.zeros((3, 12)),
                np.zeros((12, 3)),
                np.zeros((12, 12)),
                {k: np.zeros((3, np.shape(v)[-1])) for k, v in (signal_tangents or {}).items()},
                {k: np.zeros((12, np.shape(v)[-1])) for k, v in (signal_tangents or {}).items()},
                np.zeros((3, 3)),
                np.zeros((3, 12)),
                {k: np.zeros((3, np.shape(v)[-1])) for k, v in (signal_tangents or {}).items()},
            )
        else:
            inner = self.inner.local_jacobian(x[3:], ui, ctx, signal_tangents)
        rel = ui[3:6] - u[3:6]

        def through(block_u, block_q):
            """Rows in (L, q) and u columns of a quantity with inner blocks (·u', ·q)."""
            bx = np.zeros((block_u.shape[0], n))
            bx[:, :3] = block_u[:, 3:6] * inv_i
            bx[:, 3:] = block_q
            bu = block_u.copy()
            bu[:, 3:6] = 0.0
            return bx, bu

        qx, qu = through(np.asarray(inner.fu), np.asarray(inner.fx))
        yx, yu = through(np.asarray(inner.yu), np.asarray(inner.yx))
        fx = np.zeros((n, n))
        fu = np.zeros((n, 12))
        fx[:3], fu[:3] = -yx[3:6], -yu[3:6]
        fx[:3, :3] -= Db * inv_i * np.eye(3)
        fu[:3, 3:6] += Db * np.eye(3)
        fx[3:], fu[3:] = qx, qu
        yx[3:6] = 0.0
        yu[3:6] = 0.0
        yx[3:6, :3] = -Db * inv_i * np.eye(3)
        yu[3:6, 3:6] = Db * np.eye(3)
        px, pu = through(np.asarray(inner.pu), np.asarray(inner.px))
        px[0, :3] += 2.0 * Db * rel * inv_i
        pu[0, 3:6] -= 2.0 * Db * rel
        fs, ys = {}, {}
        for k, v in inner.fs.items():
            fs[k] = np.vstack([-np.asarray(inner.ys[k])[3:6], v])
            yk = np.array(inner.ys[k], dtype=float)
            yk[3:6] = 0.0
            ys[k] = yk
        return LocalJacobian(fx, fu, yx, yu, fs, ys, px, pu, dict(inner.ps or {}))

    # ------------------------------------------------------------------ switching
    def switching_function(self, x, ctx: Context) -> float:
        """Δ (m) of the ball and the surface (the inner interface's)."""
        return self.inner.switching_function(np.asarray(x, dtype=float)[3:], ctx)

    def mode_for(self, value: float) -> int:
        return self.inner.mode_for(value)

    def reset(self, x, new_mode: int, ctx: Context):
        """The inner interface's reset of the deformation (at make, E_reset = P(g)); L_b unchanged."""
        x = np.array(x, dtype=float)
        q, e = self.inner.reset(x[3:], new_mode, ctx)
        x[3:] = q
        return x, e
