"""The switched contact interface between the massage head and the human (docs/physics.md §6, §7).

:class:`ContactInterface` joins the head (a sphere of radius r centred at the head frame) and the
human surface through the corrected contact Dirac structure of docs/physics.md §7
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
P(g) (docs/physics.md §6 "Contact break", rule 1); at make ``g ← I`` and ``E_reset = P(g_before)`` is
booked by :meth:`reset`. In contact, as ``f → 0`` before a break the slider unloads the spring
continuously (rule 2), so E_reset is usually tiny.

**Storage** ``H = U(d) + P(g)`` (U only in the contact mode). Because U depends on the poses
(signals), the balance ``dH/dt = Σuᵀy − P_diss`` holds along network trajectories; the tests
check it with finite differences of U along rigid motions.

**Kernels.** The contact-mode pass is the law kernel
:func:`~phmassage.components.interface_pass.contact_forces` (the junction in closed form and the
public scalar kernels of the laws: the normal law's,
:func:`~phmassage.components.tissue.hunt_crossley` or :func:`~phmassage.components.tissue.kelvin_voigt`,
and the slider's, :func:`~phmassage.components.springs.spring_slider`) on the contact frame
(:func:`~phmassage.contact.kinematics.sphere_contact_frame`; a Plane's by
:func:`~phmassage.contact.kinematics.sphere_plane_frame`, computed with the pass in one entry
kernel, :func:`~phmassage.components.interface_pass.plane_contact_pass`, compiled by numba
after ``bind_kernels("numba")``); the derivatives of the geometry for the closed-form Jacobian
are in :mod:`phmassage.components.interface_geometry`.  The frame and the pass are kept in the
network's evaluation cache of the point (:func:`phmassage.system.cached`, keys ``"frame"``,
``"delta"``, ``"pass"`` and ``"evaluation"``); the interface keeps no memo of its own.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._records import new_record
from .._validation import require_positive
from ..contact.kinematics import ContactFrame, plane_distance, signed_distance, sphere_contact_frame
from ..contact.surfaces import AbstractSurface, Plane, Sphere
from ..dirac.switched import ContactJunction
from ..errors import ParameterError
from ..kernels import picklable_state, restore_state
from ..linearization import LocalJacobian
from ..ports import EFFORT_OUT, PortKind, PowerPort, SignalPort
from ..system import AbstractPHSystem, Context, cached
from .interface_geometry import (
    fd_geometry_tangent,
    inner_geometry_rows,
    plane_geometry_map,
    port_geometry_rows,
)
from .interface_pass import (
    NORMAL_LAWS,
    PASS_SIZE,
    contact_forces,
    pass_parameters,
    plane_contact_pass,
)
from .springs import TangentialSpringSlider, TangentialTissueParams, spring_slider_partials
from .tissue import (
    AbstractNormalLaw,
    HuntCrossleyContact,
    HuntCrossleyParams,
    KelvinVoigtContact,
    KelvinVoigtParams,
)

__all__ = [
    "ContactInterface",
    "ContactState",
    "ContactEvaluation",
    "JunctionCoefficients",
]

SEPARATED, CONTACT = 0, 1
_POSE_NAMES = ("head_pose", "surface_pose")
_NDARRAY = np.ndarray
_F64 = np.dtype(np.float64)  # the canonical float64 dtype (a fast `is` test; others take np.asarray)
_U0 = np.zeros(12)
_U0.setflags(write=False)
_Q0 = (0.0, 0.0, 0.0)  # the deformation argument of the contact pass without a slider (not read)
_Q0_ARRAY = np.zeros(3)
_Q0_ARRAY.setflags(write=False)


def _cross(a, b):
    """``a × b`` of two float 3-tuples."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _float_array(a) -> np.ndarray:
    """`a` itself if it is a float64 ndarray, else a float64 copy."""
    if type(a) is not _NDARRAY or a.dtype is not _F64:
        return np.asarray(a, dtype=float)
    return a


