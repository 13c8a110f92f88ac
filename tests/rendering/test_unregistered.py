"""A task that was never registered is drawn from its value, as a registered one.

The renderer and the plots take the task as a value (a Config or an adapter):
how it is drawn comes from the adapter's ``drawing``, here a user's own
:class:`~qjax.envs.GridMap` on a :func:`~qjax.envs.from_mdp` task, never from
a table of ids.
"""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

import qjax
from qjax.analysis._plots import THRESHOLD_GID
from qjax.rendering._policy_map import ARROW_GID

# A 2x2 room: start top left, goal bottom right; actions up, right, down, left.
TILES = ("S.", ".G")
MOVES = ((-1, 0), (0, 1), (1, 0), (0, -1))
ENV_ID = "test/TwoByTwo"


def two_by_two() -> qjax.envs.EnvAdapter:
    """The room as a finite MDP: each action moves one cell, walls stop it."""
    transitions = np.zeros((4, 4, 4))
    for cell in range(4):
        row, col = divmod(cell, 2)
        for action, (drow, dcol) in enumerate(MOVES):
            r, c = min(max(row + drow, 0), 1), min(max(col + dcol, 0), 1)
            transitions[cell, action, r * 2 + c] = 1.0
    mdp = qjax.envs.make_mdp(
        transitions, -np.ones((4, 4)), [False, False, False, True], [1, 0, 0, 0]
    )
    return qjax.envs.from_mdp(
        mdp,
        env_id=ENV_ID,
        time_limit=10,
        threshold=-2.5,
        drawing=qjax.envs.GridMap("maze", TILES, MOVES),
    )


@pytest.fixture(scope="module")
def task() -> qjax.envs.EnvAdapter:
    adapter = two_by_two()
    assert not qjax.envs.is_registered(ENV_ID)
    return adapter


def test_policy_map_of_an_unregistered_grid_follows_its_own_moves(task):
    q_table = np.zeros((4, 4))
    q_table[0, 1] = q_table[1, 2] = q_table[2, 1] = 1.0  # right, down, right
    ax = qjax.plot_policy_map(qjax.Config(env=task), q_table=q_table)
    assert ax.get_title() == ENV_ID
    drawn = {}
    for arrow in (t for t in ax.texts if t.get_gid() == ARROW_GID):
        head, tail = np.asarray(arrow.xy), np.asarray(arrow.xyann)
        col, y = np.round((head + tail) / 2).astype(int)
        drawn[(1 - y) * 2 + col] = tuple(np.sign(head - tail).astype(int))
    # Screen y is up: "down" a row is (0, -1); the goal gets no arrow.
    assert drawn == {0: (1, 0), 1: (0, -1), 2: (1, 0)}
    same = qjax.plot_policy_map(task, q_table=q_table)
    assert len([t for t in same.texts if t.get_gid() == ARROW_GID]) == 3


def test_frames_and_gif_of_an_unregistered_task(task, tmp_path):
    obs = np.array([[0.0], [1.0], [3.0]])  # start, right, down to the goal
    images = qjax.rendering.frames(obs, env=qjax.Config(env=task), size=(160, 160))
    assert images.shape == (3, 160, 160, 3)
    assert not np.array_equal(images[0], images[1])
    np.testing.assert_array_equal(
        images, qjax.rendering.frames(obs, env=task, size=(160, 160))
    )
    path = qjax.save_animation(tmp_path / "room.gif", obs, env=task)
    with Image.open(path) as gif:
        assert gif.n_frames == 3


def test_learning_curve_takes_the_unregistered_tasks_threshold(task):
    returns = np.array([[-9.0, -4.0, -2.0], [-8.0, -3.0, -2.0]])
    ax = qjax.plot_learning_curve(
        returns, num_episodes=np.array([3, 3]), env=qjax.Config(env=task)
    )
    (line,) = [a for a in ax.lines if a.get_gid() == THRESHOLD_GID]
    assert set(line.get_ydata()) == {-2.5}


def test_a_value_that_is_not_a_task_is_refused():
    with pytest.raises(ValueError, match="plot_policy_map: env=3 must be a qjax"):
        qjax.plot_policy_map(3, q_table=np.zeros((4, 4)))
