"""Action selection over one row of a Q-table: greedy and epsilon-greedy.

Two options beyond the article's rule:

* ``legal``: a bool mask, one flag per action (pgx's ``legal_action_mask``).
  Exploration draws only legal actions, and the greedy action and the max
  range only over legal ones. A row whose mask is all False is a terminal
  state, with no action to take: its value is 0 (:func:`max_value`, and
  :func:`epsilon_greedy_probs` puts no mass anywhere, so an expectation
  under it is 0), never the ``-inf`` of a masked max, and
  :func:`greedy` returns action 0 there, which the loop never takes. A
  user's own masked max should use :func:`max_value` for the same reason.
* ``tie_break="random"``: the greedy action is drawn uniformly among the
  maximizers, as Sutton & Barto's experiments assume; ``"first"`` (the
  default) takes the lowest one, like the article's ``np.argmax``.

Random draws come from given uint32 words, so that the training loop can key
them by each seed's own counters.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from qjax._checks import check_rank
from qjax._select import max_and_argmax

TIE_BREAKS = ("first", "random")


def _uniform(word: jax.Array) -> jax.Array:
    """A float in [0, 1) on a 2**-24 grid (exact in float32), from a uint32."""
    return (word >> 8).astype(jnp.float32) * jnp.float32(2.0**-24)


def _kth(flags: list[jax.Array], k: jax.Array) -> jax.Array:
    """The index of the ``k``-th True entry of ``flags`` (k counted from 0)."""
    index, seen = jnp.int32(0), jnp.int32(0)
    for i, flag in enumerate(flags):
        hit = flag & (seen == k)
        index = jnp.where(hit, jnp.int32(i), index)
        seen = seen + flag.astype(jnp.int32)
    return index


def _uniform_among(flags: jax.Array, word: jax.Array) -> jax.Array:
    """An index drawn uniformly among the True entries of ``flags``."""
    count = jnp.maximum(jnp.sum(flags.astype(jnp.int32)), 1)
    k = (word % count.astype(jnp.uint32)).astype(jnp.int32)
    if flags.shape[0] > 64:
        cumulative = jnp.cumsum(flags.astype(jnp.int32))
        return jnp.argmax(flags & (cumulative == k + 1)).astype(jnp.int32)
    return _kth([flags[i] for i in range(flags.shape[0])], k)


def masked_values(q_values: jax.Array, legal: jax.Array | None) -> jax.Array:
    """``q_values`` with illegal actions at -inf (unchanged without a mask)."""
    if legal is None:
        return q_values
    return jnp.where(legal, q_values, -jnp.inf)


def max_value(q_values: ArrayLike, legal: ArrayLike | None = None) -> jax.Array:
    """``max_a q_values[a]`` over the legal actions (0 if none is legal).

    A row with no legal action is a terminal state: its value is 0, never the
    ``-inf`` of a masked max, so a bootstrap from it adds nothing.

    Args:
      q_values: float ``(num_actions,)``.
      legal: optional bool ``(num_actions,)``; None: every action is legal.

    Returns:
      A scalar of ``q_values``' dtype.

    Example:
      >>> import jax.numpy as jnp, qjax
      >>> q = jnp.array([1.0, 3.0, 2.0])
      >>> float(qjax.algorithms.max_value(q, jnp.array([True, False, True])))
      2.0
      >>> float(qjax.algorithms.max_value(q, jnp.array([False, False, False])))
      0.0
    """
    q_values = jnp.asarray(q_values)
    if legal is None:
        return max_and_argmax(q_values)[0]
    legal = jnp.asarray(legal, jnp.bool_)
    best = max_and_argmax(masked_values(q_values, legal))[0]
    return jnp.where(jnp.any(legal), best, jnp.zeros_like(best))


def greedy(
    q_values: ArrayLike,
    legal: ArrayLike | None = None,
    *,
    tie_break: str = "first",
    tie_bits: ArrayLike | None = None,
) -> jax.Array:
    """The greedy action: ``argmax(q_values)`` over the legal actions.

    Args:
      q_values: float array of shape ``(num_actions,)``.
      legal: optional bool ``(num_actions,)``; only True actions are chosen.
      tie_break: ``"first"`` (the lowest maximizer, like ``np.argmax``) or
        ``"random"`` (uniform among the maximizers, drawn from ``tie_bits``).
      tie_bits: a uint32 scalar, required with ``tie_break="random"``.

    Returns:
      int32 scalar action (0 for a row with no legal action).

    Raises:
      ValueError: if ``q_values`` is not rank 1, ``tie_break`` is not one of
        ``TIE_BREAKS``, or ``tie_break="random"`` comes without ``tie_bits``.

    Example:
      >>> import jax.numpy as jnp, qjax
      >>> int(qjax.algorithms.greedy(jnp.array([1.0, 3.0, 3.0])))
      1
      >>> int(qjax.algorithms.greedy(jnp.array([1.0, 3.0, 3.0]),
      ...                            jnp.array([True, False, True])))
      2
    """
    q_values = jnp.asarray(q_values)
    check_rank("greedy", ["q_values"], [q_values], [1])
    if tie_break not in TIE_BREAKS:
        raise ValueError(f"greedy: tie_break={tie_break!r}; allowed: {TIE_BREAKS}")
    values = masked_values(q_values, None if legal is None else jnp.asarray(legal))
    if tie_break == "first":
        return max_and_argmax(values)[1]
    if tie_bits is None:
        raise ValueError("greedy: tie_break='random' needs tie_bits (a uint32)")
    best = max_and_argmax(values)[0]
    maximizers = values == best
    if legal is not None:
        maximizers = maximizers & jnp.asarray(legal)
    return _uniform_among(maximizers, jnp.asarray(tie_bits, jnp.uint32))


def epsilon_greedy(
    key: jax.Array,
    q_values: ArrayLike,
    epsilon: ArrayLike,
    legal: ArrayLike | None = None,
    *,
    tie_break: str = "first",
) -> jax.Array:
    """Epsilon-greedy action selection, as in the article's ``select_action``.

    With probability ``epsilon`` the action is drawn uniformly from the legal
    actions (all of them without a mask: ``environment.action_space.sample()``);
    otherwise it is the greedy action (see :func:`greedy`). Sutton & Barto,
    "Reinforcement Learning: An Introduction" (2nd ed.), section 2.2.

    Args:
      key: a PRNG key, used once.
      q_values: float array of shape ``(num_actions,)``.
      epsilon: exploration probability in ``[0, 1]``.
      legal: optional bool ``(num_actions,)``.
      tie_break: ``"first"`` or ``"random"``.

    Returns:
      int32 scalar action in ``[0, num_actions)``.

    Raises:
      ValueError: if ``q_values`` is not rank 1 or ``epsilon`` not a scalar
        (and as :func:`greedy` for ``tie_break``).

    References:
      Sutton & Barto (2018), section 2.2 (epsilon-greedy action selection).

    Example:
      >>> import jax, jax.numpy as jnp, qjax
      >>> q = jnp.array([0.0, 1.0])
      >>> int(qjax.algorithms.epsilon_greedy(jax.random.key(0), q, 0.0))
      1
    """
    q_values = jnp.asarray(q_values)
    check_rank("epsilon_greedy", ["q_values", "epsilon"], [q_values, epsilon], [1, 0])
    # Two words unless a random tie-break needs a third (so the article's
    # draws are those of earlier versions).
    bits = jax.random.bits(key, (2 if tie_break == "first" else 3,), jnp.uint32)
    tie_bits = bits[2] if tie_break != "first" else None
    return epsilon_greedy_from_bits(
        bits[:2], q_values, epsilon, legal, tie_break=tie_break, tie_bits=tie_bits
    )


def epsilon_greedy_from_bits(
    bits: ArrayLike,
    q_values: ArrayLike,
    epsilon: ArrayLike,
    legal: ArrayLike | None = None,
    *,
    tie_break: str = "first",
    tie_bits: ArrayLike | None = None,
) -> jax.Array:
    """:func:`epsilon_greedy` driven by given random uint32 words.

    Args:
      bits: uint32 ``(2,)``: the first word decides exploration (its top 24
        bits as a uniform number in [0, 1)), the second picks the random
        action.
      q_values: float array of shape ``(num_actions,)``.
      epsilon: exploration probability in ``[0, 1]``.
      legal: optional bool ``(num_actions,)``.
      tie_break: ``"first"`` or ``"random"``.
      tie_bits: uint32 scalar for a random tie-break; None: the second word
        of ``bits``. That word picks the action only when the first one says
        explore, so a greedy choice leaves it unused and independent of the
        first: the tie-break is uniform among the maximizers without a
        random word of its own.

    Returns:
      int32 scalar action.

    Raises:
      ValueError: as :func:`greedy`, for a ``tie_break`` it does not know.

    Example:
      >>> import jax.numpy as jnp, qjax
      >>> q = jnp.array([0.0, 1.0, 0.0])
      >>> explore = jnp.array([0, 5], jnp.uint32)  # uniform 0.0 < epsilon
      >>> int(qjax.algorithms.epsilon_greedy_from_bits(explore, q, 0.5))  # 5 % 3
      2
      >>> exploit = jnp.array([0xFFFFFFFF, 5], jnp.uint32)  # uniform ~1.0
      >>> int(qjax.algorithms.epsilon_greedy_from_bits(exploit, q, 0.5))
      1
    """
    q_values = jnp.asarray(q_values)
    num_actions = q_values.shape[0]
    explore = _uniform(bits[0]) < epsilon
    if legal is None:
        # For the small action counts of classic control the modulo bias is at
        # most num_actions / 2**32 (none for powers of two).
        random_action = (bits[1] % jnp.uint32(num_actions)).astype(jnp.int32)
    else:
        random_action = _uniform_among(jnp.asarray(legal, jnp.bool_), bits[1])
    if tie_break == "first" and legal is None:
        best = max_and_argmax(q_values)[1]
    else:
        if tie_bits is None:
            tie_bits = bits[1]
        best = greedy(q_values, legal, tie_break=tie_break, tie_bits=tie_bits)
    return jnp.where(explore, random_action, best)


def epsilon_greedy_probs(
    q_values: ArrayLike,
    epsilon: ArrayLike,
    legal: ArrayLike | None = None,
    *,
    tie_break: str = "first",
) -> jax.Array:
    """The probabilities of :func:`epsilon_greedy`'s actions, ``(num_actions,)``.

    ``epsilon / L`` on each of the ``L`` legal actions, plus ``1 - epsilon`` on
    the greedy action (split evenly among the maximizers with
    ``tie_break="random"``); all zeros for a terminal row (no legal action).
    Expected Sarsa's expectation is under these.

    Args:
      q_values: float ``(num_actions,)``.
      epsilon: exploration probability in ``[0, 1]`` (a scalar).
      legal: optional bool ``(num_actions,)``; None: every action is legal.
      tie_break: ``"first"`` (all greedy mass on the lowest maximizer) or
        ``"random"`` (split evenly among the maximizers).

    Returns:
      ``(num_actions,)`` of ``q_values``' dtype, summing to 1 (0 for a row
      with no legal action).

    References:
      Sutton & Barto (2018), sections 2.2 and 6.6.

    Example:
      >>> import jax.numpy as jnp, qjax
      >>> probs = qjax.algorithms.epsilon_greedy_probs(jnp.array([0.0, 1.0, 0.0]), 0.3)
      >>> [round(float(p), 4) for p in probs]
      [0.1, 0.8, 0.1]
    """
    q_values = jnp.asarray(q_values)
    n = q_values.shape[0]
    legal = jnp.ones((n,), jnp.bool_) if legal is None else jnp.asarray(legal)
    count = jnp.maximum(jnp.sum(legal.astype(jnp.float32)), 1.0)
    explore = jnp.where(legal, epsilon / count, 0.0)
    values = masked_values(q_values, legal)
    if tie_break == "first":
        greedy_mass = jax.nn.one_hot(max_and_argmax(values)[1], n)
        # A terminal row (no legal action) has no greedy action either.
        greedy_mass = jnp.where(jnp.any(legal), greedy_mass, 0.0)
    else:
        best = max_and_argmax(values)[0]
        maximizers = ((values == best) & legal).astype(jnp.float32)
        greedy_mass = maximizers / jnp.maximum(jnp.sum(maximizers), 1.0)
    return (explore + (1.0 - epsilon) * greedy_mass).astype(q_values.dtype)
