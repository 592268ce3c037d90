"""3-D animation of a massage run: an offline HTML page and an animated GIF (docs/howto.md).

``phmassage animate RESULT_DIR``, ``phmassage run --animate`` and, from Python::

    from phmassage.animation import write_animation, show_animation
    write_animation("results/pressing-lying")            # a run folder: its scenario is rebuilt
    write_animation((scenario, result), out="anim")      # a run in memory
    show_animation((scenario, result))                   # inline in a notebook

draw the arm from its URDF geometry (primitives; capsule stand-ins for meshes), the head sphere,
the body and its surface, the contact point and the contact force on the head as an arrow scaled
in newtons, frame by frame from the saved states (Pinocchio forward kinematics of ``arm.q``).

* :mod:`~phmassage.animation.scene`: what is drawn (:class:`AnimationScene`, :func:`build_scene`,
  :func:`load_run`);
* :mod:`~phmassage.animation.mesh`: triangle meshes of the shapes;
* :mod:`~phmassage.animation.page`: the self-contained page and its inline player (``player.js``);
* :mod:`~phmassage.animation.gif`: the GIF (matplotlib's PillowWriter);
* :mod:`~phmassage.animation.writer`: :func:`write_animation`, :func:`animation_html`,
  :func:`show_animation`.

This package sits with ``plotting`` at the top of the import order; it imports neither Pinocchio
(the arm package gives the frame poses) nor matplotlib at import time.
"""

from __future__ import annotations

from .gif import MIN_GIF_FRAMES, write_gif
from .page import Camera, page_html
from .scene import AnimationScene, LoadedRun, SceneMesh, build_scene, load_run
from .writer import AnimationFiles, animation_html, scene_of, show_animation, write_animation

__all__ = [
    "AnimationFiles",
    "AnimationScene",
    "Camera",
    "LoadedRun",
    "MIN_GIF_FRAMES",
    "SceneMesh",
    "animation_html",
    "build_scene",
    "load_run",
    "page_html",
    "scene_of",
    "show_animation",
    "write_animation",
    "write_gif",
]
