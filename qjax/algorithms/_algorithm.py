"""The algorithm plug-in: a small NamedTuple of pure functions per TD rule.

An :class:`Algorithm` says how many tables it learns, which values the
epsilon-greedy policy acts on, whether it needs the next action before its
update (Sarsa), and its TD error for one transition, in rlax's conventions
(``q_tm1, a_tm1, r_t, discount_t, q_t``). The training loop composes it at
trace time, so the choice costs nothing at run time; the loop applies
``Q[s, a] += alpha * td`` to the table the algorithm names.

>>> import qjax
>>> qjax.algorithm("double_q_learning").num_tables
2
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp

from qjax._select import take
from qjax.algorithms._double_q_learning import double_q_td_error
from qjax.algorithms._expected_sarsa import expected_sarsa_td_error
from qjax.algorithms._policy import epsilon_greedy_probs, greedy, max_value
from qjax.algorithms._q_learning import td_error
from qjax.algorithms._sarsa import sarsa_td_error


class TDInputs(NamedTuple):
    """What the loop hands an algorithm for one transition (one seed).

    Attributes:
      q_tm1: each table's row at the state the action was taken in, a tuple
        of float ``(num_actions,)``.
      a_tm1: int32, the action taken.
      r_t: float32, the reward.
      discount_t: float32, the discount on the next state's value (0 after a
        termination under the textbook rule).
      q_t: each table's row at the next state.
      a_t: int32, the next action, for algorithms with ``needs_next_action``;
        None otherwise.
      epsilon_t: float32, the exploration rate the policy uses at the next state.
      legal_t: bool ``(num_actions,)`` of the next state's legal actions, or None.
      tie_break: ``"first"`` or ``"random"`` (static).
      tie_bits: uint32, random bits for a random tie-break.
      coin: uint32, random bits; its lowest bit picks Double Q's table.
    """

    q_tm1: tuple
    a_tm1: jax.Array
    r_t: jax.Array
    discount_t: jax.Array
    q_t: tuple
    a_t: jax.Array | None
    epsilon_t: jax.Array
    legal_t: jax.Array | None
    tie_break: str
    tie_bits: jax.Array
    coin: jax.Array


class Algorithm(NamedTuple):
    """A tabular TD algorithm, as the training loop composes it.

    Attributes:
      name: the ``Config.algorithm`` value.
      num_tables: Q-tables learned (Double Q-learning: 2).
      needs_next_action: the next action is chosen before the update and
        then taken (Sarsa).
      act_values: ``rows -> q`` of one state: the values the epsilon-greedy
        policy acts on (``Q``; ``Q1 + Q2`` for Double Q).
      greedy_table: ``tables -> table``, the table a greedy policy acts on
        (``Q``; the mean of the two for Double Q).
      td_error: ``TDInputs -> (table, td)``: which table to update (an int or
        an int32 scalar) and the TD error of its entry ``(s_tm1, a_tm1)``.
    """

    name: str
    num_tables: int
    needs_next_action: bool
    act_values: Callable[[tuple], jax.Array]
    greedy_table: Callable[[tuple], jax.Array]
    td_error: Callable[[TDInputs], tuple]


def _first(rows: tuple) -> jax.Array:
    return rows[0]


def _bootstrapped(x: TDInputs, value_t: jax.Array, table: int = 0) -> jax.Array:
    # Rounded before the sum in every compilation (see td_error).
    bootstrap = jax.lax.optimization_barrier(x.discount_t * value_t)
    return (x.r_t + bootstrap) - take(x.q_tm1[table], x.a_tm1)


def q_learning() -> Algorithm:
    """Q-learning (Watkins, 1989; Sutton & Barto, 2nd ed., section 6.5): the
    article's rule, ``r + gamma max_a Q(s', a)``."""

    def td(x: TDInputs):
        if x.legal_t is None:
            return 0, td_error(x.q_tm1[0], x.a_tm1, x.r_t, x.discount_t, x.q_t[0])
        return 0, _bootstrapped(x, max_value(x.q_t[0], x.legal_t))

    return Algorithm("q_learning", 1, False, _first, _first, td)


def sarsa() -> Algorithm:
    """Sarsa (Rummery & Niranjan, 1994; Sutton & Barto, 2nd ed., section 6.4):
    ``r + gamma Q(s', a')`` for the next action ``a'``, chosen before the
    update and then taken."""

    def td(x: TDInputs):
        return 0, sarsa_td_error(
            x.q_tm1[0], x.a_tm1, x.r_t, x.discount_t, x.q_t[0], x.a_t
        )

    return Algorithm("sarsa", 1, True, _first, _first, td)


def expected_sarsa() -> Algorithm:
    """Expected Sarsa (van Seijen et al., 2009; Sutton & Barto, 2nd ed.,
    section 6.6): ``r + gamma sum_a pi(a | s') Q(s', a)`` under the
    epsilon-greedy policy."""

    def td(x: TDInputs):
        probs = epsilon_greedy_probs(
            x.q_t[0], x.epsilon_t, x.legal_t, tie_break=x.tie_break
        )
        return 0, expected_sarsa_td_error(
            x.q_tm1[0], x.a_tm1, x.r_t, x.discount_t, x.q_t[0], probs
        )

    return Algorithm("expected_sarsa", 1, False, _first, _first, td)


def double_q_learning() -> Algorithm:
    """Double Q-learning (van Hasselt, 2010; Sutton & Barto, 2nd ed., section
    6.7): epsilon-greedy on ``Q1 + Q2``; each step a fair coin picks the table
    to update, which selects the next action while the other evaluates it."""

    def act_values(rows: tuple) -> jax.Array:
        return rows[0] + rows[1]

    def greedy_table(tables: tuple) -> jax.Array:
        return (tables[0] + tables[1]) / 2

    def td(x: TDInputs):
        which = (x.coin & jnp.uint32(1)).astype(jnp.int32)
        pick_b = which == 1
        selector = jnp.where(pick_b, x.q_t[1], x.q_t[0])
        value = jnp.where(pick_b, x.q_t[0], x.q_t[1])
        q_tm1 = jnp.where(pick_b, x.q_tm1[1], x.q_tm1[0])
        a_star = greedy(selector, x.legal_t, tie_break=x.tie_break, tie_bits=x.tie_bits)
        td = double_q_td_error(
            q_tm1, x.a_tm1, x.r_t, x.discount_t, value, selector, a_star
        )
        if x.legal_t is not None:  # no legal action: nothing to bootstrap from
            td = jnp.where(jnp.any(x.legal_t), td, _bootstrapped(x, 0.0 * x.r_t))
        return which, td

    return Algorithm("double_q_learning", 2, False, act_values, greedy_table, td)


ALGORITHMS: dict[str, Callable[[], Algorithm]] = {
    "q_learning": q_learning,
    "sarsa": sarsa,
    "expected_sarsa": expected_sarsa,
    "double_q_learning": double_q_learning,
}


def algorithm(name: str) -> Algorithm:
    """The :class:`Algorithm` called ``name`` (one of ``ALGORITHMS``).

    Raises:
      ValueError: for an unknown name.
    """
    if name not in ALGORITHMS:
        raise ValueError(
            f"algorithm={name!r} is not supported; allowed: {', '.join(ALGORITHMS)}"
        )
    return ALGORITHMS[name]()
