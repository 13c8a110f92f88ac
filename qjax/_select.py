"""Short-axis selection primitives that stay elementwise under ``vmap``.

On the CPU, XLA vectorizes elementwise code across a batch of seeds well, but
a reduction over a short axis (the ``max`` or ``argmax`` over two actions) or a
select among a few slots becomes a slow loop. These helpers unroll such axes
into chains of ``select``s, which fuse with the surrounding arithmetic; past
``UNROLL_MAX`` entries they fall back to ordinary reductions and indexing. Both
paths return identical values.

:func:`linear_row` and :func:`linear_set` read and write a tile-coded table
(a state is several rows, its value their sum) in a fixed order.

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


def sum_in_order(values: jax.Array) -> jax.Array:
    """``values[0] + values[1] + ...`` along the leading axis, added one after
    another in this order (never a tree reduction whose order XLA may choose
    by batch size), so a single seed and a batch of seeds give the same bits."""
    total = values[0]
    for i in range(1, values.shape[0]):
        total = total + values[i]
    return total


@jax.custom_batching.custom_vmap
def set_cells(values: jax.Array, rows: jax.Array, cols: jax.Array, new) -> jax.Array:
    """``values.at[rows, cols].set(new)`` (in-bounds indices), written lane by
    lane under ``vmap``.

    A batched scatter splits XLA:CPU's compilation of a small loop into one
    kernel (see ``qjax.runners._xla``); under ``vmap`` this writes each lane's
    cells with dynamic update slices in a loop over the lanes, which keeps the
    loop one kernel. The values are the scatter's. ``rows`` and ``cols`` are
    int scalars or arrays of one shape (a tile-coded state's rows), ``new``
    broadcasts to them; indices must be in bounds (a dynamic update slice
    clamps where a scatter drops) and distinct within a lane.
    """
    return values.at[rows, cols].set(new)


@set_cells.def_vmap
def _set_cells_by_lane(axis_size, in_batched, values, rows, cols, new):
    def lanes(x, batched):
        x = jnp.asarray(x)
        return x if batched else jnp.broadcast_to(x, (axis_size, *x.shape))

    values, rows, cols, new = map(lanes, (values, rows, cols, new), in_batched)
    shape = jnp.broadcast_shapes(rows.shape[1:], cols.shape[1:], new.shape[1:])

    def each(x):  # (axis_size, k): the lane's cells, in order
        x = x.reshape(axis_size, *(1,) * (len(shape) + 1 - x.ndim), *x.shape[1:])
        return jnp.broadcast_to(x, (axis_size, *shape)).reshape(axis_size, -1)

    rows, cols, new = map(each, (rows, cols, new))
    new = new.astype(values.dtype)
    rest = (0,) * (values.ndim - 3)
    one = (1,) * values.ndim

    def write(i, values):
        for j in range(rows.shape[1]):
            start = (i, rows[i, j], cols[i, j], *rest)
            values = jax.lax.dynamic_update_slice(values, new[i, j].reshape(one), start)
        return values

    return jax.lax.fori_loop(0, axis_size, write, values), True


def linear_row(values: jax.Array, rows: jax.Array) -> jax.Array:
    """``sum_i values[rows[i]]``: the action values of binary features.

    With tile coding (Sutton & Barto, 2nd ed., sections 9.5.4 and 10.1) a
    state activates one row per tiling and its action values are
    ``q(s, a, w) = sum_i w[rows[i], a]``, summed by :func:`sum_in_order`.

    Args:
      values: float ``(num_rows, num_actions)``, the weights.
      rows: int ``(k,)``, the active rows (``k >= 1``).

    Returns:
      ``(num_actions,)``, the sum of the ``k`` rows.
    """
    return sum_in_order(values[rows])


def linear_set(
    values: jax.Array,
    rows: jax.Array,
    action: jax.Array,
    value,
    enabled=None,
    *,
    by_lane: bool = False,
) -> jax.Array:
    """Moves the linear value of ``(rows, action)`` to ``value``, evenly.

    Each active weight changes by ``(value - q(s, a)) / k``, ``k`` the number
    of rows: a tabular update ``Q[s, a] <- Q[s, a] + alpha * delta`` becomes
    the linear semi-gradient one, ``w_i += (alpha / k) * delta`` for each
    active feature (Sutton & Barto, 2nd ed., section 10.1, step size
    ``alpha / k`` for ``k`` tilings). The rows must be distinct (one per
    tiling). Where ``enabled`` is False (if given) nothing changes.
    ``by_lane``: written by :func:`set_cells` (same values).
    """
    old = values[rows, action]
    step = (value - sum_in_order(old)) / rows.shape[0]
    new = old + step
    if enabled is not None:
        new = jnp.where(enabled, new, old)
    if by_lane:
        return set_cells(values, rows, action, new)
    return values.at[rows, action].set(new)


def linear_set_each(
    values: jax.Array,
    rows: jax.Array,
    action: jax.Array,
    value,
    *,
    by_lane: bool = False,
) -> jax.Array:
    """Sets each active weight of ``(rows, action)`` to ``value / k``, so that
    their linear value is ``value``: a replacing trace's ``z_i = 1`` for each
    active feature (Sutton & Barto, 2nd ed., section 12.7) in the units of
    :func:`linear_set`'s ``alpha / k`` step."""
    share = jnp.asarray(value, values.dtype) / rows.shape[0]
    if by_lane:
        return set_cells(values, rows, action, share)
    return values.at[rows, action].set(jnp.broadcast_to(share, rows.shape))
