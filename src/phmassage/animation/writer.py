"""Write a run's animation: ``animation.html`` (offline page) and ``animation.gif``.

One entry point, :func:`write_animation`, over the pieces: :func:`~phmassage.animation.scene.build_scene`
(what is drawn), :func:`~phmassage.animation.page.page_html` (the page) and
:func:`~phmassage.animation.gif.write_gif` (the GIF).  :func:`animation_html` returns the page as
text, :func:`show_animation` shows it inline in a notebook.
"""

from __future__ import annotations

import html as _html
from pathlib import Path
from typing import NamedTuple

from ..errors import ParameterError
from .gif import check_gif_frames, check_gif_size, write_gif
from .page import page_html
from .scene import AnimationScene, build_scene, load_run

__all__ = ["AnimationFiles", "scene_of", "write_animation", "animation_html", "show_animation"]

HTML_NAME = "animation.html"
GIF_NAME = "animation.gif"


class AnimationFiles(NamedTuple):
    """What :func:`write_animation` wrote (None for a file it was asked not to write)."""

    html: Path | None
    gif: Path | None
    scene: AnimationScene


def scene_of(source, **options) -> AnimationScene:
    """The :class:`AnimationScene` of `source`: a run folder, ``(scenario, result)``,
    ``(network, result)`` or a scene already built (returned as is; `options` must then be empty).

    `options` are those of :func:`~phmassage.animation.scene.build_scene` (``analysis``, ``urdf``,
    ``max_frames``, ``standin_radius``, ``title``).
    """
    if isinstance(source, AnimationScene):
        if options:
            raise TypeError(f"scene options {sorted(options)} do not apply to a built AnimationScene.")
        return source
    if isinstance(source, str | Path):
        loaded = load_run(source)
        return build_scene(loaded.scenario, loaded.result, **options)
    if isinstance(source, tuple) and len(source) == 2:
        return build_scene(source[0], source[1], **options)
    raise ParameterError(
        "`source` must be a run folder, a (scenario, result) or (network, result) pair, or an "
        f"AnimationScene; got {type(source).__name__}."
    )


def write_animation(
    source,
    out=None,
    *,
    html: bool = True,
    gif: bool = True,
    gif_frames: int = 100,
    gif_size: tuple[int, int] = (480, 360),
    **options,
) -> AnimationFiles:
    """Write ``animation.html`` and ``animation.gif`` of a run into the folder `out`.

    Parameters
    ----------
    source : str, Path, tuple or AnimationScene
        A folder written by ``phmassage run`` (its scenario is rebuilt from ``report.json``),
        ``(scenario, result)``, ``(network, result)``, or a scene.
    out : str or Path, optional
        Output folder; default the run folder (required for any other `source`).
    html, gif : bool
        Which files to write.
    gif_frames : int
        Frames of the GIF (an integer ≥ 50), spread evenly over the run.
    gif_size : (int, int)
        GIF width and height, pixels.
    **options
        Of :func:`~phmassage.animation.scene.build_scene`: ``analysis``, ``urdf``,
        ``max_frames`` (the page holds every saved sample unless given), ``standin_radius``,
        ``title``.

    Returns
    -------
    AnimationFiles
        The paths written and the scene.

    Raises
    ------
    ParameterError
        No `out` for a source that is not a folder; a folder that is not a run's; `gif_frames`
        below 50 or `gif_size` not two positive integers (checked whether or not `gif` is set).
        Every argument is checked before anything is written: a refused call leaves `out` as it
        was.
    """
    check_gif_frames(gif_frames, "gif_frames")
    check_gif_size(gif_size, "gif_size")
    if out is None:
        if not isinstance(source, str | Path):
            raise ParameterError("`out` is required when `source` is not a run folder.")
        out = source
    scene = scene_of(source, **options)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    html_path = gif_path = None
    if html:
        html_path = folder / HTML_NAME
        html_path.write_text(page_html(scene), encoding="utf-8")
    if gif:
        gif_path = write_gif(scene, folder / GIF_NAME, n_frames=gif_frames, size=gif_size)
    return AnimationFiles(html_path, gif_path, scene)


def animation_html(source, **options) -> str:
    """The animation page of `source` (see :func:`scene_of`) as text."""
    return page_html(scene_of(source, **options))


def show_animation(source, *, height: int = 560, **options):
    """The animation inline in a notebook: an ``IPython.display.HTML`` holding the page in an
    ``<iframe srcdoc>`` (no file, no URL).

    Raises
    ------
    ModuleNotFoundError
        IPython is not installed.
    """
    from IPython.display import HTML

    page = animation_html(source, **options)
    return HTML(
        f'<div><iframe srcdoc="{_html.escape(page, quote=True)}" style="width:100%;height:{int(height)}px;'
        'border:1px solid #dde" title="phmassage animation"></iframe></div>'
    )
