"""The animated GIF of a scene: the page's drawing, redone in numpy and matplotlib (PillowWriter).

The same camera (:class:`~phmassage.animation.page.Camera`), the same back-face culling, flat
shading and painter's sort as the page's player, so the GIF looks like the page's first view;
matplotlib (and its Pillow) is imported inside :func:`write_gif` only.
"""

from __future__ import annotations

import math
import numbers
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from .page import Camera, default_camera, force_scale

__all__ = ["project", "write_gif", "check_gif_frames", "check_gif_size", "MIN_GIF_FRAMES"]

#: The fewest frames a GIF gets (a shorter run repeats no sample; it shows them all).
MIN_GIF_FRAMES = 50

_LIGHT = np.array([0.35, -0.45, 0.82]) / np.linalg.norm([0.35, -0.45, 0.82])


def check_gif_frames(n_frames, name: str = "n_frames") -> int:
    """`n_frames`, the frames of a GIF, checked: an integer ≥ :data:`MIN_GIF_FRAMES`.

    The one check of the frame count; a caller that takes it under another name
    (``write_animation(gif_frames=...)``, ``phmassage animate --gif-frames``) passes that `name`,
    so the message names what its user wrote, and checks before it writes anything.

    >>> check_gif_frames(60)
    60
    >>> check_gif_frames(10, "--gif-frames")
    Traceback (most recent call last):
    ...
    phmassage.errors.ParameterError: `--gif-frames` must be an integer of at least 50; got 10.
    """
    if isinstance(n_frames, bool) or not isinstance(n_frames, numbers.Integral) or n_frames < MIN_GIF_FRAMES:
        raise ParameterError(f"`{name}` must be an integer of at least {MIN_GIF_FRAMES}; got {n_frames!r}.")
    return int(n_frames)


def check_gif_size(size, name: str = "size") -> tuple[int, int]:
    """`size`, a GIF's (width, height) in pixels, checked: two positive integers."""
    try:
        width, height = size
    except (TypeError, ValueError):
        width = height = None
    if not all(
        isinstance(v, numbers.Integral) and not isinstance(v, bool) and v > 0 for v in (width, height)
    ):
        raise ParameterError(
            f"`{name}` must be (width, height), two positive integers (pixels); got {size!r}."
        )
    return int(width), int(height)


def _basis(camera: Camera):
    ce, se = math.cos(camera.elevation), math.sin(camera.elevation)
    ca, sa = math.cos(camera.azimuth), math.sin(camera.azimuth)
    d = np.array([ce * ca, ce * sa, se])
    eye = np.asarray(camera.target, float) + camera.distance * d
    return eye, np.array([-sa, ca, 0.0]), np.array([-se * ca, -se * sa, ce]), -d


def project(points, camera: Camera, width: float, height: float) -> np.ndarray:
    """Screen coordinates ``(x right, y down, depth)`` of world points (…, 3), pixels and m.

    >>> cam = Camera(target=(0.0, 0.0, 0.0), distance=2.0, azimuth=0.0, elevation=0.0)
    >>> project([0.0, 0.0, 0.0], cam, 200, 100).round(6).tolist()   # the target: centre, 2 m deep
    [100.0, 50.0, 2.0]
    """
    eye, right, up, forward = _basis(camera)
    d = np.asarray(points, float) - eye
    x, y, z = d @ right, d @ up, d @ forward
    focal = 0.5 * height / math.tan(0.5 * camera.fov)
    zc = np.maximum(z, 1e-6)
    return np.stack([0.5 * width + focal * x / zc, 0.5 * height - focal * y / zc, z], axis=-1)


def _polygons(scene, frame: int, camera: Camera, width: float, height: float):
    """Sorted, culled, shaded triangles of one frame: (M, 3, 2) screen corners and (M, 4) colours."""
    corners, depth, colours = [], [], []
    for m in scene.meshes:
        world = scene.world_vertices(frame, m)
        tri_w = world[m.mesh.faces]
        tri_s = project(tri_w, camera, width, height)
        e1, e2 = tri_s[:, 1, :2] - tri_s[:, 0, :2], tri_s[:, 2, :2] - tri_s[:, 0, :2]
        area = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        keep = (area < 0) & np.all(tri_s[:, :, 2] > 1e-6, axis=1)
        n = np.cross(tri_w[:, 1] - tri_w[:, 0], tri_w[:, 2] - tri_w[:, 0])[keep]
        norm = np.maximum(np.linalg.norm(n, axis=1), 1e-300)
        lam = 0.42 + 0.58 * np.abs(n @ _LIGHT) / norm
        rgba = np.tile(np.asarray(m.color, float), (int(keep.sum()), 1))
        rgba[:, :3] *= lam[:, None]
        corners.append(tri_s[keep, :, :2])
        depth.append(tri_s[keep, :, 2].sum(axis=1))
        colours.append(rgba)
    corners, depth, colours = np.concatenate(corners), np.concatenate(depth), np.concatenate(colours)
    order = np.argsort(-depth, kind="stable")
    return corners[order], np.clip(colours[order], 0.0, 1.0)


