"""The contact interface's contact-mode pass as law kernels (docs/physics.md §6, §7).

:func:`contact_forces` is the numeric core of
:class:`~phmassage.components.interface.ContactInterface` at a point in contact: from the contact
frame of the poses (a :class:`~phmassage.contact.kinematics.ContactFrame`), the port twists u
and the tangential deformation q it evaluates the junction of §7 in closed form, the normal law
(:func:`~phmassage.components.tissue.hunt_crossley` or
:func:`~phmassage.components.tissue.kelvin_voigt`, by :data:`NORMAL_LAWS` index) and the
spring–slider (:func:`~phmassage.components.springs.spring_slider`), and writes every float the
interface's outputs, state derivative, powers and Jacobian read (:data:`PASS_FIELDS`).
:func:`plane_contact_pass`, the entry kernel of a Plane, computes the frame first with
:func:`~phmassage.contact.kinematics.sphere_plane_frame` (registered here as a jitable law with
:func:`~phmassage.lie.split.tangent_basis` and
:func:`~phmassage.contact.kinematics.plane_distance`: ``contact`` and ``lie`` come before
:mod:`phmassage.kernels` in the import order).

The arguments are sequences of floats indexed alike by both kinds (:mod:`phmassage.kernels`):
the interface hands the plain functions Python lists and tuples, the compiled ones float64
arrays.  The parameters of a mode are one sequence (:func:`pass_parameters`).
"""

from __future__ import annotations

from ..contact.kinematics import plane_distance, sphere_plane_frame
from ..kernels import entry, jitable
from ..lie.split import tangent_basis
from .springs import spring_slider
from .tissue import hunt_crossley, kelvin_voigt

for _law in (tangent_basis, plane_distance, sphere_plane_frame):
    jitable(_law)

__all__ = ["NORMAL_LAWS", "PASS_FIELDS", "contact_forces", "pass_parameters", "plane_contact_pass"]

#: The normal laws :func:`contact_pass` evaluates, by their index (its argument `law`).
NORMAL_LAWS = (hunt_crossley, kelvin_voigt)

#: ``(name, start, stop)`` of the entries of :func:`contact_pass`'s result.
PASS_FIELDS = (
    ("y", 0, 12),  # port outputs (head 6, hum 6)
    ("q_dot", 12, 15),  # rate of the tangential deformation (zeros without a slider)
    ("power", 15, 16),  # P_HC + P_slip, W
    ("d", 16, 17),  # max(0, −Δ), m
    ("d_dot", 17, 18),  # ḋ = −ξ₂, m/s
    ("normal_force", 18, 19),  # f ≥ 0, N
    ("xi", 19, 23),  # ξ = (v_x, v_y, v_z, ω_z), in C
    ("w_c", 23, 27),  # (w_x, w_y, −f, τ_z), in C
    ("p_normal", 27, 28),  # normal-law dissipation, W
    ("p_slip", 28, 29),  # slider dissipation, W
    ("velocity", 29, 32),  # v at p_c, world axes, m/s
)

#: Length of the result buffer of :func:`contact_forces`.
PASS_SIZE = 32


def pass_parameters(junction, law: int, normal, slider) -> tuple:
    """The parameter sequence of :func:`contact_forces` for one mode (18 floats).

    ``(a_hum, a_head, c, law, n₀, n₁, n₂, has_slider, slider…)``: the junction's coefficients of
    the mode, the index of the normal law in :data:`NORMAL_LAWS`, its coefficients padded with
    zeros to three, 1.0 with a slider (else 0.0) and the ten slider coefficients (zeros without).
    """
    normal = tuple(float(c) for c in normal) + (0.0,) * (3 - len(normal))
    has_slider = slider is not None
    slider = tuple(float(c) for c in slider) if has_slider else (0.0,) * 10
    return (*(float(c) for c in junction), float(law), *normal, float(has_slider), *slider)


@entry
def plane_contact_pass(head_pose, surface_pose, radius, u, q, parameters, out):
    """:func:`contact_forces` on the frame of a head sphere of `radius` against a Plane
    (:func:`~phmassage.contact.kinematics.sphere_plane_frame` of the row-major poses)."""
    contact_forces(sphere_plane_frame(head_pose, surface_pose, radius), u, q, parameters, out)


