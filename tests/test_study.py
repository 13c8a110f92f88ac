"""qjax.study / qjax.Study: every seed reproduces qjax.train, however it is scheduled."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import jax
import numpy as np
import pytest

import qjax

SMALL = qjax.Config(max_episodes=150)
DEFAULT = qjax.Config()
FLOAT_ATOL = 1e-4
# Q-values approach 100, where float32 rounding differs between a vmapped and a
# single-seed compilation by a few parts in 1e6.
Q_RTOL = 1e-5
SCALARS = ("num_episodes", "num_steps", "solved_episode")

train_jit = jax.jit(qjax.train)


def _np(tree):
    return jax.tree.map(np.asarray, jax.device_get(tree))


def assert_matches_train(result: qjax.TrainResult, key, config, num_seeds) -> None:
    """Seed i of ``result`` is ``train(jax.random.split(key, n)[i], config)``."""
    result = _np(result)
    keys = jax.random.split(key, num_seeds)
    assert result.num_episodes.shape == (num_seeds,)
    for i in range(num_seeds):
        expected = _np(train_jit(keys[i], config))
        for name in ("episode_length", "streak", *SCALARS):
            actual = getattr(result, name)
            if actual is None:
                continue
            np.testing.assert_array_equal(
                actual[i], getattr(expected, name), err_msg=f"{name}, seed {i}"
            )
        for name in ("q_table", "episode_return", "explore_rate", "learning_rate"):
            actual = getattr(result, name)
            if actual is None:
                continue
            np.testing.assert_allclose(
                actual[i],
                getattr(expected, name),
                rtol=Q_RTOL if name == "q_table" else 0,
                atol=FLOAT_ATOL,
                err_msg=f"{name}, seed {i}",
            )


def assert_results_equal(a: qjax.TrainResult, b: qjax.TrainResult) -> None:
    for name, x, y in zip(a._fields, _np(a), _np(b), strict=True):
        if x is None or y is None:
            assert x is None and y is None, name
        else:
            np.testing.assert_array_equal(x, y, err_msg=name)


@pytest.fixture(scope="module")
def small_study():
    key = jax.random.key(1)
    return key, qjax.study(key, SMALL, 40)


def test_study_seeds_equal_train(small_study):
    key, result = small_study
    assert result.episode_length.shape == (40, SMALL.max_episodes)
    assert result.q_table.shape == (40, 1, 1, 6, 3, 2)
    assert_matches_train(result, key, SMALL, 40)
    # Different seeds really differ.
    assert len({tuple(row) for row in np.asarray(result.episode_length)}) == 40


def test_study_of_the_default_config_equals_train():
    key = jax.random.key(2)
    result = qjax.study(key, DEFAULT, 12)
    assert_matches_train(result, key, DEFAULT, 12)
    # Seeds stop at different times: the study really schedules them apart.
    assert len(set(np.asarray(result.num_episodes).tolist())) > 3


@pytest.mark.parametrize("num_seeds", [1, 13])
def test_padded_blocks_equal_train(num_seeds):
    """Seed counts that leave padding in the last block change nothing."""
    key = jax.random.key(3)
    runner = qjax.Study(key, SMALL, num_seeds, block_seeds=4)
    assert runner.padded >= num_seeds
    if num_seeds == 13:
        assert runner.padded % 4 == 0 and runner.padded > num_seeds
    assert_matches_train(runner.run(), key, SMALL, num_seeds)


def test_summary_only_gives_the_same_scalars(small_study):
    key, full = small_study
    summary = qjax.study(key, SMALL, 40, summary_only=True)
    for name in ("episode_length", "episode_return", "explore_rate"):
        assert getattr(summary, name) is None, name
    assert summary.learning_rate is None and summary.streak is None
    for name in SCALARS:
        np.testing.assert_array_equal(
            getattr(summary, name), getattr(full, name), err_msg=name
        )
    np.testing.assert_allclose(
        summary.q_table, full.q_table, rtol=Q_RTOL, atol=FLOAT_ATOL
    )


def test_progress_reports():
    key = jax.random.key(4)
    reports: list[qjax.StudyProgress] = []
    result = _np(qjax.study(key, DEFAULT, 24, progress=reports.append))
    assert len(reports) >= 2
    stopped = [r.seeds_stopped for r in reports]
    steps = [r.steps_done for r in reports]
    episodes = [r.episodes_done for r in reports]
    assert stopped == sorted(stopped) and stopped[-1] == 24
    assert steps == sorted(steps) and episodes == sorted(episodes)
    assert steps[-1] == int(result.num_steps.sum())
    assert episodes[-1] == int(result.num_episodes.sum())
    for report in reports:
        assert report.num_seeds == 24
        assert 0 <= report.seeds_stopped <= 24
        assert 0.0 <= report.wasted_fraction < 1.0
        assert report.elapsed > 0 and report.steps_per_second > 0
    assert reports[-1].elapsed == max(r.elapsed for r in reports)


def _interrupted_then_resumed(key, config, num_seeds, path, advances=3):
    first = qjax.Study(key, config, num_seeds)
    for _ in range(advances):
        first.advance()
    assert not first.done
    before = first.progress()
    np.savez(path, **first.state_arrays())
    del first

    second = qjax.Study(key, config, num_seeds)
    with np.load(path) as saved:
        second.load_state_arrays(dict(saved))
    after = second.progress()
    assert after.steps_done == before.steps_done > 0
    assert after.seeds_stopped == before.seeds_stopped
    assert after.episodes_done == before.episodes_done
    return second.run()


def test_checkpoint_round_trip(tmp_path):
    key = jax.random.key(5)
    resumed = _interrupted_then_resumed(key, DEFAULT, 20, tmp_path / "study.npz")
    assert_results_equal(resumed, qjax.study(key, DEFAULT, 20))


def test_mismatched_checkpoints_raise():
    key = jax.random.key(6)
    source = qjax.Study(key, SMALL, 12)
    source.advance()
    arrays = source.state_arrays()
    with pytest.raises(ValueError, match="episode_length"):
        qjax.Study(key, DEFAULT, 12).load_state_arrays(arrays)  # other max_episodes
    with pytest.raises(ValueError, match="shape"):
        qjax.Study(key, SMALL, 13, block_seeds=4).load_state_arrays(arrays)
    missing = {k: v for k, v in arrays.items() if "q_table" not in k}
    with pytest.raises(ValueError, match="q_table"):
        qjax.Study(key, SMALL, 12).load_state_arrays(missing)
    # A summary-only checkpoint lacks the per-episode arrays of a full study.
    summary = qjax.Study(key, SMALL, 12, summary_only=True).state_arrays()
    with pytest.raises(ValueError, match="episode_length"):
        qjax.Study(key, SMALL, 12).load_state_arrays(summary)


@pytest.mark.parametrize("num_seeds", [0, -1, 2.5, "4"])
def test_bad_num_seeds_raise(num_seeds):
    with pytest.raises(ValueError, match="num_seeds"):
        qjax.study(jax.random.key(0), SMALL, num_seeds)
    with pytest.raises(ValueError, match="num_seeds"):
        qjax.Study(jax.random.key(0), SMALL, num_seeds)


def test_non_config_raises_type_error():
    with pytest.raises(TypeError, match="qjax.Config"):
        qjax.study(jax.random.key(0), {"discount": 0.9}, 4)


# --- four CPU devices, in a fresh process ------------------------------------------

_FOUR_DEVICES = textwrap.dedent(
    """
    import json, sys
    {setup}
    import jax, numpy as np, qjax

    config = qjax.Config(max_episodes=150)
    key = jax.random.key(7)
    runner = qjax.Study(key, config, 10)
    result = jax.tree.map(np.asarray, runner.run())
    keys = jax.random.split(key, 10)
    train = jax.jit(qjax.train)
    same_lengths, q_close = [], []
    for i in range(10):
        expected = jax.tree.map(np.asarray, train(keys[i], config))
        same_lengths.append(
            bool(np.array_equal(result.episode_length[i], expected.episode_length))
            and int(result.num_steps[i]) == int(expected.num_steps)
        )
        q_close.append(
            bool(np.allclose(result.q_table[i], expected.q_table, 1e-5, 1e-4))
        )
    print(json.dumps({{
        "device_count": jax.device_count(),
        "study_devices": runner.num_devices,
        "sharded_over": len(runner.states.num_steps.sharding.device_set),
        "same_lengths": same_lengths,
        "q_close": q_close,
        "num_steps": result.num_steps.tolist(),
        "num_episodes": result.num_episodes.tolist(),
    }}))
    """
)


@pytest.mark.parametrize("how", ["xla_flags", "use_cpu_cores"])
def test_study_on_four_cpu_devices(how):
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    env.pop("XLA_FLAGS", None)
    if how == "xla_flags":
        env["XLA_FLAGS"] = "--xla_force_host_platform_device_count=4"
        setup = ""
    else:
        setup = "import qjax; assert qjax.use_cpu_cores(4) == 4"
    script = _FOUR_DEVICES.format(setup=setup)
    done = subprocess.run(
        [sys.executable, "-c", script],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["device_count"] == 4
    assert report["study_devices"] == 4
    assert report["sharded_over"] == 4
    assert report["same_lengths"] == [True] * 10
    assert report["q_close"] == [True] * 10
    # ... and the same numbers as this (single-device) process computes.
    keys = jax.random.split(jax.random.key(7), 10)
    config = qjax.Config(max_episodes=150)
    expected = [int(train_jit(k, config).num_steps) for k in keys]
    assert report["num_steps"] == expected
    assert report["num_episodes"] == [150] * 10
