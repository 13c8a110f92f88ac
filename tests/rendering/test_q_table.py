"""Q-table heat maps: each cell is the table row ``state_index`` gives, labelled
with the bucket ranges ``discretize`` uses; greedy panel; errors."""

from __future__ import annotations

import re

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import qjax
from qjax.rendering._q_table import (
    GREEDY_GID,
    Q_TEXT_GID,
    Q_VALUES_GID,
    has_q_table_map,
    plot_q_table,
)

CONFIG = qjax.Config()  # CartPole, buckets (1, 1, 6, 3), 2 actions


def images(figure, gid):
    return [i for ax in figure.axes for i in ax.images if i.get_gid() == gid]


def distinct_q_table(config: qjax.Config) -> np.ndarray:
    """Every entry different: row r, action a holds 10 r + a."""
    rows = np.arange(config.num_states)[:, None]
    return (10.0 * rows + np.arange(config.num_actions)).astype(np.float32)


def test_each_cell_is_the_row_state_index_gives():
    q_table = distinct_q_table(CONFIG)
    figure = plot_q_table(q_table, CONFIG)
    panels = images(figure, Q_VALUES_GID)
    assert len(panels) == 2
    for action, image in enumerate(panels):
        data = image.get_array()
        assert data.shape == (6, 3)
        assert image.origin == "lower"  # array row i is drawn at y = i
        assert image.get_extent() == [-0.5, 2.5, -0.5, 5.5]
        for i in range(6):
            for j in range(3):
                row = int(qjax.training.state_index(np.array([0, 0, i, j]), CONFIG))
                assert data[i, j] == q_table[row, action]
        # The number written at (x=j, y=i) is that entry too.
        written = {
            (round(t.get_position()[0]), round(t.get_position()[1])): t.get_text()
            for t in image.axes.texts
            if t.get_gid() == Q_TEXT_GID
        }
        assert len(written) == 18
        for (j, i), text in written.items():
            assert float(text) == pytest.approx(data[i, j], rel=1e-3)


def test_one_distinct_row_lands_in_its_cell():
    q_table = np.zeros((1, 1, 6, 3, 2))  # TrainResult.q_table's own shape
    q_table[0, 0, 4, 1, 1] = 7.0
    flat = q_table.reshape(18, 2)
    assert (
        flat[int(qjax.training.state_index(np.array([0, 0, 4, 1]), CONFIG)), 1] == 7.0
    )
    for table in (q_table, flat):
        action_0, action_1 = images(plot_q_table(table, CONFIG), Q_VALUES_GID)
        assert np.all(action_0.get_array() == 0.0)
        assert np.argwhere(action_1.get_array() != 0.0).tolist() == [[4, 1]]


def _range(label: str) -> tuple[float, float]:
    """(low, high) of a tick label: "< a", "a to b" or ">= b"."""
    numbers = [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?(?:e-?\d+)?", label)]
    if label.startswith("<"):
        return numbers[0] - 0.05, numbers[0]
    if label.startswith(">="):
        return numbers[0], numbers[0] + 0.05
    return numbers[0], numbers[1]


def test_axes_are_feature_names_and_discretize_bucket_ranges():
    figure = plot_q_table(distinct_q_table(CONFIG), CONFIG)
    panel = figure.axes[0]
    names = CONFIG.env.features.names
    assert names[2] in panel.get_ylabel()  # pole angle: the rows
    assert names[3] in panel.get_xlabel()  # pole velocity: the columns
    for axis, dim, count in ((panel.yaxis, 2, 6), (panel.xaxis, 3, 3)):
        ticks = axis.get_ticklocs()
        labels = [t.get_text() for t in axis.get_ticklabels()]
        np.testing.assert_array_equal(ticks, np.arange(count))
        for bucket, label in enumerate(labels):
            low, high = _range(label)
            obs = np.zeros(4, np.float32)
            obs[dim] = (low + high) / 2  # inside the labelled range
            assert int(qjax.training.discretize(obs, CONFIG)[dim]) == bucket, label


def test_greedy_panel_and_ties():
    q_table = np.zeros((18, 2))
    q_table[:9, 1] = 1.0  # rows 0..8: action 1
    q_table[9:15, 0] = 1.0  # rows 9..14: action 0; rows 15..17 tied
    (greedy,) = images(plot_q_table(q_table, CONFIG), GREEDY_GID)
    want = np.array([1] * 9 + [0] * 6 + [2] * 3).reshape(6, 3)  # 2: tied
    np.testing.assert_array_equal(greedy.get_array(), want)


def test_shared_colour_scale():
    figure = plot_q_table(distinct_q_table(CONFIG), CONFIG)
    action_0, action_1 = images(figure, Q_VALUES_GID)
    assert action_0.norm is action_1.norm
    assert (action_0.norm.vmin, action_0.norm.vmax) == (0.0, 171.0)


def test_another_two_feature_task_and_given_axes():
    config = qjax.Config(env_id="MountainCar-v0", buckets=(5, 4))
    assert has_q_table_map(config)
    q_table = distinct_q_table(config)
    figure = Figure(figsize=(10, 3))
    FigureCanvasAgg(figure)
    axes = figure.subplots(1, 4)
    assert plot_q_table(q_table, config, ax=axes) is figure
    panels = images(figure, Q_VALUES_GID)
    assert [p.axes for p in panels] == list(axes[:3])
    for action, image in enumerate(panels):
        # Position is the first feature (rows), velocity the second (columns).
        np.testing.assert_array_equal(
            image.get_array(), q_table[:, action].reshape(5, 4)
        )


# --- errors --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("config", "match"),
    [
        (qjax.Config(env_id="FrozenLake-v1"), "Discrete task.*plot_policy_map"),
        (
            qjax.Config(env_id="Acrobot-v1"),
            r"buckets \(3, 3, 6, 6\).*exactly two dimensions",
        ),
        (qjax.Config(buckets=(1, 1, 1, 3)), "exactly two dimensions"),
    ],
)
def test_other_bucket_shapes_are_refused(config, match):
    assert not has_q_table_map(config)
    with pytest.raises(ValueError, match=match):
        plot_q_table(np.zeros((config.num_states, config.num_actions)), config)


def test_bad_q_table_and_axes_are_refused():
    with pytest.raises(ValueError, match=r"q_table has shape \(18, 3\); expected"):
        plot_q_table(np.zeros((18, 3)), CONFIG)
    with pytest.raises(ValueError, match=r"\(1, 1, 6, 3, 2\)"):
        plot_q_table(np.zeros((6, 3, 2)), CONFIG)
    with pytest.raises(ValueError, match="non-finite"):
        plot_q_table(np.full((18, 2), np.inf), CONFIG)
    figure = Figure()
    FigureCanvasAgg(figure)
    with pytest.raises(ValueError, match="ax has 2 Axes; expected 3"):
        plot_q_table(np.zeros((18, 2)), CONFIG, ax=figure.subplots(1, 2))
    with pytest.raises(ValueError, match="not one Axes"):
        plot_q_table(np.zeros((18, 2)), CONFIG, ax=figure.add_subplot())
