"""A user's algorithm is checked: at construction by shapes, in a run by values.

The mistakes are those a user makes writing an algorithm outside qjax; each
used to pass silently (or fail deep inside JAX). ``Config`` traces the
functions once (``jax.eval_shape``) and names the function and what was
expected; ``qjax.debug_checks()`` checks what only a run shows.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import qjax
from qjax.algorithms import (
    Algorithm,
    epsilon_greedy_act,
    epsilon_greedy_probs,
    expected_sarsa_td_error,
    max_value,
    q_learning,
    table_row,
    zeros_table,
)

LAKE = dict(env_id="FrozenLake-v1", max_episodes=3)  # 16 states, 4 actions
BASE = q_learning()


def config(rule: Algorithm) -> qjax.Config:
    return qjax.Config(algorithm=rule, **LAKE)


def transposed_init(num_states, num_actions):
    return jnp.zeros((num_actions, num_states), jnp.float32)


def direct_update(tables, q, x):  # indexes the table itself
    return q.at[x.s_tm1, x.a_tm1].set(q[x.s_tm1, x.a_tm1] + x.r_t)


def direct_act(tables, q, d):
    return jnp.argmax(q[d.s]).astype(jnp.int32)


def float_act(tables, q, d):
    return jnp.max(tables.row(q, d.s))


def vector_act(tables, q, d):
    return jnp.zeros((2,), jnp.int32)


def int_update(tables, q, x):  # returns another dtype
    return tables.map(lambda t: t.astype(jnp.int32), q)


def bare_update(tables, q, x):  # returns a table no longer in the layout
    return jnp.zeros((16, 4), jnp.float32)


def failing_update(tables, q, x):
    raise KeyError("temperature")


@pytest.mark.parametrize(
    "changes, needles",
    [
        (
            dict(init=transposed_init),
            ["(q_learning): init", "(4, 16)", "(num_states, num_actions)"],
        ),
        (dict(update=direct_update), ["update uses a table directly", "tables.row"]),
        (dict(act=direct_act), ["act uses a table directly", "cell by cell"]),
        (dict(act=float_act), ["act must return an int32 scalar", "float32"]),
        (dict(act=vector_act), ["act must return an int32 scalar", "(2,)"]),
        (dict(update=int_update), ["update changed state", "float32 to", "int32"]),
        (dict(update=bare_update), ["update must return its state's tree structure"]),
        (dict(update=failing_update), ["update failed when traced: KeyError"]),
        (
            dict(greedy_table=lambda q: q[0]),
            ["greedy_table must return a (16, 4) table"],
        ),
    ],
)
def test_a_malformed_algorithm_is_refused_at_construction(changes, needles):
    rule = BASE._replace(name="q_learning", td_error=None, **changes)
    with pytest.raises(ValueError) as error:
        config(rule)
    message = str(error.value)
    assert message.startswith("Config.algorithm"), message
    assert "\n" not in message
    for needle in needles:
        assert needle in message, message


def test_a_well_formed_algorithm_passes_and_is_checked_once():
    rule = BASE._replace(name="mine", td_error=None)
    assert config(rule).algorithm == rule
    # The user's own algorithms of the test suite pass too (their files run
    # them through the loop); a built-in one is not traced at all.
    assert (
        qjax.Config(algorithm="sarsa_lambda", **LAKE).algorithm.name == "sarsa_lambda"
    )


def test_a_factory_called_inside_vmap_is_refused_with_the_way_to_sweep():
    """The value to sweep closed over by the factory, under vmap: one program
    cannot hold it, and the error says where it belongs."""

    def scaled(temperature):
        def act(tables, q, d):
            return jnp.argmax(tables.row(q, d.s) / temperature).astype(jnp.int32)

        return BASE._replace(name="scaled", act=act)

    def build(temperature):
        return config(scaled(temperature)).num_states

    with pytest.raises(ValueError, match="act closes over a traced value") as error:
        jax.vmap(build)(jnp.array([0.5, 1.0]))
    assert "Algorithm.hyperparameters" in str(error.value)


def counting(active_aware: bool) -> Algorithm:
    """Q-learning with a visit count; the careless one counts every call."""

    def init(num_states, num_actions):
        return zeros_table(num_states, num_actions), zeros_table(
            num_states, num_actions
        )

    def update(tables, state, x):
        q, n = state
        q = BASE.update(tables, q, x)
        step = x.active.astype(jnp.float32) if active_aware else 1.0
        count = table_row(tables, n, x.s_tm1)[x.a_tm1] + step
        return q, tables.set(n, x.s_tm1, x.a_tm1, count)

    return Algorithm(
        name="counting" if active_aware else "careless_counting",
        init=init,
        act=epsilon_greedy_act(lambda tables, state, s: tables.row(state[0], s)),
        update=update,
        greedy_table=lambda state: state[0],
    )


def test_debug_checks_find_an_update_that_ignores_active():
    careless = config(counting(active_aware=False))
    plain = qjax.train(jax.random.key(0), careless)  # passes, silently wrong
    counts = plain.algorithm_state[1]
    assert float(counts.sum()) > int(plain.num_steps)
    with qjax.debug_checks():
        with pytest.raises(ValueError, match="careless_counting.update changed the"):
            qjax.train(jax.random.key(0), careless)
        # The careful one passes, and its counts are the transitions.
        result = qjax.train(jax.random.key(0), config(counting(active_aware=True)))
    assert float(result.algorithm_state[1].sum()) == int(result.num_steps)


def test_debug_checks_find_an_action_out_of_range():
    wild = config(BASE._replace(name="wild", act=lambda t, q, d: jnp.int32(7)))
    qjax.train(jax.random.key(0), wild)  # unchecked: the task clips it
    with qjax.debug_checks(), pytest.raises(ValueError) as error:
        qjax.study(jax.random.key(0), wild, 2)
    assert str(error.value) == (
        "debug_checks: wild.act returned action 7, which is not in [0, 4)"
    )
    # Off again outside the block: the same config runs.
    qjax.train(jax.random.key(0), wild)


def test_debug_checks_find_an_illegal_action():
    """A two-state chain whose action 1 is illegal in state 0: an act that
    ignores Decision.legal is caught, the built-in selector is not."""
    from qjax.exact import make_mdp

    p = np.zeros((2, 2, 2))
    p[0, :, 1] = 1.0  # both actions end the episode
    model = make_mdp(p, np.ones((2, 2, 2)), np.array([False, True]), np.eye(2)[0])
    legal = np.array([[True, False], [True, True]])
    task = qjax.envs.from_mdp(model, env_id="test/masked-chain", legal_actions=legal)
    stubborn = BASE._replace(name="stubborn", act=lambda t, q, d: jnp.int32(1))
    with qjax.debug_checks():
        with pytest.raises(ValueError, match="stubborn.act returned action 1, which"):
            qjax.train(jax.random.key(0), qjax.Config(env=task, algorithm=stubborn))
        qjax.train(jax.random.key(0), qjax.Config(env=task))


def test_debug_checks_pass_the_builtin_algorithms_and_change_no_bit():
    plain = qjax.train(jax.random.key(1), qjax.Config(**LAKE))
    with qjax.debug_checks():
        checked = qjax.train(jax.random.key(1), qjax.Config(**LAKE))
    np.testing.assert_array_equal(checked.q_table, plain.q_table)
    np.testing.assert_array_equal(checked.episode_length, plain.episode_length)
    with pytest.raises(ValueError, match="enabled='yes' must be True or False"):
        with qjax.debug_checks("yes"):
            pass


def test_a_terminal_row_without_legal_actions_is_worth_zero():
    """No legal action: a terminal state, value 0, never -inf or NaN."""
    q = jnp.array([3.0, -2.0, 5.0])
    none_legal = jnp.zeros(3, jnp.bool_)
    assert float(max_value(q, none_legal)) == 0.0
    for tie_break in ("first", "random"):
        probs = epsilon_greedy_probs(q, 0.1, none_legal, tie_break=tie_break)
        np.testing.assert_array_equal(probs, np.zeros(3, np.float32))
    probs = epsilon_greedy_probs(q, 0.1, none_legal)
    td = expected_sarsa_td_error(jnp.array([1.0, 2.0]), 0, 1.0, 0.9, q, probs)
    assert float(td) == pytest.approx(0.0)  # 1 + 0.9 * 0 - 1
    # With a legal action, the masked max and probabilities as before.
    some = jnp.array([True, True, False])
    assert float(max_value(q, some)) == 3.0
    np.testing.assert_allclose(epsilon_greedy_probs(q, 0.1, some), [0.95, 0.05, 0.0])
