"""Action selection: epsilon-greedy over one row of the Q-table."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from qjax._checks import check_rank
from qjax._tables import max_and_argmax


def greedy(q_values: ArrayLike) -> jax.Array:
    """The greedy action: ``argmax(q_values)``, ties to the lowest action.

    Args:
      q_values: float array of shape ``(num_actions,)``.

    Returns:
      int32 scalar action.
    """
    q_values = jnp.asarray(q_values)
    check_rank("greedy", ["q_values"], [q_values], [1])
    return max_and_argmax(q_values)[1]


def epsilon_greedy(
    key: jax.Array, q_values: ArrayLike, epsilon: ArrayLike
) -> jax.Array:
    """Epsilon-greedy action selection, as in the article's ``select_action``.

    With probability ``epsilon`` the action is drawn uniformly from all actions
    (``environment.action_space.sample()``); otherwise it is the greedy action,
    ties going to the lowest action like ``np.argmax``. See Sutton & Barto,
    "Reinforcement Learning: An Introduction" (2nd ed.), section 2.2.

    Both random decisions come from one 64-bit draw: the top 24 bits of the
    first word give the uniform number compared with ``epsilon``, the second
    word picks the random action.

    Args:
      key: a PRNG key, used once.
      q_values: float array of shape ``(num_actions,)``.
      epsilon: exploration probability in ``[0, 1]``.

    Returns:
      int32 scalar action in ``[0, num_actions)``.

    Example:
      >>> import jax, jax.numpy as jnp, qjax
      >>> int(qjax.epsilon_greedy(jax.random.key(0), jnp.array([0.0, 1.0]), 0.0))
      1
    """
    q_values = jnp.asarray(q_values)
    check_rank("epsilon_greedy", ["q_values", "epsilon"], [q_values, epsilon], [1, 0])
    return epsilon_greedy_from_bits(
        jax.random.bits(key, (2,), jnp.uint32), q_values, epsilon
    )


def epsilon_greedy_from_bits(
    bits: ArrayLike, q_values: ArrayLike, epsilon: ArrayLike
) -> jax.Array:
    """:func:`epsilon_greedy` driven by two given random uint32 words.

    Args:
      bits: uint32 array of shape ``(2,)``: the first word decides exploration
        (its top 24 bits as a uniform number in [0, 1)), the second picks the
        random action.
      q_values: float array of shape ``(num_actions,)``.
      epsilon: exploration probability in ``[0, 1]``.

    Returns:
      int32 scalar action.
    """
    q_values = jnp.asarray(q_values)
    num_actions = q_values.shape[0]
    # A float in [0, 1) on a 2**-24 grid, exact in float32.
    uniform = (bits[0] >> 8).astype(jnp.float32) * jnp.float32(2.0**-24)
    # For the small action counts of classic control the modulo bias is at most
    # num_actions / 2**32 (none for powers of two).
    random_action = (bits[1] % jnp.uint32(num_actions)).astype(jnp.int32)
    return jnp.where(uniform < epsilon, random_action, greedy(q_values))
