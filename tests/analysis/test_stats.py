"""Seed-study statistics: hand-computed cases, brute-force peers, a real study."""

from __future__ import annotations

import itertools
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import qjax
from qjax.analysis._stats import (
    bootstrap_ci,
    episodes_before_solve,
    iqm,
    probability_of_improvement,
    probability_of_improvement_ci,
    success_rate,
    summarize,
)


def numpy_iqm(values) -> float:
    """The interquartile mean written plainly: sort, cut floor(n/4) per end."""
    values = np.sort(np.asarray(values, np.float64))
    cut = len(values) // 4
    return float(values[cut : len(values) - cut].mean())


def brute_force_improvement(x, y, lower_is_better=True) -> float:
    """P(X better than Y) + 0.5 P(tie), counted over all pairs."""
    score = 0.0
    for a, b in itertools.product(x, y):
        better = a < b if lower_is_better else a > b
        score += 1.0 if better else 0.5 if a == b else 0.0
    return score / (len(x) * len(y))


def fake_result(solved, num_episodes, num_steps, max_episodes=None):
    """A batched TrainResult of NumPy arrays (per-episode fields optional)."""
    solved = np.asarray(solved, np.int32)
    lengths = None
    if max_episodes is not None:
        lengths = np.zeros((len(solved), max_episodes), np.int32)
    return qjax.TrainResult(
        q_table=np.zeros((len(solved), 1, 2), np.float32),
        episode_length=lengths,
        episode_return=None,
        explore_rate=None,
        learning_rate=None,
        streak=None,
        num_episodes=np.asarray(num_episodes, np.int32),
        num_steps=np.asarray(num_steps, np.int32),
        solved_episode=solved,
    )


# --- episodes_before_solve, success_rate ----------------------------------------------


def test_episodes_before_solve_default_marks_unsolved_nan():
    out = episodes_before_solve(np.array([120, -1, 0]))
    assert out.dtype == np.float64
    np.testing.assert_array_equal(out[[0, 2]], [120.0, 0.0])
    assert np.isnan(out[1])


def test_episodes_before_solve_unsolved_value_and_result_input():
    result = fake_result([5, -1, -1, 7], [110, 200, 200, 120], [1, 2, 3, 4])
    np.testing.assert_array_equal(
        episodes_before_solve(result, unsolved=200), [5.0, 200.0, 200.0, 7.0]
    )
    # JAX arrays and a single seed's scalar work too.
    np.testing.assert_array_equal(
        episodes_before_solve(jnp.array([3, -1]), unsolved=9), [3.0, 9.0]
    )
    np.testing.assert_array_equal(episodes_before_solve(jnp.int32(4)), [4.0])


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        (np.zeros((2, 3), np.int32), "shape"),
        (np.array([], np.int32), "empty"),
        (np.array([3, -2]), ">= -1"),
        (np.array([1.5]), "whole numbers"),
        (np.array(["a"]), "integer"),
    ],
)
def test_episodes_before_solve_rejects_bad_input(bad, match):
    with pytest.raises(ValueError, match=match):
        episodes_before_solve(bad)


def test_success_rate():
    assert success_rate(np.array([120, -1, 80, 95])) == 0.75
    assert success_rate(np.array([-1, -1])) == 0.0
    result = fake_result([0, 3], [100, 110], [5, 6])
    assert success_rate(result) == 1.0
    assert isinstance(success_rate(result), float)


# --- iqm ------------------------------------------------------------------------------


def test_iqm_hand_cases():
    assert iqm(np.arange(1, 9)) == 4.5  # mean of 3, 4, 5, 6
    assert iqm([1, 2, 3, 100]) == 2.5  # cut 1 per end: mean of 2, 3
    assert iqm([1.0, 2.0, 9.0]) == 4.0  # n < 4: nothing cut
    assert iqm([7]) == 7.0
    assert iqm(jnp.arange(1, 9)) == 4.5


@pytest.mark.parametrize("n", [4, 5, 7, 10, 33, 100, 1001])
def test_iqm_matches_plain_numpy(n):
    values = np.random.default_rng(n).exponential(100.0, size=n)
    assert iqm(values) == pytest.approx(numpy_iqm(values), rel=1e-12)


@pytest.mark.parametrize(
    ("bad", "match"),
    [([], "non-empty"), ([[1.0, 2.0]], "1-D"), ([1.0, np.nan], "NaN")],
)
def test_iqm_rejects_bad_input(bad, match):
    with pytest.raises(ValueError, match=match):
        iqm(bad)


