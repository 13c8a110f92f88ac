"""Greedy rollouts of a learned Q-table: one episode, or many for evaluation."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from qjax._config import Config
from qjax._discretize import discretize, state_index
from qjax._policy import greedy
from qjax._train import as_key


class Trajectory(NamedTuple):
    """One greedy episode, padded to the config's horizon ``T``.

    Attributes:
      obs: float32 ``(T + 1, obs_dim)``; row ``t`` holds the features before
        step ``t`` (the observation itself for CartPole and MountainCar, see
        :class:`~qjax.EnvSpec`). Rows after the episode's end repeat the last.
      action: int32 ``(T,)``.
      reward: float32 ``(T,)``; 0 after the episode's end.
      done: bool ``(T,)``; True from the step that ended the episode on.
      length: int32 scalar, number of steps the episode lasted.
    """

    obs: jax.Array
    action: jax.Array
    reward: jax.Array
    done: jax.Array
    length: jax.Array


def rollout(key: ArrayLike, q_table: ArrayLike, config: Config) -> Trajectory:
    """Runs one episode with the greedy policy of ``q_table``.

    The episode ends when the environment terminates or truncates it, or after
    ``config.max_time_steps`` steps, whichever comes first.

    Args:
      key: PRNG key for the initial state.
      q_table: float ``buckets + (num_actions,)`` (as in ``TrainResult.q_table``).
      config: the :class:`~qjax.Config` the table was trained with.

    Returns:
      A :class:`Trajectory` with ``T = config.horizon``.
    """
    spec = config.env
    q_flat = _flat_q_table(q_table, config)
    obs0, env_state = spec.reset(as_key(key))

    def step(carry, _):
        env_state, obs, done = carry
        q_values = q_flat[state_index(discretize(obs, config), config)]
        action = greedy(q_values)
        next_obs, next_env_state, reward, terminated, truncated = spec.step(
            key, env_state, action, config.num_actions
        )
        cut = next_env_state.time >= config.max_time_steps
        now_done = terminated | truncated | cut
        keep = lambda new, old: jnp.where(done, old, new)  # noqa: E731
        next_env_state = jax.tree.map(keep, next_env_state, env_state)
        next_obs = keep(next_obs, obs)
        reward = jnp.where(done, 0.0, reward).astype(jnp.float32)
        new_done = done | now_done
        return (next_env_state, next_obs, new_done), (
            next_obs,
            action,
            reward,
            new_done,
        )

    init = (env_state, obs0, jnp.bool_(False))
    _, (obs, action, reward, done) = jax.lax.scan(
        step, init, None, length=config.horizon
    )
    return Trajectory(
        obs=jnp.concatenate([obs0[None], obs]).astype(jnp.float32),
        action=action,
        reward=reward,
        done=done,
        length=(config.horizon - jnp.sum(done) + 1).astype(jnp.int32),
    )


def evaluate(
    key: ArrayLike, q_table: ArrayLike, config: Config, num_episodes: int = 100
) -> jax.Array:
    """Returns of the greedy policy of ``q_table`` over ``num_episodes`` episodes.

    Args:
      key: PRNG key; episode ``i`` starts from ``jax.random.split(key, n)[i]``.
      q_table: float ``buckets + (num_actions,)``.
      config: the :class:`~qjax.Config` the table was trained with.
      num_episodes: static number of evaluation episodes (>= 1).

    Returns:
      float32 ``(num_episodes,)`` episode returns.
    """
    if not isinstance(num_episodes, int) or num_episodes < 1:
        raise ValueError(f"evaluate: num_episodes={num_episodes!r} must be an int >= 1")
    keys = jax.random.split(as_key(key), num_episodes)
    trajectories = jax.vmap(rollout, in_axes=(0, None, None))(keys, q_table, config)
    return jnp.sum(trajectories.reward, axis=-1)


def _flat_q_table(q_table: ArrayLike, config: Config) -> jax.Array:
    q_table = jnp.asarray(q_table, jnp.float32)
    expected = config.buckets + (config.num_actions,)
    if q_table.shape != expected:
        raise ValueError(
            f"q_table has shape {q_table.shape}; config.buckets={config.buckets} with"
            f" {config.num_actions} actions needs {expected}"
        )
    return q_table.reshape(config.num_states, config.num_actions)
