"""The article's training loop: ``train(key, config) -> TrainResult``.

The loop runs one *transition* at a time, so the work grows with the steps a
seed actually takes: :func:`run_chunk` advances ``CHUNK_STEPS`` transitions with
``lax.scan`` and :func:`run_until_stopped` repeats chunks in a
``lax.while_loop`` until the seed stops (its streak exceeded ``streak_to_end``
or it ran ``max_episodes`` episodes). A stopped seed is frozen, exactly as the
article breaks out of its loop.

Two things keep the per-transition cost low under ``vmap``, without changing
what is computed:

* Work that the article does once per episode (drawing the next initial state,
  the episode's exploration and learning rates) is done in bulk once per chunk,
  for the next ``RESET_POOL`` episodes. A seed that ends more episodes than that
  within one chunk waits, idle, for the next chunk; since every random draw is
  keyed by the seed's own step or episode counter, waiting changes nothing but
  time.
* The random bits of transition ``n`` are ``key_data(fold_in(act_key, n))``,
  keyed by the seed's own transition counter; with JAX's default threefry keys
  they are computed inside the loop body (``qjax.training._random``), otherwise in bulk
  per chunk. Per-episode records are written once per chunk.
* Inside a chunk the loop carries only per-seed scalars, the Q-table cell by
  cell (see the note above ``_Running``).

So the result depends only on the key and the config, never on chunking,
batching or where a run was checkpointed. The loop is split into
:func:`init_state`, :func:`run_chunk` and :func:`finalize` so that callers can
drive it chunk by chunk: the seed-study runner compacts stopped seeds away
between chunks, and the command line checkpoints the :class:`TrainState`.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from qjax._config import Config, check_config
from qjax.algorithms import TDInputs, algorithm, epsilon_greedy_from_bits
from qjax.training import _random
from qjax.training._rows import table_row
from qjax.training._schedules import log_decay_schedule
from qjax.training._tables import QCells, take

# Transitions per lax.scan chunk: a seed wastes at most this many after it stops.
CHUNK_STEPS = 64
# Episode starts prepared per chunk (see the module docstring).
RESET_POOL = 3
# Transitions per iteration of the compiled scan loop.
SCAN_UNROLL = 1


class TrainState(NamedTuple):
    """Everything the loop carries for one seed (shapes for one seed).

    Attributes:
      q_tables: the algorithm's tables (one; two for Double Q-learning), each
        float32 ``(num_states, num_actions)``, flat over buckets.
      env_state: the gymnax environment state of the running episode.
      state: int32, Q-table row of the current observation.
      explore_rate: float32, epsilon of the running episode.
      learning_rate: float32, alpha of the running episode.
      episode: int32, index of the running episode (or of the one that just
        ended, while ``waiting``).
      time_step: int32, steps taken in the running episode.
      episode_return: float32, return so far in the running episode.
      streak: int32, consecutive episodes that reached ``solved_time``.
      num_steps: int32, transitions taken so far.
      stopped: bool, the seed has finished and is frozen.
      waiting: bool, an episode ended and the next one starts with the next chunk.
      act_key: PRNG key of the action draws (folded with ``num_steps``).
      reset_key: PRNG key of the episode starts (folded with the episode index).
      recent_returns: float32 ``(window,)``, ring buffer of the last returns.
      solved_episode: int32, Gym's episodes-before-solve so far, -1 if not yet.
      episode_length: int32 ``(max_episodes,)`` or None (summary-only runs).
      episode_returns: float32 ``(max_episodes,)`` or None.
      episode_streak: int32 ``(max_episodes,)`` or None.
      next_action: int32, the action chosen for the current state before the
        last update (Sarsa); None for other algorithms.
    """

    q_tables: tuple
    env_state: Any
    state: jax.Array
    explore_rate: jax.Array
    learning_rate: jax.Array
    episode: jax.Array
    time_step: jax.Array
    episode_return: jax.Array
    streak: jax.Array
    num_steps: jax.Array
    stopped: jax.Array
    waiting: jax.Array
    act_key: jax.Array
    reset_key: jax.Array
    recent_returns: jax.Array
    solved_episode: jax.Array
    episode_length: jax.Array | None
    episode_returns: jax.Array | None
    episode_streak: jax.Array | None
    next_action: jax.Array | None = None


class TrainResult(NamedTuple):
    """The outcome of :func:`train` for one seed (add a leading axis per vmap).

    Attributes:
      q_table: float32 ``buckets + (num_actions,)``: the table the greedy
        policy acts on (for Double Q-learning, the mean of its two tables).
      episode_length: int32 ``(max_episodes,)``, steps per episode, 0 if not run.
      episode_return: float32 ``(max_episodes,)``, return per episode, 0 if not run.
      explore_rate: float32 ``(max_episodes,)``, epsilon used, 0 if not run.
      learning_rate: float32 ``(max_episodes,)``, alpha used, 0 if not run.
      streak: int32 ``(max_episodes,)``, streak after each episode, 0 if not run.
      num_episodes: int32 scalar, episodes run before the loop stopped.
      num_steps: int32 scalar, transitions taken (the sum of ``episode_length``).
      solved_episode: int32 scalar, Gym's "episodes before solve": the first
        episode ``e`` such that episodes ``e .. e + 99`` average at least the
        task's threshold (195 for CartPole-v0); -1 if never.
      q_tables: float32 ``(num_tables,) + buckets + (num_actions,)``, every
        table the algorithm learned, for algorithms with more than one
        (Double Q-learning); None otherwise.

    In a summary-only study the five per-episode fields are None.
    """

    q_table: jax.Array
    episode_length: jax.Array | None
    episode_return: jax.Array | None
    explore_rate: jax.Array | None
    learning_rate: jax.Array | None
    streak: jax.Array | None
    num_episodes: jax.Array
    num_steps: jax.Array
    solved_episode: jax.Array
    q_tables: jax.Array | None = None


def schedules(config: Config):
    """The (exploration, learning-rate) schedules ``episode -> rate`` of a config.

    The article's schedules read the config's precomputed per-episode tables
    (``Config.explore_rates``/``learning_rates``), custom ones are called.
    """

    def table_or(rates, schedule, low, high):
        if schedule is not None:
            return schedule
        if rates is None:  # a config built from traced values
            return log_decay_schedule(low, high, config.decay_constant)
        table = jnp.asarray(rates, jnp.float32)
        return lambda episode: jnp.take(table, episode, mode="clip")

    explore = table_or(
        config.explore_rates,
        config.explore_schedule,
        config.min_explore_rate,
        config.max_explore_rate,
    )
    learn = table_or(
        config.learning_rates,
        config.learning_schedule,
        config.min_learning_rate,
        config.max_learning_rate,
    )
    return explore, learn


class _EpisodeStart(NamedTuple):
    env_state: Any
    state: jax.Array
    explore_rate: jax.Array
    learning_rate: jax.Array


def _episode_start(config: Config, reset_key: jax.Array, episode) -> _EpisodeStart:
    """Initial state and rates of ``episode`` (a pure function of its index)."""
    explore, learn = schedules(config)
    features, env_state = config.env.reset(jax.random.fold_in(reset_key, episode))
    return _EpisodeStart(
        env_state=env_state,
        state=table_row(features, config),
        explore_rate=jnp.asarray(explore(episode), jnp.float32),
        learning_rate=jnp.asarray(learn(episode), jnp.float32),
    )


def init_state(
    key: ArrayLike, config: Config, *, record_episodes: bool = True
) -> TrainState:
    """The loop state of one seed before its first transition.

    Args:
      key: PRNG key of the seed.
      config: the :class:`~qjax.Config`.
      record_episodes: keep per-episode arrays; False keeps only per-seed
        scalars (for studies of very many seeds).

    Returns:
      A :class:`TrainState`.
    """
    act_key, reset_key = jax.random.split(as_key(key))
    start = _episode_start(config, reset_key, jnp.int32(0))

    def per_episode(dtype):
        return jnp.zeros((config.max_episodes,), dtype) if record_episodes else None

    rule = algorithm(config.algorithm)
    table = jnp.zeros((config.num_states, config.num_actions), jnp.float32)
    return TrainState(
        q_tables=(table,) * rule.num_tables,
        env_state=start.env_state,
        state=start.state,
        explore_rate=start.explore_rate,
        learning_rate=start.learning_rate,
        episode=jnp.int32(0),
        time_step=jnp.int32(0),
        episode_return=jnp.float32(0.0),
        streak=jnp.int32(0),
        num_steps=jnp.int32(0),
        stopped=jnp.bool_(False),
        waiting=jnp.bool_(False),
        act_key=act_key,
        reset_key=reset_key,
        recent_returns=jnp.zeros((config.env.window,), jnp.float32),
        solved_episode=jnp.int32(-1),
        episode_length=per_episode(jnp.int32),
        episode_returns=per_episode(jnp.float32),
        episode_streak=per_episode(jnp.int32),
        next_action=jnp.int32(0) if rule.needs_next_action else None,
    )


# --- one chunk -----------------------------------------------------------------------
#
# The per-transition body runs CHUNK_STEPS times per chunk, so its shape sets
# the speed on the CPU. XLA's CPU runtime runs a loop body as a sequence of
# small kernels, one after the other while every buffer they touch is at most
# 512 bytes, through a thread pool otherwise; for kernels of a few nanoseconds
# that hand-off costs more than the work (the README's performance section
# has the figures). So the body carries only per-seed scalars (under vmap:
# one array element per seed): the loop state's fields that change per
# transition, the Q-table cell by cell (qjax.training._tables.QCells), and
# the random bits, computed in the body from the seed's counter one
# transition ahead (qjax.training._random) rather than sliced from a
# per-chunk array. With blocks of up to 128 seeds (qjax.runners._study) no
# buffer exceeds 512 bytes.


class _Running(NamedTuple):
    """The part of a :class:`TrainState` that a transition changes."""

    q: tuple  # per table: per-cell scalars (row-major) or the flat Q-table array
    env_state: Any
    state: jax.Array
    explore_rate: jax.Array
    learning_rate: jax.Array
    episode: jax.Array
    time_step: jax.Array
    episode_return: jax.Array
    streak: jax.Array
    num_steps: jax.Array
    stopped: jax.Array
    waiting: jax.Array
    next_action: jax.Array | None


class _Chunk(NamedTuple):
    """Per-chunk bookkeeping carried through the scan next to the loop state.

    Tuples hold one scalar per slot, so that under ``vmap`` every slot is a
    contiguous array across seeds (see ``qjax.training._tables``).
    """

    first_episode: jax.Array  # int32: the episode that log slot 0 describes
    used: jax.Array  # int32: pool entries taken so far
    log_length: tuple  # RESET_POOL + 1 int32: episodes ended in the chunk
    log_return: tuple  # RESET_POOL + 1 float32
    log_streak: tuple  # RESET_POOL + 1 int32


def _pick(pool: tuple, slot: jax.Array) -> Any:
    """``pool[slot]`` for a tuple of equal pytrees, as an elementwise select."""
    index = jnp.clip(slot, 0, len(pool) - 1).astype(jnp.int32)
    return jax.tree.map(lambda *leaves: jax.lax.select_n(index, *leaves), *pool)


def _transition(config: Config, table: QCells, pool: tuple, carry, bits):
    """One transition of the article's loop; a no-op for a stopped or waiting seed.

    ``carry`` is ``(run, chunk)``: a :class:`_Running` and a :class:`_Chunk`.
    Inside a chunk, ``run.waiting`` means "the previous transition ended an
    episode": this transition first logs that episode and begins the next one
    from the pool (if the pool has one left; otherwise the seed waits for the
    next chunk), then steps. Deferring the restart by half a step changes no
    result, and it lets every per-seed output read the carried flag instead of
    recomputing the end-of-episode test (see the note above).
    """
    run, chunk = carry
    spec = config.env

    # --- the episode that ended last transition: log it, begin the next one
    ended = run.waiting
    chunk = _log_ended(run, chunk)
    begin = ended & ~run.stopped & (chunk.used < RESET_POOL)
    fresh = _pick(pool, chunk.used)

    def start(fresh_value, old):
        return jnp.where(begin, fresh_value, old)

    run = run._replace(
        env_state=jax.tree.map(start, fresh.env_state, run.env_state),
        state=start(fresh.state, run.state),
        explore_rate=start(fresh.explore_rate, run.explore_rate),
        learning_rate=start(fresh.learning_rate, run.learning_rate),
        episode=run.episode + begin,
        time_step=start(0, run.time_step),
        episode_return=start(0.0, run.episode_return),
        waiting=ended & ~begin,
    )
    chunk = chunk._replace(used=chunk.used + begin)

    # --- one transition
    active = jnp.logical_not(run.stopped | run.waiting)
    rule = algorithm(config.algorithm)
    rows = tuple(table.row(q, run.state) for q in run.q)
    q_values = rule.act_values(rows)
    legal = None if spec.legal_actions is None else spec.legal_actions(run.env_state)
    # More random words of this transition, keyed by its bits: each use has
    # its own block, so that draws stay independent; XLA removes the blocks
    # that a configuration does not use.
    tie_bits, coin = _random.more_bits(bits, 1)
    env_key = jax.random.wrap_key_data(jnp.stack(_random.more_bits(bits, 2)))

    def policy(policy_bits, values, legal_now, tie):
        return epsilon_greedy_from_bits(
            policy_bits, values, run.explore_rate, legal_now,
            tie_break=config.tie_break, tie_bits=tie,
        )  # fmt: skip

    action = policy(bits, q_values, legal, tie_bits)
    if rule.needs_next_action:  # chosen before the last update (Sarsa)
        action = jnp.where(run.time_step == 0, action, run.next_action)
    features, env_state, reward, terminated, truncated = spec.step(
        env_key, run.env_state, action, config.num_actions
    )
    done = terminated | truncated
    next_state = table_row(features, config)

    discount = jnp.asarray(config.discount, jnp.float32)
    if config.bootstrap == "textbook":  # no bootstrap from a terminal state
        discount = jnp.where(terminated, 0.0, discount)
    # The article's target: bootstrap from the next state, even a terminal one.
    next_rows = tuple(table.row(q, next_state) for q in run.q)
    legal_t = None if spec.legal_actions is None else spec.legal_actions(env_state)
    next_action = None
    if rule.needs_next_action:
        next_bits = jnp.stack(_random.more_bits(bits, 3))
        next_tie = _random.more_bits(bits, 4)[0]
        next_action = policy(next_bits, rule.act_values(next_rows), legal_t, next_tie)
    which, td = rule.td_error(
        TDInputs(
            q_tm1=rows, a_tm1=action, r_t=reward, discount_t=discount,
            q_t=next_rows, a_t=next_action, epsilon_t=run.explore_rate,
            legal_t=legal_t, tie_break=config.tie_break, tie_bits=tie_bits,
            coin=coin,
        )
    )  # fmt: skip
    learning_rate = jnp.where(active, run.learning_rate, 0.0)
    # Round the step as written: XLA may fuse a product into the following sum
    # (one rounding instead of two) in some compilations and not in others,
    # and a batched run must give the same bits as a single seed.
    step = jax.lax.optimization_barrier(learning_rate * td)
    if rule.num_tables == 1:
        q = (table.set(run.q[0], run.state, action, take(rows[0], action) + step),)
    else:
        q = tuple(
            table.set_where(
                run.q[k], run.state, action, take(rows[k], action) + step, which == k
            )
            for k in range(rule.num_tables)
        )

    length = run.time_step + 1
    episode_return = run.episode_return + reward
    # The episode ends when the env says done, or when the article's loop over
    # max_time_steps runs out (then the streak is left as it was).
    over = active & (done | (length >= config.max_time_steps))
    if config.streak_return is None:  # the article: the episode lasted long
        counts = run.time_step >= config.solved_time
    else:
        counts = episode_return >= config.streak_return
    streak = jnp.where(active & done, jnp.where(counts, run.streak + 1, 0), run.streak)
    last = run.episode + 1 >= config.max_episodes
    if config.streak_to_end is not None:
        last = last | (streak > config.streak_to_end)

    def advance(new, old):  # the running episode goes on
        return jnp.where(active, new, old)

    run = _Running(
        q=q,
        env_state=jax.tree.map(advance, env_state, run.env_state),
        state=advance(next_state, run.state),
        explore_rate=run.explore_rate,
        learning_rate=run.learning_rate,
        episode=run.episode,
        time_step=advance(length, run.time_step),
        episode_return=advance(episode_return, run.episode_return),
        streak=streak,
        num_steps=run.num_steps + active,
        stopped=run.stopped | (over & last),
        waiting=run.waiting | over,
        next_action=None
        if next_action is None
        else jnp.where(active, next_action, run.next_action),
    )
    return run, chunk


def _log_ended(run: _Running, chunk: _Chunk) -> _Chunk:
    """Writes the episode that just ended (``run.waiting``) into its log slot.

    Idempotent: a seed that stays waiting or stopped rewrites the same values.
    """
    slot = run.episode - chunk.first_episode

    def log(buffer, value):
        return tuple(
            jnp.where(run.waiting & (slot == i), value, old)
            for i, old in enumerate(buffer)
        )

    return chunk._replace(
        log_length=log(chunk.log_length, run.time_step),
        log_return=log(chunk.log_return, run.episode_return),
        log_streak=log(chunk.log_streak, run.streak),
    )


def _end_chunk(run: _Running, chunk: _Chunk) -> tuple[_Running, _Chunk]:
    """Logs an episode that ended on a chunk's last transition."""
    chunk = _log_ended(run, chunk)
    # Between chunks, waiting means: an episode ended and the next one starts
    # with the next chunk (a stopped seed never waits).
    return run._replace(waiting=run.waiting & ~run.stopped), chunk