# --- bootstrap_ci ---------------------------------------------------------------------


def test_bootstrap_ci_contains_estimate_and_is_deterministic():
    values = np.random.default_rng(0).normal(300.0, 50.0, size=200)
    low, high = bootstrap_ci(values)
    assert isinstance(low, float) and isinstance(high, float)
    assert low < iqm(values) < high
    assert bootstrap_ci(values, seed=0) == (low, high)
    assert bootstrap_ci(values, seed=1) != (low, high)


def test_bootstrap_ci_shrinks_with_more_data():
    rng = np.random.default_rng(1)
    widths = []
    for n in (100, 1000, 10000):
        low, high = bootstrap_ci(rng.normal(300.0, 50.0, size=n))
        widths.append(high - low)
    assert widths[0] > widths[1] > widths[2]
    # The width of a mean-like estimate falls as 1 / sqrt(n).
    assert widths[0] / widths[2] == pytest.approx(10.0, rel=0.3)


def test_bootstrap_ci_confidence_widens_interval():
    values = np.random.default_rng(2).normal(size=100)
    narrow = bootstrap_ci(values, confidence=0.5)
    wide = bootstrap_ci(values, confidence=0.99)
    assert wide[0] < narrow[0] < narrow[1] < wide[1]


def test_bootstrap_ci_matches_a_hand_written_percentile_bootstrap():
    """Same statistic, independent resampler: the intervals agree closely."""
    values = np.random.default_rng(3).exponential(100.0, size=60)
    rng = np.random.default_rng(123)
    stats = [
        numpy_iqm(values[rng.integers(0, values.size, values.size)])
        for _ in range(4000)
    ]
    expected = np.percentile(stats, [2.5, 97.5])
    low, high = bootstrap_ci(values, num_resamples=4000)
    width = expected[1] - expected[0]
    assert abs(low - expected[0]) < 0.1 * width
    assert abs(high - expected[1]) < 0.1 * width


@pytest.mark.parametrize("statistic", [np.mean, np.median, np.std])
def test_bootstrap_ci_other_statistics(statistic):
    values = np.random.default_rng(4).normal(10.0, 1.0, size=300)
    low, high = bootstrap_ci(values, statistic)
    assert low < statistic(values) < high


def test_bootstrap_ci_constant_values():
    assert bootstrap_ci(np.full(10, 150.0)) == (150.0, 150.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"values": [1.0]}, "at least 2"),
        ({"values": []}, "at least 2"),
        ({"values": np.ones((3, 3))}, "1-D"),
        ({"values": [1.0, np.nan, 2.0]}, "NaN"),
        ({"confidence": 1.0}, "confidence"),
        ({"confidence": 0.0}, "confidence"),
        ({"confidence": 95}, "confidence"),
        ({"num_resamples": 0}, "num_resamples"),
        ({"num_resamples": 10.5}, "num_resamples"),
        ({"seed": -1}, "seed"),
    ],
)
def test_bootstrap_ci_rejects_bad_arguments(kwargs, match):
    kwargs = {"values": [1.0, 2.0, 3.0], **kwargs}
    with pytest.raises(ValueError, match=match):
        bootstrap_ci(**kwargs)


# --- probability_of_improvement -------------------------------------------------------


def test_probability_of_improvement_hand_cases():
    # Every x below every y: X always better when lower is better.
    assert probability_of_improvement([1, 2, 3], [4, 5]) == 1.0
    assert probability_of_improvement([1, 2, 3], [4, 5], lower_is_better=False) == 0.0
    # Identical samples: 0.5 (all pairs either tie or cancel).
    same = [100, 120, 120, 300]
    assert probability_of_improvement(same, same) == 0.5
    assert probability_of_improvement([7, 7], [7, 7, 7]) == 0.5
    # By hand: pairs (100,150) win, (100,160) win, (150,150) tie, (150,160) win.
    assert probability_of_improvement([100, 150], [150, 160]) == 3.5 / 4
    # x = [1, 3], y = [2, 3, 4] higher-is-better: 3>2 win, 3=3 tie, rest lose.
    assert probability_of_improvement([1, 3], [2, 3, 4], lower_is_better=False) == (
        1.5 / 6
    )


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("lower_is_better", [True, False])
def test_probability_of_improvement_matches_brute_force(seed, lower_is_better):
    rng = np.random.default_rng(seed)
    # Small integers: plenty of ties.
    x = rng.integers(0, 10, size=rng.integers(1, 30))
    y = rng.integers(0, 10, size=rng.integers(1, 30))
    assert probability_of_improvement(
        x, y, lower_is_better=lower_is_better
    ) == pytest.approx(brute_force_improvement(x, y, lower_is_better), abs=1e-12)


