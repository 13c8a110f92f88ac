"""The Double Q-learning temporal-difference error, for one transition."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from qjax._checks import check_rank
from qjax._select import max_and_argmax, take


def double_q_td_error(
    q_tm1: ArrayLike,
    a_tm1: ArrayLike,
    r_t: ArrayLike,
    discount_t: ArrayLike,
    q_t_value: ArrayLike,
    q_t_selector: ArrayLike,
    a_t_star: ArrayLike | None = None,
) -> jax.Array:
    """``r_t + discount_t * q_t_value[argmax q_t_selector] - q_tm1[a_tm1]``.

    Double Q-learning (van Hasselt, 2010; Sutton & Barto, 2nd ed., section
    6.7) keeps two tables: the one being updated selects the next action, the
    other evaluates it, which removes Q-learning's maximization bias. Same
    arguments as ``rlax.double_q_learning``.

    Args:
      q_tm1: Q-values of the updated table at the state the action was taken
        in, ``(num_actions,)``.
      a_tm1: the action taken, int scalar.
      r_t: the reward received.
      discount_t: the discount on the next state's value (0 cuts it).
      q_t_value: the other table's Q-values at the next state.
      q_t_selector: the updated table's Q-values at the next state.
      a_t_star: optional: the selected action already computed (for a random
        tie-break or a legal-action mask); default ``argmax(q_t_selector)``,
        ties to the lowest action.

    Returns:
      float scalar TD error.
    """
    q_tm1, q_t_value, q_t_selector = (
        jnp.asarray(x) for x in (q_tm1, q_t_value, q_t_selector)
    )
    check_rank(
        "double_q_td_error",
        ["q_tm1", "q_t_value", "q_t_selector", "a_tm1", "r_t", "discount_t"],
        [q_tm1, q_t_value, q_t_selector, a_tm1, r_t, discount_t],
        [1, 1, 1, 0, 0, 0],
    )
    if a_t_star is None:
        a_t_star = max_and_argmax(q_t_selector)[1]
    bootstrap = jax.lax.optimization_barrier(discount_t * take(q_t_value, a_t_star))
    return (r_t + bootstrap) - take(q_tm1, a_tm1)
