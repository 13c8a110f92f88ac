"""Taxi's picture against Gymnasium's own decoding of its states and its map."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import qjax
from qjax.rendering import _taxi
from qjax.rendering._render import frames

WIDTH, HEIGHT = 400, 300
GYM = gymnasium.make("Taxi-v4" if "Taxi-v4" in gymnasium.envs.registry else "Taxi-v3")
ADAPTER = qjax.envs.env_adapter("Taxi-v3")
DRAWING = qjax.rendering.drawing_of(ADAPTER)


def _hex_rgb(color: str) -> np.ndarray:
    return np.array([int(color[i : i + 2], 16) for i in (1, 3, 5)])


def _centroid(frame: np.ndarray, color: str) -> np.ndarray:
    rows, cols = np.nonzero(
        np.all(np.abs(frame.astype(int) - _hex_rgb(color)) <= 12, -1)
    )
    assert len(rows) > 20, f"{color} not found"
    return np.array([cols.mean(), rows.mean()])


def _pixel(row: int, col: int) -> np.ndarray:
    """The frame pixel of cell ``(row, col)``'s centre (row 0 at the top)."""
    (x0, x1), (y0, y1) = DRAWING.limits(HEIGHT / WIDTH)
    x, y = col, 4 - row
    return np.array([(x - x0) / (x1 - x0) * WIDTH, (y1 - y) / (y1 - y0) * HEIGHT])


def test_taxi_map_is_gymnasiums():
    taxi_map = ADAPTER.drawing
    assert isinstance(taxi_map, qjax.envs.TaxiMap)
    inner = GYM.unwrapped
    assert taxi_map.depots == tuple(tuple(loc) for loc in inner.locs)
    assert taxi_map.shape == (5, 5)
    for state in range(500):
        assert taxi_map.decode(state) == tuple(inner.decode(state))
    # A wall stops a move exactly where the map shows one (action 2: east).
    for row in range(5):
        for col in range(4):
            state = inner.encode(row, col, 0, 1)
            (_, next_state, _, _), *_ = inner.P[state][2]
            moved = inner.decode(next_state)[1] == col + 1
            assert moved != taxi_map.wall_right_of(row, col), (row, col)


@pytest.mark.parametrize(
    "taxi_row, taxi_col, passenger, destination",
    [(0, 0, 3, 1), (2, 3, 4, 0), (4, 4, 1, 2), (1, 2, 4, 3)],
)
def test_taxi_frame_shows_the_taxi_passenger_and_destination(
    taxi_row, taxi_col, passenger, destination
):
    state = GYM.unwrapped.encode(taxi_row, taxi_col, passenger, destination)
    frame = frames([[state]], env="Taxi-v3", size=(WIDTH, HEIGHT))[0]
    cell = 0.8 * WIDTH / 6.4  # a cell's width in pixels, with some slack
    taxi = _centroid(frame, _taxi._TAXI_COLOR)
    assert np.linalg.norm(taxi - _pixel(taxi_row, taxi_col)) < 0.25 * cell
    rider = _centroid(frame, _taxi._PASSENGER_COLOR)
    at = (taxi_row, taxi_col) if passenger == 4 else GYM.unwrapped.locs[passenger]
    assert np.linalg.norm(rider - _pixel(*at)) < 0.25 * cell
    mark = _centroid(frame, _taxi._DESTINATION_COLOR)
    assert np.linalg.norm(mark - _pixel(*GYM.unwrapped.locs[destination])) < 0.25 * cell


def test_taxi_episode_renders_through_the_command(tmp_path):
    from qjax.cli._main import main

    out = tmp_path / "taxi.gif"
    assert (
        main(["render", "--env-id", "Taxi-v3", "--steps", "5", "--out", str(out)]) == 0
    )
    from PIL import Image

    with Image.open(out) as gif:
        assert gif.n_frames == 6
