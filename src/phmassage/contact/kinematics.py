"""Signed distance and contact kinematics of the massage head against the body (docs/physics.md §5).

Body 1 is the massage head, a :class:`~phmassage.contact.surfaces.Sphere` centred at the origin
of frame 1; body 2 is the human, any convex surface (Plane, Sphere, Ellipsoid, Capsule) in
frame 2. Poses are ``T_w1``, ``T_w2`` (frames 1 and 2 in the world). For a sphere against a
convex body, the closest point of surface 2 to the sphere centre c gives ``Δ = dist₂(c) − r₁``;
this holds for either sign of Δ while c is outside body 2 or, inside, where its closest point is
unique (away from the medial axis).

:func:`signed_distance` and :func:`contact_velocities` validate their arguments
(``signed_distance(..., check=False)`` is the unchecked fast path for right-hand sides, poses
assumed valid float 4×4 arrays). Sphere–plane and sphere–sphere use closed forms; the
sphere–plane contact frame has one scalar kernel, :func:`sphere_plane_frame` (floats in, a
:class:`ContactFrame` out), which the contact interface's hot path calls directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._validation import as_pose, as_vector
from ..errors import ParameterError
from ..lie.se3 import adjoint, inverse
from ..lie.split import tangent_basis
from .surfaces import AbstractSurface, Plane, Sphere

__all__ = [
    "ContactFrame",
    "ContactGeometry",
    "ContactVelocities",
    "signed_distance",
    "contact_velocities",
    "relative_twist",
    "plane_distance",
    "sphere_plane_frame",
    "sphere_contact_frame",
    "inverse_2x2",
]


class ContactFrame(NamedTuple):
    """The contact frame ``T_wc`` of the head against a surface, as floats (docs/physics.md §5).

    Origin ``p_c`` (the closest point of the surface), axes ``(x_c, y_c, z_c)`` with ``z_c`` the
    surface's outward normal and ``(x_c, y_c)`` its :func:`~phmassage.lie.split.tangent_basis`;
    ``delta`` the signed distance Δ; the lever arms from the head centre c and from the origin o
    of the surface frame to the contact point.  All in world coordinates; vectors are float
    3-tuples.
    """

    delta: float  # Δ, m
    x_c: tuple[float, float, float]
    y_c: tuple[float, float, float]
    z_c: tuple[float, float, float]  # the outward normal n
    p_c: tuple[float, float, float]  # the contact point on the surface, m
    head_arm: tuple[float, float, float]  # h = p_c − c, m
    surface_arm: tuple[float, float, float]  # s = p_c − o, m

    @classmethod
    def of(cls, delta: float, normal, point, centre, origin) -> ContactFrame:
        """The frame of the unit `normal` at `point`, with the tangent basis of the normal.

        `centre` and `origin` are the head centre c and the surface-frame origin o (the arms'
        base points); all 3-vectors, read as floats.
        """
        nx, ny, nz = float(normal[0]), float(normal[1]), float(normal[2])
        x_c, y_c = tangent_basis(nx, ny, nz)
        px, py, pz = float(point[0]), float(point[1]), float(point[2])
        h = (px - float(centre[0]), py - float(centre[1]), pz - float(centre[2]))
        s = (px - float(origin[0]), py - float(origin[1]), pz - float(origin[2]))
        return cls(float(delta), x_c, y_c, (nx, ny, nz), (px, py, pz), h, s)

    def matrix(self) -> np.ndarray:
        """``T_wc`` as a 4×4 array."""
        (x0, x1, x2), (y0, y1, y2), (n0, n1, n2), (p0, p1, p2) = self.x_c, self.y_c, self.z_c, self.p_c
        return np.array([[x0, y0, n0, p0], [x1, y1, n1, p1], [x2, y2, n2, p2], [0.0, 0.0, 0.0, 1.0]])


def plane_distance(head_pose, plane_pose) -> float:
    """Signed distance ``⟨n, c − o⟩`` of the head centre c from a :class:`Plane` (floats, unchecked).

    `head_pose` and `plane_pose` are the row-major 16 entries of ``T_w,head`` and ``T_w,plane``
    (sequences of floats): c is the head-frame origin, n the z axis and o the origin of the plane
    frame (docs/physics.md §5).  ``Δ = plane_distance − r`` for a head sphere of radius r.
    """
    H, S = head_pose, plane_pose
    return S[2] * (H[3] - S[3]) + S[6] * (H[7] - S[7]) + S[10] * (H[11] - S[11])


def sphere_plane_frame(head_pose, plane_pose, radius: float) -> ContactFrame:
    """The contact frame of a head sphere of `radius` against a :class:`Plane` (floats, unchecked).

    The kernel of the sphere–plane contact (docs/physics.md §5), on the row-major 16 entries of
    ``T_w,head`` and ``T_w,plane`` (see :func:`plane_distance`): with ``dist = ⟨n, c − o⟩``,

        Δ = dist − r,    p_c = c − dist n,    z_c = n,    (x_c, y_c) = tangent_basis(n),

    and the arms ``p_c − c``, ``p_c − o``.  :func:`signed_distance` and the contact interface's
    hot path both use it.

    Examples
    --------
    >>> T_h = np.eye(4); T_h[:3, 3] = [0.1, 0.2, 0.015]
    >>> f = sphere_plane_frame(T_h.ravel().tolist(), np.eye(4).ravel().tolist(), 0.02)
    >>> round(f.delta, 12), f.p_c, f.z_c, f.surface_arm
    (-0.005, (0.1, 0.2, 0.0), (0.0, 0.0, 1.0), (0.1, 0.2, 0.0))
    """
    H, S = head_pose, plane_pose
    nx, ny, nz = S[2], S[6], S[10]
    dist = plane_distance(H, S)
    x_c, y_c = tangent_basis(nx, ny, nz)
    px, py, pz = H[3] - dist * nx, H[7] - dist * ny, H[11] - dist * nz
    h = (px - H[3], py - H[7], pz - H[11])
    s = (px - S[3], py - S[7], pz - S[11])
    return ContactFrame(dist - radius, x_c, y_c, (nx, ny, nz), (px, py, pz), h, s)


def sphere_contact_frame(surface_1, surface_2, head_pose, surface_pose) -> ContactFrame:
    """The :class:`ContactFrame` of the head sphere `surface_1` against `surface_2` (unchecked).

    `head_pose`, `surface_pose`: the row-major float64 16-vectors of ``T_w1`` and ``T_w2``.  A
    :class:`Plane` goes through the kernel :func:`sphere_plane_frame`, any other convex surface
    through the closest point of :func:`signed_distance` (the same floats as its ``frame``).
    """
    if type(surface_2) is Plane:
        return sphere_plane_frame(head_pose.tolist(), surface_pose.tolist(), surface_1.radius)
    return _closest(surface_1, head_pose.reshape(4, 4), surface_2, surface_pose.reshape(4, 4))[0]


@dataclass(frozen=True)
class ContactGeometry:
    """The closest points of two bodies and their signed distance (docs/physics.md §5).

    World quantities are in the world frame; ``p1``, ``n1`` in frame 1 and ``p2``, ``n2`` in frame 2.
    """

    delta: float  # Δ = ⟨n₂(p₂), T_21 p₁ − p₂⟩: > 0 separated, < 0 penetration, m
    point_1: np.ndarray  # closest point of body 1 (head), world, (3,), m
    point_2: np.ndarray  # closest point of body 2 (human), world, (3,), m
    normal: np.ndarray  # outward unit normal of surface 2 at point_2, world, (3,)
    frame: np.ndarray  # T_wc, (4, 4): origin point_2, z_c = normal (lie.contact_frame's basis)
    p1: np.ndarray  # closest point of body 1 in frame 1, (3,), m
    p2: np.ndarray  # closest point of body 2 in frame 2, (3,), m
    n1: np.ndarray  # outward normal of surface 1 at p1, frame 1, (3,) (= −R_12 n2)
    n2: np.ndarray  # outward normal of surface 2 at p2, frame 2, (3,)


@dataclass(frozen=True)
class ContactVelocities:
    """Rates of the contact coordinates (docs/physics.md §5), resolved in frame 1."""

    delta_dot: float  # Δ̇, m/s
    v2: np.ndarray  # R_12 ṗ₂: velocity of the contact point over surface 2 (relative to body 2), (3,), m/s
    p1_dot: np.ndarray  # ṗ₁: velocity of the contact point over surface 1, frame 1, (3,), m/s
    p2_dot: np.ndarray  # ṗ₂ in frame 2 coordinates, (3,), m/s


def _cross(a, b):
    """3-vector cross product without np.cross's overhead (≈10× faster on shape (3,))."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def inverse_2x2(A, message: str) -> np.ndarray:
    """Inverse of a 2×2 matrix by its adjugate; ParameterError(`message`) if it is singular
    (|det| ≤ 1e-14 max|A|²)."""
    det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    scale = max(1e-300, float(np.max(np.abs(A))) ** 2)
    if abs(det) <= 1e-14 * scale:
        raise ParameterError(message)
    return np.array([[A[1, 1], -A[0, 1]], [-A[1, 0], A[0, 0]]]) / det


