"""The article's training loop: ``train(key, config) -> TrainResult``.

The loop runs one *transition* at a time, so the work grows with the steps a
seed actually takes: ``lax.scan`` advances a fixed chunk of transitions and a
``lax.while_loop`` repeats chunks until the seed stops (its streak exceeded
``streak_to_end`` or it ran ``max_episodes`` episodes). A stopped seed is
frozen, exactly as the article breaks out of its loop.

The loop is split into :func:`init_state`, :func:`run_steps` and
:func:`finalize` so that callers can drive it chunk by chunk: the seed-study
runner compacts stopped seeds away between chunks, and the command line checkpoints
the :class:`TrainState` to resume an interrupted run.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from qjax._config import Config
from qjax._discretize import discretize, state_index
from qjax._metrics import solved_episode
from qjax._policy import epsilon_greedy
from qjax._q_learning import q_update
from qjax._schedules import log_decay_schedule

# Transitions per lax.scan chunk; a stopped seed wastes at most this many.
CHUNK_STEPS = 128


class TrainState(NamedTuple):
    """Everything the loop carries for one seed (shapes for one seed).

    Attributes:
      q_table: float32 ``(num_states, num_actions)``, flat over buckets.
      env_state: the gymnax environment state of the running episode.
      state: int32 scalar, Q-table row of the current observation.
      episode: int32 scalar, index of the running episode.
      time_step: int32 scalar, steps taken in the running episode.
      episode_return: float32 scalar, return so far in the running episode.
      streak: int32 scalar, consecutive episodes that reached ``solved_time``.
      num_steps: int32 scalar, transitions taken so far.
      stopped: bool scalar, the seed has finished and is frozen.
      act_key: PRNG key for action selection (folded with ``num_steps``).
      reset_key: PRNG key for episode starts (folded with the episode index).
      episode_length: int32 ``(max_episodes,)``, 0 for episodes not yet ended.
      episode_returns: float32 ``(max_episodes,)``.
      episode_streak: int32 ``(max_episodes,)``, the streak after each episode.
    """

    q_table: jax.Array
    env_state: Any
    state: jax.Array
    episode: jax.Array
    time_step: jax.Array
    episode_return: jax.Array
    streak: jax.Array
    num_steps: jax.Array
    stopped: jax.Array
    act_key: jax.Array
    reset_key: jax.Array
    episode_length: jax.Array
    episode_returns: jax.Array
    episode_streak: jax.Array


class TrainResult(NamedTuple):
    """The outcome of :func:`train` for one seed (add a leading axis per vmap).

    Attributes:
      q_table: float32 ``buckets + (num_actions,)``.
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
    """

    q_table: jax.Array
    episode_length: jax.Array
    episode_return: jax.Array
    explore_rate: jax.Array
    learning_rate: jax.Array
    streak: jax.Array
    num_episodes: jax.Array
    num_steps: jax.Array
    solved_episode: jax.Array


def schedules(config: Config):
    """The (exploration, learning-rate) schedules ``episode -> rate`` of a config."""
    explore = config.explore_schedule or log_decay_schedule(
        config.min_explore_rate, config.max_explore_rate, config.decay_constant
    )
    learn = config.learning_schedule or log_decay_schedule(
        config.min_learning_rate, config.max_learning_rate, config.decay_constant
    )
    return explore, learn


def _start_episode(config: Config, reset_key: jax.Array, episode: jax.Array):
    spec = config.env
    obs, env_state = spec.env.reset_env(
        jax.random.fold_in(reset_key, episode), spec.params
    )
    return env_state, state_index(discretize(obs, config), config)


def init_state(key: ArrayLike, config: Config) -> TrainState:
    """The loop state before the first transition of one seed.

    Args:
      key: PRNG key of the seed.
      config: the :class:`~qjax.Config`.

    Returns:
      A :class:`TrainState`.
    """
    act_key, reset_key = jax.random.split(_as_key(key))
    episode = jnp.int32(0)
    env_state, state = _start_episode(config, reset_key, episode)
    zeros_i = jnp.zeros((config.max_episodes,), jnp.int32)
    return TrainState(
        q_table=jnp.zeros((config.num_states, config.num_actions), jnp.float32),
        env_state=env_state,
        state=state,
        episode=episode,
        time_step=jnp.int32(0),
        episode_return=jnp.float32(0.0),
        streak=jnp.int32(0),
        num_steps=jnp.int32(0),
        stopped=jnp.bool_(False),
        act_key=act_key,
        reset_key=reset_key,
        episode_length=zeros_i,
        episode_returns=jnp.zeros((config.max_episodes,), jnp.float32),
        episode_streak=zeros_i,
    )


def _transition(config: Config, ts: TrainState) -> TrainState:
    """One transition of the article's loop; a no-op once the seed has stopped."""
    spec = config.env
    explore_schedule, learning_schedule = schedules(config)
    active = jnp.logical_not(ts.stopped)

    explore_rate = explore_schedule(ts.episode)
    learning_rate = learning_schedule(ts.episode)
    step_key = jax.random.fold_in(ts.act_key, ts.num_steps)
    action = epsilon_greedy(step_key, ts.q_table[ts.state], explore_rate)

    # gymnax's step_env is the bare physics; the time limit is checked here so
    # that termination and truncation stay apart (gymnax's step would auto-reset).
    obs, env_state, reward, terminated, _ = spec.env.step_env(
        step_key, ts.env_state, action, spec.params
    )
    truncated = env_state.time >= spec.params.max_steps_in_episode
    done = jnp.logical_or(terminated, truncated)
    next_state = state_index(discretize(obs, config), config)

    if config.bootstrap == "article":
        discount = config.discount
    else:  # "textbook": no bootstrap from a terminal state.
        discount = jnp.where(terminated, 0.0, config.discount)
    # A stopped seed learns nothing: its step size is zero.
    q_table = q_update(
        ts.q_table,
        ts.state,
        action,
        reward,
        jnp.asarray(discount, jnp.float32),
        next_state,
        jnp.where(active, learning_rate, 0.0),
    )

    length = ts.time_step + 1
    episode_return = ts.episode_return + reward
    # The article's episode ends when the env says done, or when the loop over
    # max_time_steps runs out (then the streak is left as it was).
    episode_over = jnp.logical_or(done, length >= config.max_time_steps)
    streak = jnp.where(
        done, jnp.where(ts.time_step >= config.solved_time, ts.streak + 1, 0), ts.streak
    )
    last_episode = ts.episode + 1 >= config.max_episodes
    if config.streak_to_end is not None:
        last_episode = jnp.logical_or(last_episode, streak > config.streak_to_end)
    stopped = jnp.logical_or(ts.stopped, jnp.logical_and(episode_over, last_episode))

    # Record the running episode (index past the end drops the write once stopped).
    slot = jnp.where(active, ts.episode, config.max_episodes)
    episode_length = ts.episode_length.at[slot].set(length, mode="drop")
    episode_returns = ts.episode_returns.at[slot].set(episode_return, mode="drop")
    episode_streak = ts.episode_streak.at[slot].set(streak, mode="drop")

    new_episode = jnp.logical_and(episode_over, jnp.logical_not(stopped))
    next_episode = ts.episode + 1
    reset_env_state, reset_state = _start_episode(config, ts.reset_key, next_episode)

    def pick(if_new, if_same):
        return jnp.where(new_episode, if_new, if_same)

    def freeze(new, old):
        return jnp.where(active, new, old)

    return TrainState(
        q_table=q_table,
        env_state=jax.tree.map(
            lambda r, n, o: freeze(pick(r, n), o),
            reset_env_state,
            env_state,
            ts.env_state,
        ),
        state=freeze(pick(reset_state, next_state), ts.state),
        episode=freeze(pick(next_episode, ts.episode), ts.episode),
        time_step=freeze(pick(0, length), ts.time_step),
        episode_return=freeze(pick(0.0, episode_return), ts.episode_return),
        streak=freeze(streak, ts.streak),
        num_steps=freeze(ts.num_steps + 1, ts.num_steps),
        stopped=stopped,
        act_key=ts.act_key,
        reset_key=ts.reset_key,
        episode_length=episode_length,
        episode_returns=episode_returns,
        episode_streak=episode_streak,
    )


