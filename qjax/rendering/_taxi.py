"""Taxi's picture: the 5x5 grid with its walls and four depots, the taxi,
the passenger and the destination, as Gymnasium draws them.

The feature row is ``[row]``, the table row as a float, decoded by the
task's :class:`~qjax.envs.TaxiMap` (Gymnasium's ``TaxiEnv.decode``). The grid
is drawn in cell units, row 0 at the top; the walls and the depots (each in
Gymnasium's colour, with its letter) are drawn once, and each frame moves the
taxi, the passenger (on its depot, or a dot in the taxi once picked up) and
the frame that marks the destination depot.

Reference: Dietterich (2000), "Hierarchical reinforcement learning with the
MAXQ value function decomposition"; Gymnasium, ``toy_text/taxi.py``.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from qjax.envs import TaxiMap
from qjax.rendering._drawing import MOVES, Drawing, fit_limits
from qjax.rendering._grids import cell_centre, cell_tile

_MARGIN = 0.3
_FLOOR_COLOR = "#f4f6f7"
_GRID_COLOR = "#c8cfd4"
_WALL_COLOR = "#2c3e50"
_TAXI_COLOR = "#f1c40f"
_PASSENGER_COLOR = "#8e44ad"
_DESTINATION_COLOR = "#c0392b"
_TAXI_SIZE = 0.56
_FPS = 4.0  # Gymnasium's render_fps for Taxi


@functools.cache
def _scene_type(taxi_map: TaxiMap) -> type:
    """The scene type of a Taxi map, registered with its move (a scene holds
    the axes, then its moving artists, the step text last)."""

    class scene(NamedTuple):  # noqa: N801 - one class per map
        ax: object
        destination: object
        taxi: object
        passenger: object
        step_text: object

    scene.__name__ = scene.__qualname__ = "_TaxiScene"
    nrow, ncol = taxi_map.shape
    depots = len(taxi_map.depots)
    states = nrow * ncol * (depots + 1) * depots

    def move(scene_: NamedTuple, obs: np.ndarray) -> None:
        row = int(np.clip(round(float(obs[0])), 0, states - 1))
        taxi_row, taxi_col, passenger, destination = taxi_map.decode(row)
        x, y = cell_centre(taxi_row, taxi_col, nrow)
        scene_.taxi.set_x(x - _TAXI_SIZE / 2)
        scene_.taxi.set_y(y - _TAXI_SIZE / 2)
        if passenger < depots:  # waiting at a depot
            scene_.passenger.set_center(cell_centre(*taxi_map.depots[passenger], nrow))
            scene_.passenger.set_radius(0.2)
        else:  # in the taxi
            scene_.passenger.set_center((x, y))
            scene_.passenger.set_radius(0.12)
        dx, dy = cell_centre(*taxi_map.depots[destination], nrow)
        scene_.destination.set_xy((dx - 0.46, dy - 0.46))

    MOVES[scene] = move
    return scene


@functools.cache
def taxi_drawing(taxi_map: TaxiMap) -> Drawing:
    """The :class:`Drawing` of a Taxi map (no ``grid``: no policy map, whose
    one arrow per cell cannot show Taxi's 20 states per cell)."""
    nrow, ncol = taxi_map.shape
    names = "RGYB" if len(taxi_map.depots) == 4 else None
    scene_type = _scene_type(taxi_map)

    def draw(ax, ylim, animated: bool):
        del ylim
        from matplotlib import patches

        for row in range(nrow):
            for col in range(ncol):
                ax.add_patch(
                    cell_tile(
                        row, col, nrow, _FLOOR_COLOR, edgecolor=_GRID_COLOR, lw=0.5
                    )
                )
        for i, (row, col) in enumerate(taxi_map.depots):
            rgb = np.asarray(taxi_map.colors[i], float) / 255.0
            ax.add_patch(cell_tile(row, col, nrow, (*rgb, 0.35), lw=0))
            if names is not None:
                x, y = cell_centre(row, col, nrow)
                ax.text(x - 0.3, y + 0.3, names[i], ha="center", va="center", size=8)
        # The outer border and the walls between cells.
        line = {"color": _WALL_COLOR, "lw": 3.0, "solid_capstyle": "butt"}
        ax.plot(
            [-0.5, ncol - 0.5, ncol - 0.5, -0.5, -0.5],
            [-0.5, -0.5, nrow - 0.5, nrow - 0.5, -0.5],
            **line,
        )
        for row in range(nrow):
            for col in range(ncol - 1):
                if taxi_map.wall_right_of(row, col):
                    x, y = cell_centre(row, col, nrow)
                    ax.plot([x + 0.5, x + 0.5], [y - 0.5, y + 0.5], **line)
        destination = patches.Rectangle(
            (0.0, 0.0), 0.92, 0.92, fill=False, edgecolor=_DESTINATION_COLOR, lw=2.0,
            animated=animated,
        )  # fmt: skip
        taxi = patches.FancyBboxPatch(
            (0.0, 0.0), _TAXI_SIZE, _TAXI_SIZE, boxstyle="round,pad=0.02",
            facecolor=_TAXI_COLOR, edgecolor="#7d6608", lw=1.0, animated=animated,
        )  # fmt: skip
        passenger = patches.Circle(
            (0.0, 0.0), 0.2, color=_PASSENGER_COLOR, lw=0, animated=animated
        )
        for artist in (destination, taxi, passenger):
            ax.add_patch(artist)
        return scene_type(ax, destination, taxi, passenger, None)

    return Drawing(
        "Taxi",
        "(row,): ((taxi_row * 5 + taxi_col) * 5 + passenger) * 4 + destination",
        1,
        _FPS,
        draw,
        MOVES[scene_type],
        fit_limits(
            (-0.5 - _MARGIN, ncol - 0.5 + _MARGIN),
            (-0.5 - _MARGIN, nrow - 0.5 + 2.5 * _MARGIN),  # room for a title
        ),
    )
