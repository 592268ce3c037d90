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
from ..linearization import LocalJacobian
from ..ports import EFFORT_OUT, PortKind, PowerPort, SignalPort
from ..system import AbstractPHSystem, Context
from .springs import TangentialSpringSlider, TangentialTissueParams
from .tissue import HuntCrossleyContact, HuntCrossleyParams, KelvinVoigtContact, KelvinVoigtParams

__all__ = ["ContactInterface", "ContactState"]

SEPARATED, CONTACT = 0, 1
_SQRT_EPS = float(np.sqrt(np.finfo(float).eps))
_POSE_NAMES = ("head_pose", "surface_pose")
_NDARRAY = np.ndarray
_F64 = np.dtype(np.float64)  # the canonical float64 dtype (a fast `is` test; others take np.asarray)
# the separated mode's values (immutable: the memo shares them)
_Y0, _Q0, _Z4 = (0.0,) * 12, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0)
_U0 = np.zeros(12)
_U0.setflags(write=False)


def _cross(a, b):
    """``a × b`` of two float 3-tuples."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _inner_geometry_rows(c_xi, d_delta, xc, yc, nc, v, wh, wu) -> np.ndarray:
    """``∂ζ/∂g`` (5, 16) at fixed u: ``ζ = (ξ₀..ξ₃, d)``, ``g = (Δ, x_c, y_c, z_c, h, s)``.

    ``ξ_B = c B·v`` with ``∂/∂h = c B × ω_h``, ``∂/∂s = −c B × ω_u``; ``ξ₃ = c z_c·(ω_h − ω_u)``.
    """
    vx, vy, vz = v
    hx, hy, hz = wh
    ux, uy, uz = wu
    (ax, ay, az), (bx, by, bz), (nx, ny, nz) = xc, yc, nc
    D = np.array(
        (
            # ξ₀: (0, v, 0, 0, x_c × ω_h, −x_c × ω_u)
            *(0.0, vx, vy, vz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            *(ay * hz - az * hy, az * hx - ax * hz, ax * hy - ay * hx),
            *(az * uy - ay * uz, ax * uz - az * ux, ay * ux - ax * uy),
            # ξ₁: (0, 0, v, 0, y_c × ω_h, −y_c × ω_u)
            *(0.0, 0.0, 0.0, 0.0, vx, vy, vz, 0.0, 0.0, 0.0),
            *(by * hz - bz * hy, bz * hx - bx * hz, bx * hy - by * hx),
            *(bz * uy - by * uz, bx * uz - bz * ux, by * ux - bx * uy),
            # ξ₂: (0, 0, 0, v, z_c × ω_h, −z_c × ω_u)
            *(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, vx, vy, vz),
            *(ny * hz - nz * hy, nz * hx - nx * hz, nx * hy - ny * hx),
            *(nz * uy - ny * uz, nx * uz - nz * ux, ny * ux - nx * uy),
            # ξ₃: (0, 0, 0, ω_h − ω_u, 0, 0)
            *(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, hx - ux, hy - uy, hz - uz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            # d: ∂d/∂Δ
            *(d_delta, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        ),
        dtype=float,
    ).reshape(5, 16)
    if c_xi != 1.0:
        D[:4] *= c_xi
    return D


def _port_geometry_rows(a, r, F, wtx, wty, wtz, f, lever):
    """Rows (6 × 16, flat) of ``∂y_port/∂g`` at fixed ``(w_R, f)``, ``y_port = −a (F, τ + r × F)``.

    ``g = (Δ, x_c, y_c, z_c, h, s)``; ``F = w_x x_c + w_y y_c − f z_c``, ``τ = w_φ z_c``; the
    lever ``r`` is h (``lever = 0``) or s (``lever = 1``), with ``∂(r × F)/∂r = −[F]×``.
    """
    rx, ry, rz = r
    Fx, Fy, Fz = F
    m = -a
    mx, my, mf, mz = m * wtx, m * wty, -m * f, m * wtz
    # force rows: −a (w_x e_i, w_y e_i, −f e_i)
    # torque rows: −a (w_x [r]×, w_y [r]×, w_φ I − f [r]×) and, at the lever, a [F]×
    if lever:
        h0 = h1 = h2 = (0.0, 0.0, 0.0)
        s0, s1, s2 = (0.0, m * Fz, -m * Fy), (-m * Fz, 0.0, m * Fx), (m * Fy, -m * Fx, 0.0)
    else:
        h0, h1, h2 = (0.0, m * Fz, -m * Fy), (-m * Fz, 0.0, m * Fx), (m * Fy, -m * Fx, 0.0)
        s0 = s1 = s2 = (0.0, 0.0, 0.0)
    return (
        *(0.0, mx, 0.0, 0.0, my, 0.0, 0.0, mf, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        *(0.0, 0.0, mx, 0.0, 0.0, my, 0.0, 0.0, mf, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        *(0.0, 0.0, 0.0, mx, 0.0, 0.0, my, 0.0, 0.0, mf, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        *(0.0, 0.0, -mx * rz, mx * ry, 0.0, -my * rz, my * ry, mz, -mf * rz, mf * ry, *h0, *s0),
        *(0.0, mx * rz, 0.0, -mx * rx, my * rz, 0.0, -my * rx, mf * rz, mz, -mf * rx, *h1, *s1),
        *(0.0, -mx * ry, mx * rx, 0.0, -my * ry, my * rx, 0.0, -mf * ry, mf * rx, mz, *h2, *s2),
    )


def _plane_geometry_map(dist, nc, H, S) -> np.ndarray:
    """``∂g/∂(c, σ_s)`` (16, 13) of the Sphere–Plane geometry (``ContactInterface._frame_compute``).

    Columns: c, the head centre (head-pose entries 3, 7, 11), then the surface-pose entries 2…11
    (the normal n = column z and the origin o of T_w,surface, raw entries; 4, 5, 8, 9 do not
    enter).  With ``rel = c − o``: ``dist = n·rel``, ``Δ = dist − r``, ``p_c = c − dist n``, lever
    arms ``h = p_c − c``, ``s = p_c − o``; ``x_c = (1 + σn_x²a, σn_x n_y a, −σn_x)``,
    ``y_c = (n_x n_y a, σ + n_y²a, −n_y)`` with ``a = −1/(σ + n_z)`` (``∂a/∂n_z = a²``) and
    σ = ±1 fixed on the branch taken.
    """
    nx, ny, nz = nc
    rx, ry, rz = H[3] - S[3], H[7] - S[7], H[11] - S[11]
    sg = 1.0 if nz > -0.5 else -1.0
    a = -1.0 / (sg + nz)
    aa = a * a
    xx, xy, xz, yy, yz, zz = nx * nx, nx * ny, nx * nz, ny * ny, ny * nz, nz * nz
    b = -dist
    # ∂(x_c, y_c)/∂n, rows
    x0, x1, x2 = (
        (sg * 2.0 * nx * a, 0.0, sg * xx * aa),
        (sg * ny * a, sg * nx * a, sg * xy * aa),
        (-sg, 0.0, 0.0),
    )
    y0, y1, y2 = (ny * a, nx * a, xy * aa), (0.0, 2.0 * ny * a, yy * aa), (0.0, -1.0, 0.0)
    # −n_i rel_j − dist δ_ij: ∂h/∂n = ∂s/∂n
    m00, m01, m02 = -nx * rx + b, -nx * ry, -nx * rz
    m10, m11, m12 = -ny * rx, -ny * ry + b, -ny * rz
    m20, m21, m22 = -nz * rx, -nz * ry, -nz * rz + b
    L = np.array(
        (
            # columns: c_x, c_y, c_z | n_x, o_x, ·, ·, n_y, o_y, ·, ·, n_z, o_z
            *(nx, ny, nz, rx, -nx, 0.0, 0.0, ry, -ny, 0.0, 0.0, rz, -nz),  # Δ: d(dist)
            *(0.0, 0.0, 0.0, x0[0], 0.0, 0.0, 0.0, x0[1], 0.0, 0.0, 0.0, x0[2], 0.0),  # x_c
            *(0.0, 0.0, 0.0, x1[0], 0.0, 0.0, 0.0, x1[1], 0.0, 0.0, 0.0, x1[2], 0.0),
            *(0.0, 0.0, 0.0, x2[0], 0.0, 0.0, 0.0, x2[1], 0.0, 0.0, 0.0, x2[2], 0.0),
            *(0.0, 0.0, 0.0, y0[0], 0.0, 0.0, 0.0, y0[1], 0.0, 0.0, 0.0, y0[2], 0.0),  # y_c
            *(0.0, 0.0, 0.0, y1[0], 0.0, 0.0, 0.0, y1[1], 0.0, 0.0, 0.0, y1[2], 0.0),
            *(0.0, 0.0, 0.0, y2[0], 0.0, 0.0, 0.0, y2[1], 0.0, 0.0, 0.0, y2[2], 0.0),
            *(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),  # z_c = n
            *(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            *(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0),
            # h = p_c − c: dh = −n d(dist) − dist dn
            *(-xx, -xy, -xz, m00, xx, 0.0, 0.0, m01, xy, 0.0, 0.0, m02, xz),
            *(-xy, -yy, -yz, m10, xy, 0.0, 0.0, m11, yy, 0.0, 0.0, m12, yz),
            *(-xz, -yz, -zz, m20, xz, 0.0, 0.0, m21, yz, 0.0, 0.0, m22, zz),
            # s = p_c − o: ds = dc − do − n d(dist) − dist dn
            *(1.0 - xx, -xy, -xz, m00, xx - 1.0, 0.0, 0.0, m01, xy, 0.0, 0.0, m02, xz),
            *(-xy, 1.0 - yy, -yz, m10, xy, 0.0, 0.0, m11, yy - 1.0, 0.0, 0.0, m12, yz),
            *(-xz, -yz, 1.0 - zz, m20, xz, 0.0, 0.0, m21, yz, 0.0, 0.0, m22, zz - 1.0),
        ),
        dtype=float,
    )
    return L.reshape(16, 13)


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
        self._geo_ext = None  # (_geo_val, (p_c − c, p_c − o) as a flat 6-tuple) of the same poses
        self._state_of = None  # the memo value the last ContactState of evaluate was built from
        self._state_val = None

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
        The memo also keeps the lever arms ``p_c − c`` (head centre) and ``p_c − o`` (surface
        origin) that :meth:`evaluate` needs.
        """
        key = (hp.tobytes(), sp.tobytes())
        if key != self._geo_key:
            self._geo_fill(key, hp, sp)
        return self._geo_val

    def _geo_fill(self, key, hp: np.ndarray, sp: np.ndarray) -> None:
        """Fill the geometry memo for the poses `hp`, `sp` whose bytes are `key`."""
        self._geo_ext = ext = self._frame_and_arms(hp, sp)
        self._geo_val = ext[0]
        self._geo_key = key

    def _frame_compute(self, hp: np.ndarray, sp: np.ndarray):
        """:meth:`_frame_floats` without the memo (also for perturbed poses in :meth:`local_jacobian`)."""
        return self._frame_and_arms(hp, sp)[0]

    def _frame_and_arms(self, hp: np.ndarray, sp: np.ndarray):
        """``((Δ, x_c, y_c, z_c, p_c), (h, s))``: the frame floats and the lever arms, flat.

        ``h = p_c − c`` from the head centre, ``s = p_c − o`` from the surface-frame origin
        (world axes), as one 6-tuple.
        """
        H = hp.tolist()
        S = sp.tolist()
        if self._is_plane:
            nx, ny, nz = S[2], S[6], S[10]  # z axis of the surface frame: the outward normal
            cx, cy, cz = H[3], H[7], H[11]  # head-sphere centre
            dist = nx * (cx - S[3]) + ny * (cy - S[7]) + nz * (cz - S[11])
            pcx, pcy, pcz = cx - dist * nx, cy - dist * ny, cz - dist * nz
            delta = dist - self.head_radius
            # lie.split._contact_frame: the branch-free tangent basis of the normal
            sign = 1.0 if nz > -0.5 else -1.0
            a = -1.0 / (sign + nz)
            b = nx * ny * a
            xc = (1.0 + sign * nx * nx * a, sign * b, -sign * nx)
            yc = (b, sign + ny * ny * a, -ny)
            val = (delta, xc, yc, (nx, ny, nz), (pcx, pcy, pcz))
        else:
            geom = _signed_distance(self.head, hp.reshape(4, 4), self.surface, sp.reshape(4, 4))
            F = geom.frame.tolist()
            pcx, pcy, pcz = F[0][3], F[1][3], F[2][3]
            val = (
                float(geom.delta),
                (F[0][0], F[1][0], F[2][0]),
                (F[0][1], F[1][1], F[2][1]),
                (F[0][2], F[1][2], F[2][2]),
                (pcx, pcy, pcz),
            )
        arms = (pcx - H[3], pcy - H[7], pcz - H[11], pcx - S[3], pcy - S[7], pcz - S[11])
        return val, arms

    @staticmethod
    def _flat_poses(ctx):
        s = ctx.signals
        hp, sp = s["head_pose"], s["surface_pose"]
        if type(hp) is not _NDARRAY or hp.dtype is not _F64 or hp.ndim != 1:
            hp = np.asarray(hp, dtype=float).reshape(16)
        if type(sp) is not _NDARRAY or sp.dtype is not _F64 or sp.ndim != 1:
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

    def _evaluate_raw(self, x, u, ctx: Context):
        """The memoized pass of :meth:`evaluate` on plain floats (the hot path's workspace).

        Returns the tuple ``(y (12), q̇ (3 or 0), P_diss, Δ, d, ḋ, f, ξ (4), w_c (4), P_HC,
        P_slip, geometry)``, ``geometry`` the :meth:`_frame_floats` value of the poses.  The memo
        key holds copies (bytes) of every input (t, mode, x, u and both poses); the value is
        reused only for identical inputs and is never handed out (callers get new arrays).
        """
        hp, sp = self._flat_poses(ctx)
        if type(x) is not _NDARRAY or x.dtype is not _F64:
            x = np.asarray(x, dtype=float)
        if type(u) is not _NDARRAY or u.dtype is not _F64:
            u = np.asarray(u, dtype=float)
        hb, sb = hp.tobytes(), sp.tobytes()
        mode = ctx.mode
        key = (ctx.t, mode, x.tobytes(), u.tobytes(), hb, sb)
        if key == self._cache_key:
            return self._cache_val
        gk = (hb, sb)
        if gk != self._geo_key:
            self._geo_fill(gk, hp, sp)
        geo, arms = self._geo_ext
        delta, xc, yc, nc, _ = geo
        if mode == SEPARATED:
            val = (_Y0, _Q0, 0.0, delta, 0.0, 0.0, 0.0, _Z4, _Z4, 0.0, 0.0, geo)
        else:
            a_hum, a_head, c_xi = self._junction_coeffs[mode]
            vhx, vhy, vhz, whx, why, whz, vux, vuy, vuz, wux, wuy, wuz = u.tolist()
            # lever arms from the port points (head centre, surface-frame origin) to p_c
            hx, hy, hz, sx, sy, sz = arms
            xc0, xc1, xc2 = xc
            yc0, yc1, yc2 = yc
            n0, n1, n2 = nc
            # relative velocity of the head w.r.t. the human at p_c, world axes (v + ω × r)
            vx = (vhx + (why * hz - whz * hy)) - (vux + (wuy * sz - wuz * sy))
            vy = (vhy + (whz * hx - whx * hz)) - (vuy + (wuz * sx - wux * sz))
            vz = (vhz + (whx * hy - why * hx)) - (vuz + (wux * sy - wuy * sx))
            xi0 = c_xi * (xc0 * vx + xc1 * vy + xc2 * vz)
            xi1 = c_xi * (yc0 * vx + yc1 * vy + yc2 * vz)
            xi2 = c_xi * (n0 * vx + n1 * vy + n2 * vz)
            xi3 = c_xi * (n0 * (whx - wux) + n1 * (why - wuy) + n2 * (whz - wuz))
            d = -delta if delta < 0.0 else 0.0
            d_dot = -xi2
            f, p_n = self.normal._force_and_power(d, d_dot)
            tangential = self.tangential
            if tangential is not None:
                q0, q1, q2 = x.tolist()
                wtx, wty, wtz, qd0, qd1, qd2, _, _, _, p_s = tangential._evaluate_floats(
                    q0, q1, q2, xi0, xi1, xi3, f
                )
                q_dot = (qd0, qd1, qd2)
            else:
                wtx = wty = wtz = p_s = 0.0
                q_dot = ()
            # Gᵀw_c: force and torque at p_c in world axes
            fx = wtx * xc0 + wty * yc0 - f * n0
            fy = wtx * xc1 + wty * yc1 - f * n1
            fz = wtx * xc2 + wty * yc2 - f * n2
            tx, ty, tz = wtz * n0, wtz * n1, wtz * n2
            # y = −W at the port points (power into the interface): W_head = a_head Gᵀw_c, W_hum = a_hum Gᵀw_c
            ah, au = -a_head, -a_hum
            y = (
                ah * fx,
                ah * fy,
                ah * fz,
                ah * (tx + (hy * fz - hz * fy)),
                ah * (ty + (hz * fx - hx * fz)),
                ah * (tz + (hx * fy - hy * fx)),
                au * fx,
                au * fy,
                au * fz,
                au * (tx + (sy * fz - sz * fy)),
                au * (ty + (sz * fx - sx * fz)),
                au * (tz + (sx * fy - sy * fx)),
            )
            val = (
                y,
                q_dot,
                p_n + p_s,
                delta,
                d,
                d_dot,
                f,
                (xi0, xi1, xi2, xi3),
                (wtx, wty, -f, wtz),
                p_n,
                p_s,
                geo,
            )
        self._cache_key, self._cache_val = key, val
        return val

    def evaluate(self, x, u, ctx: Context) -> ContactState:
        """One pass over geometry, junction and tissue laws (memoized on t, mode, x, u and the poses).

        The junction of PHYSICS.md §7 is applied in closed form: with ``ΔV`` the relative twist
        of the head with respect to the human and ``G = P Ad_{T_CA}``,
        ``ξ = c G ΔV = c (x_cᵀv, y_cᵀv, z_cᵀv, z_cᵀΔω)`` where ``v`` is the relative velocity at
        the contact point p_c (world axes; each port twist moved from its own point p there,
        ``v_c = v_p + ω × (p_c − p)``); the wrenches ``Gᵀw_c`` are ``f = w_x x_c + w_y y_c − f_n z_c``
        and the torque ``τ_z z_c`` at p_c, moved to the port points (``τ_p = τ_c + (p_c − p) × f``).
        The memo is workspace: its key holds copies (bytes) of every input, its value is reused
        only for identical inputs.  The hot path (:meth:`outputs`,
        :meth:`state_derivative_and_powers`) reads the same memo on plain floats; the
        :class:`ContactState` (arrays, the frame T_wc) is built only when asked for, once per
        memo entry.
        """
        val = self._evaluate_raw(x, u, ctx)
        if self._state_of is val:
            return self._state_val
        y, q_dot, _, delta, d, d_dot, f, xi, w_c, p_n, p_s, geo = val
        _, xc, yc, nc, pc = geo
        if ctx.mode == SEPARATED:
            q_dot = np.zeros(3)
        else:
            q_dot = np.array(q_dot, dtype=float)
        st = ContactState(
            delta,
            d,
            d_dot,
            f,
            np.array(xi),
            np.array(w_c),
            q_dot,
            p_n,
            p_s,
            np.array(y),
            self._frame_matrix(xc, yc, nc, pc),
        )
        self._state_of, self._state_val = val, st
        return st

    def outputs(self, x, u=None, ctx: Context | None = None):
        if ctx.mode == SEPARATED:  # no force: nothing to evaluate
            return np.zeros(12)
        if u is None:
            u = _U0
        return np.array(self._evaluate_raw(x, u, ctx)[0])

    def state_derivative(self, x, u, ctx: Context | None = None):
        if self.tangential is None:
            return np.zeros(0)
        if ctx.mode == SEPARATED:  # the deformation is frozen
            return np.zeros(3)
        return np.array(self._evaluate_raw(x, u, ctx)[1])

    def dissipated_power(self, x, u, ctx: Context | None = None) -> float:
        if ctx.mode == SEPARATED:
            return 0.0
        return self._evaluate_raw(x, u, ctx)[2]

    def state_derivative_and_powers(self, x, u, ctx: Context | None = None):
        """``(ẋ, P_HC + P_slip, 0, 0)`` from one memo lookup (the network's hot path).

        Separated: ``(0, 0, 0, 0)`` without evaluating anything.  ẋ is None without a
        tangential element (no state), as in :meth:`AbstractPHSystem.state_derivative_and_powers`.
        """
        if ctx.mode == SEPARATED:
            return (None if self.tangential is None else np.zeros(3)), 0.0, 0.0, 0.0
        val = self._evaluate_raw(x, u, ctx)
        return (None if self.tangential is None else np.array(val[1])), val[2], 0.0, 0.0

    # ------------------------------------------------------------------ linearization
    def local_jacobian(self, x, u, ctx: Context | None = None, signal_tangents=None) -> LocalJacobian:
        """Structured :class:`~phmassage.linearization.LocalJacobian`, power rows included.

        *Separated*: ``y``, ``ẋ`` and the powers vanish identically, so every block is exactly
        zero (nothing is evaluated).  *Contact*: the chain rule through the few scalars of
        :meth:`evaluate`, in closed form except the geometry of curved surfaces.  Rows are
        ``O = (ẋ, y, P)``; they depend on

        * the inner variables ``ζ = (ξ₀, ξ₁, ξ₂, ξ₃, d)`` (ḋ = −ξ₂): ẋ through the slider
          (closed-form partials, ``TangentialSpringSlider._derivatives_floats``) and through
          ``f(d, ḋ)``, y through f only, P through the normal law and f (closed-form partials of
          the branch taken at the clamps ``f ≥ 0``, ``d = max(0, −Δ)``:
          ``_force_and_power_derivatives``);
        * the state directly (slider; ``w_R`` linear in q);
        * the geometry ``g = (Δ, x_c, y_c, z_c, h, s)`` (h, s the lever arms from the head
          centre and the surface origin to p_c): ζ through ``ξ = c (B·v, z_c·Δω)`` with
          ``v = v_h + ω_h × h − v_u − ω_u × s``, and y directly through the contact wrench and
          its moments at fixed f.

        ``∂ζ/∂u`` is closed form (ξ is linear in u: rows ``c (B, h × B, −B, B × s)`` for
        ``B = x_c, y_c, z_c`` and ``c (0, z_c, 0, −z_c)``), so ``∂O/∂u = (∂O/∂ζ)(∂ζ/∂u)`` with 4
        inner columns instead of 12.  Along the pose tangents ``dσ`` the geometry tangent ``dg``
        is closed form for a Plane (``dg = L (dc, dn, do)`` with c the head centre, n and o the
        normal column and the origin of T_w,surface: signed distance, foot point and the
        branch-free tangent basis of :meth:`_frame_compute`, as functions of the raw pose
        entries); for any other surface ``(dΔ, dx_c, dy_c, dz_c, dp_c)`` is one forward
        difference of the unmemoized geometry per tangent column (the step of
        :func:`~phmassage.linearization.fd_local_jacobian`) and the rest is closed form.

        The time and non-passive power rows are zero (the interface has neither).  The memo of
        :meth:`evaluate` is not touched, and the geometry memo ends at the point's poses, as an
        evaluation there leaves it (perturbed geometries bypass it).  Checked in
        ``tests/unit/test_interface_jacobian.py`` against central differences of
        ``state_derivative``/``outputs``/``dissipated_power`` and against
        :func:`~phmassage.linearization.fd_local_jacobian`.
        """
        if type(x) is not np.ndarray or x.dtype != np.float64:
            x = np.asarray(x, dtype=float)
        if type(u) is not np.ndarray or u.dtype != np.float64:
            u = np.asarray(u, dtype=float)
        n = self.n_states
        R = n + 15  # rows of O = (ẋ, y, P)
        hp, sp = self._flat_poses(ctx)
        tangents = {}
        for name, T in (signal_tangents or {}).items():
            tangents[name] = np.asarray(T, dtype=float).reshape(np.size(ctx.signals[name]), -1)
        mode = ctx.mode
        if mode == SEPARATED:
            O_x, O_u = np.zeros((R, n)), np.zeros((R, 12))
            O_s = {name: np.zeros((R, T.shape[1])) for name, T in tangents.items()}
            return self._split(n, O_x, O_u, O_s)
        a_hum, a_head, c_xi = self._junction_coeffs[mode]
        delta, xc, yc, nc, pc = self._frame_floats(hp, sp)
        vhx, vhy, vhz, whx, why, whz, vux, vuy, vuz, wux, wuy, wuz = u.tolist()
        H = hp.tolist()
        S = sp.tolist()
        h = (pc[0] - H[3], pc[1] - H[7], pc[2] - H[11])
        s = (pc[0] - S[3], pc[1] - S[7], pc[2] - S[11])
        hx, hy, hz = h
        sx, sy, sz = s
        v = (
            (vhx + (why * hz - whz * hy)) - (vux + (wuy * sz - wuz * sy)),
            (vhy + (whz * hx - whx * hz)) - (vuy + (wuz * sx - wux * sz)),
            (vhz + (whx * hy - why * hx)) - (vuz + (wux * sy - wuy * sx)),
        )
        n0, n1, n2 = nc
        xi2 = c_xi * (n0 * v[0] + n1 * v[1] + n2 * v[2])
        xi3 = c_xi * (n0 * (whx - wux) + n1 * (why - wuy) + n2 * (whz - wuz))
        d = -delta if delta < 0.0 else 0.0
        d_delta = -1.0 if delta < 0.0 else 0.0  # ∂d/∂Δ of the branch taken
        f, _, f_d, f_v, pn_d, pn_v = self.normal._force_and_power_derivatives(d, -xi2)
        f_2, pn_2 = -f_v, -pn_v  # ∂/∂ξ₂ = −∂/∂ḋ
        hX, hY, hN = _cross(h, xc), _cross(h, yc), _cross(h, nc)  # h × B
        sX, sY, sN = _cross(s, xc), _cross(s, yc), _cross(s, nc)  # s × B
        # ∂O/∂ζ (R, 5), columns (ξ₀, ξ₁, ξ₂, ξ₃, d); y depends on ζ through f only, with
        # ∂y/∂f = (a_head (z_c, h × z_c), a_hum (z_c, s × z_c))
        if self.tangential is not None:
            q0, q1, q2 = x.tolist()
            w_q, qd_q, qd_xi, qd_f, ps_q, ps_f = self.tangential._derivatives_floats(q0, q1, q2, xi3, f)
            kt, _, kp = w_q
            wtx, wty, wtz = kt * q0, kt * q1, kp * q2  # w_R = (k_t x, k_t y, k_φφ)
            a, b = qd_xi, qd_f
            z = [
                *(a[0][0], a[0][1], b[0] * f_2, a[0][2], b[0] * f_d),
                *(a[1][0], a[1][1], b[1] * f_2, a[1][2], b[1] * f_d),
                *(a[2][0], a[2][1], b[2] * f_2, a[2][2], b[2] * f_d),
            ]
        else:
            wtx = wty = wtz = ps_f = 0.0
            z = []
        for yk in (
            *(a_head * n0, a_head * n1, a_head * n2, a_head * hN[0], a_head * hN[1], a_head * hN[2]),
            *(a_hum * n0, a_hum * n1, a_hum * n2, a_hum * sN[0], a_hum * sN[1], a_hum * sN[2]),
        ):
            z += (0.0, 0.0, yk * f_2, 0.0, yk * f_d)
        z += (0.0, 0.0, pn_2 + ps_f * f_2, 0.0, pn_d + ps_f * f_d, *(0.0,) * 10)
        O_z = np.array(z, dtype=float).reshape(R, 5)
        # ∂ξ/∂u = c (B, h × B, −B, B × s) for B = x_c, y_c, z_c, and c (0, z_c, 0, −z_c)
        X_u = np.array(
            [
                *(*xc, *hX, -xc[0], -xc[1], -xc[2], -sX[0], -sX[1], -sX[2]),
                *(*yc, *hY, -yc[0], -yc[1], -yc[2], -sY[0], -sY[1], -sY[2]),
                *(*nc, *hN, -n0, -n1, -n2, -sN[0], -sN[1], -sN[2]),
                *(0.0, 0.0, 0.0, n0, n1, n2, 0.0, 0.0, 0.0, -n0, -n1, -n2),
            ],
            dtype=float,
        ).reshape(4, 12)
        if c_xi != 1.0:
            X_u *= c_xi
        O_u = O_z[:, :4] @ X_u
        if n:
            # ẋ: the slider; y = −a (F, τ + r × F) at the ports (r = h, s) with the contact
            # wrench F = w_x x_c + w_y y_c − f z_c, τ = w_φ z_c at p_c; P: the slider
            ah, au = -a_head, -a_hum
            O_x = np.array(
                [
                    *qd_q[0],
                    *qd_q[1],
                    *qd_q[2],
                    *(ah * kt * xc[0], ah * kt * yc[0], 0.0),
                    *(ah * kt * xc[1], ah * kt * yc[1], 0.0),
                    *(ah * kt * xc[2], ah * kt * yc[2], 0.0),
                    *(ah * kt * hX[0], ah * kt * hY[0], ah * kp * n0),
                    *(ah * kt * hX[1], ah * kt * hY[1], ah * kp * n1),
                    *(ah * kt * hX[2], ah * kt * hY[2], ah * kp * n2),
                    *(au * kt * xc[0], au * kt * yc[0], 0.0),
                    *(au * kt * xc[1], au * kt * yc[1], 0.0),
                    *(au * kt * xc[2], au * kt * yc[2], 0.0),
                    *(au * kt * sX[0], au * kt * sY[0], au * kp * n0),
                    *(au * kt * sX[1], au * kt * sY[1], au * kp * n1),
                    *(au * kt * sX[2], au * kt * sY[2], au * kp * n2),
                    *ps_q,
                    *(0.0,) * 6,
                ],
                dtype=float,
            ).reshape(R, 3)
        else:
            O_x = np.zeros((R, 0))
        O_s = {}
        if tangents:
            # ∂O/∂g, g = (Δ, x_c, y_c, z_c, h, s): through ζ, plus y directly at fixed (w_R, f)
            O_g = O_z @ _inner_geometry_rows(c_xi, d_delta, xc, yc, nc, v, (whx, why, whz), (wux, wuy, wuz))
            F = (
                wtx * xc[0] + wty * yc[0] - f * n0,
                wtx * xc[1] + wty * yc[1] - f * n1,
                wtx * xc[2] + wty * yc[2] - f * n2,
            )
            O_g[n : n + 12] += np.array(
                _port_geometry_rows(a_head, h, F, wtx, wty, wtz, f, 0)
                + _port_geometry_rows(a_hum, s, F, wtx, wty, wtz, f, 1),
                dtype=float,
            ).reshape(12, 16)
            if self._is_plane:
                O_13 = O_g @ _plane_geometry_map(delta + self.head_radius, nc, H, S)
                for name, T in tangents.items():
                    if name == "head_pose":  # the centre: entries 3, 7, 11
                        O_s[name] = O_13[:, 0:3] @ T[3:12:4]
                    elif name == "surface_pose":  # entries 2…11
                        O_s[name] = O_13[:, 3:13] @ T[2:12]
                    else:
                        O_s[name] = np.zeros((R, T.shape[1]))
            else:
                base = (delta, xc, yc, nc, pc)
                for name, T in tangents.items():
                    if name in _POSE_NAMES:
                        O_s[name] = O_g @ self._fd_geometry_tangent(hp, sp, base, name, T)
                    else:
                        O_s[name] = np.zeros((R, T.shape[1]))
        return self._split(n, O_x, O_u, O_s)

    @staticmethod
    def _split(n, O_x, O_u, O_s) -> LocalJacobian:
        """The :class:`LocalJacobian` of the stacked rows ``O = (ẋ (n), y (12), P (3))``."""
        m = n + 12
        return LocalJacobian(
            O_x[:n],
            O_u[:n],
            O_x[n:m],
            O_u[n:m],
            {k: v[:n] for k, v in O_s.items()},
            {k: v[n:m] for k, v in O_s.items()},
            O_x[m:],
            O_u[m:],
            {k: v[m:] for k, v in O_s.items()},
        )

    def _fd_geometry_tangent(self, hp, sp, base, name, T) -> np.ndarray:
        """``dg`` (16, k) along the tangents `T` of pose `name`: one forward difference per column.

        ``(dΔ, dx_c, dy_c, dz_c, dp_c)`` from :meth:`_frame_compute` at the perturbed pose (not
        memoized, so the base memo survives; the step of ``fd_local_jacobian``); the lever arms
        ``dh = dp_c − dc``, ``ds = dp_c − do`` with the centre/origin tangents read off `T`.
        """
        k = T.shape[1]
        flat = hp if name == "head_pose" else sp
        scale = max(1.0, float(np.max(np.abs(flat))))
        sizes = np.max(np.abs(T), axis=0).tolist() if k else []
        steps = [_SQRT_EPS * scale / size if size > 0.0 else 0.0 for size in sizes]
        # the perturbed poses, one row per column (zero columns: no evaluation)
        P = flat + T.T * np.array(steps)[:, None]
        g0 = (base[0], *base[1], *base[2], *base[3], *base[4])
        rows = []
        for j, step in enumerate(steps):
            if step == 0.0:
                rows.append(g0)
                continue
            g = self._frame_compute(P[j], sp) if name == "head_pose" else self._frame_compute(hp, P[j])
            rows.append((g[0], *g[1], *g[2], *g[3], *g[4]))
        G = np.empty((16, k))
        inv = np.array([1.0 / step if step else 0.0 for step in steps])
        G[:13] = (np.array(rows, dtype=float).reshape(k, 13) - np.array(g0)).T * inv
        G[13:16] = G[10:13]
        if name == "head_pose":
            G[10:13] -= T[3:12:4]
        else:
            G[13:16] -= T[3:12:4]
        return G

    # ------------------------------------------------------------------ storage
    def normal_energy(self, ctx: Context) -> float:
        """``U(d)`` of the geometric penetration (J), 0 in the separated mode (PHYSICS.md §4, §6)."""
        if ctx.mode == SEPARATED:
            return 0.0
        delta = self._delta(ctx)
        return float(self.normal.stored_energy(-delta)) if delta < 0.0 else 0.0

    def tangential_energy(self, x) -> float:
        """``P(g)`` (J) (PHYSICS.md §6)."""
        return 0.0 if self.tangential is None else self.tangential.stored_energy(x)

    def hamiltonian(self, x, ctx: Context | None = None) -> float:
        """``H = U(d) + P(g)`` (J)."""
        if ctx.mode == SEPARATED:
            U = 0.0
        else:
            delta = self._delta(ctx)
            U = float(self.normal.stored_energy(-delta)) if delta < 0.0 else 0.0
        return U if self.tangential is None else U + self.tangential.stored_energy(x)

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

    def feedthrough(self, x, ctx: Context | None = None):
        """The incremental ``∂y/∂u`` at ``u = 0`` split into skew and symmetric parts."""
        D = self.local_jacobian(x, np.zeros(12), None if ctx is None else ctx.without_cache()).yu
        return 0.5 * (D - D.T), 0.5 * (D + D.T)

    # ------------------------------------------------------------------ switching
    def switching_function(self, x, ctx: Context) -> float:
        """Δ (m), the signed distance head–surface (PHYSICS.md §5)."""
        return self._delta(ctx)

    def _delta(self, ctx: Context) -> float:
        """Δ of the poses in `ctx`: the geometry memo's if it holds them, else computed.

        For a Plane only Δ is computed (the guards and the save points rarely ask at poses an
        evaluation saw, and the frame is not needed); the memo is left as it was.  Other
        surfaces fill the memo (:meth:`_frame_floats`): the distance query gives the frame anyway.
        """
        hp, sp = self._flat_poses(ctx)
        key = (hp.tobytes(), sp.tobytes())
        if key == self._geo_key:
            return self._geo_val[0]
        if self._is_plane:  # the Δ of _frame_and_arms, the same floats
            H = hp.tolist()
            S = sp.tolist()
            dist = S[2] * (H[3] - S[3]) + S[6] * (H[7] - S[7]) + S[10] * (H[11] - S[11])
            return dist - self.head_radius
        self._geo_fill(key, hp, sp)
        return self._geo_val[0]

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