def test_probability_of_improvement_symmetry():
    rng = np.random.default_rng(7)
    x, y = rng.integers(0, 5, size=13), rng.integers(0, 5, size=9)
    p = probability_of_improvement(x, y)
    assert probability_of_improvement(y, x) == pytest.approx(1.0 - p)
    assert probability_of_improvement(x, y, lower_is_better=False) == pytest.approx(
        1.0 - p
    )


def test_probability_of_improvement_rejects_bad_input():
    with pytest.raises(ValueError, match="x must hold non-empty"):
        probability_of_improvement([], [1.0])
    with pytest.raises(ValueError, match="y must be 1-D"):
        probability_of_improvement([1.0], [[1.0]])
    with pytest.raises(ValueError, match="NaN"):
        probability_of_improvement([1.0], [np.nan])


def test_probability_of_improvement_ci():
    rng = np.random.default_rng(8)
    x = rng.normal(250.0, 40.0, size=50)
    y = rng.normal(280.0, 40.0, size=40)
    p = probability_of_improvement(x, y)
    low, high = probability_of_improvement_ci(x, y)
    assert 0.0 <= low < p < high <= 1.0
    assert probability_of_improvement_ci(x, y) == (low, high)
    # Swapping the direction mirrors the interval.
    flipped = probability_of_improvement_ci(x, y, lower_is_better=False)
    assert flipped[0] == pytest.approx(1.0 - high)
    assert flipped[1] == pytest.approx(1.0 - low)
    # Separated samples: every resample has X better.
    assert probability_of_improvement_ci([1.0, 2.0, 3.0], [5.0, 6.0]) == (1.0, 1.0)


def test_probability_of_improvement_ci_resamples_each_sample_independently():
    """Against a hand-written two-sample percentile bootstrap."""
    rng = np.random.default_rng(9)
    x, y = rng.integers(100, 300, size=25), rng.integers(120, 320, size=35)
    draws = np.random.default_rng(0)
    stats = [
        brute_force_improvement(
            x[draws.integers(0, x.size, x.size)], y[draws.integers(0, y.size, y.size)]
        )
        for _ in range(2000)
    ]
    expected = np.percentile(stats, [2.5, 97.5])
    low, high = probability_of_improvement_ci(x, y)
    assert low == pytest.approx(expected[0], abs=0.03)
    assert high == pytest.approx(expected[1], abs=0.03)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"x": [1.0]}, "x must hold at least 2"),
        ({"y": [1.0]}, "y must hold at least 2"),
        ({"confidence": 1.5}, "confidence"),
        ({"num_resamples": 0}, "num_resamples"),
    ],
)
def test_probability_of_improvement_ci_rejects_bad_arguments(kwargs, match):
    kwargs = {"x": [1.0, 2.0], "y": [3.0, 4.0], **kwargs}
    with pytest.raises(ValueError, match=match):
        probability_of_improvement_ci(**kwargs)


# --- summarize ------------------------------------------------------------------------


SUMMARY_KEYS = {
    "num_seeds",
    "seeds_solved",
    "success_rate",
    "max_episodes",
    "median_episodes_before_solve",
    "iqm_episodes_before_solve",
    "iqm_ci95",
    "median_num_episodes",
    "total_steps",
}


