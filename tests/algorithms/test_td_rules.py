"""Sarsa, Expected Sarsa and Double Q-learning: TD errors against rlax, the
epsilon-greedy probabilities, masks and random tie-breaks, and the plug-ins."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import rlax

import qjax
from qjax.algorithms import TDInputs

BATCH = 1000


def _batch(num_actions: int, seed: int = 0):
    keys = jax.random.split(jax.random.key(seed), 7)
    q_tm1 = jax.random.normal(keys[0], (BATCH, num_actions))
    q_t = jax.random.normal(keys[1], (BATCH, num_actions))
    q_t2 = jax.random.normal(keys[5], (BATCH, num_actions))
    a_tm1 = jax.random.randint(keys[2], (BATCH,), 0, num_actions)
    a_t = jax.random.randint(keys[6], (BATCH,), 0, num_actions)
    r_t = jax.random.normal(keys[3], (BATCH,))
    discount_t = jnp.clip(jax.random.uniform(keys[4], (BATCH,), maxval=1.4), 0, 1)
    discount_t = discount_t.at[:10].set(0.0)
    return q_tm1, a_tm1, r_t, discount_t, q_t, q_t2, a_t


@pytest.mark.parametrize("num_actions", [2, 3, 5])
def test_sarsa_matches_rlax(num_actions):
    q_tm1, a_tm1, r_t, discount_t, q_t, _, a_t = _batch(num_actions)
    got = jax.jit(jax.vmap(qjax.sarsa_td_error))(
        q_tm1, a_tm1, r_t, discount_t, q_t, a_t
    )
    want = jax.vmap(rlax.sarsa)(q_tm1, a_tm1, r_t, discount_t, q_t, a_t)
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("num_actions", [2, 4])
@pytest.mark.parametrize("tie_break", ["first", "random"])
def test_expected_sarsa_matches_rlax(num_actions, tie_break):
    q_tm1, a_tm1, r_t, discount_t, q_t, _, _ = _batch(num_actions)
    if tie_break == "random":  # ties matter only when there are some
        q_t = jnp.round(q_t)
    epsilon = jnp.linspace(0.0, 1.0, BATCH)
    probs = jax.vmap(lambda q, e: qjax.epsilon_greedy_probs(q, e, tie_break=tie_break))(
        q_t, epsilon
    )
    np.testing.assert_allclose(probs.sum(-1), 1.0, rtol=1e-6)
    got = jax.jit(jax.vmap(qjax.expected_sarsa_td_error))(
        q_tm1, a_tm1, r_t, discount_t, q_t, probs
    )
    want = jax.vmap(rlax.expected_sarsa)(q_tm1, a_tm1, r_t, discount_t, q_t, probs)
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("num_actions", [2, 3, 5])
def test_double_q_matches_rlax(num_actions):
    q_tm1, a_tm1, r_t, discount_t, q_t_value, q_t_selector, _ = _batch(num_actions)
    got = jax.jit(jax.vmap(qjax.double_q_td_error))(
        q_tm1, a_tm1, r_t, discount_t, q_t_value, q_t_selector
    )
    want = jax.vmap(rlax.double_q_learning)(
        q_tm1, a_tm1, r_t, discount_t, q_t_value, q_t_selector
    )
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)


def test_epsilon_greedy_probs_by_hand():
    q = jnp.array([1.0, 3.0, 3.0, 0.0])
    np.testing.assert_allclose(
        qjax.epsilon_greedy_probs(q, 0.2), [0.05, 0.85, 0.05, 0.05], rtol=1e-6
    )
    np.testing.assert_allclose(
        qjax.epsilon_greedy_probs(q, 0.2, tie_break="random"),
        [0.05, 0.45, 0.45, 0.05],
        rtol=1e-6,
    )
    legal = jnp.array([True, False, True, True])
    np.testing.assert_allclose(
        qjax.epsilon_greedy_probs(q, 0.3, legal),
        [0.1, 0.0, 0.8, 0.1],
        rtol=1e-6,
    )


def _frequencies(actions, n):
    return np.bincount(np.asarray(actions), minlength=n) / actions.shape[0]


@pytest.mark.parametrize(
    "legal,epsilon,tie_break",
    [
        (None, 0.3, "random"),
        ([True, False, True, True], 0.3, "first"),
        ([True, False, True, True], 0.6, "random"),
        ([False, True, False, False], 1.0, "random"),
    ],
)
def test_epsilon_greedy_frequencies_match_probs(legal, epsilon, tie_break):
    q = jnp.array([1.0, 3.0, 3.0, 0.0])
    legal = None if legal is None else jnp.array(legal)
    keys = jax.random.split(jax.random.key(1), 40_000)
    actions = jax.jit(
        jax.vmap(
            lambda k: qjax.epsilon_greedy(k, q, epsilon, legal, tie_break=tie_break)
        )
    )(keys)
    want = qjax.epsilon_greedy_probs(q, epsilon, legal, tie_break=tie_break)
    # Binomial standard errors are at most 0.0025; 0.015 is six of them.
    np.testing.assert_allclose(_frequencies(actions, 4), want, atol=0.015)
    if legal is not None:
        assert not np.any(~np.asarray(legal)[np.asarray(actions)])


def test_greedy_tie_breaks_and_masks():
    q = jnp.array([2.0, 5.0, 5.0, 5.0])
    assert int(qjax.greedy(q)) == 1
    picks = jax.vmap(lambda b: qjax.greedy(q, tie_break="random", tie_bits=b))(
        jnp.arange(3000, dtype=jnp.uint32) * jnp.uint32(2654435761)
    )
    freq = _frequencies(picks, 4)
    assert freq[0] == 0 and np.all(np.abs(freq[1:] - 1 / 3) < 0.03)
    assert int(qjax.greedy(q, jnp.array([True, False, False, True]))) == 3
    with pytest.raises(ValueError, match="tie_bits"):
        qjax.greedy(q, tie_break="random")
    with pytest.raises(ValueError, match="tie_break"):
        qjax.greedy(q, tie_break="last")


def _inputs(q_tm1, q_t, **kw):
    base = dict(
        a_tm1=jnp.int32(1),
        r_t=jnp.float32(1.0),
        discount_t=jnp.float32(0.5),
        a_t=None,
        epsilon_t=jnp.float32(0.2),
        legal_t=None,
        tie_break="first",
        tie_bits=jnp.uint32(0),
        coin=jnp.uint32(0),
    )
    base.update(kw)
    return TDInputs(q_tm1=q_tm1, q_t=q_t, **base)


def test_plugins_hand_computed():
    q1_tm1, q2_tm1 = jnp.array([0.0, 2.0]), jnp.array([1.0, 4.0])
    q1_t, q2_t = jnp.array([6.0, 2.0]), jnp.array([3.0, 8.0])
    ql = qjax.algorithm("q_learning")
    assert ql.td_error(_inputs((q1_tm1,), (q1_t,))) == (0, pytest.approx(2.0))
    sarsa = qjax.algorithm("sarsa")
    assert sarsa.needs_next_action
    # 1 + 0.5 * q_t[a_t=1] - 2 = 0
    assert float(sarsa.td_error(_inputs((q1_tm1,), (q1_t,), a_t=1))[1]) == 0.0
    es = qjax.algorithm("expected_sarsa")
    # probs (0.9, 0.1): 1 + 0.5 * (5.4 + 0.2) - 2 = 1.8
    assert float(es.td_error(_inputs((q1_tm1,), (q1_t,)))[1]) == pytest.approx(1.8)
    dq = qjax.algorithm("double_q_learning")
    assert dq.num_tables == 2
    np.testing.assert_allclose(dq.act_values((q1_t, q2_t)), [9.0, 10.0])
    # coin 0: update table 0; it selects argmax q1_t = 0, table 1 evaluates: 3.
    which, td = dq.td_error(_inputs((q1_tm1, q2_tm1), (q1_t, q2_t)))
    assert int(which) == 0 and float(td) == pytest.approx(1 + 1.5 - 2.0)
    # coin 1: update table 1; it selects argmax q2_t = 1, table 0 evaluates: 2.
    which, td = dq.td_error(_inputs((q1_tm1, q2_tm1), (q1_t, q2_t), coin=1))
    assert int(which) == 1 and float(td) == pytest.approx(1 + 1.0 - 4.0)
    # Q-learning with a mask takes the max over legal actions only.
    masked = _inputs((q1_tm1,), (q1_t,), legal_t=jnp.array([False, True]))
    assert float(ql.td_error(masked)[1]) == pytest.approx(1 + 1.0 - 2.0)


def test_unknown_algorithm_is_refused():
    with pytest.raises(ValueError, match="algorithm='dqn'.*allowed: q_learning"):
        qjax.algorithm("dqn")
    with pytest.raises(ValueError, match="Config.algorithm='dqn'"):
        qjax.Config(algorithm="dqn")
    with pytest.raises(ValueError, match="Config.tie_break='last'"):
        qjax.Config(tie_break="last")
