"""The Sarsa temporal-difference error, for one transition."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from qjax._checks import check_rank
from qjax._select import take


def sarsa_td_error(
    q_tm1: ArrayLike,
    a_tm1: ArrayLike,
    r_t: ArrayLike,
    discount_t: ArrayLike,
    q_t: ArrayLike,
    a_t: ArrayLike,
) -> jax.Array:
    """``r_t + discount_t * q_t[a_t] - q_tm1[a_tm1]``: Sarsa's TD error.

    The next action ``a_t`` is the one the policy will take, chosen before
    the update (Rummery & Niranjan, 1994; Sutton & Barto, 2nd ed., section
    6.4). Same arguments as ``rlax.sarsa``.

    Args:
      q_tm1: Q-values at the state the action was taken in, ``(num_actions,)``.
      a_tm1: the action taken, int scalar.
      r_t: the reward received.
      discount_t: the discount on the next state's value (0 cuts it).
      q_t: Q-values at the next state, ``(num_actions,)``.
      a_t: the next action, int scalar.

    Returns:
      float scalar TD error.

    Example:
      >>> import jax.numpy as jnp, qjax
      >>> float(qjax.sarsa_td_error(jnp.array([1.0, 2.0]), 0, 1.0, 0.5,
      ...                           jnp.array([4.0, 6.0]), 1))
      3.0
    """
    q_tm1, q_t = jnp.asarray(q_tm1), jnp.asarray(q_t)
    check_rank(
        "sarsa_td_error",
        ["q_tm1", "q_t", "a_tm1", "r_t", "discount_t", "a_t"],
        [q_tm1, q_t, a_tm1, r_t, discount_t, a_t],
        [1, 1, 0, 0, 0, 0],
    )
    # Rounded before the sum in every compilation (see td_error).
    bootstrap = jax.lax.optimization_barrier(discount_t * take(q_t, a_t))
    return (r_t + bootstrap) - take(q_tm1, a_tm1)