# --- lanes ---------------------------------------------------------------------------
#
# With loops compiled as single kernels (qjax.runners._xla, the default on the
# CPU), the transition body becomes one LLVM function, and LLVM may contract a
# multiply into the add that consumes it (an FMA: one rounding instead of two)
# wherever it sees both in one basic block. Over a batch of seeds each of the
# body's fusions is a loop over the lanes and a value crosses from one fusion
# to the next through memory, so only multiply-adds inside one fusion can be
# contracted, exactly as in the kernel-by-kernel runtime, whatever the batch
# size, as long as XLA keeps those loops (qjax disables its loop unrolling).
# A single seed has no lane loop: its whole body is one straight-line block
# and LLVM contracts across fusions too, which changes the last bits of
# Acrobot's or CartPole-v1's dynamics. So a single seed runs as lane 0 of two
# identical lanes, and a batch of one as a batch of two: every way of calling
# the loop then rounds the same way. (A second lane costs little next to the
# loop's dispatch and control.)


def _lane_axes(batched) -> Any:
    return jax.tree.map(lambda b: 0 if b else None, batched)


@jax.custom_batching.custom_vmap
def _chunk_lanes(ts: TrainState, config: Config) -> TrainState:
    pair = jax.tree.map(lambda x: jnp.stack([x] * MIN_LANES), ts)
    out = jax.vmap(_run_chunk, in_axes=(0, None))(pair, config)
    return jax.tree.map(lambda x: x[0], out)


