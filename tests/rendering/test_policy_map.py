"""Policy maps of grid tasks: arrows, blocked cells, heat-map values, errors.

The arrows are read back from the drawn annotations and checked against each
task's own dynamics (gymnax's FrozenLake without the slip, Gymnasium's
CliffWalking transition, gymnax's FourRooms directions); the blocked cells
against the maps, read independently of the renderer. The plots draw on Agg
figures of their own, never pyplot's, so no figure stays open between tests.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from PIL import Image

import qjax
from qjax.envs._toy_text import FROZEN_LAKE_MAPS
from qjax.rendering._policy_map import (
    ARROW_GID,
    LABEL_GID,
    TIED_GID,
    TILE_GID,
    VALUES_GID,
    grid_env_ids,
    plot_policy_map,
)

GRID_TASKS = {
    "FrozenLake-v1": (4, 4),
    "FrozenLake8x8-v1": (8, 8),
    "FrozenLake-misc": (4, 4),
    "CliffWalking-v1": (4, 12),
    "FourRooms-misc": (13, 13),
}
# On screen, y up: left, down, right, up (FrozenLake's actions 0..3).
FROZEN_LAKE_SCREEN = {0: (-1, 0), 1: (0, -1), 2: (1, 0), 3: (0, 1)}


def blocked_cells(env_id: str) -> set[int]:
    """The cells with no choice (holes, cliff, walls, goal), from the maps."""
    if env_id.startswith("FrozenLake"):
        desc = FROZEN_LAKE_MAPS["8x8" if "8x8" in env_id else "4x4"]
        flat = "".join(desc)
        return {i for i, tile in enumerate(flat) if tile in "HG"}
    if env_id == "CliffWalking-v1":
        return {3 * 12 + col for col in range(1, 12)}
    import gymnax

    env = gymnax.make(env_id)[0]  # gymnax's own FourRooms, the map's source
    walls = {int(i) for i in np.flatnonzero(np.asarray(env.env_map) == 0)}
    goal = np.asarray(env.goal_fixed)
    return walls | {int(goal[0]) * 13 + int(goal[1])}


def arrows(ax) -> dict[int, tuple[float, float]]:
    """cell -> the arrow's unit direction on screen (display coordinates, y up)."""
    _, nrow = ax.get_ylim()
    nrow = round(nrow + 0.5)
    ncol = round(ax.get_xlim()[1] + 0.5)
    out = {}
    for annotation in ax.texts:
        if annotation.get_gid() != ARROW_GID:
            continue
        head = np.asarray(annotation.xy, float)
        tail = np.asarray(annotation.xyann, float)
        x, y = (head + tail) / 2
        col, row = round(x), nrow - 1 - round(y)
        assert 0 <= row < nrow and 0 <= col < ncol
        cell = row * ncol + col
        assert cell not in out, "two arrows on one cell"
        screen = ax.transData.transform(head) - ax.transData.transform(tail)
        out[cell] = tuple(screen / np.linalg.norm(screen))
    return out


def the_image(ax):
    (image,) = [i for i in ax.images if i.get_gid() == VALUES_GID]
    return image


# --- arrows --------------------------------------------------------------------------


def test_all_down_q_table_points_every_arrow_down():
    q_table = np.zeros((16, 4))
    q_table[:, 1] = 1.0  # FrozenLake's action 1 is "down"
    ax = plot_policy_map("FrozenLake-v1", q_table=q_table)
    drawn = arrows(ax)
    assert set(drawn) == set(range(16)) - blocked_cells("FrozenLake-v1")
    for dx, dy in drawn.values():
        assert dx == pytest.approx(0.0, abs=1e-9)
        assert dy == pytest.approx(-1.0)  # down the screen


@pytest.mark.parametrize("action", range(4))
def test_frozen_lake_arrows_follow_each_action(action):
    q_table = np.zeros((16, 4))
    q_table[:, action] = 0.5
    drawn = arrows(plot_policy_map("FrozenLake-v1", q_table=q_table))
    want = FROZEN_LAKE_SCREEN[action]
    for direction in drawn.values():
        np.testing.assert_allclose(direction, want, atol=1e-9)


