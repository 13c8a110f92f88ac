"""qjax.study and qjax.Study: every seed reproduces qjax.train, however scheduled."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from agreement import assert_same

import qjax

# Small, and seeds stop at very different episodes (after their first 200-step
# episode, or at 150), so the study's compaction of stopped seeds is exercised.
SMALL = qjax.Config(max_episodes=150, streak_to_end=0)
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
    assert_same(a, b, "results")


@pytest.fixture(scope="module")
def small_study():
    key = jax.random.key(1)
    return key, qjax.study(key, SMALL, 40)


def test_study_seeds_equal_train(small_study):
    key, result = small_study
    assert result.episode_length.shape == (40, SMALL.max_episodes)
    assert result.q_table.shape == (40, 1, 1, 6, 3, 2)
    assert_matches_train(result, key, SMALL, 40)
    # Different seeds really differ, and stop at different times.
    assert len({tuple(row) for row in np.asarray(result.episode_length)}) == 40
    assert len(set(np.asarray(result.num_episodes).tolist())) > 10


def test_padded_blocks_equal_train():
    """A seed count that leaves padding in the last block changes nothing."""
    key = jax.random.key(3)
    runner = qjax.Study(key, SMALL, 13, block_seeds=4)
    assert runner.padded == 16
    assert_matches_train(runner.run(), key, SMALL, 13)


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
    result = _np(qjax.study(key, SMALL, 40, progress=reports.append))
    assert len(reports) >= 2
    stopped = [r.seeds_stopped for r in reports]
    steps = [r.steps_done for r in reports]
    episodes = [r.episodes_done for r in reports]
    assert stopped == sorted(stopped) and stopped[-1] == 40
    assert steps == sorted(steps) and episodes == sorted(episodes)
    assert steps[-1] == int(result.num_steps.sum())
    assert episodes[-1] == int(result.num_episodes.sum())
    for report in reports:
        assert report.num_seeds == 40
        assert 0 <= report.seeds_stopped <= 40
        assert 0.0 <= report.wasted_fraction < 1.0
        assert report.elapsed > 0 and report.steps_per_second > 0
    assert reports[-1].elapsed == max(r.elapsed for r in reports)


def _interrupted_then_resumed(key, config, num_seeds, path, advances=1):
    first = qjax.Study(key, config, num_seeds)
    for _ in range(advances):  # short calls: interrupted part-way
        first.advance(num_chunks=1)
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


def test_checkpoint_round_trip(small_study, tmp_path):
    key, uninterrupted = small_study
    resumed = _interrupted_then_resumed(key, SMALL, 40, tmp_path / "study.npz")
    assert_results_equal(resumed, uninterrupted)


def test_resuming_a_checkpoint_does_not_recompile(small_study):
    """A resumed study reuses the compiled device call of the same shapes.

    ``Study.state_arrays`` goes through NumPy, which drops JAX's weak types;
    the loaded loop state must still match what the device call was compiled
    for (gymnax's ``env_state.time`` starts weakly typed), or every resume
    pays a full compile.
    """
    key, _ = small_study
    # Summary-only: no other test resumes such a study, so nothing compiled
    # the resumed shapes and types before (and the fresh ones share the
    # compile of test_summary_only_gives_the_same_scalars).
    first = qjax.Study(key, SMALL, 40, summary_only=True)
    first.advance()
    second = qjax.Study(key, SMALL, 40, summary_only=True)
    second.load_state_arrays(first.state_arrays())
    compiles: list[float] = []

    def listen(event: str, duration: float, **_) -> None:
        if event == "/jax/core/compile/backend_compile_duration":
            compiles.append(duration)

    first.advance()  # warm: the continuing study compiles nothing
    jax.monitoring.register_event_duration_secs_listener(listen)
    try:
        second.advance()
    finally:
        jax.monitoring.unregister_event_duration_listener(listen)
    assert compiles == [], f"resuming compiled {len(compiles)} time(s)"


def test_mismatched_checkpoints_raise():
    key = jax.random.key(6)
    source = qjax.Study(key, SMALL, 40)
    source.advance()
    arrays = source.state_arrays()
    with pytest.raises(ValueError, match="episode_length"):
        qjax.Study(key, DEFAULT, 40).load_state_arrays(arrays)  # other max_episodes
    with pytest.raises(ValueError, match="shape"):
        qjax.Study(key, SMALL, 13, block_seeds=4).load_state_arrays(arrays)
    missing = {k: v for k, v in arrays.items() if "algorithm_state" not in k}
    with pytest.raises(ValueError, match="algorithm_state"):
        qjax.Study(key, SMALL, 40).load_state_arrays(missing)
    # A summary-only checkpoint lacks the per-episode arrays of a full study.
    summary = qjax.Study(key, SMALL, 40, summary_only=True).state_arrays()
    with pytest.raises(ValueError, match="episode_length"):
        qjax.Study(key, SMALL, 40).load_state_arrays(summary)


@pytest.mark.parametrize("num_seeds", [0, -1, 2.5, "4"])
def test_bad_num_seeds_raise(num_seeds):
    with pytest.raises(ValueError, match="num_seeds"):
        qjax.study(jax.random.key(0), SMALL, num_seeds)
    with pytest.raises(ValueError, match="num_seeds"):
        qjax.Study(jax.random.key(0), SMALL, num_seeds)


@pytest.mark.parametrize("num_seeds", [jnp.int32(2), np.int64(2)])
def test_numpy_and_jax_integer_num_seeds_are_accepted(num_seeds):
    study = qjax.Study(jax.random.key(0), SMALL, num_seeds)
    assert study.num_seeds == 2 and type(study.num_seeds) is int


@pytest.mark.parametrize("num_seeds", [True, jnp.float32(2.0), jnp.ones(2, jnp.int32)])
def test_bool_float_and_array_num_seeds_are_refused(num_seeds):
    with pytest.raises(ValueError, match="num_seeds=.* must be an integer >= 1"):
        qjax.Study(jax.random.key(0), SMALL, num_seeds)


def test_non_config_raises_type_error():
    with pytest.raises(TypeError, match="qjax.Config"):
        qjax.study(jax.random.key(0), {"discount": 0.9}, 4)


# --- four CPU devices, in a fresh process ------------------------------------------

_FOUR_DEVICES = textwrap.dedent(
    """
    import json
    {setup}
    import jax, numpy as np, qjax

    config = qjax.Config(max_episodes=150, streak_to_end=0)
    runner = qjax.Study(jax.random.key(7), config, 10)
    result = jax.tree.map(lambda x: np.asarray(x).tolist(), runner.run())
    print(json.dumps({{
        "device_count": jax.device_count(),
        "study_devices": runner.num_devices,
        "sharded_over": len(runner.states.running.num_steps.sharding.device_set),
        "result": result._asdict(),
    }}))
    """
)


def _study_on_four_devices(how: str) -> None:
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    env.pop("XLA_FLAGS", None)
    if how == "xla_flags":
        env["XLA_FLAGS"] = "--xla_force_host_platform_device_count=4"
        setup = ""
    else:
        setup = "import qjax; assert qjax.use_cpu_cores(4) == 4"
    done = subprocess.run(
        [sys.executable, "-c", _FOUR_DEVICES.format(setup=setup)],
        env=env,
        capture_output=True,
        text=True,
        timeout=1800,  # a guard against a hang (generous: the machine may be loaded)
        check=False,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["device_count"] == 4
    assert report["study_devices"] == 4
    assert report["sharded_over"] == 4
    # 10 seeds over 4 devices: padding on every device; still seed i is
    # train(keys[i]) as this (single-device) process computes it.
    fields = {k: np.asarray(v) for k, v in report["result"].items()}
    fields["q_table"] = fields["q_table"].astype(np.float32)
    result = qjax.TrainResult(**fields)
    assert_matches_train(result, jax.random.key(7), SMALL, 10)


def test_study_on_four_cpu_devices():
    _study_on_four_devices("xla_flags")


@pytest.mark.slow
def test_study_on_four_cpu_devices_via_use_cpu_cores():
    _study_on_four_devices("use_cpu_cores")


# --- sizes up front ------------------------------------------------------------------


def test_study_refuses_what_memory_cannot_hold(monkeypatch):
    config = qjax.Config(max_episodes=10_000)
    sizes = qjax.training.training_sizes(config, 10)
    assert sizes.episode_records == 3 * 4 * 10_000 * 10
    assert sizes.loop_state == 10 * qjax.training._sizes.seed_state_bytes(config)
    # The limit is the sum of the parts; make it smaller than these sizes.
    monkeypatch.setenv("QJAX_MEMORY_LIMIT", str(sizes.total - 1))
    with pytest.raises(
        ValueError, match=r"Config\.max_episodes=10000 needs about .* on 10 seeds"
    ):
        qjax.study(jax.random.key(0), config, 10)
    # Summary-only drops the records: it fits.
    qjax.training.check_training_size(config, 10, summary_only=True)
    small = qjax.Config(max_episodes=5)
    monkeypatch.setenv("QJAX_MEMORY_LIMIT", "100000")
    with pytest.raises(ValueError, match=r"num_seeds=1000 needs about .*fewer seeds"):
        qjax.Study(jax.random.key(0), small, 1000)