def _check_pair(surface_1, surface_2):
    if not isinstance(surface_1, Sphere):
        raise ParameterError(
            f"`surface_1` must be a Sphere (the massage head); got {type(surface_1).__name__}."
        )
    if not isinstance(surface_2, AbstractSurface) or not surface_2.is_convex:
        raise ParameterError(
            f"`surface_2` must be a convex AbstractSurface (Plane, Sphere, Ellipsoid, Capsule); "
            f"got {type(surface_2).__name__}."
        )


def signed_distance(surface_1, T_w1, surface_2, T_w2, *, check: bool = True) -> ContactGeometry:
    """Signed distance Δ between the head (sphere, body 1) and a convex body 2 (docs/physics.md §5).

    Parameters
    ----------
    surface_1 : Sphere
        The massage head, centred at the origin of frame 1.
    T_w1 : array_like, shape (4, 4)
        Pose of frame 1 in the world.
    surface_2 : AbstractSurface
        The body surface (convex), in frame 2.
    T_w2 : array_like, shape (4, 4)
        Pose of frame 2 in the world.
    check : bool
        Validate the arguments (default).  ``check=False`` is the unchecked fast path: the
        poses must then be float 4×4 arrays and the surfaces of the right kinds.

    Returns
    -------
    ContactGeometry

    Raises
    ------
    ParameterError
        If a pose is not a homogeneous transform, `surface_1` is not a Sphere or `surface_2`
        is not a convex surface.

    Notes
    -----
    Closed forms: sphere–plane ``Δ = ⟨n, c₁ − p₀⟩ − r₁``, ``p₂ = c₁ − ⟨n, c₁ − p₀⟩n``; sphere–sphere
    ``Δ = |c₂ − c₁| − r₁ − r₂``. Otherwise ``Δ = dist₂(c₁) − r₁`` with the closest point of
    surface 2 to the sphere centre.

    Examples
    --------
    A head of radius 0.01 m with its centre 0.015 m above the floor plane:

    >>> from phmassage.contact import Plane, Sphere
    >>> T_w1 = np.eye(4); T_w1[:3, 3] = [0.2, 0.1, 0.015]
    >>> g = signed_distance(Sphere(0.01), T_w1, Plane(), np.eye(4))
    >>> round(g.delta, 12), g.point_2.tolist(), np.round(g.point_1, 12).tolist()
    (0.005, [0.2, 0.1, 0.0], [0.2, 0.1, 0.005])
    """
    if check:
        _check_pair(surface_1, surface_2)
        T_w1 = as_pose("T_w1", T_w1)
        T_w2 = as_pose("T_w2", T_w2)
    return _signed_distance(surface_1, T_w1, surface_2, T_w2)


