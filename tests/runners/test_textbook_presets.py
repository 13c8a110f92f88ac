"""The FrozenLake and CliffWalking presets, measured against the exact optimum."""

from __future__ import annotations

import jax
import numpy as np
import pytest

import qjax
from qjax.exact import fraction_of_optimum

SEEDS = 32


def _fractions(name: str, seeds: int = SEEDS):
    config = qjax.preset(name)
    result = qjax.study(jax.random.key(0), config, seeds)
    best = qjax.optimum(config.env_id)
    values = np.asarray(qjax.greedy_value(result.q_table, config))
    return config, result, values, fraction_of_optimum(values, best.value)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, target, seeds",
    [("frozenlake-4x4", 0.95, 1024), ("frozenlake-8x8", 0.90, SEEDS)],
)
def test_frozen_lake_presets_learn_close_to_the_optimum(name, target, seeds):
    """Issue #11's targets: in 90% of seeds, 95% of the optimum (4x4), 90% (8x8).

    Each seed is measured exactly: the success probability of its greedy
    policy within the time limit, by policy evaluation on the task's MDP.
    The 4x4 rate is about 0.93 (0.936 and 0.933 of 1,024 seeds of key 0,
    before and after FrozenLake-v1 stepped from Gymnasium's P), so 32 seeds
    fail the 90% bar in about one random stream of six (28 of key 0's 32
    did, 2026-12-24): it is measured on 1,024 seeds, a few seconds.
    """
    _, _, values, fractions = _fractions(name, seeds)
    assert np.mean(fractions >= target) >= 0.9, np.sort(fractions)
    assert np.all(values <= qjax.optimum(qjax.preset(name).env_id).value + 1e-5)


def test_cliff_walking_presets_use_the_books_settings():
    for algorithm in ("sarsa", "q-learning", "expected-sarsa"):
        config = qjax.preset(f"cliffwalking-{algorithm}")
        assert config.env_id == "CliffWalking-v1"
        assert config.algorithm == algorithm.replace("-", "_")
        assert config.max_episodes == 500 and config.discount == 1.0
        assert config.streak_to_end is None
        rates = np.asarray(config.explore_rates), np.asarray(config.learning_rates)
        np.testing.assert_allclose(rates[0], 0.1, rtol=1e-7)
        np.testing.assert_allclose(rates[1], 0.5, rtol=1e-7)


@pytest.mark.slow
def test_cliff_walking_reproduces_example_6_6():
    """Sutton & Barto, Example 6.6: Q-learning learns the optimal path along the
    cliff but, exploring, falls off and earns less online than Sarsa, which
    learns the safer path."""
    runs = {}
    for algorithm in ("sarsa", "q-learning"):
        _, result, values, _ = _fractions(f"cliffwalking-{algorithm}")
        online = np.asarray(result.episode_return)[:, -100:].mean()
        runs[algorithm] = online, values
    (sarsa_online, sarsa_values), (q_online, q_values) = (
        runs["sarsa"],
        runs["q-learning"],
    )
    # The book's figure: about -25 (Sarsa) and -50 (Q-learning).
    assert -35 < sarsa_online < -18 and -60 < q_online < -40
    assert np.mean(q_values == -13.0) >= 0.9  # the optimal path
    finite = sarsa_values[np.isfinite(sarsa_values)]
    assert np.median(finite) < -13.0  # a longer, safer path
