"""The animation engine: a task's :class:`Drawing` on an Agg figure, frame by frame.

A picture is a scene: :func:`draw_scene` draws a drawing's static background
once (with the title) and creates its moving artists and the step text;
:func:`update_scene` moves them to one feature row. :func:`iter_frames`
renders an episode by blitting: the background is drawn and cached once, and
each frame restores it and redraws only the moving artists, so a frame costs
a few artists instead of a whole figure.

Only the Agg canvas is used (no pyplot, no display); matplotlib is imported
when a figure is first made.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from qjax.rendering._drawing import MOVES, Drawing

if TYPE_CHECKING:
    from matplotlib.axes import Axes

_DPI = 100
_BACKGROUND = "#ffffff"
_TEXT_COLOR = "#333333"


def new_figure(size: tuple[int, int]) -> Axes:
    """Axes filling a new Agg figure of ``size = (width, height)`` pixels."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    width, height = size
    figure = Figure(figsize=(width / _DPI, height / _DPI), dpi=_DPI)
    FigureCanvasAgg(figure)
    return figure.add_axes((0.0, 0.0, 1.0, 1.0))


def draw_scene(
    ax: Axes,
    drawing: Drawing,
    *,
    aspect: float,
    title: str | None,
    animated: bool,
) -> NamedTuple:
    """Draws the static background of ``drawing`` and creates its moving artists.

    Args:
      ax: the axes to draw on; their limits are set and their aspect made equal.
      drawing: the task's drawing.
      aspect: the axes' height / width, which the drawing's limits fit.
      title: optional text shown at the top.
      animated: whether the moving artists are left out of a full draw (for
        blitting).

    Returns:
      The scene: the axes, then the moving artists, the step text last.
    """
    xlim, ylim = drawing.limits(aspect)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.figure.set_facecolor(_BACKGROUND)
    if title:
        ax.text(
            0.5,
            0.97,
            title,
            transform=ax.transAxes,
            ha="center",
            va="top",
            size=11,
            color=_TEXT_COLOR,
        )
    scene = drawing.draw(ax, ylim, animated)
    step_text = ax.text(
        0.02,
        0.97,
        "",
        transform=ax.transAxes,
        ha="left",
        va="top",
        size=10,
        color=_TEXT_COLOR,
        family="monospace",
        animated=animated,
    )
    return scene._replace(step_text=step_text)


def update_scene(scene: NamedTuple, obs: np.ndarray, step: int) -> None:
    """Moves a scene's artists to ``obs`` and shows ``step``."""
    MOVES[type(scene)](scene, obs)
    scene.step_text.set_text(f"step {step}")


def iter_frames(
    drawing: Drawing,
    obs_sequence: np.ndarray,
    title: str | None,
    size: tuple[int, int],
) -> Iterator[np.ndarray]:
    """Yields uint8 ``(height, width, 3)`` frames, one per row, blitting the scene.

    Row ``t`` of ``obs_sequence`` (checked float ``(T, obs_dim)``) is shown as
    step ``t``; ``size`` is ``(width, height)`` in pixels. Nothing is drawn
    until the first frame is asked for.
    """
    width, height = size
    ax = new_figure(size)
    scene = draw_scene(ax, drawing, aspect=height / width, title=title, animated=True)
    canvas = ax.figure.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(ax.figure.bbox)
    buffer = np.asarray(canvas.buffer_rgba())
    if buffer.shape[:2] != (height, width):
        raise RuntimeError(
            f"matplotlib drew {buffer.shape[1]}x{buffer.shape[0]} px for size={size}"
        )
    for t, obs in enumerate(obs_sequence):
        canvas.restore_region(background)
        update_scene(scene, obs, t)
        for artist in scene[1:]:
            ax.draw_artist(artist)
        # The Agg buffer is reused by the next frame: copy before yielding.
        yield np.array(buffer[..., :3])