def run_steps(ts: TrainState, config: Config, num_steps: int = CHUNK_STEPS) -> TrainState:
    """Advances one seed by ``num_steps`` transitions (fewer if it stops).

    Args:
      ts: the :class:`TrainState` of one seed.
      config: the :class:`~qjax.Config`.
      num_steps: static number of transitions (the length of the ``lax.scan``).

    Returns:
      The advanced :class:`TrainState`.
    """

    def body(carry, _):
        return _transition(config, carry), None

    ts, _ = jax.lax.scan(body, ts, None, length=num_steps)
    return ts


def run_until_stopped(ts: TrainState, config: Config) -> TrainState:
    """Runs chunks of :func:`run_steps` until the seed has stopped."""
    return jax.lax.while_loop(
        lambda s: jnp.logical_not(s.stopped), lambda s: run_steps(s, config), ts
    )


def finalize(ts: TrainState, config: Config) -> TrainResult:
    """Turns the loop state of one seed into its :class:`TrainResult`."""
    explore_schedule, learning_schedule = schedules(config)
    num_episodes = jnp.where(ts.stopped, ts.episode + 1, ts.episode).astype(jnp.int32)
    episodes = jnp.arange(config.max_episodes)
    ran = episodes < num_episodes
    spec = config.env
    threshold = spec.threshold if spec.threshold is not None else jnp.inf
    return TrainResult(
        q_table=ts.q_table.reshape(config.buckets + (config.num_actions,)),
        episode_length=jnp.where(ran, ts.episode_length, 0),
        episode_return=jnp.where(ran, ts.episode_returns, 0.0),
        explore_rate=jnp.where(ran, explore_schedule(episodes), 0.0).astype(
            jnp.float32
        ),
        learning_rate=jnp.where(ran, learning_schedule(episodes), 0.0).astype(
            jnp.float32
        ),
        streak=jnp.where(ran, ts.episode_streak, 0),
        num_episodes=num_episodes,
        num_steps=ts.num_steps,
        solved_episode=solved_episode(
            ts.episode_returns, num_episodes, threshold, spec.window
        ),
    )


def train(key: ArrayLike, config: Config) -> TrainResult:
    """Trains the article's tabular Q-learner for one seed.

    Follows "Balancing CartPole with Machine Learning" (Sean Saito): per
    episode, epsilon and alpha come from the schedules; each step picks an
    epsilon-greedy action, steps gymnax's CartPole, discretizes the next
    observation and applies the Q-learning update (Watkins 1989); an episode
    that lasts past ``solved_time`` extends the streak, a shorter one resets
    it; training stops once the streak exceeds ``streak_to_end``.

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
    if not isinstance(config, Config):
        raise TypeError(f"train: config must be a qjax.Config, got {type(config)}")
    ts = run_until_stopped(init_state(key, config), config)
    return finalize(ts, config)


def _as_key(key: ArrayLike) -> jax.Array:
    """Accepts new-style typed keys and legacy uint32[2] keys."""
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
    if shape != (2,):
        raise ValueError(
            f"key must be a jax.random.key(...) or a legacy PRNGKey of shape (2,),"
            f" got {type(key).__name__} with shape {shape}"
        )
    return jax.random.wrap_key_data(jnp.asarray(key, jnp.uint32))
