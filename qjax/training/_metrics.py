"""Gym's "solved" rule over a sequence of episode returns."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike


def solved_episode(
    episode_return: ArrayLike,
    num_episodes: ArrayLike,
    threshold: ArrayLike,
    window: int = 100,
) -> jax.Array:
    """Gym's "episodes before solve" for one seed.

    The first episode ``e`` such that the returns of episodes ``e .. e+window-1``
    average at least ``threshold``, counting only windows that lie entirely
    inside the ``num_episodes`` episodes that ran (the rule of Gym's CartPole-v0
    leaderboard: solved at an average of 195 over 100 consecutive episodes).

    Args:
      episode_return: float array ``(max_episodes,)``.
      num_episodes: int scalar, how many leading entries ran.
      threshold: the average return to reach (``inf``: never solved).
      window: static number of consecutive episodes.

    Returns:
      int32 scalar episode index, or -1 if no window qualifies.

    Example:
      >>> import jax.numpy as jnp, qjax
      >>> returns = jnp.array([10.0] * 5 + [200.0] * 100)
      >>> int(qjax.training.solved_episode(returns, 105, 195.0))
      3
    """
    returns = jnp.asarray(episode_return, jnp.float32)
    (max_episodes,) = returns.shape
    if window > max_episodes:
        return jnp.int32(-1)
    cumulative = jnp.concatenate([jnp.zeros((1,), jnp.float32), jnp.cumsum(returns)])
    window_sum = cumulative[window:] - cumulative[:-window]
    starts = jnp.arange(max_episodes - window + 1)
    ok = jnp.logical_and(
        window_sum / window >= threshold, starts + window <= num_episodes
    )
    return jnp.where(jnp.any(ok), jnp.argmax(ok), -1).astype(jnp.int32)