@_chunk_lanes.def_vmap
def _chunk_lanes_batched(axis_size: int, in_batched, ts: TrainState, config: Config):
    ts_batched, config_batched = in_batched
    axes = (_lane_axes(ts_batched), _lane_axes(config_batched))
    lanes = axis_size
    if axis_size < MIN_LANES:  # a batch of one rounds as one seed would: widen it
        lanes = MIN_LANES

        def widen(x, batched):
            return jnp.concatenate([x] * MIN_LANES) if batched else x

        ts = jax.tree.map(widen, ts, ts_batched)
        config = jax.tree.map(widen, config, config_batched)
    out = jax.vmap(_run_chunk, in_axes=axes, axis_size=lanes)(ts, config)
    if lanes != axis_size:
        out = jax.tree.map(lambda x: x[:axis_size], out)
    return out, jax.tree.map(lambda _: True, out)


def run_chunk(ts: TrainState, config: Config) -> TrainState:
    """Advances one seed by ``CHUNK_STEPS`` transitions (fewer if it stops).

    ``vmap`` it for many seeds (and stacked configs); a single seed and a
    batch of one are computed as two identical lanes, so that every batch
    size rounds alike (see the note above).

    Args:
      ts: the :class:`TrainState` of one seed.
      config: the :class:`~qjax.Config`.

    Returns:
      The advanced :class:`TrainState`.
    """
    return _chunk_lanes(ts, config)


