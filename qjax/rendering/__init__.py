"""Rendering: pictures and animations of episodes (``_render``), drawn with
matplotlib from feature rows, grid maps (``_grids``), a grid task's policy
over its map (``_policy_map``) and a Box task's Q-table as heat maps
(``_q_table``); ``_drawing`` holds what they share (:class:`Drawing`,
:func:`fit_limits`).

The renderer owns the drawings: an :class:`~qjax.envs.EnvAdapter` carries only
plain data on how its task is drawn (a drawing's key, or a
:class:`~qjax.envs.GridMap`), and :func:`drawing_of` picks the
:class:`Drawing` by it. An environment never imports the renderer.
"""

from qjax.rendering._drawing import Drawing, fit_limits
from qjax.rendering._policy_map import plot_policy_map
from qjax.rendering._q_table import plot_q_table
from qjax.rendering._render import (
    drawing_of,
    frames,
    render_frame,
    save_animation,
)

__all__ = [
    "Drawing",
    "drawing_of",
    "fit_limits",
    "frames",
    "plot_policy_map",
    "plot_q_table",
    "render_frame",
    "save_animation",
]
