"""Sarsa, Expected Sarsa and Double Q-learning: TD errors against rlax, the
epsilon-greedy probabilities, masks and random tie-breaks, and the plug-ins."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import rlax

import qjax
from qjax.algorithms import ArrayTables, Decision, Transition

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
    got = jax.jit(jax.vmap(qjax.algorithms.sarsa_td_error))(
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
    probs = jax.vmap(
        lambda q, e: qjax.algorithms.epsilon_greedy_probs(q, e, tie_break=tie_break)
    )(q_t, epsilon)
    np.testing.assert_allclose(probs.sum(-1), 1.0, rtol=1e-6)
    got = jax.jit(jax.vmap(qjax.algorithms.expected_sarsa_td_error))(
        q_tm1, a_tm1, r_t, discount_t, q_t, probs
    )
    want = jax.vmap(rlax.expected_sarsa)(q_tm1, a_tm1, r_t, discount_t, q_t, probs)
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("num_actions", [2, 3, 5])
def test_double_q_matches_rlax(num_actions):
    q_tm1, a_tm1, r_t, discount_t, q_t_value, q_t_selector, _ = _batch(num_actions)
    got = jax.jit(jax.vmap(qjax.algorithms.double_q_td_error))(
        q_tm1, a_tm1, r_t, discount_t, q_t_value, q_t_selector
    )
    want = jax.vmap(rlax.double_q_learning)(
        q_tm1, a_tm1, r_t, discount_t, q_t_value, q_t_selector
    )
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)


def test_epsilon_greedy_probs_by_hand():
    q = jnp.array([1.0, 3.0, 3.0, 0.0])
    np.testing.assert_allclose(
        qjax.algorithms.epsilon_greedy_probs(q, 0.2),
        [0.05, 0.85, 0.05, 0.05],
        rtol=1e-6,
    )
    np.testing.assert_allclose(
        qjax.algorithms.epsilon_greedy_probs(q, 0.2, tie_break="random"),
        [0.05, 0.45, 0.45, 0.05],
        rtol=1e-6,
    )
    legal = jnp.array([True, False, True, True])
    np.testing.assert_allclose(
        qjax.algorithms.epsilon_greedy_probs(q, 0.3, legal),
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
            lambda k: qjax.algorithms.epsilon_greedy(
                k, q, epsilon, legal, tie_break=tie_break
            )
        )
    )(keys)
    want = qjax.algorithms.epsilon_greedy_probs(q, epsilon, legal, tie_break=tie_break)
    # Binomial standard errors are at most 0.0025; 0.015 is six of them.
    np.testing.assert_allclose(_frequencies(actions, 4), want, atol=0.015)
    if legal is not None:
        assert not np.any(~np.asarray(legal)[np.asarray(actions)])


@pytest.mark.parametrize(
    "legal,epsilon", [(None, 0.3), (None, 0.0), ([True, False, True, True], 0.6)]
)
def test_a_tie_drawn_from_the_action_word_keeps_the_probs(legal, epsilon):
    # Without tie_bits the greedy tie comes from the second word, the one a
    # random action would use: the two never decide the same pull, so the
    # frequencies are still epsilon_greedy_probs'.
    q = jnp.array([1.0, 3.0, 3.0, 0.0])
    legal = None if legal is None else jnp.array(legal)
    words = jax.random.bits(jax.random.key(2), (40_000, 2), jnp.uint32)
    actions = jax.jit(
        jax.vmap(
            lambda w: qjax.algorithms.epsilon_greedy_from_bits(
                w, q, epsilon, legal, tie_break="random"
            )
        )
    )(words)
    want = qjax.algorithms.epsilon_greedy_probs(q, epsilon, legal, tie_break="random")
    np.testing.assert_allclose(_frequencies(actions, 4), want, atol=0.015)
    # The greedy pulls (the first word says exploit) are uniform among the
    # legal maximizers.
    greedy = np.asarray(words[:, 0] >> 8) * 2.0**-24 >= epsilon
    ties = np.asarray(actions)[greedy]
    maximizers = [1, 2] if legal is None else [2]
    assert sorted(np.unique(ties)) == maximizers
    assert abs(np.mean(ties == maximizers[0]) - 1 / len(maximizers)) < 0.015


def test_greedy_tie_breaks_and_masks():
    q = jnp.array([2.0, 5.0, 5.0, 5.0])
    assert int(qjax.algorithms.greedy(q)) == 1
    picks = jax.vmap(
        lambda b: qjax.algorithms.greedy(q, tie_break="random", tie_bits=b)
    )(jnp.arange(3000, dtype=jnp.uint32) * jnp.uint32(2654435761))
    freq = _frequencies(picks, 4)
    assert freq[0] == 0 and np.all(np.abs(freq[1:] - 1 / 3) < 0.03)
    assert int(qjax.algorithms.greedy(q, jnp.array([True, False, False, True]))) == 3
    with pytest.raises(ValueError, match="tie_bits"):
        qjax.algorithms.greedy(q, tie_break="random")
    with pytest.raises(ValueError, match="tie_break"):
        qjax.algorithms.greedy(q, tie_break="last")


def _td(rule, state, **kw):
    """The TD error an algorithm's update applies to Q[0, 1] (step size 1)
    for the transition 0 --1--> 1 with reward 1 and discount 0.5."""
    fields = dict(
        s_tm1=0, a_tm1=1, r_t=1.0, discount_t=0.5, s_t=1, learning_rate=1.0,
        epsilon_t=0.2,
    )  # fmt: skip
    fields.update(kw)
    new = rule.update(ArrayTables(), state, Transition.of(**fields))
    old, new = (np.asarray(x) for x in (state, new))
    changed = np.argwhere(old != new)
    return changed, float((new - old).sum())


def test_algorithms_hand_computed():
    q1_tm1, q2_tm1 = jnp.array([0.0, 2.0]), jnp.array([1.0, 4.0])
    q1_t, q2_t = jnp.array([6.0, 2.0]), jnp.array([3.0, 8.0])
    q1, q2 = jnp.stack([q1_tm1, q1_t]), jnp.stack([q2_tm1, q2_t])
    ql = qjax.algorithms.algorithm("q_learning")
    assert _td(ql, q1)[1] == pytest.approx(2.0)
    sarsa = qjax.algorithms.algorithm("sarsa")
    assert sarsa.needs_next_action
    # 1 + 0.5 * q_t[a_t=1] - 2 = 0
    assert _td(sarsa, q1, a_t=1)[1] == 0.0
    es = qjax.algorithms.algorithm("expected_sarsa")
    # probs (0.9, 0.1): 1 + 0.5 * (5.4 + 0.2) - 2 = 1.8
    assert _td(es, q1)[1] == pytest.approx(1.8)
    dq = qjax.algorithms.algorithm("double_q_learning")
    both = (q1, q2)
    assert len(dq.result_tables(dq.init(2, 2))) == 2
    # It acts on q1 + q2 = (9, 10): greedy action 1.
    decision = Decision(
        s=jnp.int32(1), epsilon=jnp.float32(0.0), legal=None,
        bits=jnp.zeros(2, jnp.uint32), tie_bits=jnp.uint32(0), tie_break="first",
        time_step=jnp.int32(0),
    )  # fmt: skip
    assert int(dq.act(ArrayTables(), both, decision)) == 1
    # coin 0: update table 0; it selects argmax q1_t = 0, table 1 evaluates: 3.
    step = dict(s_tm1=0, a_tm1=1, r_t=1.0, discount_t=0.5, s_t=1, learning_rate=1.0)
    new = dq.update(ArrayTables(), both, Transition.of(**step))
    assert float(new[0][0, 1] - q1[0, 1]) == pytest.approx(1 + 1.5 - 2.0)
    np.testing.assert_array_equal(new[1], q2)
    # coin 1: update table 1; it selects argmax q2_t = 1, table 0 evaluates: 2.
    new = dq.update(ArrayTables(), both, Transition.of(**step, coin=1))
    assert float(new[1][0, 1] - q2[0, 1]) == pytest.approx(1 + 1.0 - 4.0)
    np.testing.assert_array_equal(new[0], q1)
    # Q-learning with a mask takes the max over legal actions only.
    assert _td(ql, q1, legal_t=[False, True])[1] == pytest.approx(1 + 1.0 - 2.0)
    # Only the visited cell changes.
    assert _td(ql, q1)[0].tolist() == [[0, 1]]
    # An inactive transition (a stopped seed) changes nothing.
    for rule in (ql, sarsa, es):
        assert _td(rule, q1, a_t=1, active=False, learning_rate=0.0)[0].size == 0


def test_config_takes_an_algorithm_value_or_a_name():
    rule = qjax.algorithms.sarsa()
    assert qjax.Config(algorithm=rule).algorithm is rule
    assert qjax.Config(algorithm="sarsa").algorithm is rule
    assert qjax.Config(algorithm="sarsa") == qjax.Config(algorithm=rule)
    assert qjax.Config(algorithm="sarsa").algorithm == "sarsa"
    with pytest.raises(ValueError, match="Config.algorithm=42 must be a"):
        qjax.Config(algorithm=42)


def test_unknown_algorithm_is_refused():
    with pytest.raises(ValueError, match="algorithm='dqn'.*allowed: q_learning"):
        qjax.algorithms.algorithm("dqn")
    with pytest.raises(ValueError, match="Config.algorithm='dqn'"):
        qjax.Config(algorithm="dqn")
    with pytest.raises(ValueError, match="Config.tie_break='last'"):
        qjax.Config(tie_break="last")