@jitable
def _port_wrench(a, fx, fy, fz, tx, ty, tz, px, py, pz, out, k):
    """``a`` times the wrench (f, t + p × f) into ``out[k : k + 6]`` (the contact wrench moved
    to a port whose point is p, relative to the contact point; world axes)."""
    out[k] = a * fx
    out[k + 1] = a * fy
    out[k + 2] = a * fz
    out[k + 3] = a * (tx + (py * fz - pz * fy))
    out[k + 4] = a * (ty + (pz * fx - px * fz))
    out[k + 5] = a * (tz + (px * fy - py * fx))


@jitable
def contact_forces(frame, u, q, parameters, out):
    """The contact-mode pass at one point, written into `out` (32, :data:`PASS_FIELDS`).

    Parameters
    ----------
    frame : ContactFrame
        ``(Δ, x_c, y_c, z_c, p_c, h, s)`` of the poses (floats and float 3-tuples).
    u : sequence of 12 floats
        The port twists ``(V_head, V_hum)`` at the head centre and the surface origin, world axes.
    q : sequence of 3 floats
        The tangential deformation ``(x, y, φ)`` (any three floats without a slider).
    parameters : sequence of 18 floats
        :func:`pass_parameters` of the mode.
    out : mutable sequence of 32 floats
        The result.

    Notes
    -----
    With ``ΔV`` the relative twist and ``G = P Ad_{T_CA}``: ``ξ = c (x_cᵀv, y_cᵀv, z_cᵀv,
    z_cᵀΔω)``, v the velocity of the head relative to the human at p_c (each port twist moved
    there, ``v_c = v_p + ω × (p_c − p)``); the laws at ``(d, ḋ = −ξ₂)`` and ``(q, ξ_t, f)``; the
    wrenches ``Gᵀw_c`` are ``F = w_x x_c + w_y y_c − f z_c`` and ``τ_z z_c`` at p_c, moved to the
    port points (``τ_p = τ_c + (p_c − p) × F``), and ``y = −W``.
    """
    delta, xc, yc, nc, _, h, s = frame
    hx, hy, hz = h
    sx, sy, sz = s
    a_hum, a_head, c_xi = parameters[0], parameters[1], parameters[2]
    vhx, vhy, vhz, whx, why, whz, vux, vuy, vuz, wux, wuy, wuz = u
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
    if parameters[3] == 0.0:
        f, p_n = hunt_crossley(d, d_dot, parameters[4], parameters[5], parameters[6])
    else:
        f, p_n = kelvin_voigt(d, d_dot, parameters[4], parameters[5])
    if parameters[7] != 0.0:
        r = spring_slider(q[0], q[1], q[2], xi0, xi1, xi3, f, parameters[8:18])
        wtx, wty, wtz, qd0, qd1, qd2, p_s = r[0], r[1], r[2], r[3], r[4], r[5], r[9]
    else:
        wtx = wty = wtz = qd0 = qd1 = qd2 = p_s = 0.0
    # Gᵀw_c: force and torque at p_c in world axes
    fx = wtx * xc0 + wty * yc0 - f * n0
    fy = wtx * xc1 + wty * yc1 - f * n1
    fz = wtx * xc2 + wty * yc2 - f * n2
    tx, ty, tz = wtz * n0, wtz * n1, wtz * n2
    # y = −W at the port points (power into the interface): W_head = a_head Gᵀw_c, W_hum = a_hum Gᵀw_c
    _port_wrench(-a_head, fx, fy, fz, tx, ty, tz, hx, hy, hz, out, 0)
    _port_wrench(-a_hum, fx, fy, fz, tx, ty, tz, sx, sy, sz, out, 6)
    out[12] = qd0
    out[13] = qd1
    out[14] = qd2
    out[15] = p_n + p_s
    out[16] = d
    out[17] = d_dot
    out[18] = f
    out[19] = xi0
    out[20] = xi1
    out[21] = xi2
    out[22] = xi3
    out[23] = wtx
    out[24] = wty
    out[25] = -f
    out[26] = wtz
    out[27] = p_n
    out[28] = p_s
    out[29] = vx
    out[30] = vy
    out[31] = vz
