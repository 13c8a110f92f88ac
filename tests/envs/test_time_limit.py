"""``Config.time_limit`` and ``EnvAdapter.with_time_limit``: another time limit,
or none, for a registered task (Sutton & Barto lift Mountain Car's 200 steps)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import qjax
from qjax.envs import AdapterError, env_adapter
from qjax.exact import value_iteration

# A coarse, short MountainCar: episodes of a zero table that explores 10% of
# the time never reach the flag within 400 steps from the valley.
SMALL_CAR = dict(env_id="MountainCar-v0", buckets=(4, 4), max_episodes=3)


def _truncations(adapter, steps: int) -> np.ndarray:
    """The ``truncated`` flag of each of ``steps`` steps of action 1 (no push)."""
    _, start = adapter.reset(jax.random.key(0))

    def one(state, key):
        _, state, _, terminated, truncated = adapter.step(key, state, jnp.int32(1), 3)
        return state, (terminated, truncated)

    keys = jax.random.split(jax.random.key(1), steps)
    _, (terminated, truncated) = jax.lax.scan(one, start, keys)
    assert not np.any(terminated)  # no push: the car never leaves the valley
    return np.asarray(truncated)


def test_with_time_limit_truncates_at_the_new_limit_or_never():
    car = env_adapter("MountainCar-v0")
    assert np.flatnonzero(_truncations(car, 260))[0] == 199  # step 200
    fifty = car.with_time_limit(50)
    assert fifty.time_limit == 50 and fifty.retimed_from is car
    np.testing.assert_array_equal(
        np.flatnonzero(_truncations(fifty, 60)), range(49, 60)
    )
    lifted = car.with_time_limit(None)
    assert lifted.time_limit is None and not np.any(_truncations(lifted, 260))
    # One adapter per limit, and the task itself for its own: configs of one
    # limit share their programs.
    assert car.with_time_limit(50) is fifty and fifty.with_time_limit(None) is lifted
    assert car.with_time_limit(200) is car and fifty.with_time_limit(200) is car
    for bad in (0, -3, 2.5, "200", True):
        with pytest.raises(AdapterError, match=r"time_limit=.* must be an integer"):
            car.with_time_limit(bad)


def test_config_time_limit_defaults_to_the_tasks_own():
    article = qjax.Config()
    assert article.time_limit == 200 and article.env is env_adapter("CartPole-v0")
    car = qjax.Config(env_id="MountainCar-v0")
    assert (car.time_limit, car.max_time_steps) == (200, 200)
    assert car.env is env_adapter("MountainCar-v0")
    assert qjax.Config(env_id="MountainCar-v0", time_limit=200).env is car.env
    # MountainCar's default max_time_steps restates its limit: it follows the
    # new one; the article's own 250 steps stay the article's.
    fifty = qjax.Config(env_id="MountainCar-v0", time_limit=50)
    assert (fifty.max_time_steps, fifty.horizon) == (None, 50)
    assert qjax.Config(time_limit=500).horizon == 250
    with pytest.raises(
        ValueError,
        match=r"^Config\.max_time_steps=None: MountainCar-v0 has no time limit"
        r" \(time_limit=None lifts it\), so an episode could run forever",
    ):
        qjax.Config(env_id="MountainCar-v0", time_limit=None)
    with pytest.raises(
        ValueError,
        match=r"^Config\.time_limit=0 must be an integer in \[1, 2,147,483,647\],"
        r" or None \(no time limit\); the task's own is 200$",
    ):
        qjax.Config(env_id="MountainCar-v0", time_limit=0)
    # A new task takes its own limit again.
    assert fifty.replace(env_id="Acrobot-v1").time_limit == 500


def test_mountain_car_with_its_limit_lifted_or_shortened():
    lifted = qjax.Config(**SMALL_CAR, time_limit=None, max_time_steps=400)
    result = jax.jit(qjax.train)(jax.random.key(0), lifted)
    assert lifted.horizon == 400
    np.testing.assert_array_equal(result.episode_length, 400)  # past 200
    short = qjax.Config(**SMALL_CAR, time_limit=50)
    result = jax.jit(qjax.train)(jax.random.key(0), short)
    np.testing.assert_array_equal(result.episode_length, 50)


@pytest.mark.parametrize("limit", [10, 20])
def test_frozen_lakes_optimum_follows_the_time_limit(limit):
    """The exact optimum is the best probability of reaching the goal within
    the task's limit: backward induction over ``limit`` steps of the model."""
    config = qjax.Config(env_id="FrozenLake-v1", time_limit=limit)
    assert config.horizon == limit
    model = qjax.mdp("FrozenLake-v1")
    p, r = np.asarray(model.transitions), np.asarray(model.rewards)
    terminal = np.asarray(model.terminal)
    v = np.zeros(model.num_states)
    for _ in range(limit):  # v_k: the best expected reward within k steps
        q = np.einsum("san,san->sa", p, r + np.where(terminal, 0.0, v)[None, None])
        v = np.where(terminal, 0.0, q.max(axis=1))
    want = float(np.asarray(model.initial) @ v)
    got = qjax.optimum(config.env)
    assert got.horizon == limit
    np.testing.assert_allclose(got.value, want, rtol=1e-6)
    assert got.value < qjax.optimum("FrozenLake-v1").value  # 100 steps do better
    solution = value_iteration(model, 1.0, limit)
    np.testing.assert_allclose(float(model.start_value(solution.v)), want, rtol=1e-6)
    # A table's greedy value is measured within the same limit.
    table = np.zeros(config.table_shape, np.float32)
    own = qjax.Config(env_id="FrozenLake-v1")
    np.testing.assert_allclose(
        qjax.greedy_value(table, config),
        qjax.greedy_value(table, own, horizon=limit),
    )
