"""qjax.runners._sweep: every grid entry reproduces qjax.train on the same keys."""

from __future__ import annotations

import json
from types import SimpleNamespace

import jax
import numpy as np
import pytest

import qjax
from qjax.analysis._stats import summarize
from qjax.runners._sweep import SweepResult, grid_configs, sweep

# Short runs whose lengths vary: a streak of 3 episodes of 30+ steps stops a seed.
BASE = qjax.Config(max_episodes=60, streak_to_end=3, solved_time=30)
KEY = jax.random.key(7)
NUM_SEEDS = 3

train_jit = jax.jit(qjax.train)


def assert_rows_match_train(result: SweepResult, key, num_seeds: int) -> None:
    keys = jax.random.split(key, num_seeds)
    for j, config in enumerate(result.configs):
        for i in range(num_seeds):
            expected = train_jit(keys[i], config)
            for name in ("solved_episode", "num_episodes", "num_steps"):
                assert getattr(result, name)[j, i] == int(getattr(expected, name)), (
                    f"{name}, config {j}, seed {i}"
                )


WIDE = ((-4.8, -1.0, -0.42, -1.5), (4.8, 1.0, 0.42, 1.5))
NARROW = ((-2.4, -0.5, -0.21, -0.5), (2.4, 0.5, 0.21, 0.5))


def test_float_grid_matches_train():
    grid = {
        "discount": [0.9, 1.0],
        "decay_constant": [2.0, 25.0],
        ("obs_low", "obs_high"): [WIDE, NARROW],  # varied together
    }
    result = sweep(KEY, BASE, grid, NUM_SEEDS)
    assert len(result) == 8 and result.num_seeds == NUM_SEEDS
    assert result.solved_episode.shape == (8, NUM_SEEDS)
    # Rows follow the grid's product, the last key fastest.
    assert result.fields == ("discount", "decay_constant", "obs_low", "obs_high")
    assert result.values[:3] == (
        (0.9, 2.0, *WIDE),
        (0.9, 2.0, *NARROW),
        (0.9, 25.0, *WIDE),
    )
    assert [c.discount for c in result.configs] == [0.9] * 4 + [1.0] * 4
    assert result.configs[1].obs_high == NARROW[1]
    assert_rows_match_train(result, KEY, NUM_SEEDS)
    # The runs differ, so the test can tell configs and seeds apart.
    assert len(np.unique(result.num_steps)) > 1


def test_static_loop_and_chunked_calls():
    grid = {
        "buckets": [(1, 1, 6, 3), (1, 1, 3, 2)],
        "min_learning_rate": [0.05, 0.5],
    }
    # 3 pairs per call: each static group of 2 configs x 2 seeds splits in two.
    result = sweep(KEY, BASE, grid, 2, max_pairs_per_call=3)
    assert len(result) == 4
    buckets = [c.buckets for c in result.configs]
    assert buckets == [(1, 1, 6, 3), (1, 1, 6, 3), (1, 1, 3, 2), (1, 1, 3, 2)]
    assert_rows_match_train(result, KEY, 2)


def test_statistics_and_ranking():
    configs = tuple(BASE.replace(max_episodes=100 + 100 * j) for j in range(3))
    solved = np.array([[10, 20, 30, 40], [5, -1, -1, 7], [-1, -1, -1, -1]])
    result = SweepResult(
        fields=("max_episodes",),
        values=((100,), (200,), (300,)),
        configs=configs,
        solved_episode=solved,
        num_episodes=np.full((3, 4), 50),
        num_steps=np.full((3, 4), 900),
    )
    np.testing.assert_allclose(result.success_rate, [1.0, 0.5, 0.0])
    # Median over solved seeds; IQM over all, unsolved counted as max_episodes.
    np.testing.assert_allclose(result.median_episodes_before_solve[:2], [25.0, 6.0])
    assert np.isnan(result.median_episodes_before_solve[2])
    np.testing.assert_allclose(
        result.iqm_episodes_before_solve, [25.0, (7 + 200) / 2, 300.0]
    )
    np.testing.assert_allclose(result.median_num_episodes, [50.0] * 3)
    # The same numbers as the seed-study summary of each row.
    for j, config in enumerate(configs):
        row = SimpleNamespace(
            solved_episode=solved[j],
            num_episodes=result.num_episodes[j],
            num_steps=result.num_steps[j],
        )
        summary = summarize(row, max_episodes=config.max_episodes)
        record = result.record(j)
        for name in (
            "success_rate",
            "median_episodes_before_solve",
            "iqm_episodes_before_solve",
            "median_num_episodes",
        ):
            assert record[name] == pytest.approx(summary[name]), (name, j)

    assert list(result.order()) == [0, 1, 2]
    assert list(result.order("median_episodes_before_solve")) == [1, 0, 2]
    assert list(result.order("success_rate")) == [0, 1, 2]
    assert list(result.order(min_success_rate=0.6)) == [0]
    assert result.best("median_episodes_before_solve")["index"] == 1
    assert result.best(min_success_rate=0.9)["index"] == 0
    with pytest.raises(ValueError, match="min_success_rate"):
        result.best(min_success_rate=1.5)
    with pytest.raises(ValueError, match="by='speed'"):
        result.order("speed")

    records = result.to_records()
    assert records[2]["median_episodes_before_solve"] is None
    assert records[1]["max_episodes"] == 200 and records[1]["success_rate"] == 0.5
    json.dumps(records)  # plain values only
    assert [r["index"] for r in result.top(2, "median_episodes_before_solve")] == [1, 0]
    sorted_ = result.sort("median_episodes_before_solve")
    assert sorted_.values == ((200,), (100,), (300,))
    assert "median_episodes_before_solve" in result.format(2)


