"""The Q-learning update and the epsilon-greedy policy."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import rlax

import qjax

NUM_KEYS = 20_000
# Binomial standard error of a frequency over NUM_KEYS draws is at most
# sqrt(0.25 / 20_000) = 0.0035; 0.02 is more than 5 of them.
FREQ_TOL = 0.02


# --- td_error and q_update -------------------------------------------------------


@pytest.mark.parametrize("num_actions", [2, 3, 5])
def test_td_error_matches_rlax(num_actions):
    keys = jax.random.split(jax.random.key(0), 5)
    batch = 1000
    q_tm1 = jax.random.normal(keys[0], (batch, num_actions))
    q_t = jax.random.normal(keys[1], (batch, num_actions))
    a_tm1 = jax.random.randint(keys[2], (batch,), 0, num_actions)
    r_t = jax.random.normal(keys[3], (batch,))
    # Discounts of exactly 0 and 1 as well as those in between.
    discount_t = jnp.clip(jax.random.uniform(keys[4], (batch,), maxval=1.4), 0, 1)
    discount_t = discount_t.at[:10].set(0.0)

    got = jax.jit(jax.vmap(qjax.algorithms.td_error))(
        q_tm1, a_tm1, r_t, discount_t, q_t
    )
    want = jax.vmap(rlax.q_learning)(q_tm1, a_tm1, r_t, discount_t, q_t)

    assert got.shape == (batch,)
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)
    # And the definition written out in NumPy.
    q_tm1, q_t, a_tm1, r_t, discount_t = map(
        np.asarray, (q_tm1, q_t, a_tm1, r_t, discount_t)
    )
    by_hand = r_t + discount_t * q_t.max(-1) - q_tm1[np.arange(batch), a_tm1]
    np.testing.assert_allclose(got, by_hand, rtol=1e-5, atol=1e-6)


def test_td_error_hand_computed():
    # 1 + 0.9 * max(2, -1) - q_tm1[1] = 1 + 1.8 - 0.5
    got = qjax.algorithms.td_error(
        jnp.array([3.0, 0.5]), jnp.int32(1), 1.0, 0.9, jnp.array([2.0, -1.0])
    )
    assert float(got) == pytest.approx(2.3, abs=1e-6)


def _q_table():
    return jnp.array([[0.0, 1.0], [4.0, -2.0], [0.5, 2.0]], jnp.float32)


def test_q_update_hand_computed():
    # Q[0, 1] += 0.5 * (1 + 0.99 * max(0.5, 2.0) - 1.0) = 1 + 0.5 * 1.98 = 1.99
    got = qjax.algorithms.q_update(_q_table(), 0, 1, 1.0, 0.99, 2, 0.5)
    want = np.array(_q_table()).copy()
    want[0, 1] = 1.99
    np.testing.assert_allclose(got, want, rtol=1e-6)
    assert got.dtype == jnp.float32


def test_q_update_bootstraps_from_a_terminal_state_like_the_article():
    # The article's update on the step that ends the episode still adds
    # discount * max Q[s'], s' being the terminal state's bucket (here row 1):
    # Q[2, 0] += 0.1 * (1 + 0.99 * 4 - 0.5) = 0.5 + 0.1 * 4.46 = 0.946.
    got = qjax.algorithms.q_update(_q_table(), 2, 0, 1.0, 0.99, 1, 0.1)
    assert float(got[2, 0]) == pytest.approx(0.946, abs=1e-6)
    # Every other entry is left alone.
    mask = np.ones((3, 2), bool)
    mask[2, 0] = False
    np.testing.assert_array_equal(np.asarray(got)[mask], np.asarray(_q_table())[mask])


@pytest.mark.parametrize("learning_rate", [1.0, 0.25])
def test_q_update_with_discount_zero_moves_towards_the_reward(learning_rate):
    # discount 0: the TD error is r - Q[s, a] = 3 - 4 = -1.
    got = qjax.algorithms.q_update(_q_table(), 1, 0, 3.0, 0.0, 2, learning_rate)
    assert float(got[1, 0]) == pytest.approx(4.0 - learning_rate, abs=1e-6)
    if learning_rate == 1.0:
        assert float(got[1, 0]) == 3.0


def test_q_update_self_transition_uses_the_old_row():
    # s' = s: target 2 + 0.5 * max(4, -2) = 4 uses Q[1] before the update.
    got = qjax.algorithms.q_update(_q_table(), 1, 1, 2.0, 0.5, 1, 1.0)
    np.testing.assert_allclose(got[1], [4.0, 4.0])


def test_q_update_jit_and_vmap_agree():
    rng = np.random.default_rng(0)
    n = 64
    tables = rng.normal(size=(n, 6, 2)).astype(np.float32)
    s_tm1, s_t = rng.integers(0, 6, n), rng.integers(0, 6, n)
    a_tm1 = rng.integers(0, 2, n)
    r_t = rng.normal(size=n).astype(np.float32)
    discount = rng.uniform(size=n).astype(np.float32)
    lr = rng.uniform(size=n).astype(np.float32)
    batched = jax.jit(jax.vmap(qjax.algorithms.q_update))(
        tables, s_tm1, a_tm1, r_t, discount, s_t, lr
    )
    for i in range(0, n, 8):
        one = qjax.algorithms.q_update(
            tables[i], s_tm1[i], a_tm1[i], r_t[i], discount[i], s_t[i], lr[i]
        )
        np.testing.assert_allclose(batched[i], one, rtol=1e-6)
        want = tables[i].copy()
        target = r_t[i] + discount[i] * tables[i][s_t[i]].max()
        want[s_tm1[i], a_tm1[i]] += lr[i] * (target - tables[i][s_tm1[i], a_tm1[i]])
        np.testing.assert_allclose(batched[i], want, rtol=1e-5, atol=1e-6)


# --- greedy and epsilon-greedy ---------------------------------------------------


@pytest.mark.parametrize(
    ("q_values", "action"),
    [
        ([0.0, 1.0], 1),
        ([1.0, 0.0], 0),
        ([0.0, 0.0], 0),  # ties go to the lowest action, like np.argmax
        ([-1.0, 2.0, 2.0], 1),
        ([5.0, 5.0, 5.0, 5.0], 0),
    ],
)
def test_greedy(q_values, action):
    got = qjax.algorithms.greedy(jnp.array(q_values))
    assert got.dtype == jnp.int32
    assert int(got) == action == int(np.argmax(q_values))


_epsilon_greedy_over_keys = jax.jit(
    jax.vmap(qjax.algorithms.epsilon_greedy, in_axes=(0, None, None))
)


def _actions(q_values, epsilon, seed=0) -> np.ndarray:
    """Actions for NUM_KEYS keys split from ``seed``."""
    keys = jax.random.split(jax.random.key(seed), NUM_KEYS)
    actions = _epsilon_greedy_over_keys(
        keys, jnp.asarray(q_values, jnp.float32), jnp.float32(epsilon)
    )
    assert actions.dtype == jnp.int32
    assert actions.shape == (NUM_KEYS,)
    return np.asarray(actions)


def test_epsilon_zero_is_greedy():
    rng = np.random.default_rng(1)
    for q_values in rng.normal(size=(20, 3)).astype(np.float32):
        np.testing.assert_array_equal(_actions(q_values, 0.0), np.argmax(q_values))
    # Ties: the lowest action, for every key.
    np.testing.assert_array_equal(_actions([0.0, 0.0], 0.0), 0)
    np.testing.assert_array_equal(_actions([1.0, 3.0, 3.0], 0.0), 1)


@pytest.mark.parametrize("q_values", [[0.0, 1.0], [1.0, 0.0], [0.0, 0.0]])
def test_epsilon_one_is_uniform(q_values):
    actions = _actions(q_values, 1.0)
    assert set(np.unique(actions)) == {0, 1}
    assert np.mean(actions == 1) == pytest.approx(0.5, abs=FREQ_TOL)


def test_epsilon_one_is_uniform_over_more_actions():
    actions = _actions([0.0, 9.0, 0.0, 0.0, 0.0], 1.0)
    counts = np.bincount(actions, minlength=5) / NUM_KEYS
    np.testing.assert_allclose(counts, 0.2, atol=FREQ_TOL)


@pytest.mark.parametrize("num_actions", [2, 4])
def test_epsilon_point_three(num_actions):
    epsilon = 0.3
    q_values = np.zeros(num_actions, np.float32)
    q_values[1] = 1.0  # the greedy action is 1
    actions = _actions(q_values, epsilon)
    # Exploring picks each action with probability 1 / num_actions, the greedy
    # one included: the greedy share is 1 - eps + eps / n.
    greedy_share = np.mean(actions == 1)
    assert greedy_share == pytest.approx(
        1 - epsilon + epsilon / num_actions, abs=FREQ_TOL
    )
    # A non-greedy action is only ever an exploration, so the exploration
    # frequency is the non-greedy share times n / (n - 1).
    explore = np.mean(actions != 1) * num_actions / (num_actions - 1)
    assert explore == pytest.approx(epsilon, abs=2 * FREQ_TOL)
    for a in range(num_actions):
        if a != 1:
            assert np.mean(actions == a) == pytest.approx(
                epsilon / num_actions, abs=FREQ_TOL
            )


def test_epsilon_greedy_is_a_function_of_the_key():
    keys = jax.random.split(jax.random.key(3), NUM_KEYS)
    first = _epsilon_greedy_over_keys(keys, jnp.zeros(2), 0.5)
    np.testing.assert_array_equal(
        first, _epsilon_greedy_over_keys(keys, jnp.zeros(2), 0.5)
    )
    # Eager, one key at a time, gives the same actions.
    for i in range(0, NUM_KEYS, 4000):
        assert int(qjax.algorithms.epsilon_greedy(keys[i], jnp.zeros(2), 0.5)) == int(
            first[i]
        )
    # Different keys give different actions: half explore, half of those pick 1.
    assert float(jnp.mean(first)) == pytest.approx(0.25, abs=FREQ_TOL)
    # Legacy uint32 keys work as well.
    legacy = qjax.algorithms.epsilon_greedy(jax.random.PRNGKey(0), jnp.zeros(2), 1.0)
    assert int(legacy) in (0, 1)
