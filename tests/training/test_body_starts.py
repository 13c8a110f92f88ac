"""Episode starts in the body (``qjax.training._transition.BodyStarts``) give
the pool's results bit for bit.

A task whose reset is cheap (every finite task) computes the next episode's
start at the transition that begins it, instead of preparing a pool of
starts per chunk; both key the start by the episode's index, so only the
speed may differ. Each case runs both ways through ``vmap(train)`` and
compares every field of the result, for the features the two ways handle
apart: the solve rule's window, TD-error logs, Sarsa's next action, a run's
bound in transitions, episodes cut by ``max_time_steps``, a task that restarts
by itself, and summary-only studies.
"""

from __future__ import annotations

import jax
import numpy as np
import pytest

import qjax
from qjax.runners import _export
from qjax.training import _transition

CASES = {
    # The solve rule (threshold 0.70) and the TD-error logs; short episodes,
    # many per chunk.
    "frozenlake": lambda: qjax.Config(
        env_id="FrozenLake-v1", max_episodes=150, record_td_error=True
    ),
    # Sarsa's next action, a bound in transitions, a legal-action mask.
    "taxi-sarsa": lambda: qjax.Config(
        env_id="Taxi-v3",
        algorithm="sarsa",
        max_episodes=100,
        max_total_steps=3000,
        max_time_steps=50,
    ),
    # A maze that goes back to its start by itself (EnvAdapter.restarts).
    "blocking-maze": lambda: qjax.Config(
        env_id="BlockingMaze-sutton-barto", max_total_steps=1500
    ),
}
KEYS = jax.random.split(jax.random.key(11), 3)


def _both_ways(monkeypatch, run):
    # The switch is read at trace time: no program of one way may serve the
    # other (neither JAX's caches nor the export cache on disk).
    monkeypatch.setattr(_export, "export_dir", lambda: None)
    results = {}
    for in_body in (False, True):
        monkeypatch.setattr(_transition, "BODY_STARTS", in_body)
        jax.clear_caches()
        results[in_body] = jax.tree.map(np.asarray, run())
    return results[False], results[True]


def _assert_same(pool, body):
    leaves_pool, tree = jax.tree.flatten(pool)
    leaves_body, tree_body = jax.tree.flatten(body)
    assert tree == tree_body
    for a, b in zip(leaves_pool, leaves_body, strict=True):
        np.testing.assert_array_equal(a, b)


def test_finite_tasks_start_their_episodes_in_the_body():
    config = qjax.Config(env_id="FrozenLake-v1")
    key = jax.random.key(0)
    assert _transition.starts_in_body(config, key)
    # CartPole's reset draws with JAX's Threefry: its starts stay pooled.
    assert not _transition.starts_in_body(qjax.Config(), key)
    # Other PRNG implementations take the pool's path.
    assert not _transition.starts_in_body(config, jax.random.key(0, impl="rbg"))


@pytest.mark.parametrize("name", CASES)
def test_body_starts_equal_the_pool_bit_for_bit(monkeypatch, name):
    config = CASES[name]()

    def run():
        return jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))(KEYS, config)

    pool, body = _both_ways(monkeypatch, run)
    _assert_same(pool, body)
    if name == "frozenlake":
        # Many episodes ended within a chunk: a pool of 3 would have waited.
        assert int(np.min(pool.num_episodes)) > 3 * int(np.max(pool.num_steps)) // 64


def test_summary_only_studies_agree(monkeypatch):
    config = CASES["frozenlake"]()
    pool, body = _both_ways(
        monkeypatch, lambda: qjax.study(KEYS[0], config, 5, summary_only=True)
    )
    _assert_same(pool, body)


def _one_step_task(window: int):
    # One step an episode: action 1 pays 0.3 (not exact in float32), action 0
    # nothing; solved once the window's mean reaches 0.25.
    p = np.zeros((2, 2, 2))
    p[0, :, 1] = 1.0
    p[1, :, 1] = 1.0
    rewards = np.zeros((2, 2, 2))
    rewards[0, 1, 1] = 0.3
    mdp = qjax.envs.make_mdp(p, rewards, [False, True], [1.0, 0.0])
    return qjax.envs.from_mdp(
        mdp, env_id=f"one-step-{window}", threshold=0.25, window=window
    )


@pytest.mark.parametrize("window", [10, 100])
def test_the_solve_rule_in_the_body_is_gyms_rule(window):
    # Many episodes end within a chunk (one per transition), and with a window
    # of 10 the ring buffer wraps within one: the running sum of the window
    # must still decide as the window's own mean does.
    config = qjax.Config(env=_one_step_task(window), max_episodes=600)
    assert _transition.starts_in_body(config, KEYS[0])
    keys = jax.random.split(jax.random.key(5), 8)
    result = jax.tree.map(
        np.asarray, jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))(keys, config)
    )
    for i in range(len(keys)):
        returns = result.episode_return[i].astype(np.float64)
        means = np.convolve(returns, np.ones(window), "valid") / window
        reached = np.flatnonzero(means >= 0.25)
        want = int(reached[0]) if reached.size else -1
        assert int(result.solved_episode[i]) == want, i
    assert np.all(result.solved_episode >= 0)