class _LeverMoments(NamedTuple):
    """The moments ``r × B`` of the contact-frame axes about the two port points (the Jacobian's)."""

    hx: tuple  # h × x_c
    hy: tuple  # h × y_c
    hn: tuple  # h × z_c
    sx: tuple  # s × x_c
    sy: tuple  # s × y_c
    sn: tuple  # s × z_c

    @classmethod
    def of(cls, frame: ContactFrame) -> _LeverMoments:
        _, xc, yc, nc, _, h, s = frame
        return cls(_cross(h, xc), _cross(h, yc), _cross(h, nc), _cross(s, xc), _cross(s, yc), _cross(s, nc))


class JunctionCoefficients(NamedTuple):
    """The contact junction's scalars in one mode (docs/physics.md §7; 1, −1, 1 in contact, 0 separated)."""

    w_hum: float  # W_hum = w_hum Gᵀw_c
    w_head: float  # W_head = w_head Gᵀw_c
    xi: float  # ξ = xi G ΔV


class ContactEvaluation(NamedTuple):
    """One contact-mode pass of :class:`ContactInterface` on plain floats (its evaluation cache).

    Everything the outputs, the state derivative, the powers, the full :class:`ContactState` and
    the closed-form local Jacobian read at one point.
    """

    y: tuple  # port outputs (head 6, hum 6)
    q_dot: tuple  # rate of the tangential deformation (x, y, φ); () without a slider
    power: float  # P_HC + P_slip, W
    d: float  # max(0, −Δ), m
    d_dot: float  # ḋ = −ξ₂, m/s
    normal_force: float  # f ≥ 0, N
    xi: tuple  # ξ = (v_x, v_y, v_z, ω_z) of the head relative to the human, in C
    w_c: tuple  # (w_x, w_y, −f, τ_z): effort of the tissue elements, in C
    p_normal: float  # normal-law dissipation, W
    p_slip: float  # slider dissipation, W
    velocity: tuple  # v: velocity of the head relative to the human at p_c, world axes, m/s
    frame: ContactFrame  # the contact frame and lever arms of the poses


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
    """Switched contact element: head sphere against the human surface (docs/physics.md §6, §7).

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
    State: ``tangential`` (3) = ``(x, y, φ)`` of the deformation g ∈ SE(2)×ℝ (docs/physics.md §6).
    Feed-through: declared by :meth:`feedthrough` (the incremental ``∂y/∂u`` at u = 0 of the
    nonlinear normal law, ``P = λdⁿ wwᵀ ⪰ 0``); :meth:`outputs` and :meth:`dissipated_power` keep
    the law itself.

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
    #: the switching function is the signed distance Δ (m): `simulate`'s `max_penetration` applies
    is_contact = True
    signal_inputs = (
        SignalPort("head_pose", 16, "T_w,head: pose of the head frame (sphere centre), row-major"),
        SignalPort("surface_pose", 16, "T_w,surface: pose of the human surface frame, row-major"),
    )

    def __init__(self, surface, *, head_radius: float = 0.02, normal=None, tangential="default"):
        if not isinstance(surface, AbstractSurface):
            raise ParameterError(f"`surface` must be an AbstractSurface; got {type(surface).__name__}.")
        self.surface = surface
        self.head_radius = float(require_positive("head_radius", head_radius, scalar=True))
        self.head = Sphere(self.head_radius)
        if normal is None:
            normal = HuntCrossleyParams()
        if isinstance(normal, HuntCrossleyParams):
            normal = HuntCrossleyContact(normal)
        elif isinstance(normal, KelvinVoigtParams):
            normal = KelvinVoigtContact(normal)
        if not isinstance(normal, AbstractNormalLaw):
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
        self.ports = (
            PowerPort("head", 6, EFFORT_OUT, PortKind.SPATIAL, "world"),
            PowerPort("hum", 6, EFFORT_OUT, PortKind.SPATIAL, "world"),
        )
        self.state_layout = (("tangential", 3),) if tangential is not None else ()
        # The junction's per-mode scalars (W_hum = a_hum Gᵀw_c, W_head = a_head Gᵀw_c, ξ = c G ΔV;
        # docs/physics.md §7: 1, −1, 1 in contact), read once through its public map so that the hot
        # path can apply G = P Ad_{T_CA} in closed form (see evaluate).
        G0 = np.eye(6)[[0, 1, 2, 5]]
        e6, e4 = np.eye(6)[0], np.eye(4)[0]
        self.junction_coefficients = tuple(
            JunctionCoefficients(float(w_hum[0]), float(w_head[0]), float(xi[0]))
            for w_hum, w_head, xi in (self.junction.apply(m, G0, np.zeros(6), e6, e4) for m in range(2))
        )
        self._is_plane = type(surface) is Plane
        # the kernels of the laws and their coefficients (constants, read once per evaluation)
        if normal.kernel not in NORMAL_LAWS:
            raise ParameterError(
                "`normal` must be a Hunt–Crossley or Kelvin–Voigt law (the laws of the contact pass, "
                f"phmassage.components.interface_pass.NORMAL_LAWS); got {type(normal).__name__}."
            )
        self._slider = None if tangential is None else tangential.coefficients
        law = NORMAL_LAWS.index(normal.kernel)
        self._mode_parameters = tuple(
            pass_parameters(jc, law, normal.coefficients, self._slider) for jc in self.junction_coefficients
        )
        self.bind_kernels("python")

    def __repr__(self) -> str:
        return (
            f"ContactInterface({self.surface!r}, head_radius={self.head_radius}, normal={self.normal!r}, "
            f"tangential={self.tangential!r})"
        )

    # ------------------------------------------------------------------ geometry
    @staticmethod
    def _poses(ctx):
        s = ctx.signals
        return np.reshape(s["head_pose"], (4, 4)), np.reshape(s["surface_pose"], (4, 4))

    @staticmethod
    def flat_poses(ctx) -> tuple[np.ndarray, np.ndarray]:
        """The signals ``head_pose`` and ``surface_pose`` of `ctx` as float64 16-vectors."""
        s = ctx.signals
        hp, sp = s["head_pose"], s["surface_pose"]
        if type(hp) is not _NDARRAY or hp.dtype is not _F64 or hp.ndim != 1:
            hp = np.asarray(hp, dtype=float).reshape(16)
        if type(sp) is not _NDARRAY or sp.dtype is not _F64 or sp.ndim != 1:
            sp = np.asarray(sp, dtype=float).reshape(16)
        return hp, sp

    def geometry(self, ctx: Context):
        """:class:`~phmassage.contact.kinematics.ContactGeometry` of the head and the surface."""
        T_wh, T_ws = self._poses(ctx)
        return signed_distance(self.head, T_wh, self.surface, T_ws, check=False)

    def contact_frame(self, ctx: Context) -> ContactFrame:
        """The :class:`~phmassage.contact.kinematics.ContactFrame` (lever arms included) of the
        poses in `ctx` (cached)."""
        return cached(ctx, "frame", self._compute_frame, ctx)

    def _compute_frame(self, ctx: Context) -> ContactFrame:
        return sphere_contact_frame(self.head, self.surface, *self.flat_poses(ctx))

    def _delta(self, ctx: Context) -> float:
        """Δ of the poses in `ctx` (cached).

        For a Plane only Δ is computed, under its own key (the guards and the save points rarely
        need the frame; the same floats as the frame's Δ); other surfaces read the cached frame:
        the distance query gives it anyway.
        """
        return cached(ctx, "delta", self._compute_delta, ctx)

    def _compute_delta(self, ctx: Context) -> float:
        if self._is_plane:  # the Δ of sphere_plane_frame, the same floats
            hp, sp = self.flat_poses(ctx)
            return plane_distance(hp.tolist(), sp.tolist()) - self.head_radius
        return self.contact_frame(ctx).delta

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
    def evaluation(self, x, u, ctx: Context) -> ContactEvaluation:
        """The contact-mode pass at ``(x, u)`` and the poses of `ctx` (cached; `ctx.mode` ≠ 0).

        The junction of docs/physics.md §7 in closed form: with ``ΔV`` the relative twist of the head
        with respect to the human and ``G = P Ad_{T_CA}``,
        ``ξ = c G ΔV = c (x_cᵀv, y_cᵀv, z_cᵀv, z_cᵀΔω)`` where ``v`` is the relative velocity at
        the contact point p_c (world axes; each port twist moved from its own point p there,
        ``v_c = v_p + ω × (p_c − p)``); the tissue kernels at ``(d, ḋ = −ξ₂)`` and
        ``(q, ξ_t, f)``; the wrenches ``Gᵀw_c`` are ``F = w_x x_c + w_y y_c − f z_c`` and the
        torque ``τ_z z_c`` at p_c, moved to the port points (``τ_p = τ_c + (p_c − p) × F``).
        In a network, u is a function of the point, so the pass is cached with the point.
        """
        return cached(ctx, "evaluation", self._evaluate, x, u, ctx)

    def _evaluate(self, x, u, ctx: Context) -> ContactEvaluation:
        """The :class:`ContactEvaluation` of the pass of the point (:meth:`_pass`) and its frame."""
        r = self._pass(x, u, ctx)
        if type(r) is _NDARRAY:
            r = r.tolist()
        return new_record(
            ContactEvaluation,
            (
                tuple(r[0:12]),
                tuple(r[12:15]) if self._slider is not None else (),
                *r[15:19],
                tuple(r[19:23]),
                tuple(r[23:27]),
                r[27],
                r[28],
                tuple(r[29:32]),
                self.contact_frame(ctx),
            ),
        )

    def _pass(self, x, u, ctx: Context):
        """The result of :func:`~phmassage.components.interface_pass.contact_forces` at the point
        (cached as ``"pass"``; a list, or a float64 array from the compiled kernel): the kernel of
        a Plane (:func:`~phmassage.components.interface_pass.plane_contact_pass`, bound by
        :meth:`bind_kernels`), else the plain pass on the frame of :meth:`contact_frame`."""
        return cached(ctx, "pass", self._compute_pass, x, u, ctx)

    def _compute_pass(self, x, u, ctx: Context):
        if type(u) is not _NDARRAY or u.dtype is not _F64:
            u = np.asarray(u, dtype=float)
        if self._slider is None:
            q = _Q0
        elif type(x) is not _NDARRAY or x.dtype is not _F64:
            q = np.asarray(x, dtype=float)
        else:
            q = x
        parameters = self._pass_parameters[ctx.mode]
        if self._plane_kernel is None:  # another surface, or the plain kind: lists of floats
            out = [0.0] * PASS_SIZE
            u = u.tolist()
            q = q if q is _Q0 else q.tolist()
            if self._is_plane:
                hp, sp = self.flat_poses(ctx)
                plane_contact_pass.py(hp.tolist(), sp.tolist(), self.head_radius, u, q, parameters, out)
            else:
                contact_forces(self.contact_frame(ctx), u, q, parameters, out)
            return out
        hp, sp = self.flat_poses(ctx)
        out = np.empty(PASS_SIZE)
        self._plane_kernel(hp, sp, self.head_radius, u, _Q0_ARRAY if q is _Q0 else q, parameters, out)
        return out

    def bind_kernels(self, kind: str) -> None:
        """Run the contact pass of a Plane
        (:func:`~phmassage.components.interface_pass.plane_contact_pass`) as `kind` (``"python"``
        or ``"numba"``; :mod:`phmassage.kernels`); ``"python"`` until bound.  Other surfaces run
        the plain pass (their closest-point query is Python)."""
        plane_contact_pass.bind(self, "_plane_kernel", kind)  # an unknown kind raises
        compiled = kind == "numba" and self._is_plane
        if not compiled:
            self._plane_kernel = None
        self._pass_parameters = tuple(np.array(p) if compiled else p for p in self._mode_parameters)

    def __getstate__(self):
        return picklable_state(self)  # the bound kernels are bound again on unpickling

    def __setstate__(self, state):
        restore_state(self, state)

    def evaluate(self, x, u, ctx: Context) -> ContactState:
        """The full :class:`ContactState` (new arrays) at ``(x, u)`` and the poses of `ctx`.

        Built from the cached :meth:`evaluation` (contact) or the geometry alone (separated:
        no force, the deformation frozen).
        """
        if ctx.mode == SEPARATED:
            frame = self.contact_frame(ctx)
            z4 = np.zeros(4)
            return ContactState(
                frame.delta, 0.0, 0.0, 0.0, z4, z4.copy(), np.zeros(3), 0.0, 0.0, np.zeros(12), frame.matrix()
            )
        ev = self.evaluation(x, u, ctx)
        frame = ev.frame
        return ContactState(
            frame.delta,
            ev.d,
            ev.d_dot,
            ev.normal_force,
            np.array(ev.xi),
            np.array(ev.w_c),
            np.array(ev.q_dot, dtype=float),
            ev.p_normal,
            ev.p_slip,
            np.array(ev.y),
            frame.matrix(),
        )

    def outputs(self, x, u=None, ctx: Context | None = None):
        if ctx.mode == SEPARATED:  # no force: nothing to evaluate
            return np.zeros(12)
        if u is None:  # not the point's input: not cached
            return np.array(self._pass(x, _U0, ctx.without_cache())[0:12])
        return np.array(self._pass(x, u, ctx)[0:12])  # = evaluation(...).y

    def state_derivative(self, x, u, ctx: Context | None = None):
        if self.tangential is None:
            return np.zeros(0)
        if ctx.mode == SEPARATED:  # the deformation is frozen
            return np.zeros(3)
        return np.array(self.evaluation(x, u, ctx).q_dot)

    def dissipated_power(self, x, u, ctx: Context | None = None) -> float:
        if ctx.mode == SEPARATED:
            return 0.0
        return self.evaluation(x, u, ctx).power

    def state_derivative_and_powers(self, x, u, ctx: Context | None = None):
        """``(ẋ, P_HC + P_slip, 0, 0)`` from one :meth:`evaluation` (the network's hot path).

        Separated: ``(0, 0, 0, 0)`` without evaluating anything.  ẋ is None without a
        tangential element (no state), as in :meth:`AbstractPHSystem.state_derivative_and_powers`.
        """
        if ctx.mode == SEPARATED:
            return (None if self.tangential is None else np.zeros(3)), 0.0, 0.0, 0.0
        r = self._pass(x, u, ctx)  # = evaluation(...) without its record
        return (None if self.tangential is None else np.array(r[12:15])), float(r[15]), 0.0, 0.0

    def feedthrough(self, x, ctx: Context | None = None):
        """``(S, P)``: the incremental ``∂y/∂u`` at u = 0, split into skew and symmetric parts.

        The ``yu`` block of :meth:`local_jacobian` at u = 0 (the point's cache is not used:
        u = 0 is not the point's input).  Only the normal law's damping reads the input there:
        ``yu = λdⁿ w wᵀ`` (Hunt–Crossley; c for Kelvin–Voigt) with ``w = c(z_c, h × z_c, −z_c,
        −s × z_c)`` the row of ξ₂ = −ḋ, so S vanishes to rounding and ``P ⪰ 0``.  Zero in the
        separated mode.
        """
        if ctx is None or ctx.mode == SEPARATED:
            return np.zeros((12, 12)), np.zeros((12, 12))
        yu = self.local_jacobian(x, _U0, ctx.without_cache()).yu
        return 0.5 * (yu - yu.T), 0.5 * (yu + yu.T)

    # ------------------------------------------------------------------ linearization
    def local_jacobian(self, x, u, ctx: Context | None = None, signal_tangents=None) -> LocalJacobian:
        """Structured :class:`~phmassage.linearization.LocalJacobian`, power rows included.

        *Separated*: ``y``, ``ẋ`` and the powers vanish identically, so every block is exactly
        zero (nothing is evaluated).  *Contact*: the chain rule through the few scalars of
        :meth:`evaluation` (read from it: the same point's pass), in closed form except the
        geometry of curved surfaces.  Rows are ``O = (ẋ, y, P)``; they depend on

        * the inner variables ``ζ = (ξ₀, ξ₁, ξ₂, ξ₃, d)`` (ḋ = −ξ₂): ẋ through the slider
          (:func:`~phmassage.components.springs.spring_slider_partials`) and through
          ``f(d, ḋ)``, y through f only, P through the normal law and f (the partials kernel of
          the law, of the branch taken at the clamps ``f ≥ 0``, ``d = max(0, −Δ)``);
        * the state directly (slider; ``w_R`` linear in q);
        * the geometry ``g = (Δ, x_c, y_c, z_c, h, s)`` (h, s the lever arms from the head
          centre and the surface origin to p_c): ζ through ``ξ = c (B·v, z_c·Δω)`` with
          ``v = v_h + ω_h × h − v_u − ω_u × s``, and y directly through the contact wrench and
          its moments at fixed f.

        ``∂ζ/∂u`` is closed form (ξ is linear in u: rows ``c (B, h × B, −B, B × s)`` for
        ``B = x_c, y_c, z_c`` and ``c (0, z_c, 0, −z_c)``), so ``∂O/∂u = (∂O/∂ζ)(∂ζ/∂u)`` with 4
        inner columns instead of 12.  Along the pose tangents ``dσ`` the geometry tangent ``dg``
        is closed form for a Plane (:func:`~phmassage.components.interface_geometry.plane_geometry_map`);
        for any other surface one forward difference of the geometry per tangent column
        (:func:`~phmassage.components.interface_geometry.fd_geometry_tangent`) and the rest is
        closed form.  The time and non-passive power rows are zero (the interface has neither).
        Checked in ``tests/unit/test_interface_jacobian.py`` against central differences of
        ``state_derivative``/``outputs``/``dissipated_power`` and against
        :func:`~phmassage.linearization.fd_local_jacobian`.
        """
        x, u = _float_array(x), _float_array(u)
        n = self.n_states
        R = n + 15  # rows of O = (ẋ, y, P)
        tangents = {}
        for name, T in (signal_tangents or {}).items():
            tangents[name] = np.asarray(T, dtype=float).reshape(np.size(ctx.signals[name]), -1)
        if ctx.mode == SEPARATED:
            O_x, O_u = np.zeros((R, n)), np.zeros((R, 12))
            O_s = {name: np.zeros((R, T.shape[1])) for name, T in tangents.items()}
            return self._split(n, O_x, O_u, O_s)
        ev = self.evaluation(x, u, ctx)
        moments = _LeverMoments.of(ev.frame)
        O_z, O_x = self._inner_and_state_rows(x, ev, moments, ctx.mode, R)
        O_u = O_z[:, :4] @ self._xi_input_rows(ev.frame, moments, ctx.mode)
        O_s = self._signal_rows(u, ev, ctx, O_z, tangents, n) if tangents else {}
        return self._split(n, O_x, O_u, O_s)

    def _inner_and_state_rows(self, x, ev: ContactEvaluation, moments: _LeverMoments, mode: int, R: int):
        """``∂O/∂ζ`` (R, 5), columns ``(ξ₀, ξ₁, ξ₂, ξ₃, d)``, and ``∂O/∂x`` (R, n) at fixed ζ.

        y depends on ζ through f only, with ``∂y/∂f = (a_head (z_c, h × z_c), a_hum (z_c, s × z_c))``;
        ẋ through the slider; y directly on x through ``w_R`` at the port points
        (``y = −a (F, τ + r × F)`` with r = h, s and ``F = w_x x_c + w_y y_c − f z_c``,
        ``τ = w_φ z_c``); P through the slider.
        """
        _, xc, yc, nc, _, h, s = ev.frame
        a_hum, a_head, _ = self.junction_coefficients[mode]
        n0, n1, n2 = nc
        normal = self.normal
        f, _, f_d, f_v, pn_d, pn_v = normal.partials_kernel(ev.d, ev.d_dot, *normal.coefficients)
        f_2, pn_2 = -f_v, -pn_v  # ∂/∂ξ₂ = −∂/∂ḋ
        hX, hY, hN, sX, sY, sN = moments
        if self._slider is not None:
            q0, q1, q2 = x.tolist()
            w_q, qd_q, a, b, ps_q, ps_f = spring_slider_partials(q0, q1, q2, ev.xi[3], f, self._slider)
            z = [
                *(a[0][0], a[0][1], b[0] * f_2, a[0][2], b[0] * f_d),
                *(a[1][0], a[1][1], b[1] * f_2, a[1][2], b[1] * f_d),
                *(a[2][0], a[2][1], b[2] * f_2, a[2][2], b[2] * f_d),
            ]
        else:
            ps_f = 0.0
            z = []
        for yk in (
            *(a_head * n0, a_head * n1, a_head * n2, a_head * hN[0], a_head * hN[1], a_head * hN[2]),
            *(a_hum * n0, a_hum * n1, a_hum * n2, a_hum * sN[0], a_hum * sN[1], a_hum * sN[2]),
        ):
            z += (0.0, 0.0, yk * f_2, 0.0, yk * f_d)
        z += (0.0, 0.0, pn_2 + ps_f * f_2, 0.0, pn_d + ps_f * f_d, *(0.0,) * 10)
        O_z = np.array(z, dtype=float).reshape(R, 5)
        if self._slider is None:
            return O_z, np.zeros((R, 0))
        kt, _, kp = w_q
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
        return O_z, O_x

    def _xi_input_rows(self, frame: ContactFrame, moments: _LeverMoments, mode: int) -> np.ndarray:
        """``∂ξ/∂u`` (4, 12) = c (B, h × B, −B, B × s) for B = x_c, y_c, z_c, and c (0, z_c, 0, −z_c)."""
        _, xc, yc, nc = frame[:4]
        c_xi = self.junction_coefficients[mode].xi
        n0, n1, n2 = nc
        hX, hY, hN, sX, sY, sN = moments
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
        return X_u

    def _signal_rows(self, u, ev: ContactEvaluation, ctx: Context, O_z, tangents, n: int) -> dict:
        """``∂O/∂σ · T`` per pose tangent: ``∂O/∂g`` (through ζ, plus y directly at fixed (w_R, f))
        times the geometry tangent ``dg`` (closed form for a Plane, differences otherwise)."""
        R = n + 15
        frame = ev.frame
        delta, xc, yc, nc, _, h, s = frame
        a_hum, a_head, c_xi = self.junction_coefficients[ctx.mode]
        d_delta = -1.0 if delta < 0.0 else 0.0  # ∂d/∂Δ of the branch taken
        O_g = O_z @ inner_geometry_rows(
            c_xi, d_delta, xc, yc, nc, ev.velocity, u[3:6].tolist(), u[9:12].tolist()
        )
        wtx, wty, _, wtz = ev.w_c
        f = ev.normal_force
        F = (
            wtx * xc[0] + wty * yc[0] - f * nc[0],
            wtx * xc[1] + wty * yc[1] - f * nc[1],
            wtx * xc[2] + wty * yc[2] - f * nc[2],
        )
        O_g[n : n + 12] += np.array(
            port_geometry_rows(a_head, h, F, wtx, wty, wtz, f, 0)
            + port_geometry_rows(a_hum, s, F, wtx, wty, wtz, f, 1),
            dtype=float,
        ).reshape(12, 16)
        hp, sp = self.flat_poses(ctx)
        O_s = {}
        if self._is_plane:
            O_13 = O_g @ plane_geometry_map(delta + self.head_radius, nc, hp.tolist(), sp.tolist())
            for name, T in tangents.items():
                if name == "head_pose":  # the centre: entries 3, 7, 11
                    O_s[name] = O_13[:, 0:3] @ T[3:12:4]
                elif name == "surface_pose":  # entries 2…11
                    O_s[name] = O_13[:, 3:13] @ T[2:12]
                else:
                    O_s[name] = np.zeros((R, T.shape[1]))
            return O_s
        for name, T in tangents.items():
            if name in _POSE_NAMES:
                dg = fd_geometry_tangent(self.head, self.surface, hp, sp, frame, name, T)
                O_s[name] = O_g @ dg
            else:
                O_s[name] = np.zeros((R, T.shape[1]))
        return O_s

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

    # ------------------------------------------------------------------ storage
    def normal_energy(self, ctx: Context) -> float:
        """``U(d)`` of the geometric penetration (J), 0 in the separated mode (docs/physics.md §4, §6)."""
        if ctx.mode == SEPARATED:
            return 0.0
        delta = self._delta(ctx)
        return float(self.normal.stored_energy(-delta)) if delta < 0.0 else 0.0

    def tangential_energy(self, x) -> float:
        """``P(g)`` (J) (docs/physics.md §6)."""
        return 0.0 if self.tangential is None else self.tangential.stored_energy(x)

    def hamiltonian(self, x, ctx: Context | None = None) -> float:
        """``H = U(d) + P(g)`` (J)."""
        U = self.normal_energy(ctx)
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
        frame = self.contact_frame(ctx)
        G = self._G(frame.matrix())[[0, 1, 3]]

        def shift(p):
            A = np.eye(6)
            A[0:3, 3:6] = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
            return A

        from ..lie.split import se2r_right_fields

        Rf = se2r_right_fields(np.array([x[0], x[1], 0.0, x[2]]))[np.ix_([0, 1, 3], [0, 1, 3])]
        g = Rf @ np.hstack((G @ shift(T_wh[:3, 3]), -G @ shift(T_ws[:3, 3])))
        # slider R at the elastic normal force (the damping part depends on the input)
        delta = frame.delta
        fn = float(self.normal.elastic_force(-delta)) if delta < 0.0 else 0.0
        _, R, _ = self.tangential.structure(x, Context(signals={"normal_force": np.array([fn])}))
        return np.zeros((3, 3)), R, g

    # ------------------------------------------------------------------ switching
    def switching_function(self, x, ctx: Context) -> float:
        """Δ (m), the signed distance head–surface (docs/physics.md §5)."""
        return self._delta(ctx)

    def mode_for(self, value: float) -> int:
        """0 (separated) if Δ > 0, else 1 (contact): Δ = 0 is contact (erratum 9)."""
        return SEPARATED if value > 0.0 else CONTACT

    def reset(self, x, new_mode: int, ctx: Context):
        """At make: ``g ← I``, ``E_reset = P(g_before)``; at break: frozen.

        docs/physics.md §6 "Contact break", rule 1.
        """
        x = np.array(x, dtype=float)
        if new_mode == CONTACT and self.tangential is not None:
            e = self.tangential.stored_energy(x)
            return np.zeros_like(x), float(e)
        return x, 0.0

    def contact_state(self, x, u, ctx: Context) -> ContactState:
        """The full :class:`ContactState` (copy-safe) for reports."""
        return self.evaluate(np.asarray(x, dtype=float), np.asarray(u, dtype=float), ctx)
