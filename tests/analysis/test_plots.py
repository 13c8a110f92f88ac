"""Learning-curve and histogram plots: the drawn data, masking, atomic PNG files."""

from __future__ import annotations

import os
import subprocess
import sys

import jax
import numpy as np
import pytest
from PIL import Image

import qjax
from qjax.analysis._plots import (
    BAND_GID,
    MAX_POINTS,
    MEDIAN_GID,
    OPTIMUM_GID,
    SEED_GID,
    THRESHOLD_GID,
    UNSOLVED_GID,
    plot_learning_curve,
    plot_solve_histogram,
    save_figure,
)


def lines_with_gid(ax, gid):
    return [line for line in ax.lines if line.get_gid() == gid]


def the_line(ax, gid):
    (line,) = lines_with_gid(ax, gid)
    return line


def band(ax):
    (collection,) = [c for c in ax.collections if c.get_gid() == BAND_GID]
    return collection


def band_bounds(ax):
    """(x, low, high) of the interquartile band, read back from its polygon."""
    vertices = band(ax).get_paths()[0].vertices
    xs = np.unique(vertices[:, 0])
    low = np.array([vertices[vertices[:, 0] == x, 1].min() for x in xs])
    high = np.array([vertices[vertices[:, 0] == x, 1].max() for x in xs])
    return xs, low, high


def plain_running_stats(lengths, num_episodes):
    """Per-episode median, 25th and 75th percentile over the running seeds."""
    horizon = int(np.max(num_episodes))
    median, q25, q75 = [], [], []
    for e in range(horizon):
        running = lengths[np.asarray(num_episodes) > e, e]
        median.append(np.median(running))
        q25.append(np.percentile(running, 25))
        q75.append(np.percentile(running, 75))
    return np.array(median), np.array(q25), np.array(q75)


@pytest.fixture(scope="module")
def real_study():
    """Seeds that solve and stop at different episodes (so zeros trail)."""
    config = qjax.Config(max_episodes=400)
    result = qjax.study(jax.random.key(0), config, 8)
    num_episodes = np.asarray(result.num_episodes)
    assert len(set(num_episodes.tolist())) > 1
    assert num_episodes.max() < config.max_episodes
    return result


# --- plot_learning_curve -------------------------------------------------------------


def test_median_line_is_median_of_running_seeds(real_study):
    lengths = np.asarray(real_study.episode_length)
    num_episodes = np.asarray(real_study.num_episodes)
    ax = plot_learning_curve(lengths, num_episodes=num_episodes)
    median, q25, q75 = plain_running_stats(lengths, num_episodes)

    line = the_line(ax, MEDIAN_GID)
    np.testing.assert_array_equal(line.get_xdata(), np.arange(num_episodes.max()))
    np.testing.assert_allclose(line.get_ydata(), median)
    xs, low, high = band_bounds(ax)
    np.testing.assert_array_equal(xs, np.arange(num_episodes.max()))
    np.testing.assert_allclose(low, q25)
    np.testing.assert_allclose(high, q75)
    # The trailing zeros of stopped seeds never pull the median down.
    assert np.all(line.get_ydata() > 0)


def test_a_long_run_is_drawn_at_evenly_spaced_exact_episodes():
    # 12,001 episodes of 3 seeds, one stopping early: the curve keeps
    # MAX_POINTS of them, first and last included, each the exact median.
    rng = np.random.default_rng(0)
    lengths = rng.integers(1, 200, size=(3, 12_001))
    num_episodes = np.array([12_001, 12_001, 7_000])
    ax = plot_learning_curve(lengths, num_episodes=num_episodes, per_seed=True)
    line = the_line(ax, MEDIAN_GID)
    x = np.asarray(line.get_xdata())
    assert len(x) == MAX_POINTS and x[0] == 0 and x[-1] == 12_000
    assert np.all(np.diff(x) >= 2) and np.all(np.diff(x) <= 3)
    running = np.arange(12_001)[None] < num_episodes[:, None]
    expected = np.nanmedian(np.where(running, lengths, np.nan)[:, x], axis=0)
    np.testing.assert_array_equal(line.get_ydata(), expected)
    # The seed that stopped draws only the episodes it ran.
    seed_lines = lines_with_gid(ax, SEED_GID)
    assert max(seed_lines[2].get_xdata()) < 7_000
    np.testing.assert_array_equal(seed_lines[0].get_ydata(), lengths[0, x])