def _closest(surface_1, T_w1, surface_2, T_w2):
    """``(frame, normal, point_2, p2, n2)`` of :func:`_signed_distance` (the closest point query)."""
    r1 = surface_1.radius
    c1 = T_w1[:3, 3]
    R2 = T_w2[:3, :3]
    o2 = T_w2[:3, 3]
    kind = type(surface_2)
    if kind is Plane:
        frame = sphere_plane_frame(T_w1.ravel().tolist(), T_w2.ravel().tolist(), r1)
        normal = np.array(frame.z_c)
        point_2 = np.array(frame.p_c)
        p2 = R2.T @ (point_2 - o2)
        p2[2] = 0.0
        n2 = np.array([0.0, 0.0, 1.0])
    elif kind is Sphere:
        diff = c1 - o2
        norm = math.sqrt(float(diff @ diff))
        normal = diff / norm if norm > 0.0 else R2[:, 2].copy()
        dist = norm - surface_2.radius
        point_2 = o2 + surface_2.radius * normal
        n2 = R2.T @ normal
        p2 = surface_2.radius * n2
    else:
        cp = surface_2._closest_point(R2.T @ (c1 - o2))
        p2, n2, dist = cp.point, cp.normal, cp.distance
        normal = R2 @ n2
        point_2 = R2 @ p2 + o2
    if kind is not Plane:
        frame = ContactFrame.of(dist - r1, normal, point_2, c1, o2)
    return frame, normal, point_2, p2, n2


