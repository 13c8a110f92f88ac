"""A grid task's map as plain data: its tiles and how each action moves.

These are facts about the task, read from its own definition (the lake's
map, the rooms' walls, the moves gymnax steps), so they live with the
environments; :mod:`qjax.rendering` turns a :class:`GridMap` into a picture
and a policy map. An environment never imports the renderer.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

# What each tile of GridMap.tiles stands for.
TILES = {
    "S": "the start",
    "F": "frozen ice (FrozenLake)",
    "H": "a hole (ends the episode)",
    "G": "the goal (ends the episode)",
    "C": "the cliff (back to the start)",
    "#": "a wall (cannot be stood in)",
    ".": "floor",
}
# Cells where no action is chosen: the agent never acts from them.
BLOCKED = "HGC#"


class GridMap(NamedTuple):
    """A grid task's map and moves (an :class:`~qjax.envs.EnvAdapter`'s ``drawing``).

    Cell ``(row, col)`` is the table row ``row * ncol + col``; row 0 is the
    top row, so ``drow = +1`` moves the agent down.

    Attributes:
      kind: which family it is, e.g. ``"frozen_lake"``, ``"cliff_walking"``,
        ``"four_rooms"`` (the renderer picks colours and speed by it).
      tiles: one string per row, one character per cell (see ``TILES``).
      moves: the ``(drow, dcol)`` of each action.
    """

    kind: str
    tiles: tuple[str, ...]
    moves: tuple[tuple[int, int], ...]

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.tiles), len(self.tiles[0])


def grid_map(kind: str, tiles: Sequence[str], moves) -> GridMap:
    """A checked :class:`GridMap` (rectangular, known tiles, ``(A, 2)`` moves)."""
    tiles = tuple(str(row) for row in tiles)
    if not tiles or any(len(row) != len(tiles[0]) for row in tiles) or not tiles[0]:
        raise ValueError(f"{kind}: tiles must be a non-empty rectangular map")
    unknown = sorted({t for row in tiles for t in row} - set(TILES))
    if unknown:
        raise ValueError(f"{kind}: unknown tiles {unknown}; allowed: {''.join(TILES)}")
    array = np.asarray(moves, np.int64)
    if array.ndim != 2 or array.shape[1] != 2:
        raise ValueError(
            f"moves has shape {array.shape}; expected (num_actions, 2): one"
            " (drow, dcol) per action"
        )
    return GridMap(kind, tiles, tuple((int(r), int(c)) for r, c in array))
