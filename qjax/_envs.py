"""Environment adapter: the gymnax task behind each ``env_id``.

Everything a learner needs to know about a task that is not a hyperparameter
lives in an :class:`EnvSpec`: the gymnax environment and its parameters (with
Gym's time limit), the number of actions, Gym's "solved" threshold, the
*features* the discretizer sees and their default bounds.

The features are the observation itself for CartPole and MountainCar. For
Acrobot they are the two joint angles and velocities, a derived state (Gym
observes each angle as its sine and cosine: six numbers that tile poorly), and
for Pendulum the angle, wrapped to [-pi, pi], and the angular velocity.
Pendulum's torque is continuous; qjax offers ``num_actions`` torques evenly
spaced over [-2, 2].
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np


@dataclasses.dataclass(frozen=True)
class EnvSpec:
    """Static description of one task.

    Attributes:
      env_id: the Gym name, e.g. ``"CartPole-v0"``.
      env: the gymnax environment object (pure ``step_env``/``reset_env``).
      params: the gymnax ``EnvParams`` pytree, with Gym's time limit.
      num_actions: default size of the discrete action space.
      obs_dim: number of features the discretizer sees.
      max_steps: Gym's ``TimeLimit`` for the task (an episode is truncated there).
      threshold: Gym's ``reward_threshold``: solved once the average return over
        ``window`` consecutive episodes reaches it (None where Gym has none).
      window: number of consecutive episodes averaged for the solve rule.
      obs_low: default lower discretization bounds, one per feature.
      obs_high: default upper discretization bounds.
      feature_names: what each feature is.
      features: maps ``(obs, env_state)`` to the float32 feature vector.
      continuous_action: for Pendulum, ``(low, high)`` of the torque that the
        discrete actions are spread over; None for discrete tasks.
    """

    env_id: str
    env: Any
    params: Any
    num_actions: int
    obs_dim: int
    max_steps: int
    threshold: float | None
    window: int
    obs_low: tuple[float, ...]
    obs_high: tuple[float, ...]
    feature_names: tuple[str, ...]
    features: Callable[[Any, Any], jax.Array] = dataclasses.field(repr=False)
    continuous_action: tuple[float, float] | None = None

    def env_action(self, action: jax.Array, num_actions: int) -> jax.Array:
        """The gymnax action for discrete action ``action``."""
        if self.continuous_action is None:
            return action
        low, high = self.continuous_action
        return low + (high - low) * action.astype(jnp.float32) / (num_actions - 1)

    def reset(self, key: jax.Array) -> tuple[jax.Array, Any]:
        """``(features, env_state)`` at the start of an episode."""
        obs, env_state = self.env.reset_env(key, self.params)
        # gymnax starts the clock at a Python 0 (a weakly typed int): make it a
        # plain int32, so loop states saved to NumPy and loaded back have the
        # same types and reuse the compiled functions.
        env_state = env_state.replace(time=jnp.asarray(env_state.time, jnp.int32))
        return self.features(obs, env_state), env_state

    def step(self, key: jax.Array, env_state: Any, action: jax.Array, num_actions: int):
        """One step: ``(features, env_state, reward, terminated, truncated)``.

        gymnax's ``step_env`` is the bare dynamics; the time limit is checked
        here so that termination and truncation stay apart (gymnax's ``step``
        would also reset the environment).
        """
        obs, env_state, reward, terminated, _ = self.env.step_env(
            key, env_state, self.env_action(action, num_actions), self.params
        )
        truncated = env_state.time >= self.params.max_steps_in_episode
        reward = jnp.asarray(reward, jnp.float32).reshape(())
        terminated = jnp.asarray(terminated).reshape(())
        return self.features(obs, env_state), env_state, reward, terminated, truncated


def _observation(obs, env_state) -> jax.Array:
    del env_state
    return jnp.asarray(obs, jnp.float32)


def _cartpole(env_id: str, max_steps: int, threshold: float) -> EnvSpec:
    # Imported here: importing gymnax starts JAX's backend, and qjax must not
    # do that at import time (see qjax.use_cpu_cores).
    import gymnax

    env, params = gymnax.make("CartPole-v1")
    params = params.replace(max_steps_in_episode=max_steps)
    # The article's bounds: Gym's (float32) observation space for position and
    # angle, and hand-picked ranges for the two unbounded velocities: +-0.5 for
    # the cart and +-50 degrees/s for the pole.
    x_high = float(np.float32(params.x_threshold * 2))
    theta_high = float(np.float32(params.theta_threshold_radians * 2))
    omega_high = math.radians(50)
    return EnvSpec(
        env_id=env_id,
        env=env,
        params=params,
        num_actions=2,
        obs_dim=4,
        max_steps=max_steps,
        threshold=threshold,
        window=100,
        obs_low=(-x_high, -0.5, -theta_high, -omega_high),
        obs_high=(x_high, 0.5, theta_high, omega_high),
        feature_names=("cart position", "cart velocity", "pole angle", "pole velocity"),
        features=_observation,
    )


def _mountain_car() -> EnvSpec:
    import gymnax

    env, params = gymnax.make("MountainCar-v0")
    return EnvSpec(
        env_id="MountainCar-v0",
        env=env,
        params=params,
        num_actions=3,
        obs_dim=2,
        max_steps=200,
        threshold=-110.0,
        window=100,
        # The observation space: position in [-1.2, 0.6], velocity in +-0.07.
        obs_low=(float(params.min_position), -float(params.max_speed)),
        obs_high=(float(params.max_position), float(params.max_speed)),
        feature_names=("position", "velocity"),
        features=_observation,
    )


def _acrobot_features(obs, env_state) -> jax.Array:
    del obs
    return jnp.stack(
        [
            env_state.joint_angle1,
            env_state.joint_angle2,
            env_state.velocity_1,
            env_state.velocity_2,
        ]
    ).astype(jnp.float32)


def _acrobot() -> EnvSpec:
    import gymnax

    env, params = gymnax.make("Acrobot-v1")
    return EnvSpec(
        env_id="Acrobot-v1",
        env=env,
        params=params,
        num_actions=3,
        obs_dim=4,
        max_steps=500,
        threshold=-100.0,
        window=100,
        # Derived state: both angles wrap to [-pi, pi]; velocities are clipped
        # to 4 pi and 9 pi (Gym's observation space).
        obs_low=(-math.pi, -math.pi, -4 * math.pi, -9 * math.pi),
        obs_high=(math.pi, math.pi, 4 * math.pi, 9 * math.pi),
        feature_names=(
            "angle 1",
            "angle 2",
            "angular velocity 1",
            "angular velocity 2",
        ),
        features=_acrobot_features,
    )


def _pendulum_features(obs, env_state) -> jax.Array:
    del obs
    theta = jnp.mod(env_state.theta + jnp.pi, 2 * jnp.pi) - jnp.pi
    return jnp.stack([theta, env_state.theta_dot]).astype(jnp.float32).reshape(2)


def _pendulum() -> EnvSpec:
    import gymnax

    env, params = gymnax.make("Pendulum-v1")
    return EnvSpec(
        env_id="Pendulum-v1",
        env=env,
        params=params,
        num_actions=5,
        obs_dim=2,
        max_steps=200,
        threshold=None,
        window=100,
        obs_low=(-math.pi, -float(params.max_speed)),
        obs_high=(math.pi, float(params.max_speed)),
        feature_names=("angle", "angular velocity"),
        features=_pendulum_features,
        continuous_action=(-float(params.max_torque), float(params.max_torque)),
    )


_REGISTRY = {
    # Gym's registrations: CartPole-v0 has a 200-step limit and is solved at an
    # average return of 195 over 100 episodes; CartPole-v1 has 500 and 475.
    "CartPole-v0": lambda: _cartpole("CartPole-v0", 200, 195.0),
    "CartPole-v1": lambda: _cartpole("CartPole-v1", 500, 475.0),
    "MountainCar-v0": _mountain_car,
    "Acrobot-v1": _acrobot,
    "Pendulum-v1": _pendulum,
}


def env_ids() -> tuple[str, ...]:
    """The ``env_id`` values qjax accepts."""
    return tuple(_REGISTRY)


@functools.cache
def env_spec(env_id: str) -> EnvSpec:
    """Returns the :class:`EnvSpec` of ``env_id``.

    Raises:
      ValueError: if ``env_id`` is not one of :func:`env_ids`.
    """
    if env_id not in _REGISTRY:
        raise ValueError(
            f"env_id={env_id!r} is not supported; allowed: {', '.join(env_ids())}"
        )
    return _REGISTRY[env_id]()