# Fewest lanes a batch may have (see the note above).
MIN_LANES = 2


def run_chunk_lanes(ts: TrainState, config: Config) -> TrainState:
    """:func:`run_chunk` over a batch of at least ``MIN_LANES`` seeds.

    ``ts`` has a leading seed axis; the config is shared. The same as
    ``jax.vmap(run_chunk, in_axes=(0, None))``, but traced once rather than
    twice (``custom_vmap`` traces its one-seed form as well): the seed-study
    runner, whose blocks always have two or more lanes, calls this.
    """
    lanes = jax.tree.leaves(ts)[0].shape[0]
    if lanes < MIN_LANES:
        raise ValueError(f"a batch of {lanes} lanes; run_chunk_lanes needs >= 2")
    return jax.vmap(_run_chunk, in_axes=(0, None))(ts, config)


def _run_chunk(ts: TrainState, config: Config) -> TrainState:
    """:func:`run_chunk` of one lane (vmapped by ``_chunk_lanes``)."""
    # Episode starts for the next RESET_POOL episodes; a waiting seed takes the
    # first one right away.
    pool = tuple(
        _episode_start(config, ts.reset_key, ts.episode + 1 + i)
        for i in range(RESET_POOL)
    )
    begin = ts.waiting & ~ts.stopped
    first = pool[0]
    table = QCells(config.num_states, config.num_actions)
    run = _Running(
        q=tuple(table.unpack(q) for q in ts.q_tables),
        env_state=jax.tree.map(
            lambda f, o: jnp.where(begin, f, o), first.env_state, ts.env_state
        ),
        state=jnp.where(begin, first.state, ts.state),
        explore_rate=jnp.where(begin, first.explore_rate, ts.explore_rate),
        learning_rate=jnp.where(begin, first.learning_rate, ts.learning_rate),
        episode=ts.episode + begin,
        time_step=jnp.where(begin, 0, ts.time_step),
        episode_return=jnp.where(begin, 0.0, ts.episode_return),
        streak=ts.streak,
        num_steps=ts.num_steps,
        stopped=ts.stopped,
        waiting=jnp.zeros_like(ts.waiting),
        next_action=ts.next_action,
    )

    def empty(like):  # zeros that vary with the seed (also under shard_map)
        return (jnp.zeros_like(like),) * (RESET_POOL + 1)

    chunk = _Chunk(
        first_episode=run.episode,
        used=begin.astype(jnp.int32),
        log_length=empty(ts.time_step),
        log_return=empty(ts.episode_return),
        log_streak=empty(ts.streak),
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
            run, chunk = _transition(config, table, pool, (run, chunk), bits)
            return (run, chunk, bits_at(run.num_steps)), None

        (run, chunk, _), _ = jax.lax.scan(
            body, (run, chunk, bits_at(run.num_steps)), None,
            length=CHUNK_STEPS, unroll=SCAN_UNROLL,
        )  # fmt: skip
    else:  # another PRNG implementation: the chunk's bits in bulk
        steps = ts.num_steps + jnp.arange(CHUNK_STEPS, dtype=jnp.int32)
        xs = jax.vmap(lambda n: _key_bits(jax.random.fold_in(ts.act_key, n)))(steps)

        def body(carry, bits):
            return _transition(config, table, pool, carry, bits), None

        (run, chunk), _ = jax.lax.scan(
            body, (run, chunk), xs, length=CHUNK_STEPS, unroll=SCAN_UNROLL
        )
    run, chunk = _end_chunk(run, chunk)
    was_stopped = ts.stopped
    ts = ts._replace(
        q_tables=tuple(table.pack(q) for q in run.q),
        env_state=run.env_state,
        state=run.state,
        explore_rate=run.explore_rate,
        learning_rate=run.learning_rate,
        episode=run.episode,
        time_step=run.time_step,
        episode_return=run.episode_return,
        streak=run.streak,
        num_steps=run.num_steps,
        stopped=run.stopped,
        waiting=run.waiting,
        next_action=run.next_action,
    )
    return _record(ts, chunk, was_stopped, config)


def _record(ts: TrainState, chunk: _Chunk, was_stopped, config: Config) -> TrainState:
    """Writes the episodes that ended during a chunk into the per-seed records."""
    spec = config.env
    window = spec.window
    threshold = spec.threshold if spec.threshold is not None else jnp.inf
    # Log slots 0 .. num_ended-1 hold episodes first_episode, first_episode+1, ...
    first_episode = chunk.first_episode
    ended_last = (ts.stopped & ~was_stopped) | ts.waiting
    num_ended = ts.episode - first_episode + ended_last
    recent, solved = ts.recent_returns, ts.solved_episode
    for slot in range(RESET_POOL + 1):
        episode = first_episode + slot
        ended = slot < num_ended
        recent = jnp.where(
            ended, recent.at[episode % window].set(chunk.log_return[slot]), recent
        )
        reached = (episode + 1 >= window) & (jnp.sum(recent) / window >= threshold)
        solved = jnp.where(ended & (solved < 0) & reached, episode + 1 - window, solved)
    ts = ts._replace(recent_returns=recent, solved_episode=solved)
    if ts.episode_length is None:
        return ts
    slots = jnp.arange(RESET_POOL + 1)
    index = jnp.where(slots < num_ended, first_episode + slots, config.max_episodes)

    def write(buffer, values):
        return buffer.at[index].set(jnp.stack(values), mode="drop")

    return ts._replace(
        episode_length=write(ts.episode_length, chunk.log_length),
        episode_returns=write(ts.episode_returns, chunk.log_return),
        episode_streak=write(ts.episode_streak, chunk.log_streak),
    )


def run_until_stopped(ts: TrainState, config: Config) -> TrainState:
    """Runs chunks of :func:`run_chunk` until the seed has stopped."""
    return jax.lax.while_loop(
        lambda s: jnp.logical_not(s.stopped), lambda s: run_chunk(s, config), ts
    )


def num_episodes_done(ts: TrainState) -> jax.Array:
    """Episodes completed so far (all episodes run, once the seed has stopped)."""
    return (ts.episode + (ts.stopped | ts.waiting)).astype(jnp.int32)


def finalize(ts: TrainState, config: Config) -> TrainResult:
    """Turns the loop state of one seed into its :class:`TrainResult`."""
    num_episodes = num_episodes_done(ts)
    shape = config.buckets + (config.num_actions,)
    rule = algorithm(config.algorithm)
    q_table = rule.greedy_table(ts.q_tables).reshape(shape)
    q_tables = None
    if rule.num_tables > 1:
        q_tables = jnp.stack([q.reshape(shape) for q in ts.q_tables])
    if ts.episode_length is None:
        return TrainResult(
            q_table, None, None, None, None, None,
            num_episodes, ts.num_steps, ts.solved_episode, q_tables,
        )  # fmt: skip
    explore, learn = schedules(config)
    episodes = jnp.arange(config.max_episodes)
    ran = episodes < num_episodes

    def per_episode(values, dtype):
        return jnp.where(ran, values, 0).astype(dtype)

    return TrainResult(
        q_table=q_table,
        episode_length=per_episode(ts.episode_length, jnp.int32),
        episode_return=per_episode(ts.episode_returns, jnp.float32),
        explore_rate=per_episode(explore(episodes), jnp.float32),
        learning_rate=per_episode(learn(episodes), jnp.float32),
        streak=per_episode(ts.episode_streak, jnp.int32),
        num_episodes=num_episodes,
        num_steps=ts.num_steps,
        solved_episode=ts.solved_episode,
        q_tables=q_tables,
    )


def train(key: ArrayLike, config: Config) -> TrainResult:
    """Trains the article's tabular Q-learner for one seed.

    Follows "Balancing CartPole with Machine Learning" (Sean Saito): per
    episode, epsilon and alpha come from the schedules; each step picks an
    epsilon-greedy action, steps the config's task, discretizes the next
    observation and applies the Q-learning update (Watkins 1989; Sutton &
    Barto, 2nd ed., section 6.5); an episode that lasts past ``solved_time``
    extends the streak, a shorter one resets it; training stops once the streak
    exceeds ``streak_to_end`` or after ``max_episodes`` episodes.

    Pure and jittable; ``vmap`` over keys for seeds and over a stacked config
    (:func:`~qjax.stack_configs`) for hyperparameters.

    Args:
      key: PRNG key (``jax.random.key`` or legacy ``PRNGKey``).
      config: a :class:`~qjax.Config`.

    Returns:
      A :class:`TrainResult`.

    Example:
      >>> import jax, qjax
      >>> result = jax.jit(qjax.train)(jax.random.key(0), qjax.Config())
      >>> bool(result.num_episodes <= 1000)
      True
    """
    check_config(config, "train")
    ts = run_until_stopped(init_state(key, config), config)
    return finalize(ts, config)


def _key_bits(key: jax.Array) -> jax.Array:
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
