"""Short-axis primitives that stay elementwise under ``vmap``.

On the CPU, XLA vectorizes elementwise code across a batch of seeds well, but
a reduction over a short axis (the ``max`` or ``argmax`` over two actions) or a
select among a few slots becomes a slow loop. These helpers unroll such axes
into chains of ``select``s, which fuse with the surrounding arithmetic; past
``UNROLL_MAX`` entries they fall back to ordinary reductions and indexing. Both
paths return identical values.

:class:`QCells` is how the training loop carries a small Q-table through its
per-transition body: one scalar per cell (see the note in ``qjax.training._train``).
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp

# Up to this many rows (or actions) are read with an unrolled select chain.
UNROLL_MAX = 64
# Q-tables of at most this many cells are carried cell by cell (QCells).
CELLWISE_MAX = 64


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


class QCells:
    """A Q-table inside the training loop's body: cell by cell, or one array.

    A table of at most ``CELLWISE_MAX`` cells (CartPole's 18 x 2) is carried
    as a tuple of per-cell scalars, so that under ``vmap`` each cell is one
    small array across seeds. A write is then kept pending, as ``(cell,
    value)``, and applied at the next transition: every cell's new value is a
    select on the pending pair and only reads carried values, instead of each
    cell recomputing the whole update. Larger tables (MountainCar's or
    Pendulum's tilings) stay one ``(num_states, num_actions)`` array, read
    with a gather and written with a scatter. Both layouts hold the same
    values.
    """

    def __init__(self, num_states: int, num_actions: int):
        self.num_states, self.num_actions = num_states, num_actions
        self.cellwise = num_states * num_actions <= CELLWISE_MAX

    def unpack(self, q_table: jax.Array) -> Any:
        """The body's form of a flat ``(num_states, num_actions)`` table."""
        if not self.cellwise:
            return q_table
        cells = tuple(q_table.reshape(-1)[i] for i in range(q_table.size))
        # No write pending; zeros derived from the table vary with the seed
        # (also under shard_map).
        return cells, jnp.zeros_like(cells[0], jnp.int32) - 1, jnp.zeros_like(cells[0])

    def _applied(self, q: Any) -> tuple:
        cells, cell, value = q
        return tuple(jnp.where(cell == i, value, old) for i, old in enumerate(cells))

    def pack(self, q: Any) -> jax.Array:
        """Back to the flat ``(num_states, num_actions)`` table."""
        if not self.cellwise:
            return q
        return jnp.stack(self._applied(q)).reshape(self.num_states, self.num_actions)

    def row(self, q: Any, state: jax.Array) -> jax.Array:
        """``q_table[state]``, shape ``(num_actions,)``."""
        if not self.cellwise:
            return q[state]
        cells = self._applied(q)
        index = jnp.clip(state, 0, self.num_states - 1)
        a = self.num_actions
        return jnp.stack(
            [jax.lax.select_n(index, *cells[action::a]) for action in range(a)]
        )

    def set(self, q: Any, state: jax.Array, action: jax.Array, value) -> Any:
        """``q_table.at[state, action].set(value)``."""
        if not self.cellwise:
            return q.at[state, action].set(value)
        return self._applied(q), state * self.num_actions + action, value

    def set_where(
        self, q: Any, state: jax.Array, action: jax.Array, value, enabled
    ) -> Any:
        """:meth:`set` where ``enabled``, the table unchanged elsewhere."""
        if not self.cellwise:
            old = q[state, action]
            return q.at[state, action].set(jnp.where(enabled, value, old))
        cell = jnp.where(enabled, state * self.num_actions + action, -1)
        return self._applied(q), cell, value
