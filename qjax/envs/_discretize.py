"""The article's discretizer: continuous observations to bucket indices."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from qjax._checks import check_config, check_shape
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

    The result is exactly the article's function run on Gym's float32
    observations with NumPy 2 (``offset`` and ``scaling`` are Python floats,
    ``scaling * x - offset`` a float32 operation): qjax finds, once per bounds,
    the float32 values where that index steps up (``config.bucket_edges``) and
    compares against them, so no rounding inside JAX can move a value across a
    bucket edge. (Only a config built from traced bounds, inside a jitted
    function, falls back to the formula in float32.)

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
    check_config(config, "discretize")
    if config.discrete:
        raise ValueError(
            f"discretize: {config.env_id} is Discrete; its observation is the table"
            " row already (see table_row)"
        )
    obs = jnp.asarray(obs, jnp.float32)
    check_shape(
        "discretize",
        "obs",
        obs,
        (len(config.buckets),),
        f"one value per feature of {config.env_id}; vmap for a batch",
    )
    # One dimension at a time: under vmap each stays a contiguous array across
    # seeds, which vectorizes better on the CPU than a (seeds, obs_dim) block.
    return jnp.stack(
        [
            _bucket(obs[i], config.obs_low[i], config.obs_high[i], n, edges)
            for i, (n, edges) in enumerate(
                zip(config.buckets, config.bucket_edges, strict=True)
            )
        ]
    )


def _bucket(x: jax.Array, lo, hi, n: int, edges) -> jax.Array:
    """The article's bucket index of one value (see :func:`discretize`)."""
    if n == 1:
        return jnp.zeros(jnp.shape(x), jnp.int32)
    lo32, hi32 = jnp.asarray(lo, jnp.float32), jnp.asarray(hi, jnp.float32)
    if edges is not None:  # count the edges passed (qjax.envs._buckets)
        inside = sum(
            (x >= jnp.asarray(e, jnp.float32)).astype(jnp.int32) for e in edges
        )
    else:  # bounds that were traced when the config was built: the formula
        width = hi32 - lo32
        # The barrier keeps XLA from fusing the product into the difference
        # (a fused multiply-add rounds once, the article rounds twice).
        product = jax.lax.optimization_barrier((n - 1) / width * x)
        value = jnp.round(product - (n - 1) * lo32 / width)
        inside = jnp.clip(jnp.where(jnp.isnan(value), 0.0, value), 0, n - 1)
        inside = inside.astype(jnp.int32)
    index = jnp.where(x <= lo32, 0, jnp.where(x >= hi32, n - 1, inside))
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
    check_shape(
        "state_index",
        "bucket_index",
        bucket_index,
        (len(config.buckets),),
        "one bucket index per feature",
    )
    # Horner's scheme, unrolled: a sum over a short axis would not vectorize.
    flat = bucket_index[0]
    for i, n in enumerate(config.buckets[1:], start=1):
        flat = flat * n + bucket_index[i]
    return flat


def table_row(features: ArrayLike, config: Config) -> jax.Array:
    """The Q-table row of one task's features (see :class:`~qjax.envs.EnvAdapter`).

    A Box task's features go through :func:`discretize` and
    :func:`state_index`; a Discrete task's features are the row already.

    Args:
      features: what the adapter's ``reset``/``step`` return for one state.
      config: the :class:`~qjax.Config`.

    Returns:
      int32 scalar in ``[0, config.num_states)``.
    """
    if config.discrete:
        row = jnp.asarray(features, jnp.int32).reshape(())
        return jnp.clip(row, 0, config.num_states - 1)
    return state_index(discretize(features, config), config)