@pytest.mark.parametrize(
    ("grid", "match"),
    [
        ({"learning_rate": [0.1]}, "'learning_rate' is not a Config field"),
        ({"bucket_edges": [None]}, "'bucket_edges' is derived"),
        ({"bootstrap": "textbook"}, "must be a list or tuple"),
        ({"discount": []}, r"grid\['discount'\] is empty"),
        ({"discount": [0.9, 1.5]}, r"Config.discount=1.5"),
        ({"buckets": [(1, 1, 6)]}, r"Config.buckets=\(1, 1, 6\)"),
        ({"bootstrap": ["article", "sarsa"]}, "Config.bootstrap='sarsa'"),
        ({("obs_low", "obs_high"): [WIDE[0]]}, "must be a tuple of 2"),
        ({"discount": [0.9], ("discount", "decay_constant"): [(1, 2)]}, "twice"),
        ({"min_explore_rate": [0.5], "max_explore_rate": [0.2]}, "must not exceed"),
    ],
)
def test_bad_grids_raise(grid, match):
    with pytest.raises(ValueError, match=match):
        grid_configs(BASE, grid)
    with pytest.raises(ValueError, match=match):
        sweep(KEY, BASE, grid, 2)


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="num_seeds=0"):
        sweep(KEY, BASE, {"discount": [0.9]}, 0)
    with pytest.raises(ValueError, match="max_pairs_per_call=0"):
        sweep(KEY, BASE, {"discount": [0.9]}, 2, max_pairs_per_call=0)
    with pytest.raises(ValueError, match="grid must be a dict"):
        sweep(KEY, BASE, [("discount", [0.9])], 2)
    with pytest.raises(TypeError, match="qjax.Config"):
        sweep(KEY, {"discount": 0.9}, {"discount": [0.9]}, 2)


def test_empty_grid_is_the_base_config():
    fields, values, configs = grid_configs(BASE, {})
    assert fields == () and values == [()] and configs == [BASE]


# --- the tuned presets that the sweeps found (notebooks/03_sweep.ipynb) -----------


@pytest.mark.parametrize("name", ["cartpole-v0-tuned", "cartpole-v1-tuned"])
def test_tuned_presets_are_registered(name):
    config = qjax.preset(name)
    assert name in qjax.preset_names()
    assert config.env_id == ("CartPole-v1" if "v1" in name else "CartPole-v0")
    assert config.horizon == config.env.max_steps
    assert config.solved_time == config.horizon - 1
    assert config.max_episodes <= 1000


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "max_median", "min_success"),
    [("cartpole-v0-tuned", 40, 0.99), ("cartpole-v1-tuned", None, 0.95)],
)
def test_tuned_presets_reach_their_targets(name, max_median, min_success):
    """The verification recorded in the presets' comments: 100 seeds, key 2024."""
    config = qjax.preset(name)
    result = qjax.study(jax.random.key(2024), config, 100, summary_only=True)
    summary = summarize(result, max_episodes=config.max_episodes)
    assert summary["success_rate"] >= min_success
    if max_median is not None:
        assert summary["median_episodes_before_solve"] <= max_median


def test_an_algorithms_hyperparameter_is_a_grid_key_swept_in_one_program():
    """A sarsa_lambda base sweeps its lambda by name, like the discount: the
    grid points share one static group (one compiled call)."""
    from qjax._config import static_values

    base = qjax.Config(algorithm=qjax.algorithms.sarsa_lambda(), max_episodes=5)
    fields, values, configs = grid_configs(
        base, {"trace_decay": [0.5, 0.9], "discount": [0.9, 0.99]}
    )
    assert fields == ("trace_decay", "discount")
    lambdas = [float(c.algorithm.hyperparameters["trace_decay"]) for c in configs]
    assert lambdas == [0.5, 0.5, 0.9, 0.9]
    assert len({static_values(c) for c in configs}) == 1
    stacked = qjax.stack_configs(configs)
    np.testing.assert_array_equal(
        stacked.algorithm.hyperparameters["trace_decay"], np.float32(lambdas)
    )
    with pytest.raises(ValueError, match="trace_decay=1.5 must be in"):
        grid_configs(base, {"trace_decay": [1.5]})
    # A Q-learning base has no lambda: the key is refused, naming what is allowed.
    with pytest.raises(ValueError, match="nor a hyperparameter of q_learning"):
        grid_configs(qjax.Config(), {"trace_decay": [0.5]})
