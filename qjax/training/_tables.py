"""How the training loop carries a small Q-table through its per-transition body.

:class:`QCells` holds one scalar per cell, or one array (see its
docstring and :func:`cellwise`). The short-axis primitives it is read with
(:func:`take`, :func:`max_and_argmax`) live in :mod:`qjax._select`, below the
algorithms; they are re-exported here for the loop.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp

from qjax._select import (
    UNROLL_MAX,
    linear_row,
    linear_set,
    linear_set_each,
    max_and_argmax,
    set_cells,
    take,
)

__all__ = [
    "CELLWISE_MAX",
    "UNROLL_MAX",
    "QCells",
    "cellwise",
    "max_and_argmax",
    "take",
]


def seed_zeros(like: jax.Array, dtype: Any = None) -> jax.Array:
    """Zeros shaped like ``like`` that vary with the seed as ``like`` does.

    ``jnp.zeros_like`` of a value batched by ``vmap`` is one unbatched zero;
    as the initial value of a ``lax.scan`` carry that the body then makes
    per-seed, it costs the scan's batching rule a second pass over the whole
    transition body (about a fifth of tracing the chunk). A select on a
    constant true predicate keeps ``like``'s batching (and, under
    ``shard_map``, its variance), and XLA folds it to the zeros.
    """
    dtype = like.dtype if dtype is None else dtype
    return jnp.where(True, jnp.zeros((), dtype), like.astype(dtype))


# Q-tables of at most this many cells may be carried cell by cell (QCells).
CELLWISE_MAX = 64
# A CELLWISE_MAX this large forces every table cell by cell, also in a body of
# many kernels (``benchmarks/layouts.py`` sets it per process); 0 forces arrays.
FORCED = 10**9


# Tables of at most this many cells (256 KiB of float32 per seed, so a block
# of 64 seeds stays within the 64 MiB of a loop compiled as one kernel, see
# qjax.runners._xla) of tasks with discrete observations (and of continuous
# tasks that round alike, up to ROUNDS_ALIKE_LANE_MAX) are written lane by
# lane (qjax._select.set_cells) rather than by a scatter, so that their loops
# compile as one kernel (a scatter keeps a loop kernel by kernel).
# ``benchmarks/layouts.py`` and ``bench.py --tasks`` measure the layouts;
# a 64-seed block of Taxi's 3,000 cells passed the 1 MiB limit of earlier
# versions and ran kernel by kernel, far slower.
# Tasks with continuous observations keep the scatter for tables of more than
# CELLWISE_MAX cells unless their dynamics round alike both ways
# (EnvAdapter.rounds_alike: CartPole's, MountainCar-v0's, Acrobot's) and the
# table is at most ROUNDS_ALIKE_LANE_MAX cells: a loop compiled as one kernel
# rounds some float dynamics differently from one run kernel by kernel
# (Pendulum's, see qjax.runners._xla), and whether a loop fits one kernel
# depends on how many seeds it carries, so their results would depend on the
# batch. Tile coded, the lane writes replace a scatter of one row per tiling.
# Small tables (CartPole's 18 x 2), whose loops are one kernel either way,
# are written lane by lane whatever the task.
LANE_WRITE_MAX = 65536
# A continuous task whose dynamics round alike is written lane by lane only up
# to this many cells: past it, a loop of one kernel over the larger table ran
# slower than the scatter's loop of kernels (64-seed vmap(train) of
# MountainCar-v0 side by side: a 20 x 20 grid 2.0x, 40 x 40 1.14x, 60 x 60
# 1.0x, its default 80 x 80 0.78x; tile coded, 16 tilings' 8,112 cells, 2.0x).
ROUNDS_ALIKE_LANE_MAX = 8192


def cellwise(num_states: int, num_actions: int, *, one_kernel: bool) -> bool:
    """Whether a table is small enough, in a body of one kernel, to be carried
    cell by cell rather than as one array written by a scatter.

    :class:`QCells` writes such a table lane by lane as one array instead,
    unless ``CELLWISE_MAX`` is ``FORCED`` (``benchmarks/layouts.py``): that
    keeps the loop one kernel too, compiles faster, and costs an elementwise
    pass over the whole table (an eligibility trace's) one operation rather
    than one per cell. Side by side on CartPole-v0 (1,024 seeds, the same
    bits): Q-learning 1.0 to 1.45x, Expected Sarsa 1.1 to 1.2x, Dyna-Q 1.7x,
    Sarsa(lambda) 5.7x and Q(lambda) 8.6x the rate of cell by cell.

    Cell by cell pays only for a small table in a body that XLA compiles as
    one kernel (see ``qjax.runners._xla``): the cells are then values of one
    loop over the seeds, while a gather and a scatter split the loop into
    kernels. But each cell costs a select per transition and each row read a
    chain of selects as long as the table, and a body with a scatter anyway
    (``one_kernel`` False: the log of a large pool of episode starts, for
    tasks with short episodes) runs kernel by kernel, where every cell costs
    kernels. ``benchmarks/layouts.py`` (1,024-seed studies) measured cell by
    cell against one array: CartPole-v0's 18 x 2 table (one kernel) 2.0x as
    fast, Double Q-learning's two of them 1.2x; FrozenLake-v1's 16 x 4 (pool
    of 9, kernel by kernel) 0.30x; CliffWalking-v1's 48 x 4 and
    FrozenLake8x8-v1's 64 x 4 (one kernel) 0.17x and 0.18x, with compiles 5
    and 6 times as long; Blackjack-v1's 380 x 2 0.20x (compile 87 s against
    12 s); Acrobot-v1's 324 x 3 did not finish in 150 s (as one array: 17 s).

    Args:
      num_states, num_actions: the table's shape.
      one_kernel: whether the rest of the body is free of scatters.
    """
    cells = num_states * num_actions
    return cells <= CELLWISE_MAX and (one_kernel or CELLWISE_MAX >= FORCED)


def _like(value: Any, cell: jax.Array) -> jax.Array:
    """``value`` as a pending write of a table whose cells are like ``cell``:
    its dtype, and under ``shard_map`` varying with the seeds as the cells do
    (a constant written, as a model's discount, would otherwise change the
    loop carry's type). XLA folds the select."""
    return jnp.where(True, jnp.asarray(value, cell.dtype), cell)


class QCells:
    """A Q-table inside the training loop's body: cell by cell, or one array.

    A table is one ``(num_states, num_actions)`` array, read with a gather
    and written lane by lane (``by_lane``, and every small table in a body
    of one kernel, such as CartPole's 18 x 2: see :func:`cellwise`) or with
    a scatter (the larger tables of continuous tasks whose dynamics do not
    round alike in both of XLA's emitters, Pendulum's and
    MountainCarContinuous's, and those of more than
    ``ROUNDS_ALIKE_LANE_MAX`` cells of tasks that do: MountainCar-v0's 80 x
    80 grid, Acrobot's tile coding). With ``CELLWISE_MAX`` set to ``FORCED``
    (``benchmarks/layouts.py``) a small table is carried instead as a tuple
    of per-cell scalars, so that under ``vmap`` each cell is one small array
    across seeds. A write is then kept pending, as ``(cell, value)``, and
    applied at the next transition: every cell's new value is a select on
    the pending pair and only reads carried values, instead of each cell
    recomputing the whole update. Every layout holds the same values.

    A tile-coded table (``tilings > 1``, Sutton & Barto, 2nd ed., sections
    9.5.4 and 10.1) is always one array, and a state is then int32
    ``(tilings,)`` rows, one per tiling: :meth:`row` is their linear value
    ``sum_i q[s_i]`` (added in a fixed order, ``qjax._select.linear_row``)
    and :meth:`set` spreads a change over the active rows evenly, so the
    tabular TD updates become linear semi-gradient ones with step size
    ``alpha / tilings`` per weight.

    Args:
      num_states: rows of the flat table (>= 1).
      num_actions: columns of the flat table (>= 1).
      one_kernel: whether the rest of the loop body is free of scatters (so
        XLA compiles it as one kernel, where carrying cells pays).
      tilings: tilings of a tile-coded table (1: not tile coded).
      by_lane: write the table lane by lane (``qjax._select.set_cells``)
        rather than by a scatter, for tables of at most ``LANE_WRITE_MAX``
        cells (a small table in a body of one kernel is, regardless).

    Attributes:
      num_states, num_actions, tilings: as given.
      by_lane: bool, whether writes go lane by lane.
      cellwise: bool, whether the table is carried cell by cell.

    Example:
      >>> import jax.numpy as jnp
      >>> from qjax.internal import QCells
      >>> cells = QCells(18, 2)  # CartPole-v0's table
      >>> q = cells.unpack(jnp.zeros((18, 2)))
      >>> q = cells.set(q, jnp.int32(3), jnp.int32(1), 0.5)
      >>> cells.by_lane, cells.cellwise, cells.row(q, jnp.int32(3)).tolist()
      (True, False, [0.0, 0.5])
    """

    def __init__(
        self,
        num_states: int,
        num_actions: int,
        *,
        one_kernel: bool = True,
        tilings: int = 1,
        by_lane: bool = False,
    ):
        self.num_states, self.num_actions = num_states, num_actions
        self.tilings = tilings
        # A small table in a body of one kernel (see cellwise) is written lane
        # by lane whatever the observations: the loop stays one kernel.
        small = tilings == 1 and cellwise(
            num_states, num_actions, one_kernel=one_kernel
        )
        self.by_lane = (by_lane or small) and num_states * num_actions <= LANE_WRITE_MAX
        # A table written lane by lane keeps its loop one kernel as one array,
        # which is faster than cell by cell (FrozenLake-v1's 16 x 4 1.6x,
        # DeepSea's 1.2x, Catch's and UmbrellaChain's 1.1x; a bandit's alike).
        self.cellwise = small and CELLWISE_MAX >= FORCED

    def _write(self, q: jax.Array, state, action, value) -> jax.Array:
        if self.by_lane:
            return set_cells(q, state, action, value)
        return q.at[state, action].set(value)

    def unpack(self, q_table: jax.Array) -> Any:
        """The body's form of a flat ``(num_states, num_actions)`` table."""
        if not self.cellwise:
            return q_table
        cells = tuple(q_table.reshape(-1)[i] for i in range(q_table.size))
        # No write pending; zeros derived from the table vary with the seed
        # (also under shard_map).
        return cells, seed_zeros(cells[0], jnp.int32) - 1, seed_zeros(cells[0])

    def _applied(self, q: Any) -> tuple:
        cells, cell, value = q
        return tuple(jnp.where(cell == i, value, old) for i, old in enumerate(cells))

    def pack(self, q: Any) -> jax.Array:
        """Back to the flat ``(num_states, num_actions)`` table."""
        if not self.cellwise:
            return q
        return jnp.stack(self._applied(q)).reshape(self.num_states, self.num_actions)

    def row(self, q: Any, state: jax.Array) -> jax.Array:
        """``q_table[state]``, shape ``(num_actions,)``; tile coded, the sum
        of the rows ``state`` (int ``(tilings,)``)."""
        if jnp.ndim(state) == 1:
            return linear_row(q, state)
        if not self.cellwise:
            return q[state]
        cells = self._applied(q)
        index = jnp.clip(state, 0, self.num_states - 1)
        a = self.num_actions
        return jnp.stack(
            [jax.lax.select_n(index, *cells[action::a]) for action in range(a)]
        )

    def set(self, q: Any, state: jax.Array, action: jax.Array, value) -> Any:
        """``q_table.at[state, action].set(value)``; tile coded, each active
        cell moves by ``(value - row(q, state)[action]) / tilings``."""
        if jnp.ndim(state) == 1:
            return linear_set(q, state, action, value, by_lane=self.by_lane)
        if not self.cellwise:
            return self._write(q, state, action, value)
        cells = self._applied(q)
        return cells, state * self.num_actions + action, _like(value, cells[0])

    def set_where(
        self, q: Any, state: jax.Array, action: jax.Array, value, enabled
    ) -> Any:
        """:meth:`set` where ``enabled``, the table unchanged elsewhere."""
        if jnp.ndim(state) == 1:
            return linear_set(q, state, action, value, enabled, by_lane=self.by_lane)
        if not self.cellwise:
            old = q[state, action]
            return self._write(q, state, action, jnp.where(enabled, value, old))
        cell = jnp.where(enabled, state * self.num_actions + action, -1)
        cells = self._applied(q)
        return cells, cell, _like(value, cells[0])

    def set_each(self, q: Any, state: jax.Array, action: jax.Array, value) -> Any:
        """Each active cell of ``(state, action)`` set to ``value / tilings``
        (a replacing trace, Sutton & Barto section 12.7); :meth:`set` for a
        table that is not tile coded."""
        if jnp.ndim(state) == 1:
            return linear_set_each(q, state, action, value, by_lane=self.by_lane)
        return self.set(q, state, action, value)

    def map(self, fn: Any, *qs: Any) -> Any:
        """``fn(*tables)`` over whole tables, cell by cell: ``fn`` must be
        elementwise (an eligibility trace's decay, ``Q + alpha * delta * e``).

        Returns one table in this layout (no write pending).
        """
        if not self.cellwise:
            return fn(*qs)
        applied = [self._applied(q) for q in qs]
        cells = tuple(fn(*cell) for cell in zip(*applied, strict=True))
        return cells, seed_zeros(cells[0], jnp.int32) - 1, seed_zeros(cells[0])
