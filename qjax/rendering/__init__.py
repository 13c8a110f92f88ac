"""Rendering: pictures and animations of episodes, and maps of learned tables.

One idea a module, drawn with matplotlib on the Agg canvas:

- ``_render``: the public functions on episodes, :func:`render_frame`,
  :func:`frames` and :func:`save_animation`, and :func:`drawing_of`, which
  picks a task's :class:`Drawing`;
- ``_drawing``: what a drawing is (:class:`Drawing`, :func:`fit_limits`, the
  scenes' moves, the heat maps' ink), the lowest module here;
- ``_classic_control``: Gym's renderers of CartPole, MountainCar, Acrobot and
  Pendulum, with their sizes and colours;
- ``_grids``: the grid worlds' maps (FrozenLake, CliffWalking, FourRooms,
  Sutton & Barto's windy gridworld and mazes);
- ``_taxi``: Taxi's grid, walls and depots, with the taxi, the passenger and
  the destination;
- ``_animation``: the engine that draws a scene once and blits its moving
  artists frame by frame;
- ``_writers``: the GIF and MP4 writers, atomic;
- ``_policy_map``: a grid task's policy as arrows over its map
  (:func:`plot_policy_map`);
- ``_q_table``: a Box task's Q-table as heat maps (:func:`plot_q_table`).

The renderer owns the drawings: an :class:`~qjax.envs.EnvAdapter` carries
only plain data on how its task is drawn (a drawing's key, a
:class:`~qjax.envs.GridMap` or a :class:`~qjax.envs.TaxiMap`), and
:func:`drawing_of` picks the :class:`Drawing` by it. An environment never
imports the renderer.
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
