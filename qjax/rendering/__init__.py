"""Rendering: pictures and animations of episodes (``_render``), drawn with
matplotlib from feature rows, grid maps (``_grids``), a grid task's policy
over its map (``_policy_map``) and a Box task's Q-table as heat maps
(``_q_table``). Each task's :class:`Drawing` lives in its
:class:`~qjax.envs.EnvAdapter`."""

from qjax.rendering._policy_map import plot_policy_map
from qjax.rendering._q_table import plot_q_table
from qjax.rendering._render import (
    Drawing,
    fit_limits,
    frames,
    render_frame,
    save_animation,
)

__all__ = [
    "Drawing",
    "fit_limits",
    "frames",
    "plot_policy_map",
    "plot_q_table",
    "render_frame",
    "save_animation",
]