def check_summary(summary, result, max_episodes):
    """Every number of a summary, recomputed plainly from the result's arrays."""
    solved = np.asarray(result.solved_episode).astype(np.int64)
    num_episodes = np.asarray(result.num_episodes)
    num_steps = np.asarray(result.num_steps).astype(np.int64)
    pessimistic = np.where(solved >= 0, solved, max_episodes).astype(np.float64)

    assert set(summary) == SUMMARY_KEYS
    assert summary["num_seeds"] == len(solved)
    assert summary["seeds_solved"] == int(np.sum(solved >= 0))
    assert summary["success_rate"] == np.sum(solved >= 0) / len(solved)
    assert summary["max_episodes"] == max_episodes
    if np.any(solved >= 0):
        assert summary["median_episodes_before_solve"] == np.median(solved[solved >= 0])
    else:
        assert summary["median_episodes_before_solve"] is None
    assert summary["iqm_episodes_before_solve"] == pytest.approx(
        numpy_iqm(pessimistic), rel=1e-12
    )
    low, high = summary["iqm_ci95"]
    assert (low, high) == bootstrap_ci(pessimistic)
    assert low <= summary["iqm_episodes_before_solve"] <= high
    assert summary["median_num_episodes"] == np.median(num_episodes)
    assert summary["total_steps"] == num_steps.sum()
    # Plain Python types only: json round-trips them unchanged.
    assert json.loads(json.dumps(summary)) == summary
    for key, value in summary.items():
        assert value is None or type(value) in (int, float, list), key


def test_summarize_synthetic_result():
    result = fake_result(
        solved=[10, -1, 30, 40, -1, 60, 70, 80],
        num_episodes=[120, 200, 140, 150, 200, 170, 180, 190],
        num_steps=[5000, 9000, 6000, 6500, 8800, 7000, 7100, 7900],
        max_episodes=200,
    )
    summary = summarize(result, max_episodes=200)
    check_summary(summary, result, 200)
    # By hand: solved medians of 10 30 40 60 70 80; the pessimistic values
    # sorted are 10 30 40 60 70 80 200 200, whose middle four average 62.5.
    assert summary["median_episodes_before_solve"] == 50.0
    assert summary["iqm_episodes_before_solve"] == 62.5
    assert summary["seeds_solved"] == 6
    assert summary["success_rate"] == 0.75
    assert summary["median_num_episodes"] == 175.0
    assert summary["total_steps"] == 57300


def test_summarize_no_seed_solved_and_one_seed():
    result = fake_result([-1, -1, -1], [50, 50, 50], [10, 20, 30])
    summary = summarize(result, max_episodes=50)
    check_summary(summary, result, 50)
    assert summary["median_episodes_before_solve"] is None
    assert summary["iqm_episodes_before_solve"] == 50.0
    assert summary["iqm_ci95"] == [50.0, 50.0]

    one = summarize(fake_result([5], [110], [3000]), max_episodes=200)
    assert one["iqm_ci95"] is None
    assert one["iqm_episodes_before_solve"] == 5.0
    json.dumps(one)


def test_summarize_does_not_overflow_int32_steps():
    big = np.iinfo(np.int32).max
    result = fake_result([1, 2], [10, 10], [big, big])
    assert summarize(result, max_episodes=10)["total_steps"] == 2 * big


def test_summarize_rejects_mismatches():
    result = fake_result([1, 2], [100, 100], [5, 5], max_episodes=100)
    with pytest.raises(ValueError, match="records 100 episodes"):
        summarize(result, max_episodes=150)
    with pytest.raises(ValueError, match="ran 100 episodes"):
        summarize(fake_result([1, 2], [100, 100], [5, 5]), max_episodes=50)
    with pytest.raises(ValueError, match="max_episodes"):
        summarize(result, max_episodes=0)
    single = fake_result([1], [100], [5])._replace(
        solved_episode=np.int32(1), num_episodes=np.int32(100), num_steps=np.int32(5)
    )
    with pytest.raises(ValueError, match="study over seeds"):
        summarize(single, max_episodes=100)


@pytest.fixture(scope="module")
def short_study():
    """No seed solves within 150 episodes (a window of 100 must fit)."""
    config = qjax.Config(max_episodes=150)
    return config, qjax.study(jax.random.key(0), config, 8)


@pytest.fixture(scope="module")
def long_study():
    """Most seeds solve and stop early within 400 episodes."""
    config = qjax.Config(max_episodes=400)
    return config, qjax.study(jax.random.key(0), config, 8)


@pytest.mark.parametrize("which", ["short_study", "long_study"])
def test_summarize_real_study(which, request):
    config, result = request.getfixturevalue(which)
    summary = summarize(result, max_episodes=config.max_episodes)
    check_summary(summary, result, config.max_episodes)
    # total_steps is also the sum of every recorded episode length.
    assert summary["total_steps"] == int(
        np.asarray(result.episode_length, np.int64).sum()
    )
    if which == "long_study":
        assert summary["seeds_solved"] > 0
        assert summary["median_num_episodes"] < config.max_episodes
