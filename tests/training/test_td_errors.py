"""Config.record_td_error: each episode's mean TD error, as Gymnasium's
tutorials plot their agents' training error."""

from __future__ import annotations

import jax
import numpy as np
import pytest

import qjax

# Example 6.6's cliff with a constant step size, so that the TD errors add up
# to the table: each update moves one cell by alpha * delta.
CLIFF = qjax.preset("cliffwalking-q-learning").replace(
    max_episodes=30, record_td_error=True
)
ALPHA = 0.5


@pytest.mark.parametrize("algorithm", ["q_learning", "sarsa", "expected_sarsa"])
def test_the_td_errors_add_up_to_what_the_table_learned(algorithm):
    config = CLIFF.replace(algorithm=algorithm)
    assert config.min_learning_rate == config.max_learning_rate == ALPHA
    result = jax.jit(qjax.train)(jax.random.key(0), config)
    n = int(result.num_episodes)
    steps = np.asarray(result.episode_length[:n], np.float64)
    mean_td = np.asarray(result.td_error[:n], np.float64)
    # Every transition changed Q[s, a] by alpha * delta, from a table of zeros.
    total = ALPHA * np.sum(mean_td * steps)
    assert total == pytest.approx(
        float(np.asarray(result.q_table, np.float64).sum()), rel=1e-4
    )
    magnitude = np.asarray(result.td_error_abs[:n])
    assert (magnitude >= np.abs(mean_td) - 1e-6).all() and magnitude.max() > 0
    assert (np.asarray(result.td_error[n:]) == 0).all()


def test_recording_changes_nothing_else_and_batches_agree():
    key = jax.random.key(3)
    plain = jax.jit(qjax.train)(key, CLIFF.replace(record_td_error=False))
    assert plain.td_error is None and plain.td_error_abs is None
    recorded = qjax.study(key, CLIFF, 2)
    batch = jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))(
        jax.random.split(key, 2), CLIFF
    )
    for name in ("q_table", "episode_length", "td_error", "td_error_abs"):
        np.testing.assert_array_equal(getattr(recorded, name), getattr(batch, name))
    single = jax.jit(qjax.train)(
        jax.random.split(key, 2)[0], CLIFF.replace(record_td_error=False)
    )
    np.testing.assert_array_equal(single.q_table, batch.q_table[0])


def test_an_algorithm_without_a_td_error_is_refused():
    with pytest.raises(ValueError, match="record_td_error=True: n_step_sarsa reports"):
        CLIFF.replace(algorithm="n_step_sarsa")
    with pytest.raises(ValueError, match="record_td_error=1 must be True or False"):
        CLIFF.replace(record_td_error=1)