@pytest.mark.parametrize("env_id", GRID_TASKS)
def test_no_arrow_on_walls_holes_cliff_or_goal(env_id):
    nrow, ncol = GRID_TASKS[env_id]
    q_table = np.random.default_rng(0).normal(size=(nrow * ncol, 4))
    ax = plot_policy_map(env_id, q_table=q_table)
    blocked = blocked_cells(env_id)
    assert set(arrows(ax)) == set(range(nrow * ncol)) - blocked
    tiles = [p for p in ax.patches if p.get_gid() == TILE_GID]
    assert len(tiles) == len(blocked)
    labels = {t.get_text() for t in ax.texts if t.get_gid() == LABEL_GID}
    assert "G" in labels


def _moves_from_dynamics(env_id: str) -> np.ndarray:
    """(drow, dcol) of each action, stepped through the task's own dynamics."""
    key = jax.random.key(0)
    if env_id.startswith("FrozenLake"):
        from gymnax.environments.misc.frozen_lake import EnvState, FrozenLake

        env = FrozenLake(desc=FROZEN_LAKE_MAPS["8x8"], is_slippery=False)
        start = 2 * 8 + 2  # an ice cell with ice around it
        moves = []
        for action in range(4):
            state = EnvState(position=jnp.int32(start), time=0)
            _, new, *_ = env.step_env(key, state, action, env.default_params)
            row, col = divmod(int(new.position), 8)
            moves.append((row - 2, col - 2))
        return np.array(moves)
    if env_id == "CliffWalking-v1":
        from gymnasium.envs.tabular.cliffwalking import (
            CliffWalkingFunctional,
            EnvState,
        )

        env = CliffWalkingFunctional()
        moves = []
        for action in range(4):
            state = EnvState(
                player_position=jnp.array([1, 5]), last_action=-1, fallen=False
            )
            new = env.transition(state, jnp.array([action]), key)
            moves.append(tuple(np.asarray(new.player_position).reshape(2) - (1, 5)))
        return np.array(moves)
    import gymnax

    return np.asarray(gymnax.make(env_id)[0].directions)


@pytest.mark.parametrize("env_id", GRID_TASKS)
def test_arrows_follow_the_tasks_own_dynamics(env_id):
    nrow, ncol = GRID_TASKS[env_id]
    moves = _moves_from_dynamics(env_id)
    policy = np.arange(nrow * ncol) % 4  # every action somewhere
    q_table = np.zeros((nrow * ncol, 4))
    q_table[np.arange(nrow * ncol), policy] = 1.0
    drawn = arrows(plot_policy_map(env_id, q_table=q_table))
    assert drawn
    for cell, direction in drawn.items():
        drow, dcol = moves[policy[cell]]
        want = np.array([dcol, -drow], float)  # row 0 on top: down is -y
        np.testing.assert_allclose(direction, want / np.linalg.norm(want), atol=1e-9)


# --- values and ties -----------------------------------------------------------------


@pytest.mark.parametrize("env_id", ["FrozenLake8x8-v1", "CliffWalking-v1"])
def test_colour_values_are_max_over_actions(env_id):
    nrow, ncol = GRID_TASKS[env_id]
    q_table = np.random.default_rng(1).normal(size=(nrow * ncol, 4))
    ax = plot_policy_map(env_id, q_table=q_table)
    data = the_image(ax).get_array()
    assert data.shape == (nrow, ncol)
    blocked = np.zeros(nrow * ncol, bool)
    blocked[list(blocked_cells(env_id))] = True
    np.testing.assert_array_equal(np.ma.getmaskarray(data).reshape(-1), blocked)
    np.testing.assert_allclose(
        data.reshape(-1)[~blocked], q_table.max(axis=1)[~blocked]
    )
    # Array row 0 is the map's top row (the image's origin is "upper").
    assert the_image(ax).origin == "upper"
    assert the_image(ax).get_extent() == [-0.5, ncol - 0.5, -0.5, nrow - 0.5]
    assert len(ax.figure.axes) == 2  # the map and its colorbar


