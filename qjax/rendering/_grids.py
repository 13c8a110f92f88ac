"""Pictures of grid worlds: FrozenLake, CliffWalking and FourRooms.

A grid task's feature row is ``[cell]``, the table row as a float, with
``cell = row * ncol + col``. The grid is drawn in cell units, row 0 at the
top, as Gymnasium draws it: the static tiles (ice and holes and the goal;
the cliff, start and goal; walls and the goal) are drawn once, and each frame
moves only the agent, a disc on its cell.

Each grid shape gets its own scene type (a NamedTuple of the axes, the agent
and the step text), registered with the renderer's table of move functions,
so that a scene knows how to decode its cell.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from qjax.rendering import _render

_MARGIN = 0.3
_ICE_COLOR = "#d6ecf8"
_HOLE_COLOR = "#1f3a5f"
_GOAL_COLOR = "#f1c40f"
_START_COLOR = "#a9dfbf"
_CLIFF_COLOR = "#7b4a2e"
_WALL_COLOR = "#34495e"
_FLOOR_COLOR = "#f4f6f7"
_GRID_COLOR = "#9aa5ad"
_AGENT_COLOR = "#c0392b"
_AGENT_RADIUS = 0.3


@functools.cache
def _scene_type(nrow: int, ncol: int) -> type:
    """The scene type of an ``nrow x ncol`` grid, registered with its move."""

    class scene(NamedTuple):  # noqa: N801 - one class per grid shape
        ax: object
        agent: object
        step_text: object

    scene.__name__ = scene.__qualname__ = f"_GridScene{nrow}x{ncol}"

    def move(scene_: NamedTuple, obs: np.ndarray) -> None:
        cell = int(np.clip(round(float(obs[0])), 0, nrow * ncol - 1))
        row, col = divmod(cell, ncol)
        scene_.agent.set_center(_centre(row, col, nrow))

    _render._MOVES[scene] = move
    return scene


def _centre(row: int, col: int, nrow: int) -> tuple[float, float]:
    return float(col), float(nrow - 1 - row)


def _grid_drawing(
    name: str, colors: np.ndarray, labels: dict[tuple[int, int], str], fps: float
) -> _render.Drawing:
    """A Drawing of a grid of cell ``colors`` (``nrow x ncol`` strings)."""
    nrow, ncol = colors.shape
    scene_type = _scene_type(nrow, ncol)

    def draw(ax, ylim, animated: bool):
        del ylim
        from matplotlib import patches

        for row in range(nrow):
            for col in range(ncol):
                x, y = _centre(row, col, nrow)
                ax.add_patch(
                    patches.Rectangle(
                        (x - 0.5, y - 0.5),
                        1.0,
                        1.0,
                        facecolor=colors[row, col],
                        edgecolor=_GRID_COLOR,
                        lw=0.5,
                    )
                )
        for (row, col), text in labels.items():
            x, y = _centre(row, col, nrow)
            ax.text(x, y, text, ha="center", va="center", size=9, color="#333333")
        agent = patches.Circle(
            (0.0, 0.0), _AGENT_RADIUS, color=_AGENT_COLOR, lw=0, animated=animated
        )
        ax.add_patch(agent)
        return scene_type(ax, agent, None)

    return _render.Drawing(
        name,
        f"(cell,): row * {ncol} + col of the {nrow}x{ncol} grid",
        1,
        fps,
        draw,
        _render._MOVES[scene_type],
        _render.fit_limits(
            (-0.5 - _MARGIN, ncol - 0.5 + _MARGIN),
            (-0.5 - _MARGIN, nrow - 0.5 + _MARGIN),
        ),
    )


def frozen_lake(desc: Sequence[str]) -> _render.Drawing:
    """FrozenLake: ice, holes, the start and the goal (Gymnasium's 4 fps)."""
    tiles = np.array([list(row) for row in desc])
    colors = np.full(tiles.shape, _ICE_COLOR, dtype=object)
    colors[tiles == "H"] = _HOLE_COLOR
    colors[tiles == "G"] = _GOAL_COLOR
    colors[tiles == "S"] = _START_COLOR
    labels = {
        tuple(int(i) for i in np.argwhere(tiles == "S")[0]): "S",
        tuple(int(i) for i in np.argwhere(tiles == "G")[0]): "G",
    }
    return _grid_drawing(f"FrozenLake {len(desc)}x{len(desc[0])}", colors, labels, 4.0)


def cliff_walking() -> _render.Drawing:
    """CliffWalking's 4x12 grid: the cliff, the start and the goal."""
    colors = np.full((4, 12), _FLOOR_COLOR, dtype=object)
    colors[3, 1:11] = _CLIFF_COLOR
    colors[3, 0] = _START_COLOR
    colors[3, 11] = _GOAL_COLOR
    return _grid_drawing("CliffWalking", colors, {(3, 0): "S", (3, 11): "G"}, 4.0)


def four_rooms(open_map: np.ndarray, goal: tuple[int, int]) -> _render.Drawing:
    """FourRooms: walls (``open_map`` False), floor and the goal cell."""
    open_map = np.asarray(open_map, bool)
    colors = np.where(open_map, _FLOOR_COLOR, _WALL_COLOR).astype(object)
    colors[goal] = _GOAL_COLOR
    return _grid_drawing("FourRooms", colors, {tuple(goal): "G"}, 8.0)
