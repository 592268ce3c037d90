"""The self-contained HTML page of an animation: the scene as inline data, a small inline player.

The page holds no URL at all: the player (``player.js``, a Canvas2D painter's-algorithm renderer
of ~250 lines, no library) and its style are inlined, the scene is a JSON block whose arrays are
base64 float32; it plays offline in any browser, from a file or inside a notebook (an
``<iframe srcdoc>``, :func:`~phmassage.animation.writer.show_animation`).  Every frame of the
scene is in the page; controls: play/pause (space), time slider (arrow keys step), speed, loop;
drag to orbit, shift-drag to pan, wheel to zoom, double-click to reset the view.

The page reports on itself for tests: once the player has drawn its first, middle and last frames
the ``<body>`` gets ``data-status="ok"`` and ``data-frames``; an uncaught error sets ``data-error``.
"""

from __future__ import annotations

import base64
import html
import json
import math
from dataclasses import dataclass
from importlib import resources

import numpy as np

__all__ = ["Camera", "default_camera", "force_scale", "scene_payload", "page_html", "player_script"]


@dataclass(frozen=True)
class Camera:
    """A camera on a sphere around `target` (world, m): azimuth from +x about z and elevation (rad),
    `distance` (m), vertical field of view `fov` (rad)."""

    target: tuple
    distance: float
    azimuth: float = math.radians(-60.0)
    elevation: float = math.radians(22.0)
    fov: float = math.radians(35.0)


def default_camera(scene) -> Camera:
    """Looks at the centre of everything drawn, far enough back to see it all, from 22° above and
    60° to the side of the body's surface normal (of the arm's reach along +x when it points up)."""
    lo, hi = scene.bounds()
    radius = 0.5 * float(np.linalg.norm(hi - lo))
    fov = math.radians(35.0)
    azimuth = math.radians(-60.0)
    if "body" in scene.track_names and scene.n_frames:
        n = scene.poses[0, scene.track_names.index("body"), :3, 2]
        if math.hypot(n[0], n[1]) > 0.5:  # a surface facing sideways (sitting): look at its face
            azimuth = math.atan2(n[1], n[0]) - math.radians(60.0)
    target = tuple(float(v) for v in (lo + hi) / 2.0)
    return Camera(target, 0.95 * radius / math.sin(fov / 2.0), azimuth=azimuth, fov=fov)


def force_scale(scene, length: float = 0.15) -> tuple[float, str]:
    """Arrow scale (m per N) so the largest force draws about `length` m, and its legend.

    The scale is a round number of newtons per 10 cm (1, 2 or 5 × 10^k).
    """
    peak = float(np.max(np.linalg.norm(scene.force, axis=1), initial=0.0))
    per_10cm = peak * 0.10 / length if peak > 0 else 10.0
    exponent = math.floor(math.log10(per_10cm))
    mantissa = next(m for m in (1.0, 2.0, 5.0, 10.0) if m * 10.0**exponent >= per_10cm * 0.999)
    newtons = mantissa * 10.0**exponent
    return 0.10 / newtons, f"10 cm = {newtons:g} N"


def _b64(array, dtype) -> str:
    return base64.b64encode(
        np.ascontiguousarray(array, dtype=np.dtype(dtype).newbyteorder("<")).tobytes()
    ).decode("ascii")


def scene_payload(scene, *, camera: Camera | None = None, autoplay: bool = True) -> dict:
    """The JSON-ready data the player reads (arrays base64, little-endian)."""
    camera = camera if camera is not None else default_camera(scene)
    scale, legend = force_scale(scene)
    lo, hi = scene.bounds()
    half = 0.5 * float(max(hi[0] - lo[0], hi[1] - lo[1])) + 0.2
    step = 0.1 if half < 1.5 else 0.5
    return {
        "title": scene.title,
        "notes": list(scene.notes),
        "t": _b64(scene.t, "f4"),
        "n_tracks": int(scene.poses.shape[1]),
        "poses": _b64(scene.poses[:, :, :3, :].reshape(-1), "f4"),
        "meshes": [
            {
                "name": m.name,
                "vertices": _b64(m.mesh.vertices.reshape(-1), "f4"),
                "faces": _b64(m.mesh.faces.reshape(-1), "u4"),
                "color": [float(c) for c in m.color],
                "track": int(m.track),
            }
            for m in scene.meshes
        ],
        "contact_point": _b64(scene.contact_point.reshape(-1), "f4"),
        "force": _b64(scene.force.reshape(-1), "f4"),
        "in_contact": _b64(scene.in_contact.astype(np.uint8), "u1"),
        "normal_force": _b64(scene.normal_force, "f4"),
        "force_scale": scale,
        "force_legend": legend,
        "camera": {
            "target": list(camera.target),
            "distance": camera.distance,
            "azimuth": camera.azimuth,
            "elevation": camera.elevation,
            "fov": camera.fov,
        },
        "floor": float(lo[2]) - 0.01,
        "floor_half": math.ceil(half / step) * step,
        "floor_step": step,
        "stride": int(scene.stride),
        "n_saved": int(scene.n_saved),
        "autoplay": bool(autoplay),
    }


def player_script() -> str:
    """The player's JavaScript source (package data ``animation/player.js``)."""
    return (resources.files("phmassage") / "animation" / "player.js").read_text(encoding="utf-8")


_STYLE = """
html, body { margin: 0; height: 100%; font-family: sans-serif; background: #f7f8fa; }
#phm-canvas { display: block; width: 100%; height: calc(100% - 44px); min-height: 240px;
  cursor: grab; touch-action: none; }
#phm-bar { display: flex; align-items: center; gap: 10px; height: 44px; padding: 0 10px;
  box-sizing: border-box; border-top: 1px solid #dde; font-size: 13px; }
#phm-slider { flex: 1; }
#phm-play { width: 64px; }
#phm-time { min-width: 230px; font-variant-numeric: tabular-nums; }
"""


def page_html(scene, *, camera: Camera | None = None, autoplay: bool = True) -> str:
    """The whole page as text (UTF-8): style, controls, the scene's data and the player, all inline."""
    data = json.dumps(scene_payload(scene, camera=camera, autoplay=autoplay), separators=(",", ":"))
    data = data.replace("</", "<\\/")  # cannot close the <script> block
    script = player_script().replace("</script", "<\\/script")
    title = html.escape(f"phmassage animation: {scene.title}")
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{title}</title>
<style>{_STYLE}</style>
</head>
<body>
<canvas id="phm-canvas"></canvas>
<div id="phm-bar">
<button id="phm-play" type="button">play</button>
<input id="phm-slider" type="range" min="0" max="0" step="1" value="0" aria-label="time">
<span id="phm-time"></span>
<label>speed <select id="phm-speed">
<option value="0.1">0.1×</option><option value="0.25">0.25×</option><option value="0.5">0.5×</option>
<option value="1" selected>1×</option><option value="2">2×</option></select></label>
<label><input id="phm-loop" type="checkbox" checked> loop</label>
</div>
<script type="application/json" id="phm-data">{data}</script>
<script>
{script}
</script>
</body>
</html>
"""
