"""Every algorithm through the one loop: reproducible however batched, and
behaving as the textbook says (maximization bias, legal actions, fresh
randomness per transition)."""

from __future__ import annotations

import jax
import numpy as np
import optax
import pytest
import toy_envs
from agreement import assert_train_vmap_study_agree

import qjax

SHORT = qjax.Config(max_episodes=60, streak_to_end=5)
# The one-step TD algorithms; the others (n-step, traces, planning) have their
# own tests, on smaller tasks (tests/algorithms/test_planning_and_traces.py).
ONE_STEP = ("q_learning", "sarsa", "expected_sarsa", "double_q_learning")
train_jit = jax.jit(qjax.train)


def _register(env_id, env_class):
    if not qjax.envs.is_registered(env_id):
        env = env_class()
        qjax.register_env(env_id, lambda: (env, env.default_params))


@pytest.fixture(scope="module")
def toys():
    _register("test/CoinFlips-v0", toy_envs.CoinFlips)
    _register("test/MaximizationBias-v0", toy_envs.MaximizationBias)
    _register("test/Forbidden-v0", toy_envs.Forbidden)


def _check_tables(result, algorithm: str) -> None:
    assert (result.q_tables is not None) == (algorithm == "double_q_learning")
    if result.q_tables is not None:
        np.testing.assert_allclose(
            result.q_table, result.q_tables.mean(axis=1), rtol=1e-6
        )


@pytest.mark.parametrize("algorithm", ONE_STEP)
def test_train_vmap_study_agree_and_learn_cartpole(algorithm):
    """The article's setup with each algorithm (ties to the first action),
    whole runs on 16 seeds: the same bits however batched, and CartPole
    solved on most seeds. (With Q-learning, ``train`` is the golden tests'
    program, which the shared compile cache then holds once.)"""
    config = qjax.Config(algorithm=algorithm)
    result = assert_train_vmap_study_agree(config, jax.random.key(0), 16, (0, 3))
    _check_tables(result, algorithm)
    solved = np.asarray(result.solved_episode) >= 0
    assert solved.mean() >= 0.75, algorithm


@pytest.mark.parametrize("algorithm", ONE_STEP)
def test_train_vmap_study_agree_with_random_ties(algorithm):
    config = SHORT.replace(algorithm=algorithm, tie_break="random")
    result = assert_train_vmap_study_agree(config, jax.random.key(3), 5, (0, 3))
    _check_tables(result, algorithm)


def test_step_key_is_fresh_every_transition(toys):
    # 100 fair coin flips per episode: Binomial(100, 1/2). A key reused for a
    # whole episode would pay 0 or 100.
    config = qjax.Config(env_id="test/CoinFlips-v0", max_episodes=50)
    result = train_jit(jax.random.key(0), config)
    returns = np.asarray(result.episode_return)
    assert np.all(np.asarray(result.episode_length) == 100)
    assert 30 < returns.min() and returns.max() < 70
    assert abs(returns.mean() - 50) < 3


def test_illegal_actions_are_never_taken(toys):
    config = qjax.Config(
        env_id="test/Forbidden-v0",
        max_episodes=30,
        explore_schedule=optax.constant_schedule(0.5),
    )
    for algorithm in ONE_STEP:
        result = train_jit(jax.random.key(1), config.replace(algorithm=algorithm))
        # Action 0 would pay +100 per step; only action 1 (-1) was ever taken.
        np.testing.assert_array_equal(result.episode_return, -10.0)
        assert float(result.q_table[0, 0]) == 0.0 < -float(result.q_table[0, 1])
        # The greedy policy ranges over legal actions only, though Q[., 0] > Q[., 1].
        returns = qjax.evaluate(jax.random.key(2), result.q_table, config, 3)
        np.testing.assert_array_equal(returns, -10.0)


def test_double_q_removes_maximization_bias(toys):
    """Sutton & Barto, Figure 6.5: with epsilon = 0.1, alpha = 0.1, gamma = 1,
    Q-learning takes "left" in A far more often than the optimal 5% for its
    first hundred episodes; Double Q-learning soon comes close to it."""
    config = qjax.Config(
        env_id="test/MaximizationBias-v0",
        max_episodes=300,
        discount=1.0,
        bootstrap="textbook",
        streak_to_end=None,
        tie_break="random",
        explore_schedule=optax.constant_schedule(0.1),
        learning_schedule=optax.constant_schedule(0.1),
    )
    left = {}
    for algorithm in ("q_learning", "double_q_learning"):
        result = qjax.study(jax.random.key(0), config.replace(algorithm=algorithm), 500)
        # An episode that went left lasts two steps.
        left[algorithm] = (np.asarray(result.episode_length) == 2).mean(axis=0)
    # Measured with 1,000 seeds: 0.90 and 0.24 over episodes 10-49, 0.12 and
    # 0.07 over the last 50 (the optimum, epsilon / 2, is 0.05).
    early = slice(10, 50)
    assert left["q_learning"][early].mean() > 0.7
    assert left["double_q_learning"][early].mean() < 0.4
    assert left["double_q_learning"][-50:].mean() < 0.1
    assert left["q_learning"][-50:].mean() > left["double_q_learning"][-50:].mean()
