"""PRNG keys as the loop takes them: typed keys and legacy ``uint32[2]`` keys."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike


def key_bits(key: jax.Array) -> jax.Array:
    """Two uint32 words of a key's data (a threefry block's output)."""
    return jax.random.key_data(key).reshape(-1)[:2]


def as_key(key: ArrayLike) -> jax.Array:
    """Accepts typed keys (``jax.random.key``) and legacy ``uint32[2]`` keys."""
    if isinstance(key, jax.Array) and jax.dtypes.issubdtype(
        key.dtype, jax.dtypes.prng_key
    ):
        if key.shape != ():
            raise ValueError(
                f"key must be a single PRNG key, got shape {key.shape}; vmap over"
                " keys for several seeds"
            )
        return key
    shape = getattr(key, "shape", None)
    dtype = getattr(key, "dtype", None)
    if shape != (2,) or dtype is None or not jnp.issubdtype(dtype, jnp.unsignedinteger):
        raise ValueError(
            "key must be a jax.random.key(...) or a legacy jax.random.PRNGKey"
            f" (uint32, shape (2,)); got {type(key).__name__} with shape {shape}"
            f" and dtype {dtype}"
        )
    return jax.random.wrap_key_data(jnp.asarray(key, jnp.uint32))
