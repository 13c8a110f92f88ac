"""Short-axis selection primitives that stay elementwise under ``vmap``.

On the CPU, XLA vectorizes elementwise code across a batch of seeds well, but
a reduction over a short axis (the ``max`` or ``argmax`` over two actions) or a
select among a few slots becomes a slow loop. These helpers unroll such axes
into chains of ``select``s, which fuse with the surrounding arithmetic; past
``UNROLL_MAX`` entries they fall back to ordinary reductions and indexing. Both
paths return identical values.

A leaf module (rlax's ``_src`` style): the TD rules, the policies and the
training loop all read their tables through it, and it imports nothing of qjax.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

# Up to this many rows (or actions) are read with an unrolled select chain.
UNROLL_MAX = 64


def take(values: jax.Array, index: jax.Array) -> jax.Array:
    """``values[index]`` along the leading axis, ``index`` an int scalar."""
    if values.shape[0] > UNROLL_MAX:
        return values[index]
    index = jnp.clip(index, 0, values.shape[0] - 1).astype(jnp.int32)
    return jax.lax.select_n(jnp.broadcast_to(index, values.shape[1:]), *list(values))


def max_and_argmax(values: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``(max(values), argmax(values))`` of a 1-D array; ties to the lowest index."""
    if values.shape[0] > UNROLL_MAX:
        return jnp.max(values), jnp.argmax(values).astype(jnp.int32)
    best, best_index = values[0], jnp.int32(0)
    for i in range(1, values.shape[0]):
        # Strictly greater, so the first of equal values wins (like np.argmax);
        # NaN never wins, also like np.argmax only for finite tables.
        better = values[i] > best
        best = jnp.where(better, values[i], best)
        best_index = jnp.where(better, jnp.int32(i), best_index)
    return best, best_index