def _signed_distance(surface_1, T_w1, surface_2, T_w2) -> ContactGeometry:
    frame, normal, point_2, p2, n2 = _closest(surface_1, T_w1, surface_2, T_w2)
    r1 = surface_1.radius
    R1 = T_w1[:3, :3]
    c1 = T_w1[:3, 3]
    point_1 = c1 - r1 * normal
    n1 = -(R1.T @ normal)
    return ContactGeometry(
        delta=frame.delta,
        point_1=point_1,
        point_2=point_2,
        normal=normal,
        frame=frame.matrix(),
        p1=r1 * n1,
        p2=p2,
        n1=n1,
        n2=n2,
    )


def relative_twist(T_w1, V_w1, V_w2):
    """The twist ``V^1_{2/1} = Ad_{T_1w}(V^w_2 − V^w_1)`` of body 2 relative to body 1, in frame 1.

    Parameters
    ----------
    T_w1 : array_like, shape (4, 4)
        Pose of frame 1 in the world.
    V_w1, V_w2 : array_like, shape (6,)
        Spatial twists ``(Ṫ_wi T_wi⁻¹)^∨`` of bodies 1 and 2, world frame and origin, linear first.

    Returns
    -------
    ndarray, shape (6,)
        ``(Ṫ_12 T_12⁻¹)^∨`` with ``T_12 = T_w1⁻¹ T_w2`` (docs/physics.md §1, §5).

    Examples
    --------
    >>> T_w1 = np.eye(4); T_w1[:3, 3] = [0.0, 0.0, 1.0]
    >>> V = relative_twist(T_w1, np.zeros(6), [0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    >>> (V + 0.0).tolist()
    [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    """
    T_w1 = as_pose("T_w1", T_w1)
    dV = as_vector("V_w2", V_w2, 6) - as_vector("V_w1", V_w1, 6)
    return adjoint(inverse(T_w1)) @ dV


