"""Pictures of grid worlds: FrozenLake, CliffWalking and FourRooms.

A grid task's feature row is ``[cell]``, the table row as a float, with
``cell = row * ncol + col``. The grid is drawn in cell units, row 0 at the
top, as Gymnasium draws it: the static tiles (ice and holes and the goal;
the cliff, start and goal; walls and the goal) are drawn once, and each frame
moves only the agent, a disc on its cell.

Each grid shape gets its own scene type (a NamedTuple of the axes, the agent
and the step text), registered with the renderer's table of move functions,
so that a scene knows how to decode its cell.

Each drawing also holds a :class:`Grid`: the tiles, which cells hold no
choice (walls, holes, the cliff, the goal) and which way each action moves
the agent, as the task's adapter reads them from the task's own definition.
:func:`qjax.plot_policy_map` draws a policy over the map from it.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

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


class Grid(NamedTuple):
    """What a policy map needs to know of a grid task.

    Cell ``(row, col)`` is the table row ``row * ncol + col``; row 0 is drawn
    at the top, so ``drow = +1`` moves the agent down the screen.
    """

    colors: np.ndarray  # object (nrow, ncol): each tile's colour
    labels: dict[tuple[int, int], str]  # (row, col) -> text, e.g. "S", "G"
    moves: np.ndarray  # int (num_actions, 2): action a moves by (drow, dcol)
    blocked: np.ndarray  # bool (nrow, ncol): walls and terminal cells (no choice)
    legend: tuple[tuple[str, str], ...]  # (name, colour) of the blocked tiles


def _grid(
    colors: np.ndarray,
    labels: dict[tuple[int, int], str],
    moves: ArrayLike,
    blocked: np.ndarray,
    legend: tuple[tuple[str, str], ...],
) -> Grid:
    moves = np.asarray(moves, np.int64)
    if moves.ndim != 2 or moves.shape[1] != 2:
        raise ValueError(
            f"moves has shape {moves.shape}; expected (num_actions, 2): one"
            " (drow, dcol) per action"
        )
    blocked = np.asarray(blocked, bool)
    if blocked.shape != colors.shape:
        raise ValueError(
            f"blocked has shape {blocked.shape}; expected {colors.shape}, the grid's"
        )
    return Grid(colors, dict(labels), moves, blocked, tuple(legend))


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
        scene_.agent.set_center(cell_centre(row, col, nrow))

    _render._MOVES[scene] = move
    return scene


def cell_centre(row: int, col: int, nrow: int) -> tuple[float, float]:
    """The centre of cell ``(row, col)`` in the grid's axes (row 0 at the top)."""
    return float(col), float(nrow - 1 - row)


def cell_tile(row: int, col: int, nrow: int, facecolor: str, **style):
    """The unit square of cell ``(row, col)``, row 0 at the top (a matplotlib patch)."""
    from matplotlib import patches

    x, y = cell_centre(row, col, nrow)
    return patches.Rectangle((x - 0.5, y - 0.5), 1.0, 1.0, facecolor=facecolor, **style)


def _grid_drawing(
    name: str,
    colors: np.ndarray,
    labels: dict[tuple[int, int], str],
    fps: float,
    grid: Grid | None = None,
) -> _render.Drawing:
    """A Drawing of a grid of cell ``colors`` (``nrow x ncol`` strings).

    Args:
      name: the task's name in messages.
      colors: object ``(nrow, ncol)``: each tile's colour.
      labels: ``(row, col) -> text`` drawn on the tiles.
      fps: frames per second of an animation.
      grid: the tiles and moves for a policy map, or None.

    Returns:
      The :class:`~qjax.rendering.Drawing`, its ``grid`` field ``grid``.
    """
    nrow, ncol = colors.shape
    scene_type = _scene_type(nrow, ncol)

    def draw(ax, ylim, animated: bool):
        del ylim
        from matplotlib import patches

        for row in range(nrow):
            for col in range(ncol):
                ax.add_patch(
                    cell_tile(
                        row, col, nrow, colors[row, col], edgecolor=_GRID_COLOR, lw=0.5
                    )
                )
        for (row, col), text in labels.items():
            x, y = cell_centre(row, col, nrow)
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
        grid,
    )


def frozen_lake(desc: Sequence[str], moves: ArrayLike) -> _render.Drawing:
    """FrozenLake: ice, holes, the start and the goal (Gymnasium's 4 fps).

    Args:
      desc: the map, one string per row of ``S``, ``F``, ``H``, ``G`` tiles.
      moves: int ``(4, 2)``: the ``(drow, dcol)`` of each action (gymnax's
        ``_DIRECTIONS``: left, down, right, up).

    Returns:
      The Drawing; holes and the goal end an episode (blocked in its grid).
    """
    tiles = np.array([list(row) for row in desc])
    colors = np.full(tiles.shape, _ICE_COLOR, dtype=object)
    colors[tiles == "H"] = _HOLE_COLOR
    colors[tiles == "G"] = _GOAL_COLOR
    colors[tiles == "S"] = _START_COLOR
    labels = {
        tuple(int(i) for i in np.argwhere(tiles == "S")[0]): "S",
        tuple(int(i) for i in np.argwhere(tiles == "G")[0]): "G",
    }
    grid = _grid(
        colors,
        labels,
        moves,
        (tiles == "H") | (tiles == "G"),
        (("hole", _HOLE_COLOR), ("goal", _GOAL_COLOR)),
    )
    name = f"FrozenLake {len(desc)}x{len(desc[0])}"
    return _grid_drawing(name, colors, labels, 4.0, grid)


def cliff_walking(moves: ArrayLike) -> _render.Drawing:
    """CliffWalking's 4x12 grid: the cliff, the start and the goal.

    Args:
      moves: int ``(4, 2)``: the ``(drow, dcol)`` of each action (up, right,
        down, left).

    Returns:
      The Drawing; the cliff (a step into it goes back to the start, so the
      agent is never on it) and the goal are blocked in its grid.
    """
    colors = np.full((4, 12), _FLOOR_COLOR, dtype=object)
    colors[3, 1:11] = _CLIFF_COLOR
    colors[3, 0] = _START_COLOR
    colors[3, 11] = _GOAL_COLOR
    labels = {(3, 0): "S", (3, 11): "G"}
    blocked = np.zeros((4, 12), bool)
    blocked[3, 1:] = True
    legend = (("cliff", _CLIFF_COLOR), ("goal", _GOAL_COLOR))
    grid = _grid(colors, labels, moves, blocked, legend)
    return _grid_drawing("CliffWalking", colors, labels, 4.0, grid)


def four_rooms(
    open_map: np.ndarray, goal: tuple[int, int], moves: ArrayLike
) -> _render.Drawing:
    """FourRooms: walls (``open_map`` False), floor and the goal cell.

    Args:
      open_map: bool ``(13, 13)``, True where the agent may stand.
      goal: ``(row, col)`` of the goal.
      moves: int ``(4, 2)``: the ``(drow, dcol)`` of each action (gymnax's
        ``env.directions``: up, right, down, left).

    Returns:
      The Drawing; walls and the goal are blocked in its grid.
    """
    open_map = np.asarray(open_map, bool)
    colors = np.where(open_map, _FLOOR_COLOR, _WALL_COLOR).astype(object)
    colors[goal] = _GOAL_COLOR
    labels = {tuple(goal): "G"}
    blocked = ~open_map
    blocked[goal] = True
    legend = (("wall", _WALL_COLOR), ("goal", _GOAL_COLOR))
    grid = _grid(colors, labels, moves, blocked, legend)
    return _grid_drawing("FourRooms", colors, labels, 8.0, grid)