def test_a_curve_of_millions_of_episodes_saves(tmp_path):
    # Agg refused a path of 2,000,000 points ("Exceeded cell block limit").
    lengths = np.random.default_rng(1).integers(1, 200, size=2_000_000)
    ax = plot_learning_curve(lengths, threshold=None)
    save_figure(ax.figure, tmp_path / "long.png")
    assert Image.open(tmp_path / "long.png").size == (700, 400)


def test_train_result_input_and_inferred_num_episodes_agree(real_study):
    lengths = np.asarray(real_study.episode_length)
    explicit = plot_learning_curve(lengths, num_episodes=real_study.num_episodes)
    from_result = plot_learning_curve(real_study)
    inferred = plot_learning_curve(lengths)
    expected = the_line(explicit, MEDIAN_GID).get_ydata()
    for ax in (from_result, inferred):
        np.testing.assert_array_equal(the_line(ax, MEDIAN_GID).get_ydata(), expected)


def test_masks_episodes_that_did_not_run():
    lengths = np.array(
        [
            [10, 20, 30, 40],
            [12, 22, 0, 0],  # stopped after 2 episodes
            [14, 0, 0, 0],  # stopped after 1
        ]
    )
    ax = plot_learning_curve(lengths)
    np.testing.assert_array_equal(
        the_line(ax, MEDIAN_GID).get_ydata(), [12.0, 21.0, 30.0, 40.0]
    )
    _, low, high = band_bounds(ax)
    np.testing.assert_allclose(low, [11.0, 20.5, 30.0, 40.0])
    np.testing.assert_allclose(high, [13.0, 21.5, 30.0, 40.0])

    # num_episodes overrides the trailing-zero rule (and can cut a run short).
    ax = plot_learning_curve(lengths, num_episodes=np.array([2, 2, 1]))
    np.testing.assert_array_equal(the_line(ax, MEDIAN_GID).get_ydata(), [12.0, 21.0])


def test_single_seed_curve():
    lengths = np.array([5, 9, 200, 0, 0])
    ax = plot_learning_curve(lengths)
    np.testing.assert_array_equal(the_line(ax, MEDIAN_GID).get_ydata(), [5, 9, 200])
    ax = plot_learning_curve(lengths, num_episodes=np.int32(2))
    np.testing.assert_array_equal(the_line(ax, MEDIAN_GID).get_ydata(), [5, 9])


def test_threshold_line_and_labels():
    ax = plot_learning_curve(np.array([[10, 20], [30, 40]]))
    line = the_line(ax, THRESHOLD_GID)
    np.testing.assert_array_equal(line.get_ydata(), [195.0, 195.0])
    assert line.get_linestyle() == "--"
    assert "195" in line.get_label()
    assert ax.get_xlabel() == "episode"
    assert ax.get_ylabel() == "episode length (steps)"
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("195" in text for text in legend)
    assert any("median" in text for text in legend)

    ax = plot_learning_curve(np.array([[10, 20]]), threshold=None, title="t")
    assert lines_with_gid(ax, THRESHOLD_GID) == []
    assert ax.get_title() == "t"


def test_per_seed_draws_one_line_per_seed(real_study):
    lengths = np.asarray(real_study.episode_length)
    num_episodes = np.asarray(real_study.num_episodes)
    ax = plot_learning_curve(lengths, num_episodes=num_episodes, per_seed=True)
    seeds = lines_with_gid(ax, SEED_GID)
    assert len(seeds) == lengths.shape[0]
    for line, row, count in zip(seeds, lengths, num_episodes, strict=True):
        np.testing.assert_array_equal(line.get_ydata(), row[:count])
        assert line.get_linewidth() < the_line(ax, MEDIAN_GID).get_linewidth()
    # Per-seed lines stay out of the legend.
    assert len(ax.get_legend().get_texts()) == 3
    assert lines_with_gid(plot_learning_curve(lengths), SEED_GID) == []


def test_two_studies_on_one_axes():
    ax = plot_learning_curve(np.array([[10, 20], [30, 40]]), label="a")
    plot_learning_curve(np.array([[50, 60, 70]]), ax=ax, label="b")
    medians = lines_with_gid(ax, MEDIAN_GID)
    assert [line.get_label() for line in medians] == ["a", "b"]
    assert medians[0].get_color() != medians[1].get_color()
    assert len(lines_with_gid(ax, THRESHOLD_GID)) == 1


