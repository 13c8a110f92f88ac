"""One chunk of the loop for one seed: ``CHUNK_STEPS`` transitions in a
``lax.scan``, then the episodes that ended written into the seed's records.

The random bits of transition ``n`` are ``key_data(fold_in(act_key, n))``,
keyed by the seed's own transition counter; with JAX's default threefry keys
they are computed inside the loop body (``qjax.training._random``), otherwise
in bulk per chunk. So the result depends only on the key and the config,
never on chunking, batching or where a run was checkpointed.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp

from qjax._config import Config
from qjax._select import set_cells, take
from qjax.envs import Discrete
from qjax.training import _random, _transition
from qjax.training._keys import key_bits
from qjax.training._state import TrainState, episode_start
from qjax.training._tables import ROUNDS_ALIKE_LANE_MAX, QCells, seed_zeros
from qjax.training._transition import Chunk, begin_episode, end_chunk, transition

# Transitions per lax.scan chunk: a seed wastes at most this many after it stops.
CHUNK_STEPS = 64
# Transitions per iteration of the compiled scan loop.
SCAN_UNROLL = 1


# --- one chunk -----------------------------------------------------------------------
#
# The per-transition body runs CHUNK_STEPS times per chunk, so its shape sets
# the speed on the CPU. XLA's CPU runtime runs a loop body as a sequence of
# small kernels, one after the other while every buffer they touch is at most
# 512 bytes, through a thread pool otherwise; for kernels of a few nanoseconds
# that hand-off costs more than the work (the README's performance section
# has the figures). So the body carries only per-seed scalars (under vmap:
# one array element per seed): the loop state's fields that change per
# transition, the Q-table (laid out by qjax.training._tables.QCells), and
# the random bits, computed in the body from the seed's counter one
# transition ahead (qjax.training._random) rather than sliced from a
# per-chunk array. With blocks of up to 128 seeds (qjax.runners._study) no
# buffer exceeds 512 bytes.


def lane_writes(config: Config) -> bool:
    """Whether the task's tables are written lane by lane (see
    ``qjax.training._tables.LANE_WRITE_MAX``): its observation is a row
    itself (a ``Discrete`` one), or its dynamics round alike in a loop of one
    kernel and kernel by kernel (``EnvAdapter.rounds_alike``), so that how a
    loop compiles cannot change its results, and its table is at most
    ``ROUNDS_ALIKE_LANE_MAX`` cells."""
    if isinstance(config.env.features, Discrete):
        return True
    cells = config.num_states * config.num_actions
    return config.env.rounds_alike and cells <= ROUNDS_ALIKE_LANE_MAX


def _is_table(leaf: Any, table: QCells) -> bool:
    return tuple(jnp.shape(leaf)) == (table.num_states, table.num_actions)


def _unpack(table: QCells, state: Any) -> Any:
    """The algorithm's state with each ``(num_states, num_actions)`` leaf in
    the body's form."""
    return jax.tree.map(lambda x: table.unpack(x) if _is_table(x, table) else x, state)


def _pack(table: QCells, like: Any, body: Any) -> Any:
    """Back from :func:`_unpack`'s form, leaf by leaf of ``like``."""
    return jax.tree.map(
        lambda x, b: table.pack(b) if _is_table(x, table) else b, like, body
    )