def test_tied_cells_get_a_dot_not_an_arrow():
    q_table = np.zeros((16, 4))
    learned = [0, 1, 4]
    q_table[learned, 2] = 1.0
    ax = plot_policy_map("FrozenLake-v1", q_table=q_table)
    assert set(arrows(ax)) == set(learned)
    (dots,) = [line for line in ax.lines if line.get_gid() == TIED_GID]
    dot_cells = {
        (3 - round(y)) * 4 + round(x) for x, y in dots.get_xydata()
    }  # row 0 on top
    assert dot_cells == set(range(16)) - blocked_cells("FrozenLake-v1") - set(learned)


def test_values_and_policy_given_directly():
    values = np.linspace(0.0, 1.0, 16)
    policy = np.full(16, 3)  # up
    ax = plot_policy_map("FrozenLake-v1", values=values, policy=policy, title="exact")
    assert ax.get_title() == "exact"
    data = the_image(ax).get_array().reshape(-1)
    free = sorted(set(range(16)) - blocked_cells("FrozenLake-v1"))
    np.testing.assert_allclose(data[free], values[free])
    drawn = arrows(ax)
    assert sorted(drawn) == free  # no ties without a Q-table
    for direction in drawn.values():
        np.testing.assert_allclose(direction, (0.0, 1.0), atol=1e-9)
    # Blocked cells are not looked at: nan there and any action are fine.
    values[5], policy[5] = np.nan, 99
    plot_policy_map("FrozenLake-v1", values=values, policy=policy)


def test_draws_on_given_axes_and_saves_a_png(tmp_path):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(5, 4))
    FigureCanvasAgg(figure)
    ax = figure.add_subplot()
    q_table = np.random.default_rng(2).normal(size=(48, 4))
    assert plot_policy_map("CliffWalking-v1", q_table=q_table, ax=ax) is ax
    path = qjax.analysis.save_figure(figure, tmp_path / "policy.png")
    with Image.open(path) as png:
        assert png.format == "PNG"
        assert png.size == (500, 400)


# --- errors --------------------------------------------------------------------------


def test_a_task_that_is_not_a_grid_is_refused_with_the_grid_ids():
    with pytest.raises(ValueError, match="not a grid task") as error:
        plot_policy_map("CartPole-v0", q_table=np.zeros((18, 2)))
    for env_id in GRID_TASKS:
        assert env_id in str(error.value)
    assert set(GRID_TASKS) <= set(grid_env_ids())


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({}, "neither"),
        (
            {"q_table": np.zeros((16, 4)), "values": np.zeros(16), "policy": [0] * 16},
            "both",
        ),
        ({"values": np.zeros(16)}, "policy is None"),
        ({"policy": np.zeros(16, int)}, "values is None"),
        ({"q_table": np.zeros((16, 3))}, r"q_table has shape \(16, 3\); expected"),
        ({"q_table": np.zeros((4, 4, 4))}, r"expected \(16, 4\)"),
        (
            {"values": np.zeros(15), "policy": np.zeros(16, int)},
            r"values has shape \(15,\); expected \(16,\)",
        ),
        (
            {"values": np.zeros(16), "policy": np.zeros(17, int)},
            r"policy has shape \(17,\); expected \(16,\)",
        ),
        ({"values": np.zeros(16), "policy": np.full(16, 4)}, r"policy\[0\]=4"),
        ({"values": np.zeros(16), "policy": np.zeros(16)}, "integer actions"),
        ({"q_table": np.full((16, 4), np.nan)}, "non-finite"),
    ],
)
def test_bad_input_is_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        plot_policy_map("FrozenLake-v1", **kwargs)