def test_optimum_line_beside_the_threshold_line():
    ax = plot_learning_curve(np.array([[10, 20], [30, 40]]), optimum=200)
    optimum = the_line(ax, OPTIMUM_GID)
    np.testing.assert_array_equal(optimum.get_ydata(), [200.0, 200.0])
    assert optimum.get_linestyle() == ":"
    assert "exact optimum" in optimum.get_label()
    assert "200" in optimum.get_label()
    the_line(ax, THRESHOLD_GID)  # still drawn, dashed
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("exact optimum" in text for text in legend)
    # Drawn once per Axes, however many studies share it.
    plot_learning_curve(np.array([[50, 60]]), ax=ax, optimum=200)
    assert len(lines_with_gid(ax, OPTIMUM_GID)) == 1
    assert lines_with_gid(plot_learning_curve(np.array([[1, 2]])), OPTIMUM_GID) == []


@pytest.mark.parametrize(
    ("values", "kwargs", "lines"),
    [
        # Lengths far below both lines (CartPole: threshold 195).
        ([[10, 20], [30, 40]], {"optimum": 200.0}, (195.0, 200.0)),
        # Returns above an optimum far below them, and a threshold above.
        (
            [[-12.0, -11.0], [-10.0, -9.0]],
            {
                "score": "return",
                "num_episodes": np.array([2, 2]),
                "threshold": 5.0,
                "optimum": -50.0,
            },
            (5.0, -50.0),
        ),
        # Success rates with FrozenLake's threshold and an exact optimum.
        (
            [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            {
                "env": "FrozenLake-v1",
                "num_episodes": np.array([3, 3]),
                "optimum": 0.74,
            },
            (0.70, 0.74),
        ),
    ],
)
def test_y_limits_include_the_threshold_and_the_optimum(values, kwargs, lines):
    ax = plot_learning_curve(np.array(values), **kwargs)
    low, high = ax.get_ylim()
    for level in lines:
        assert low < level < high
    data = the_line(ax, MEDIAN_GID).get_ydata()
    assert low <= data.min() and data.max() <= high


@pytest.mark.parametrize("optimum", [float("nan"), float("inf"), "200", True])
def test_a_bad_optimum_is_refused(optimum):
    with pytest.raises(ValueError, match=r"optimum=.* must be a finite number"):
        plot_learning_curve(np.array([[10, 20]]), optimum=optimum)


@pytest.mark.parametrize(
    ("lengths", "kwargs", "match"),
    [
        (np.zeros((2, 3, 4)), {}, "shape"),
        (np.zeros((0, 3)), {}, "shape"),
        (np.array([[1, -1]]), {}, ">= 0"),
        (np.zeros((2, 3)), {}, "no seed ran"),
        (np.ones((2, 3)), {"num_episodes": np.array([1, 2, 3])}, r"shape \(2,\)"),
        (np.ones((2, 3)), {"num_episodes": np.array([1, 4])}, r"\[0, 3\]"),
        (np.ones((2, 3)), {"num_episodes": np.array([1.0, 2.0])}, "integers"),
    ],
)
def test_plot_learning_curve_rejects_bad_input(lengths, kwargs, match):
    with pytest.raises(ValueError, match=match):
        plot_learning_curve(lengths, **kwargs)


def test_summary_only_result_is_rejected():
    result = qjax.TrainResult(
        q_table=np.zeros((2, 1, 2)),
        episode_length=None,
        episode_return=None,
        explore_rate=None,
        learning_rate=None,
        streak=None,
        num_episodes=np.array([3, 4]),
        num_steps=np.array([30, 40]),
        solved_episode=np.array([-1, -1]),
    )
    with pytest.raises(ValueError, match="summary-only"):
        plot_learning_curve(result)


# --- plot_solve_histogram ------------------------------------------------------------


def test_solve_histogram_counts_and_median(real_study):
    solved = np.asarray(real_study.solved_episode).copy()
    solved[:2] = -1
    ax = plot_solve_histogram(solved, max_episodes=400)
    done = solved[solved >= 0]
    (stairs,) = ax.patches[:1]
    counts, edges = np.histogram(done, bins="auto")
    np.testing.assert_array_equal(stairs.get_data().values, counts)
    np.testing.assert_array_equal(stairs.get_data().edges, edges)
    np.testing.assert_array_equal(
        the_line(ax, MEDIAN_GID).get_xdata(), [np.median(done)] * 2
    )
    (unsolved,) = [p for p in ax.patches if p.get_gid() == UNSOLVED_GID]
    assert unsolved.get_height() == 2
    assert unsolved.get_x() >= 400
    assert ax.get_xlabel() == "episodes before solve"


def test_solve_histogram_edge_cases():
    ax = plot_solve_histogram(np.array([-1, -1, -1]), max_episodes=150)
    assert lines_with_gid(ax, MEDIAN_GID) == []
    (unsolved,) = [p for p in ax.patches if p.get_gid() == UNSOLVED_GID]
    assert unsolved.get_height() == 3
    # Without max_episodes the unsolved seeds are only counted in the legend.
    ax = plot_solve_histogram(np.array([10, -1]))
    assert not [p for p in ax.patches if p.get_gid() == UNSOLVED_GID]
    assert any("unsolved: 1 of 2" in t.get_text() for t in ax.get_legend().texts)
    with pytest.raises(ValueError, match="beyond max_episodes"):
        plot_solve_histogram(np.array([10, 200]), max_episodes=150)
    with pytest.raises(ValueError, match="shape"):
        plot_solve_histogram(np.zeros((2, 2), np.int32))


# --- save_figure ---------------------------------------------------------------------


def test_save_figure_writes_a_png(real_study, tmp_path):
    ax = plot_learning_curve(real_study, per_seed=True, title="CartPole-v0")
    path = save_figure(ax.figure, tmp_path / "curve.png")
    assert path == tmp_path / "curve.png"
    with Image.open(path) as image:
        assert image.format == "PNG"
        image.load()
        width, height = image.size
    assert (width, height) == (700, 400)
    # Only the PNG: no temporary file is left behind.
    assert os.listdir(tmp_path) == ["curve.png"]


def test_save_figure_accepts_axes_str_paths_and_other_formats(tmp_path):
    ax = plot_solve_histogram(np.array([100, 120, -1]), max_episodes=400)
    save_figure(ax, str(tmp_path / "hist.png"), dpi=50)
    with Image.open(tmp_path / "hist.png") as image:
        assert image.size == (350, 200)
    save_figure(ax.figure, tmp_path / "hist.svg")
    assert (tmp_path / "hist.svg").read_text().lstrip().startswith("<?xml")
    assert sorted(os.listdir(tmp_path)) == ["hist.png", "hist.svg"]


def test_save_figure_replaces_atomically_and_cleans_up_on_failure(tmp_path):
    path = tmp_path / "curve.png"
    path.write_bytes(b"old")
    ax = plot_learning_curve(np.array([[10, 20, 30]]))
    save_figure(ax.figure, path)
    assert path.read_bytes().startswith(b"\x89PNG")

    class Boom(RuntimeError):
        pass

    def fail(*args, **kwargs):
        raise Boom

    ax.figure.savefig = fail
    with pytest.raises(Boom):
        save_figure(ax.figure, path)
    assert path.read_bytes().startswith(b"\x89PNG")  # the old file is intact
    assert os.listdir(tmp_path) == ["curve.png"]

    with pytest.raises(ValueError, match="suffix"):
        save_figure(ax.figure, tmp_path / "curve.jpg")


def test_importing_plots_and_stats_stays_light():
    code = (
        "import sys, qjax, qjax.analysis._plots, qjax.analysis._stats;"
        " print([m for m in ('matplotlib', 'scipy.stats') if m in sys.modules])"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "[]"


# --- plot_step_curves, plot_value_error --------------------------------------------


def test_step_and_value_error_curves_are_the_means_at_the_drawn_points():
    rng = np.random.default_rng(2)
    rewards = rng.normal(size=(4, 9_000))
    top, _ = qjax.analysis.plot_step_curves(rewards)
    line = the_line(top, MEDIAN_GID)
    x = np.asarray(line.get_xdata())  # steps, from 1
    assert len(x) == MAX_POINTS and x[0] == 1 and x[-1] == 9_000
    np.testing.assert_allclose(line.get_ydata(), rewards.mean(axis=0)[x - 1])
    short, _ = qjax.analysis.plot_step_curves(rewards[:, :30])
    np.testing.assert_array_equal(
        the_line(short, MEDIAN_GID).get_xdata(), np.arange(1, 31)
    )

    errors = rng.uniform(size=(3, 6_000))
    ax = qjax.analysis.plot_value_error(errors, initial=0.9)
    (line,) = ax.lines
    x = np.asarray(line.get_xdata())  # episodes, 0 for the initial values
    assert len(x) == MAX_POINTS + 1 and x[0] == 0 and x[1] == 1 and x[-1] == 6_000
    np.testing.assert_allclose(line.get_ydata()[1:], errors.mean(axis=0)[x[1:] - 1])
