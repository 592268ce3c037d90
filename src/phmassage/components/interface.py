"""The switched contact interface between the massage head and the human (PHYSICS.md §6, §7).

:class:`ContactInterface` joins the head (a sphere of radius r centred at the head frame) and the
human surface through the corrected contact Dirac structure of PHYSICS.md §7
(:class:`phmassage.dirac.switched.ContactJunction`) and the tissue elements of §4 and §6:

* normal: Hunt–Crossley ``f = max(0, k dⁿ + λ dⁿ ḋ)`` with the *geometric* ``d = max(0, −Δ)``
  (Δ from :func:`phmassage.contact.kinematics.signed_distance`) and ``ḋ = −v_z``, ``w_z = −f``;
* tangential: the series spring–slider on SE(2)×ℝ
  (:class:`phmassage.components.springs.TangentialSpringSlider`, state ``(x, y, φ)``).

**Ports and reference points.** ``head`` and ``hum`` (6, spatial, effort_out, world axes): twist
in, wrench out. The head twist is at the head-frame origin with world axes (the arm's
LOCAL_WORLD_ALIGNED tool port); the human twist at its surface-frame origin with world axes.
Inside, both are shifted to the world origin A (``v_A = v_p + p × ω``), ``ξ = G(V_head − V_hum)``
with ``G = P Ad_{T_CA}``, and the junction's wrenches (``W_hum = Gᵀw_c``, ``W_head = −Gᵀw_c``, on
the bodies, in A) are shifted back to the same points (``τ_p = τ_A − p × f``). The port *outputs*
are the efforts of the interface's ports, ``y = −W`` (power into the interface; the connection
``e_a = −e_b`` hands ``W`` to the arm and to the human), so that exactly

    u_headᵀ y_head + u_humᵀ y_hum = w_cᵀ ξ = f ḋ + w_Rᵀ ξ_t = dU/dt + Ṗ + P_HC + P_slip.

**Modes** ``("separated", "contact")``: switching function Δ, ``mode_for(Δ) = 0 if Δ > 0 else 1``
(Δ = 0 is contact, erratum 9). Separated: no force, the tangential deformation is frozen and keeps
P(g) (PHYSICS.md §6 "contact break", option 1); at make ``g ← I`` and ``E_reset = P(g_before)`` is
booked by :meth:`reset`. In contact, as ``f → 0`` before a break the slider unloads the spring
continuously (option 2), so E_reset is usually tiny.

**Storage** ``H = U(d) + P(g)`` (U only in the contact mode). Because U depends on the poses
(signals), the balance ``dH/dt = Σuᵀy − P_diss`` holds along network trajectories; the tests
check it with finite differences of U along rigid motions.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._validation import require_positive
from ..contact.kinematics import _signed_distance
from ..contact.surfaces import AbstractSurface, Plane, Sphere
from ..dirac.switched import ContactJunction
from ..errors import ParameterError
from ..ports import EFFORT_OUT, PortKind, PowerPort, SignalPort
from ..system import AbstractPHSystem, Context
from .springs import TangentialSpringSlider, TangentialTissueParams
from .tissue import HuntCrossleyContact, HuntCrossleyParams, KelvinVoigtContact, KelvinVoigtParams

__all__ = ["ContactInterface", "ContactState"]

SEPARATED, CONTACT = 0, 1


class ContactState(NamedTuple):
    """Everything the interface computed at one instant (for reports and tests)."""

    delta: float  # Δ, m
    d: float  # max(0, −Δ), m
    d_dot: float  # ḋ = −v_z, m/s
    normal_force: float  # f ≥ 0, N
    xi: np.ndarray  # (v_x, v_y, v_z, ω_z) of the head relative to the human, in C
    w_c: np.ndarray  # (w_x, w_y, −f, τ_z): effort of the tissue elements, in C
    q_dot: np.ndarray  # rate of the tangential deformation (x, y, φ)
    p_normal: float  # Hunt–Crossley dissipation, W
    p_slip: float  # slider dissipation, W
    y: np.ndarray  # port outputs (head 6, hum 6)
    frame: np.ndarray  # T_wc


class ContactInterface(AbstractPHSystem):
    """Switched contact element: head sphere against the human surface (PHYSICS.md §6, §7).

    Parameters
    ----------
    surface : AbstractSurface
        The human body surface, in the human's surface frame (``surface_pose``).
    head_radius : float
        r, m (0.02, §9.1).
    normal : HuntCrossleyParams, KelvinVoigtParams, HuntCrossleyContact or KelvinVoigtContact
        The normal tissue law (default: the §9.2 Hunt–Crossley defaults).
    tangential : TangentialTissueParams, TangentialSpringSlider or None
        The tangential element (default §9.4); None for a frictionless contact (no state).

    Notes
    -----
    Signals in: ``head_pose`` (16, row-major T_w,head), ``surface_pose`` (16, T_w,surface).
    State: ``tangential`` (3) = ``(x, y, φ)`` of the deformation g ∈ SE(2)×ℝ (PHYSICS.md §6).
    The instance keeps a one-entry cache of its last evaluation (workspace, one per thread).

    Examples
    --------
    >>> from phmassage.contact.surfaces import Plane
    >>> ci = ContactInterface(Plane(), head_radius=0.02)
    >>> T_h = np.eye(4); T_h[2, 3] = 0.01      # head centre 10 mm above the plane: d = 10 mm
    >>> ctx = Context(mode=1, signals={"head_pose": T_h.ravel(), "surface_pose": np.eye(4).ravel()})
    >>> y = ci.outputs(np.zeros(3), np.zeros(12), ctx)
    >>> round(float(ci.switching_function(np.zeros(3), ctx)), 6), round(float(-y[2]), 6)
    (-0.01, 5.0)
    """

    has_feedthrough = True
    modes = ("separated", "contact")
    signal_inputs = (
        SignalPort("head_pose", 16, "T_w,head: pose of the head frame (sphere centre), row-major"),
        SignalPort("surface_pose", 16, "T_w,surface: pose of the human surface frame, row-major"),
    )

    def __init__(self, surface, *, head_radius: float = 0.02, normal=None, tangential="default"):
        if not isinstance(surface, AbstractSurface):
            raise ParameterError(f"`surface` must be an AbstractSurface; got {type(surface).__name__}.")
        self.surface = surface
        self.head_radius = float(require_positive("head_radius", head_radius))
        self.head = Sphere(self.head_radius)
        if normal is None:
            normal = HuntCrossleyParams()
        if isinstance(normal, HuntCrossleyParams):
            normal = HuntCrossleyContact(normal)
        elif isinstance(normal, KelvinVoigtParams):
            normal = KelvinVoigtContact(normal)
        if not isinstance(normal, HuntCrossleyContact | KelvinVoigtContact):
            raise ParameterError(
                "`normal` must be HuntCrossleyParams, KelvinVoigtParams or a contact law; "
                f"got {type(normal).__name__}."
            )
        self.normal = normal
        if isinstance(tangential, str) and tangential == "default":
            tangential = TangentialTissueParams()
        if isinstance(tangential, TangentialTissueParams):
            tangential = TangentialSpringSlider(tangential)
        if tangential is not None and not isinstance(tangential, TangentialSpringSlider):
            raise ParameterError(
                "`tangential` must be TangentialTissueParams, a TangentialSpringSlider or None; "
                f"got {type(tangential).__name__}."
            )
        self.tangential = tangential
        self.junction = ContactJunction(self.modes, (1.0, 0.0))
        self._ports = (
            PowerPort("head", 6, EFFORT_OUT, PortKind.SPATIAL, "world"),
            PowerPort("hum", 6, EFFORT_OUT, PortKind.SPATIAL, "world"),
        )
        self._layout = (("tangential", 3),) if tangential is not None else ()
        # The junction's per-mode scalars (W_hum = a_hum Gᵀw_c, W_head = a_head Gᵀw_c, ξ = c G ΔV;
        # PHYSICS.md §7: 1, −1, 1 in contact), read once through its public map so that the hot
        # path can apply G = P Ad_{T_CA} in closed form (see evaluate).
        G0 = np.eye(6)[[0, 1, 2, 5]]
        e6, e4 = np.eye(6)[0], np.eye(4)[0]
        self._junction_coeffs = tuple(
            (float(w_hum[0]), float(w_head[0]), float(xi[0]))
            for w_hum, w_head, xi in (self.junction.apply(m, G0, np.zeros(6), e6, e4) for m in range(2))
        )
        self._is_plane = type(surface) is Plane
        self._cache_key = None  # (t, mode, x, u, head_pose, surface_pose) bytes of the last evaluate
        self._cache_val = None
        self._geo_key = None  # (head_pose, surface_pose) bytes of the last contact geometry
        self._geo_val = None  # (delta, x_c, y_c, n, p_c) as floats

    def __repr__(self) -> str:
        return (
            f"ContactInterface({self.surface!r}, head_radius={self.head_radius}, normal={self.normal!r}, "
            f"tangential={self.tangential!r})"
        )

    # ------------------------------------------------------------------ declaration
    @property
    def state_layout(self):
        return self._layout

    @property
    def ports(self):
        return self._ports

    # ------------------------------------------------------------------ geometry
    @staticmethod
    def _poses(ctx):
        s = ctx.signals
        return np.reshape(s["head_pose"], (4, 4)), np.reshape(s["surface_pose"], (4, 4))

    def geometry(self, ctx: Context):
        """:class:`~phmassage.contact.kinematics.ContactGeometry` of the head and the surface."""
        T_wh, T_ws = self._poses(ctx)
        return _signed_distance(self.head, T_wh, self.surface, T_ws)

    @staticmethod
    def _G(T_wc):
        """``G = P Ad_{T_CW}`` (4×6), written out: rows (v_x, v_y, v_z, ω_z) of Ad of T_cw."""
        R = T_wc[:3, :3].T  # R_cw
        p = -(R @ T_wc[:3, 3])  # p_cw
        G = np.zeros((4, 6))
        G[:3, :3] = R
        # p̂ R, row by row: (p × R[:, j])
        G[0, 3:] = p[1] * R[2] - p[2] * R[1]
        G[1, 3:] = p[2] * R[0] - p[0] * R[2]
        G[2, 3:] = p[0] * R[1] - p[1] * R[0]
        G[3, 3:] = R[2]
        return G

    # ------------------------------------------------------------------ evaluation (hot path)
    def _frame_floats(self, hp: np.ndarray, sp: np.ndarray):
        """``(Δ, x_c, y_c, z_c, p_c)`` of the contact frame T_wc as float tuples, memoized on the poses.

        `hp`, `sp` are the row-major 16-vectors of T_w,head and T_w,surface.  Sphere against a
        Plane in closed form (PHYSICS.md §5; the basis of :func:`phmassage.lie.split.contact_frame`
        written out), any other surface through :func:`~phmassage.contact.kinematics._signed_distance`.
        """
        key = (hp.tobytes(), sp.tobytes())
        if key == self._geo_key:
            return self._geo_val
        if self._is_plane:
            H = hp.tolist()
            S = sp.tolist()
            nx, ny, nz = S[2], S[6], S[10]  # z axis of the surface frame: the outward normal
            cx, cy, cz = H[3], H[7], H[11]  # head-sphere centre
            dist = nx * (cx - S[3]) + ny * (cy - S[7]) + nz * (cz - S[11])
            pc = (cx - dist * nx, cy - dist * ny, cz - dist * nz)
            delta = dist - self.head_radius
            # lie.split._contact_frame: the branch-free tangent basis of the normal
            sign = 1.0 if nz > -0.5 else -1.0
            a = -1.0 / (sign + nz)
            b = nx * ny * a
            xc = (1.0 + sign * nx * nx * a, sign * b, -sign * nx)
            yc = (b, sign + ny * ny * a, -ny)
            val = (delta, xc, yc, (nx, ny, nz), pc)
        else:
            geom = _signed_distance(self.head, hp.reshape(4, 4), self.surface, sp.reshape(4, 4))
            F = geom.frame.tolist()
            val = (
                float(geom.delta),
                (F[0][0], F[1][0], F[2][0]),
                (F[0][1], F[1][1], F[2][1]),
                (F[0][2], F[1][2], F[2][2]),
                (F[0][3], F[1][3], F[2][3]),
            )
        self._geo_key, self._geo_val = key, val
        return val

    @staticmethod
    def _flat_poses(ctx):
        s = ctx.signals
        hp, sp = s["head_pose"], s["surface_pose"]
        if type(hp) is not np.ndarray or hp.dtype != np.float64 or hp.ndim != 1:
            hp = np.asarray(hp, dtype=float).reshape(16)
        if type(sp) is not np.ndarray or sp.dtype != np.float64 or sp.ndim != 1:
            sp = np.asarray(sp, dtype=float).reshape(16)
        return hp, sp

    @staticmethod
    def _frame_matrix(xc, yc, nc, pc):
        return np.array(
            [
                [xc[0], yc[0], nc[0], pc[0]],
                [xc[1], yc[1], nc[1], pc[1]],
                [xc[2], yc[2], nc[2], pc[2]],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )

    def evaluate(self, x, u, ctx: Context) -> ContactState:
        """One pass over geometry, junction and tissue laws (memoized on t, mode, x, u and the poses).

        The junction of PHYSICS.md §7 is applied in closed form: with ``ΔV`` the relative twist
        of the head with respect to the human and ``G = P Ad_{T_CA}``,
        ``ξ = c G ΔV = c (x_cᵀv, y_cᵀv, z_cᵀv, z_cᵀΔω)`` where ``v`` is the relative velocity at
        the contact point p_c (world axes; each port twist moved from its own point p there,
        ``v_c = v_p + ω × (p_c − p)``); the wrenches ``Gᵀw_c`` are ``f = w_x x_c + w_y y_c − f_n z_c``
        and the torque ``τ_z z_c`` at p_c, moved to the port points (``τ_p = τ_c + (p_c − p) × f``).
        The memo is workspace: its key holds copies (bytes) of every input, its value is reused
        only for identical inputs.
        """
        hp, sp = self._flat_poses(ctx)
        mode = ctx.mode
        if type(x) is not np.ndarray or x.dtype != np.float64:
            x = np.asarray(x, dtype=float)
        if type(u) is not np.ndarray or u.dtype != np.float64:
            u = np.asarray(u, dtype=float)
        key = (ctx.t, mode, x.tobytes(), u.tobytes(), hp.tobytes(), sp.tobytes())
        if key == self._cache_key:
            return self._cache_val
        delta, xc, yc, nc, pc = self._frame_floats(hp, sp)
        frame = self._frame_matrix(xc, yc, nc, pc)
        if mode == SEPARATED:
            z3 = np.zeros(3)
            val = ContactState(
                delta, 0.0, 0.0, 0.0, np.zeros(4), np.zeros(4), z3, 0.0, 0.0, np.zeros(12), frame
            )
        else:
            a_hum, a_head, c_xi = self._junction_coeffs[mode]
            vhx, vhy, vhz, whx, why, whz, vux, vuy, vuz, wux, wuy, wuz = u.tolist()
            H = hp.tolist()
            S = sp.tolist()
            # lever arms from the port points (head centre, surface-frame origin) to p_c
            hx, hy, hz = pc[0] - H[3], pc[1] - H[7], pc[2] - H[11]
            sx, sy, sz = pc[0] - S[3], pc[1] - S[7], pc[2] - S[11]
            # relative velocity of the head w.r.t. the human at p_c, world axes (v + ω × r)
            vx = (vhx + (why * hz - whz * hy)) - (vux + (wuy * sz - wuz * sy))
            vy = (vhy + (whz * hx - whx * hz)) - (vuy + (wuz * sx - wux * sz))
            vz = (vhz + (whx * hy - why * hx)) - (vuz + (wux * sy - wuy * sx))
            xi0 = c_xi * (xc[0] * vx + xc[1] * vy + xc[2] * vz)
            xi1 = c_xi * (yc[0] * vx + yc[1] * vy + yc[2] * vz)
            xi2 = c_xi * (nc[0] * vx + nc[1] * vy + nc[2] * vz)
            xi3 = c_xi * (nc[0] * (whx - wux) + nc[1] * (why - wuy) + nc[2] * (whz - wuz))
            d = -delta if delta < 0.0 else 0.0
            d_dot = -xi2
            f, p_n = self.normal._force_and_power(d, d_dot)
            if self.tangential is not None:
                wtx, wty, wtz, qd0, qd1, qd2, _, _, _, p_s = self.tangential._evaluate_floats(
                    float(x[0]), float(x[1]), float(x[2]), xi0, xi1, xi3, f
                )
                q_dot = np.array([qd0, qd1, qd2])
            else:
                wtx = wty = wtz = 0.0
                q_dot, p_s = np.zeros(0), 0.0
            # Gᵀw_c: force and torque at p_c in world axes
            fx = wtx * xc[0] + wty * yc[0] - f * nc[0]
            fy = wtx * xc[1] + wty * yc[1] - f * nc[1]
            fz = wtx * xc[2] + wty * yc[2] - f * nc[2]
            tx, ty, tz = wtz * nc[0], wtz * nc[1], wtz * nc[2]
            # y = −W at the port points (power into the interface): W_head = a_head Gᵀw_c, W_hum = a_hum Gᵀw_c
            y = np.array(
                [
                    -a_head * fx,
                    -a_head * fy,
                    -a_head * fz,
                    -a_head * (tx + (hy * fz - hz * fy)),
                    -a_head * (ty + (hz * fx - hx * fz)),
                    -a_head * (tz + (hx * fy - hy * fx)),
                    -a_hum * fx,
                    -a_hum * fy,
                    -a_hum * fz,
                    -a_hum * (tx + (sy * fz - sz * fy)),
                    -a_hum * (ty + (sz * fx - sx * fz)),
                    -a_hum * (tz + (sx * fy - sy * fx)),
                ]
            )
            xi = np.array([xi0, xi1, xi2, xi3])
            w_c = np.array([wtx, wty, -f, wtz])
            val = ContactState(delta, d, d_dot, f, xi, w_c, q_dot, p_n, p_s, y, frame)
        self._cache_key, self._cache_val = key, val
        return val

    def outputs(self, x, u=None, ctx: Context | None = None):
        if u is None:
            u = np.zeros(12)
        return self.evaluate(x, u, ctx).y.copy()

    def state_derivative(self, x, u, ctx: Context | None = None):
        if self.tangential is None:
            return np.zeros(0)
        return self.evaluate(x, u, ctx).q_dot.copy()

    def dissipated_power(self, x, u, ctx: Context | None = None) -> float:
        st = self.evaluate(x, u, ctx)
        return st.p_normal + st.p_slip

    # ------------------------------------------------------------------ storage
    def normal_energy(self, ctx: Context) -> float:
        """``U(d)`` of the geometric penetration (J), 0 in the separated mode (PHYSICS.md §4, §6)."""
        if ctx.mode == SEPARATED:
            return 0.0
        delta = self._frame_floats(*self._flat_poses(ctx))[0]
        return float(self.normal.stored_energy(-delta)) if delta < 0.0 else 0.0

    def tangential_energy(self, x) -> float:
        """``P(g)`` (J) (PHYSICS.md §6)."""
        return 0.0 if self.tangential is None else self.tangential.stored_energy(x)

    def hamiltonian(self, x, ctx: Context | None = None) -> float:
        """``H = U(d) + P(g)`` (J)."""
        return self.normal_energy(ctx) + self.tangential_energy(x)

    def grad_hamiltonian(self, x, ctx: Context | None = None):
        """``∂H/∂(x, y, φ) = (k_t x, k_t y, k_φφ)`` (U does not depend on the own state)."""
        return np.zeros(0) if self.tangential is None else self.tangential.wrench_right(x)

    def structure(self, x, ctx: Context | None = None):
        """``(J, R, g)`` of the tangential part in the contact mode (the normal law is a feedthrough).

        ``q̇ = −R ∂P + g u`` with ``g = R_f [G_t Ad_h, −G_t Ad_u]`` (3×12), G_t the rows
        (v_x, v_y, ω_z) of G and Ad_h, Ad_u the shifts of the port twists to the world origin;
        ``R = L_f C L_fᵀ`` of the slider at the current normal force. Zero in the separated mode.
        """
        n = self.n_states
        if ctx is None or ctx.mode == SEPARATED or self.tangential is None:
            return np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, 12))
        T_wh, T_ws = self._poses(ctx)
        geom = self.geometry(ctx)
        G = self._G(geom.frame)[[0, 1, 3]]

        def shift(p):
            A = np.eye(6)
            A[0:3, 3:6] = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
            return A

        from ..lie.split import se2r_right_fields

        Rf = se2r_right_fields(np.array([x[0], x[1], 0.0, x[2]]))[np.ix_([0, 1, 3], [0, 1, 3])]
        g = Rf @ np.hstack((G @ shift(T_wh[:3, 3]), -G @ shift(T_ws[:3, 3])))
        # slider R at the elastic normal force (the damping part depends on the input)
        delta = geom.delta
        fn = float(self.normal.elastic_force(-delta)) if delta < 0.0 else 0.0
        _, R, _ = self.tangential.structure(x, Context(signals={"normal_force": np.array([fn])}))
        return np.zeros((3, 3)), R, g

    # ------------------------------------------------------------------ switching
    def switching_function(self, x, ctx: Context) -> float:
        """Δ (m), the signed distance head–surface (PHYSICS.md §5)."""
        return float(self._frame_floats(*self._flat_poses(ctx))[0])

    def mode_for(self, value: float) -> int:
        """0 (separated) if Δ > 0, else 1 (contact): Δ = 0 is contact (erratum 9)."""
        return SEPARATED if value > 0.0 else CONTACT

    def reset(self, x, new_mode: int, ctx: Context):
        """At make: ``g ← I`` and ``E_reset = P(g_before)`` (PHYSICS.md §6, option 1); at break: frozen."""
        x = np.array(x, dtype=float)
        if new_mode == CONTACT and self.tangential is not None:
            e = self.tangential.stored_energy(x)
            return np.zeros_like(x), float(e)
        return x, 0.0

    def contact_state(self, x, u, ctx: Context) -> ContactState:
        """The full :class:`ContactState` (copy-safe) for reports."""
        return self.evaluate(np.asarray(x, dtype=float), np.asarray(u, dtype=float), ctx)
