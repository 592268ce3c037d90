"""The derivatives of the contact interface's geometry (its closed-form local Jacobian).

:class:`~phmassage.components.interface.ContactInterface` reads the poses of the head (a sphere of
radius r centred at the head frame) and of the human surface as signals; its geometry is the
:class:`~phmassage.contact.kinematics.ContactFrame` of the poses
(:func:`~phmassage.contact.kinematics.sphere_contact_frame`: Δ, ``x_c``, ``y_c``, ``z_c``, ``p_c``
and the lever arms ``h = p_c − c``, ``s = p_c − o`` from the head centre and the surface-frame
origin).  The closed-form local Jacobian of the interface differentiates through
``g = (Δ, x_c, y_c, z_c, h, s)`` (16 entries): :func:`inner_geometry_rows` (the relative twist ξ
and the penetration d), :func:`port_geometry_rows` (the port wrenches at fixed contact wrench),
:func:`plane_geometry_map` (``∂g/∂σ`` of the plane kernel
:func:`~phmassage.contact.kinematics.sphere_plane_frame`) and :func:`fd_geometry_tangent` (``dg``
by differences for curved surfaces).
"""

from __future__ import annotations

import numpy as np

from ..contact.kinematics import ContactFrame, sphere_contact_frame

__all__ = [
    "inner_geometry_rows",
    "port_geometry_rows",
    "plane_geometry_map",
    "fd_geometry_tangent",
]

_SQRT_EPS = float(np.sqrt(np.finfo(float).eps))


def inner_geometry_rows(c_xi, d_delta, xc, yc, nc, v, wh, wu) -> np.ndarray:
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


def port_geometry_rows(a, r, F, wtx, wty, wtz, f, lever):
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


def plane_geometry_map(dist, nc, H, S) -> np.ndarray:
    """``∂g/∂(c, σ_s)`` (16, 13) of :func:`~phmassage.contact.kinematics.sphere_plane_frame`.

    Columns: c, the head centre (head-pose entries 3, 7, 11), then the surface-pose entries 2…11
    (the normal n = column z and the origin o of T_w,surface, raw entries; 4, 5, 8, 9 do not
    enter).  With ``rel = c − o``: ``dist = n·rel``, ``Δ = dist − r``, ``p_c = c − dist n``, lever
    arms ``h = p_c − c``, ``s = p_c − o``; ``x_c = (1 + σn_x²a, σn_x n_y a, −σn_x)``,
    ``y_c = (n_x n_y a, σ + n_y²a, −n_y)`` (:func:`~phmassage.lie.split.tangent_basis`) with
    ``a = −1/(σ + n_z)`` (``∂a/∂n_z = a²``) and σ = ±1 fixed on the branch taken.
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


def _flat(frame: ContactFrame) -> tuple:
    """``(Δ, x_c, y_c, z_c, p_c)`` as 13 floats."""
    return (frame.delta, *frame.x_c, *frame.y_c, *frame.z_c, *frame.p_c)


def fd_geometry_tangent(head, surface, head_pose, surface_pose, frame, name, T) -> np.ndarray:
    """``dg`` (16, k) along the tangents `T` of pose `name`: one forward difference per column.

    ``(dΔ, dx_c, dy_c, dz_c, dp_c)`` from :func:`~phmassage.contact.kinematics.sphere_contact_frame`
    at the perturbed pose (the
    step of :func:`~phmassage.linearization.fd_local_jacobian`), `frame` the
    :class:`~phmassage.contact.kinematics.ContactFrame` at the poses; the lever arms
    ``dh = dp_c − dc``, ``ds = dp_c − do`` with the centre/origin tangents read off `T`.
    """
    k = T.shape[1]
    flat = head_pose if name == "head_pose" else surface_pose
    scale = max(1.0, float(np.max(np.abs(flat))))
    sizes = np.max(np.abs(T), axis=0).tolist() if k else []
    steps = [_SQRT_EPS * scale / size if size > 0.0 else 0.0 for size in sizes]
    # the perturbed poses, one row per column (zero columns: no evaluation)
    P = flat + T.T * np.array(steps)[:, None]
    g0 = _flat(frame)
    rows = []
    for j, step in enumerate(steps):
        if step == 0.0:
            rows.append(g0)
            continue
        if name == "head_pose":
            g = sphere_contact_frame(head, surface, P[j], surface_pose)
        else:
            g = sphere_contact_frame(head, surface, head_pose, P[j])
        rows.append(_flat(g))
    G = np.empty((16, k))
    inv = np.array([1.0 / step if step else 0.0 for step in steps])
    G[:13] = (np.array(rows, dtype=float).reshape(k, 13) - np.array(g0)).T * inv
    G[13:16] = G[10:13]
    if name == "head_pose":
        G[10:13] -= T[3:12:4]
    else:
        G[13:16] -= T[3:12:4]
    return G