def run_lane_chunk(ts: TrainState, config: Config) -> TrainState:
    """Advances one seed by ``CHUNK_STEPS`` transitions (fewer if it stops).

    The computation of one lane; :func:`qjax.internal.run_chunk` runs it as
    the lanes of a batch (see ``qjax.training._lanes``).
    """
    # Episode starts for the next RESET_POOL episodes; a waiting seed takes the
    # first one right away.
    old = ts.running
    if _transition.starts_in_body(config, ts.reset_key):
        return _run_body_starts(ts, config)
    size = _transition.reset_pool(config, CHUNK_STEPS)
    small = size <= _transition.TUPLE_POOL_MAX
    if small:
        pool = tuple(
            episode_start(config, ts.reset_key, old.episode + 1 + i)
            for i in range(size)
        )
    else:
        pool = jax.vmap(
            lambda i: episode_start(config, ts.reset_key, old.episode + 1 + i)
        )(jnp.arange(size, dtype=jnp.int32))
    begin = old.waiting & ~old.stopped
    # A large pool logs its episodes with a scatter, so the loop is not one
    # kernel and the table is faster as one array (see QCells).
    table = QCells(
        config.num_states,
        config.num_actions,
        one_kernel=small,
        tilings=config.tilings,
        by_lane=lane_writes(config),
    )
    first = pool[0] if small else jax.tree.map(lambda leaf: leaf[0], pool)
    run = begin_episode(old, first, begin)._replace(
        algorithm_state=_unpack(table, old.algorithm_state),
        waiting=seed_zeros(old.waiting),
    )

    def empty(like):
        if small:
            return (seed_zeros(like),) * (size + 1)
        return jnp.broadcast_to(seed_zeros(like), (size + 1,))

    chunk = Chunk(
        first_episode=run.episode,
        used=begin.astype(jnp.int32),
        log_length=empty(old.time_step),
        log_return=empty(old.episode_return),
        log_streak=empty(old.streak),
        log_td=None if old.td_sum is None else empty(old.td_sum),
        log_td_abs=None if old.td_sum is None else empty(old.td_sum),
        log_value_error=None if old.value_error is None else empty(old.value_error),
    )
    # The random bits of transition n are key_data(fold_in(act_key, n)).
    if _random.is_threefry(ts.act_key):
        # Computed in the body, from the seed's transition counter, one
        # transition ahead (so the bits are a carried buffer, not recomputed by
        # every kernel that reads them).
        k0, k1 = (jax.random.key_data(ts.act_key)[i] for i in range(2))

        def bits_at(num_steps):
            n = num_steps.astype(jnp.uint32)
            return _random.threefry2x32(k0, k1, jnp.zeros_like(n), n)

        def body(carry, _):
            run, chunk, bits = carry
            run, chunk, step = transition(config, table, pool, (run, chunk), bits)
            return (run, chunk, bits_at(run.num_steps)), step

        (run, chunk, _), steps = jax.lax.scan(
            body, (run, chunk, bits_at(run.num_steps)), None,
            length=CHUNK_STEPS, unroll=SCAN_UNROLL,
        )  # fmt: skip
    else:  # another PRNG implementation: the chunk's bits in bulk
        counters = old.num_steps + jnp.arange(CHUNK_STEPS, dtype=jnp.int32)
        xs = jax.vmap(lambda n: key_bits(jax.random.fold_in(ts.act_key, n)))(counters)

        def body(carry, bits):
            run, chunk, step = transition(config, table, pool, carry, bits)
            return (run, chunk), step

        (run, chunk), steps = jax.lax.scan(
            body, (run, chunk), xs, length=CHUNK_STEPS, unroll=SCAN_UNROLL
        )
    run, chunk = end_chunk(run, chunk)
    tables = _pack(table, old.algorithm_state, run.algorithm_state)
    run = run._replace(algorithm_state=tables)
    ts = _record(ts._replace(running=run), chunk, old.stopped, config)
    return _write_steps(ts, steps)


def _run_body_starts(ts: TrainState, config: Config) -> TrainState:
    """:func:`run_lane_chunk` with episode starts computed in the body
    (``_transition.BodyStarts``): no pool, no waiting, and each transition's
    :class:`~qjax.training._transition.Ended` written into the records after
    the scan."""
    old = ts.running
    starts = _transition.BodyStarts(jax.random.key_data(ts.reset_key))
    table = QCells(
        config.num_states,
        config.num_actions,
        one_kernel=True,
        tilings=config.tilings,
        by_lane=lane_writes(config),
    )
    # A seed waiting since the last chunk begins its episode at the first
    # transition, as it would at any other.
    run = old._replace(algorithm_state=_unpack(table, old.algorithm_state))
    k0, k1 = (jax.random.key_data(ts.act_key)[i] for i in range(2))

    def bits_at(num_steps):
        n = num_steps.astype(jnp.uint32)
        return _random.threefry2x32(k0, k1, jnp.zeros_like(n), n)

    def body(carry, _):
        run, bits = carry
        run, ended, step = transition(config, table, starts, (run, None), bits)
        return (run, bits_at(run.num_steps)), (ended, step)

    (run, _), (ended, steps) = jax.lax.scan(
        body, (run, bits_at(run.num_steps)), None,
        length=CHUNK_STEPS, unroll=SCAN_UNROLL,
    )  # fmt: skip
    run = run._replace(
        waiting=run.waiting & ~run.stopped,
        algorithm_state=_pack(table, old.algorithm_state, run.algorithm_state),
    )
    ts = _write_steps(ts._replace(running=run), steps)
    if config.env.threshold is not None:
        ts = _track_solved_ended(ts, ended, config)
    if ts.episode_length is None:
        return ts
    index = jnp.where(ended.ended, ended.episode, config.max_episodes)
    logs = (ended.length, ended.episode_return, ended.streak, ended.td, ended.td_abs)
    return _write_records(ts, index, *logs, ended.value_error)


def _write_steps(ts: TrainState, steps) -> TrainState:
    """The per-step records with a chunk's :class:`StepRecord` outputs
    written at their transitions' places (an inactive transition's place is
    past the end: written nowhere). None: no per-step records."""
    if steps is None or ts.step_rewards is None:
        return ts
    ts = ts._replace(
        step_rewards=ts.step_rewards.at[steps.index].set(steps.reward, mode="drop")
    )
    if ts.step_optimal is None:
        return ts
    return ts._replace(
        step_optimal=ts.step_optimal.at[steps.index].set(steps.optimal, mode="drop")
    )


