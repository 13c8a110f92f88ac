"""The article's log-decay rate schedule, and optax schedules in qjax.train."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest
from article_reference import rate

import qjax

EPISODES = np.arange(2000)
MAX_EPISODES = 30


@pytest.mark.parametrize(
    ("lo", "hi", "decay_constant"),
    [
        (0.01, 1.0, 25.0),  # the article's exploration rate
        (0.1, 0.5, 25.0),  # the article's learning rate
        (0.0, 1.0, 100.0),
        (0.05, 0.8, 10.0),
        (0.3, 0.9, 1.0),  # starts below its upper clip
        (0.2, 0.2, 25.0),  # a constant
        (0.0, 0.0, 3.0),
    ],
)
def test_log_decay_matches_the_article(lo, hi, decay_constant):
    schedule = qjax.training.log_decay_schedule(lo, hi, decay_constant)
    want = np.array([rate(int(e), lo, hi, decay_constant) for e in EPISODES])

    got = jax.jit(schedule)(jnp.asarray(EPISODES, jnp.int32))
    assert got.shape == EPISODES.shape
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)
    # Python ints one at a time, as a training loop may call it.
    for e in (0, 1, 24, 25, 99, 1999):
        assert float(schedule(e)) == pytest.approx(want[e], abs=1e-6)


def test_log_decay_hand_computed():
    schedule = qjax.training.log_decay_schedule(0.01, 1.0, 25.0)
    # 1 - log10(1 / 25) = 2.40 -> 1; 1 - log10(25 / 25) = 1; 1 - log10(100 / 25)
    # = 0.398; 1 - log10(1000 / 25) = -0.60 -> 0.01.
    np.testing.assert_allclose(
        schedule(jnp.array([0, 24, 99, 999])),
        [1.0, 1.0, 1.0 - np.log10(4.0), 0.01],
        rtol=1e-6,
    )


def test_log_decay_takes_traced_constants():
    @jax.jit
    @functools.partial(jax.vmap, in_axes=(0, None))
    def sweep(decay_constant, episodes):
        return qjax.training.log_decay_schedule(0.01, 1.0, decay_constant)(episodes)

    constants = np.array([5.0, 25.0, 50.0], np.float32)
    got = sweep(constants, jnp.arange(200))
    for row, c in zip(got, constants, strict=True):
        want = [rate(e, 0.01, 1.0, float(c)) for e in range(200)]
        np.testing.assert_allclose(row, want, rtol=0, atol=1e-6)


def test_log_decay_is_an_optax_schedule():
    # In an optax optimizer the schedule is called with the update count:
    # plain SGD on a gradient of 1 steps by -schedule(count).
    schedule = qjax.training.log_decay_schedule(0.01, 1.0, 2.0)
    optimizer = optax.sgd(learning_rate=schedule)
    params = jnp.zeros(())
    state = optimizer.init(params)
    steps = []
    for _ in range(6):
        updates, state = optimizer.update(jnp.ones(()), state, params)
        steps.append(-float(updates))
    want = [rate(e, 0.01, 1.0, 2.0) for e in range(6)]
    np.testing.assert_allclose(steps, want, rtol=1e-6)
    # 1, 1, 1 - log10(1.5), ...: the decay shows within six steps.
    assert want[1] == 1.0 and want[2] < 1.0


# --- schedules in train ----------------------------------------------------------

# Exploring for the first ten episodes, then greedy.
EXPLORE_THEN_GREEDY = optax.piecewise_constant_schedule(1.0, {10: 0.0})
# Exploring for the first ten episodes, then decaying to 0 at episode 20.
EXPLORE_THEN_DECAY = optax.linear_schedule(1.0, 0.0, 10, transition_begin=10)
LEARNING_DECAY = optax.linear_schedule(0.5, 0.1, 20)


@functools.cache
def _train(config: qjax.Config) -> qjax.TrainResult:
    return jax.device_get(jax.jit(qjax.train)(jax.random.key(7), config))


def _schedule_values(schedule, num_episodes: int) -> np.ndarray:
    values = np.array([float(schedule(e)) for e in range(MAX_EPISODES)], np.float32)
    values[num_episodes:] = 0.0
    return values


def test_train_records_the_default_log_decay():
    config = qjax.Config(max_episodes=MAX_EPISODES, decay_constant=5.0)
    result = _train(config)
    assert int(result.num_episodes) == MAX_EPISODES
    explore = [rate(e, 0.01, 1.0, 5.0) for e in range(MAX_EPISODES)]
    learning = [rate(e, 0.1, 0.5, 5.0) for e in range(MAX_EPISODES)]
    np.testing.assert_allclose(result.explore_rate, explore, rtol=0, atol=1e-6)
    np.testing.assert_allclose(result.learning_rate, learning, rtol=0, atol=1e-6)
    # Both actually decay within these episodes.
    assert explore[-1] < 0.3 and learning[-1] < 0.3


def test_train_uses_optax_schedules_and_zero_after_the_last_episode():
    # solved_time 0: every episode extends the streak, so training stops after
    # streak_to_end + 1 = 15 of the 30 episodes.
    config = qjax.Config(
        max_episodes=MAX_EPISODES,
        streak_to_end=14,
        solved_time=0,
        explore_schedule=EXPLORE_THEN_DECAY,
        learning_schedule=LEARNING_DECAY,
    )
    result = _train(config)
    assert int(result.num_episodes) == 15
    np.testing.assert_allclose(
        result.explore_rate, _schedule_values(EXPLORE_THEN_DECAY, 15), atol=1e-6
    )
    np.testing.assert_allclose(
        result.learning_rate, _schedule_values(LEARNING_DECAY, 15), atol=1e-6
    )
    assert result.explore_rate[14] == pytest.approx(0.6, abs=1e-6)
    np.testing.assert_array_equal(result.episode_length[15:], 0)
    assert np.all(result.episode_length[:15] > 0)
    assert np.any(result.q_table != 0)


def test_train_acts_and_learns_by_the_given_schedules():
    # A zero learning rate leaves the Q-table at zero, so once exploration
    # stops the policy is the greedy one of a zero table: always push left,
    # which drops the pole within 8 to 11 steps from any start in +-0.05.
    greedy = qjax.Config(
        max_episodes=MAX_EPISODES,
        explore_schedule=EXPLORE_THEN_GREEDY,
        learning_schedule=optax.constant_schedule(0.0),
    )
    result = _train(greedy)
    assert int(result.num_episodes) == MAX_EPISODES
    np.testing.assert_array_equal(result.q_table, 0.0)
    np.testing.assert_array_equal(result.learning_rate, 0.0)
    np.testing.assert_array_equal(result.explore_rate, [1.0] * 10 + [0.0] * 20)
    assert np.all(
        (result.episode_length[10:] >= 8) & (result.episode_length[10:] <= 11)
    )

    # The same seed with another schedule that also explores fully for the
    # first ten episodes (and learns meanwhile): those ten episodes are the same.
    decaying = qjax.Config(
        max_episodes=MAX_EPISODES,
        streak_to_end=14,
        solved_time=0,
        explore_schedule=EXPLORE_THEN_DECAY,
        learning_schedule=LEARNING_DECAY,
    )
    other = _train(decaying)
    np.testing.assert_array_equal(other.episode_length[:10], result.episode_length[:10])
    np.testing.assert_array_equal(other.episode_return[:10], result.episode_return[:10])
    # Random actions do not keep to 8 to 11 steps: the short episodes after
    # episode 10 are the greedy policy's doing.
    lengths = result.episode_length[:10]
    assert np.any((lengths < 8) | (lengths > 11))