def contact_velocities(surface_1, T_w1, surface_2, T_w2, V, geometry=None) -> ContactVelocities:
    """Montana's contact equations extended to Δ ≠ 0, resolved in frame 1 (docs/physics.md §5).

    Parameters
    ----------
    surface_1, T_w1, surface_2, T_w2
        As in :func:`signed_distance`.
    V : array_like, shape (6,)
        ``V = V^1_{2/1} = (v, ω)``: twist of body 2 relative to body 1, resolved in frame 1, so
        the material points of body 2 move as ``ẋ = ω × x + v`` in frame 1 (see :func:`relative_twist`).
    geometry : ContactGeometry, optional
        The result of :func:`signed_distance` for these poses, if already computed.

    Returns
    -------
    ContactVelocities
        ``Δ̇``, ``v₂ = R_12 ṗ₂``, ``ṗ₁`` (frame 1) and ``ṗ₂`` (frame 2).

    Raises
    ------
    ParameterError
        Bad poses, surfaces or `V`; or both surfaces flat at the contact (v₂ undetermined).

    Notes
    -----
    With ``P₂ = T_12 p₂``, ``N₂ = R_12 n₂``, ``Π = I − N₂N₂ᵀ``, ``U = ω × P₂ + v``, ``S₁`` at p₁ and
    ``S₂ = R_12 S₂⁽²⁾ R_12ᵀ``::

        Δ̇ = −⟨N₂, U⟩
        [S₂ + S₁(I + ΔS₂)] v₂ = −(I + ΔS₁)(ω × N₂) − S₁ΠU      (on the tangent plane)
        ṗ₁ = ΠU + (I + ΔS₂)v₂ + Δ(ω × N₂)

    Examples
    --------
    A plane sliding at 1 m/s along x under a resting head: the contact point slides back over
    the plane, the head's contact point stays.

    >>> from phmassage.contact import Plane, Sphere
    >>> T_w1 = np.eye(4); T_w1[2, 3] = 0.01
    >>> cv = contact_velocities(Sphere(0.01), T_w1, Plane(), np.eye(4), [1.0, 0, 0, 0, 0, 0])
    >>> cv.delta_dot + 0.0, (cv.v2 + 0.0).tolist(), (cv.p1_dot + 0.0).tolist()
    (0.0, [-1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    """
    _check_pair(surface_1, surface_2)
    T_w1 = as_pose("T_w1", T_w1)
    T_w2 = as_pose("T_w2", T_w2)
    V = as_vector("V", V, 6)
    if geometry is not None and not isinstance(geometry, ContactGeometry):
        raise ParameterError(f"`geometry` must be a ContactGeometry or None; got {type(geometry).__name__}.")
    if geometry is None:
        geometry = _signed_distance(surface_1, T_w1, surface_2, T_w2)
    return _contact_velocities(surface_1, T_w1, surface_2, T_w2, V, geometry)


def _contact_velocities(surface_1, T_w1, surface_2, T_w2, V, geometry) -> ContactVelocities:
    R1 = T_w1[:3, :3]
    R12 = R1.T @ T_w2[:3, :3]
    c1 = T_w1[:3, 3]
    delta = geometry.delta
    N2 = R1.T @ geometry.normal
    P2 = R1.T @ (geometry.point_2 - c1)
    v = V[:3]
    w = V[3:]
    U = _cross(w, P2) + v
    wxN = _cross(w, N2)
    PiU = U - float(N2 @ U) * N2
    delta_dot = -float(N2 @ U)
    S1 = surface_1._shape_operator(geometry.p1)
    S2 = R12 @ surface_2._shape_operator(geometry.p2) @ R12.T
    eye = np.eye(3)
    A = S2 + S1 @ (eye + delta * S2)
    b = -(eye + delta * S1) @ wxN - S1 @ PiU
    E = np.array(tangent_basis(float(N2[0]), float(N2[1]), float(N2[2]))).T  # (t₁, t₂) in frame 1
    A2_inv = inverse_2x2(
        E.T @ A @ E,
        "the contact velocity v₂ is undetermined: `surface_1` and `surface_2` are both flat at the contact.",
    )
    y = A2_inv @ (E.T @ b)
    v2 = E @ y
    p1_dot = PiU + (eye + delta * S2) @ v2 + delta * wxN
    return ContactVelocities(delta_dot=delta_dot, v2=v2, p1_dot=p1_dot, p2_dot=R12.T @ v2)