def _write_records(
    ts: TrainState, index, length, returns, streak, td, td_abs, value_error=None
):
    """The per-episode records with ``values[i]`` written at episode
    ``index[i]`` (an index past ``max_episodes`` writes nothing); the logs
    are arrays or tuples of per-slot scalars."""

    def write(buffer, values):
        values = jnp.stack(values) if isinstance(values, tuple) else values
        return buffer.at[index].set(values, mode="drop")

    ts = ts._replace(
        episode_length=write(ts.episode_length, length),
        episode_returns=write(ts.episode_returns, returns),
        episode_streak=write(ts.episode_streak, streak),
    )
    if ts.episode_value_error is not None:
        ts = ts._replace(episode_value_error=write(ts.episode_value_error, value_error))
    if ts.episode_td_error is None:
        return ts
    return ts._replace(
        episode_td_error=write(ts.episode_td_error, td),
        episode_td_abs=write(ts.episode_td_abs, td_abs),
    )


def _track_solved_ended(ts: TrainState, ended, config: Config) -> TrainState:
    """:func:`_track_solved` over a chunk's transitions, in order (a loop of
    its own, outside the transitions' kernel).

    The window's sum is taken once per chunk and then moved by each return
    written into the ring buffer (the one cell a transition can change, read
    and written lane by lane), instead of summing all ``window`` returns after
    every transition: that sum was a reduction per transition, which kept the
    loop from compiling as one kernel and cost a third of a FrozenLake
    study's time. For integer returns (every task with a threshold but
    MountainCarContinuous) every partial sum is exact, so the rule decides as
    before; otherwise the sum is the exact one at each chunk's start, moved by
    at most ``CHUNK_STEPS`` rounded steps.
    """
    window, threshold = config.env.window, config.env.threshold

    def one(i, carry):
        recent, total, solved = carry
        episode, here = ended.episode[i], ended.ended[i]
        cell = episode % window
        old = take(recent, cell)[0]
        new = jnp.where(here, ended.episode_return[i], old)
        recent = set_cells(recent, cell, 0, new)
        total = total + (new - old)  # + 0 where nothing ended
        reached = (episode + 1 >= window) & (total / window >= threshold)
        solved = jnp.where(here & (solved < 0) & reached, episode + 1 - window, solved)
        return recent, total, solved

    # (window, 1): a column, so that set_cells writes one cell of it per lane.
    recent = ts.recent_returns[:, None]
    recent, _, solved = jax.lax.fori_loop(
        0, CHUNK_STEPS, one, (recent, jnp.sum(ts.recent_returns), ts.solved_episode)
    )
    return ts._replace(recent_returns=recent[:, 0], solved_episode=solved)


def _record(ts: TrainState, chunk: Chunk, was_stopped, config: Config) -> TrainState:
    """Writes the episodes that ended during a chunk into the per-seed records."""
    # Log slots 0 .. num_ended-1 hold episodes first_episode, first_episode+1, ...
    first_episode = chunk.first_episode
    run = ts.running
    ended_last = (run.stopped & ~was_stopped) | run.waiting
    num_ended = run.episode - first_episode + ended_last
    slots = len(chunk.log_return) if isinstance(chunk.log_return, tuple) else None
    if slots is None:
        slots = chunk.log_return.shape[0]
    if config.env.threshold is not None:
        # A task without a threshold is never solved, and its window of recent
        # returns is read by nothing: it is left out of the program (a pool of
        # one start per transition, as Blackjack's, would repeat it 65 times).
        ts = _track_solved(ts, chunk, num_ended, slots, config)
    if ts.episode_length is None:
        return ts
    slot_ids = jnp.arange(slots)
    index = jnp.where(
        slot_ids < num_ended, first_episode + slot_ids, config.max_episodes
    )
    logs = (chunk.log_length, chunk.log_return, chunk.log_streak)
    return _write_records(
        ts, index, *logs, chunk.log_td, chunk.log_td_abs, chunk.log_value_error
    )


def _track_solved(
    ts: TrainState, chunk: Chunk, num_ended, slots: int, config: Config
) -> TrainState:
    """Gym's solve rule, episode by episode: the ring buffer of the last
    ``window`` returns, and the first episode of a window that reached the
    task's threshold."""
    spec = config.env
    window = spec.window
    first_episode = chunk.first_episode
    recent, solved = ts.recent_returns, ts.solved_episode
    for slot in range(slots):
        episode = first_episode + slot
        ended = slot < num_ended
        recent = jnp.where(
            ended, recent.at[episode % window].set(chunk.log_return[slot]), recent
        )
        reached = (episode + 1 >= window) & (jnp.sum(recent) / window >= spec.threshold)
        solved = jnp.where(ended & (solved < 0) & reached, episode + 1 - window, solved)
    return ts._replace(recent_returns=recent, solved_episode=solved)
