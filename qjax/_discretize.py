"""The article's discretizer: continuous observations to bucket indices."""

from __future__ import annotations

import chex
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from qjax._config import Config


def discretize(obs: ArrayLike, config: Config) -> jax.Array:
    """Maps one observation to one bucket index per dimension.

    This is ``bucketize_state_value`` from "Balancing CartPole with Machine
    Learning" (Sean Saito). For dimension ``i`` with ``n`` buckets and bounds
    ``[lo, hi]`` (``config.obs_low[i]``, ``config.obs_high[i]``): values at or
    below ``lo`` go to bucket 0, values at or above ``hi`` to bucket ``n - 1``,
    and values in between to ``round(scaling * x - offset)`` with
    ``scaling = (n - 1) / (hi - lo)``, ``offset = (n - 1) * lo / (hi - lo)`` and
    rounding half to even (Python's ``round``). The index is clipped into
    ``[0, n - 1]``, so NaN and infinities still give a valid bucket.

    Args:
      obs: float observation of shape ``(obs_dim,)``; one observation, ``vmap``
        for a batch.
      config: the :class:`~qjax.Config` with ``buckets``, ``obs_low``, ``obs_high``.

    Returns:
      int32 array of shape ``(obs_dim,)``.

    Example:
      >>> import qjax, jax.numpy as jnp
      >>> qjax.discretize(jnp.array([0.0, 0.0, 0.05, -0.3]), qjax.Config()).tolist()
      [0, 0, 3, 1]
    """
    obs = jnp.asarray(obs, jnp.float32)
    chex.assert_shape(obs, (len(config.buckets),))
    n = jnp.asarray(np.asarray(config.buckets, np.float32))
    lo = jnp.stack([jnp.asarray(b, jnp.float32) for b in config.obs_low])
    hi = jnp.stack([jnp.asarray(b, jnp.float32) for b in config.obs_high])
    width = hi - lo
    offset = (n - 1.0) * lo / width
    scaling = (n - 1.0) / width
    inside = jnp.round(scaling * obs - offset)  # jnp.round is half to even.
    index = jnp.where(obs <= lo, 0.0, jnp.where(obs >= hi, n - 1.0, inside))
    # NaN passes neither comparison and rounds to NaN: the clip keeps it in range.
    index = jnp.clip(jnp.nan_to_num(index, nan=0.0), 0.0, n - 1.0)
    return index.astype(jnp.int32)


def state_index(bucket_index: ArrayLike, config: Config) -> jax.Array:
    """Flattens per-dimension bucket indices into one row index of the Q-table.

    Row-major (C order), so ``q_table.reshape(-1, num_actions)[state_index(b)]``
    equals ``q_table[tuple(b)]``.

    Args:
      bucket_index: int array of shape ``(obs_dim,)`` from :func:`discretize`.
      config: the :class:`~qjax.Config`.

    Returns:
      int32 scalar in ``[0, config.num_states)``.
    """
    bucket_index = jnp.asarray(bucket_index, jnp.int32)
    strides = np.cumprod((config.buckets[1:] + (1,))[::-1])[::-1].astype(np.int32)
    return jnp.sum(bucket_index * jnp.asarray(strides)).astype(jnp.int32)