def _gif_frames(n: int, n_gif: int) -> np.ndarray:
    """`n_gif` frame indices spread evenly over n frames (all of them when there are fewer)."""
    if n <= n_gif:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, n_gif)).astype(int))


def write_gif(
    scene,
    path,
    *,
    n_frames: int = 100,
    fps: float | None = None,
    size: tuple[int, int] = (480, 360),
    camera: Camera | None = None,
) -> Path:
    """Write an animated GIF of `scene` to `path`; return the path.

    Parameters
    ----------
    scene : AnimationScene
    path : str or Path
    n_frames : int
        Frames of the GIF, ≥ 50, spread evenly over the scene's (all of them if it has fewer).
    fps : float, optional
        Frames per second; default: real time (``n_frames`` over the run's duration), at most 30.
    size : (int, int)
        Width and height, pixels.
    camera : Camera, optional
        Default :func:`~phmassage.animation.page.default_camera`, the page's first view.

    Raises
    ------
    ParameterError
        `n_frames` not an integer ≥ 50 (:func:`check_gif_frames`), `size` not two positive
        integers (:func:`check_gif_size`).
    """
    n_frames, size = check_gif_frames(n_frames), check_gif_size(size)
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib.animation import PillowWriter
    from matplotlib.collections import PolyCollection

    camera = camera if camera is not None else default_camera(scene)
    frames = _gif_frames(scene.n_frames, n_frames)
    span = float(scene.t[-1] - scene.t[0])
    if fps is None:
        fps = min(30.0, max(1.0, frames.size / span)) if span > 0 else 10.0
    width, height = size
    scale, legend = force_scale(scene)
    dpi = 100
    fig = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.set_xlim(0, width)
    ax.set_ylim(height, 0)
    ax.set_axis_off()
    fig.patch.set_facecolor("#f7f8fa")
    polys = PolyCollection([], linewidths=0.4, antialiased=True)
    ax.add_collection(polys)
    text = ax.text(8, 8, "", fontsize=8, va="top", color="#222")
    ax.text(8, 38, f"force on the head: {legend}", fontsize=8, va="top", color="#d62728")
    (shaft,) = ax.plot([], [], color="#d62728", lw=2.5, solid_capstyle="butt")
    (dot,) = ax.plot([], [], "o", ms=5, mfc="#ffd21f", mec="#1b1b1b")
    head = ax.fill([0, 0, 0], [0, 0, 0], color="#d62728")[0]
    path = Path(path)
    writer = PillowWriter(fps=fps)
    with writer.saving(fig, str(path), dpi):
        for i in frames:
            corners, colours = _polygons(scene, int(i), camera, width, height)
            polys.set_verts(corners)
            polys.set_facecolor(colours)
            polys.set_edgecolor(colours)
            text.set_text(
                f"{scene.title}\nt = {scene.t[i]:.2f} s   "
                f"{'contact' if scene.in_contact[i] else 'separated'}   f_n = {scene.normal_force[i]:.1f} N"
            )
            _draw_arrow(scene, int(i), scale, camera, width, height, shaft, dot, head)
            writer.grab_frame(facecolor=fig.get_facecolor())
    plt.close(fig)
    return path


def _draw_arrow(scene, i, scale, camera, width, height, shaft, dot, head) -> None:
    """The contact point and the force arrow of frame i (hidden out of contact)."""
    if not scene.in_contact[i]:
        for artist in (shaft, dot, head):
            artist.set_visible(False)
        return
    p = scene.contact_point[i]
    a, b = project(np.array([p, p + scale * scene.force[i]]), camera, width, height)[:, :2]
    d = b - a
    length = float(np.hypot(*d))
    u = d / length if length > 1e-9 else np.zeros(2)
    h = min(9.0, 0.4 * length)
    base = b - u * h
    normal = np.array([-u[1], u[0]]) * 0.45 * h
    shaft.set_data([a[0], base[0]], [a[1], base[1]])
    head.set_xy([b, base + normal, base - normal])
    dot.set_data([a[0]], [a[1]])
    for artist in (shaft, dot, head):
        artist.set_visible(True)
