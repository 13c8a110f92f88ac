"""Rollouts of a learned Q-table: one episode, or many for evaluation."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from qjax._config import Config
from qjax.algorithms._policy import epsilon_greedy
from qjax.training._keys import as_key
from qjax.training._rows import table_row


class Trajectory(NamedTuple):
    """One episode, padded to the config's horizon ``T``.

    Attributes:
      obs: float32 ``(T + 1, obs_dim)``; row ``t`` holds the features before
        step ``t`` (see :class:`~qjax.envs.EnvAdapter`; a Discrete task's one
        feature is its state). Rows after the episode's end repeat the last.
      action: int32 ``(T,)``.
      reward: float32 ``(T,)``; 0 after the episode's end.
      done: bool ``(T,)``; True from the step that ended the episode on.
      length: int32 scalar, number of steps the episode lasted.
      state: int32 ``(T + 1,)``, the Q-table row before each step.
      terminated: bool scalar: the task ended the episode (not a time limit).
    """

    obs: jax.Array
    action: jax.Array
    reward: jax.Array
    done: jax.Array
    length: jax.Array
    state: jax.Array
    terminated: jax.Array


def rollout(
    key: ArrayLike,
    q_table: ArrayLike | None,
    config: Config,
    *,
    epsilon: float = 0.0,
) -> Trajectory:
    """Runs one episode with the (epsilon-)greedy policy of ``q_table``.

    The episode ends when the environment terminates or truncates it, or after
    ``config.max_time_steps`` steps, whichever comes first. The initial state
    comes from ``key``; step ``t`` draws from ``jax.random.fold_in(key, t + 1)``
    (the environment's randomness and any exploration), so a stochastic task
    gets a fresh draw each step. Greedy ties go to the lowest action, and
    only legal actions are taken where the task has a mask.

    Args:
      key: PRNG key of the episode.
      q_table: float ``buckets + (num_actions,)`` (as in ``TrainResult.q_table``);
        None for a uniformly random policy (then ``epsilon`` must be 1).
      config: the :class:`~qjax.Config` the table was trained with.
      epsilon: the probability of a uniformly random (legal) action per step;
        0 is the greedy policy, 1 the random policy of the article's "Running
        an environment".

    Returns:
      A :class:`Trajectory` with ``T = config.horizon``.
    """
    if isinstance(epsilon, bool) or not (
        isinstance(epsilon, int | float) and 0.0 <= epsilon <= 1.0
    ):
        raise ValueError(f"rollout: epsilon={epsilon!r} must be a float in [0, 1]")
    spec = config.env
    if q_table is None:
        if epsilon != 1.0:
            raise ValueError("rollout: q_table=None needs epsilon=1 (random actions)")
        q_table = jnp.zeros(config.buckets + (config.num_actions,), jnp.float32)
    q_flat = flat_q_table(q_table, config)
    key = as_key(key)
    features0, env_state = spec.reset(key)

    def step(carry, t):
        env_state, features, done = carry
        step_key = jax.random.fold_in(key, t + 1)
        act_key, env_key = jax.random.split(step_key)
        state = table_row(features, config)
        legal = None if spec.legal_actions is None else spec.legal_actions(env_state)
        action = epsilon_greedy(act_key, q_flat[state], jnp.float32(epsilon), legal)
        next_features, next_env_state, reward, terminated, truncated = spec.step(
            env_key, env_state, action, config.num_actions
        )
        cut = t + 1 >= config.max_time_steps
        now_done = terminated | truncated | cut

        def keep(new, old):
            return jnp.where(done, old, new)

        next_env_state = jax.tree.map(keep, next_env_state, env_state)
        next_features = keep(next_features, features)
        reward = jnp.where(done, 0.0, reward).astype(jnp.float32)
        ended_here = ~done & terminated
        new_done = done | now_done
        out = (next_features, action, reward, new_done, ended_here)
        return (next_env_state, next_features, new_done), out

    init = (env_state, features0, jnp.bool_(False))
    _, (features, action, reward, done, ended) = jax.lax.scan(
        step, init, jnp.arange(config.horizon)
    )
    all_features = jnp.concatenate([features0[None], features])
    states = jax.vmap(lambda f: table_row(f, config))(all_features)
    obs = all_features.astype(jnp.float32).reshape(config.horizon + 1, -1)
    return Trajectory(
        obs=obs,
        action=action,
        reward=reward,
        done=done,
        length=(config.horizon - jnp.sum(done) + 1).astype(jnp.int32),
        state=states.astype(jnp.int32),
        terminated=jnp.any(ended),
    )


def evaluate(
    key: ArrayLike,
    q_table: ArrayLike,
    config: Config,
    num_episodes: int = 100,
    *,
    return_lengths: bool = False,
) -> jax.Array | tuple[jax.Array, jax.Array]:
    """Returns of the greedy policy of ``q_table`` over ``num_episodes`` episodes.

    Args:
      key: PRNG key; episode ``i`` runs :func:`rollout` with
        ``jax.random.split(key, n)[i]``.
      q_table: float ``buckets + (num_actions,)``.
      config: the :class:`~qjax.Config` the table was trained with.
      num_episodes: static number of evaluation episodes (>= 1).
      return_lengths: also return each episode's length.

    Returns:
      float32 ``(num_episodes,)`` episode returns; with ``return_lengths``,
      ``(returns, lengths)`` (lengths int32).
    """
    if not isinstance(num_episodes, int) or num_episodes < 1:
        raise ValueError(f"evaluate: num_episodes={num_episodes!r} must be an int >= 1")
    keys = jax.random.split(as_key(key), num_episodes)
    trajectories = jax.vmap(rollout, in_axes=(0, None, None))(keys, q_table, config)
    returns = jnp.sum(trajectories.reward, axis=-1)
    if return_lengths:
        return returns, trajectories.length
    return returns


def flat_q_table(q_table: ArrayLike, config: Config) -> jax.Array:
    """A ``config.buckets + (num_actions,)`` table as ``(num_states, num_actions)``.

    Raises:
      ValueError: for a table of another shape (the message names the one needed).
    """
    q_table = jnp.asarray(q_table, jnp.float32)
    expected = config.buckets + (config.num_actions,)
    if q_table.shape != expected:
        raise ValueError(
            f"q_table has shape {q_table.shape}; config.buckets={config.buckets} with"
            f" {config.num_actions} actions needs {expected}"
        )
    return q_table.reshape(config.num_states, config.num_actions)
