"""Environment adapter: the gymnax task behind each ``env_id``.

Everything a learner needs to know about a task that is not a hyperparameter
lives in an :class:`EnvSpec`: the gymnax environment and its parameters, the
number of actions, the episode time limit, Gym's "solved" threshold and the
default discretization bounds.
"""

from __future__ import annotations

import functools
import math
from typing import Any, NamedTuple

import numpy as np


class EnvSpec(NamedTuple):
    """Static description of one task.

    Attributes:
      env_id: the Gym name, e.g. ``"CartPole-v0"``.
      env: the gymnax environment object (pure ``step_env``/``reset_env``).
      params: the gymnax ``EnvParams`` pytree, with Gym's time limit.
      num_actions: size of the discrete action space.
      obs_dim: length of the observation vector.
      max_steps: Gym's ``TimeLimit`` for the task (an episode is truncated there).
      threshold: Gym's ``reward_threshold``: the task counts as solved once the
        average return over ``window`` consecutive episodes reaches it (``None``
        where Gym defines none).
      window: number of consecutive episodes averaged for the solve rule.
      obs_low: default lower discretization bounds, one per observation dimension.
      obs_high: default upper discretization bounds.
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


def _cartpole(env_id: str, max_steps: int, threshold: float) -> EnvSpec:
    # Imported here: importing gymnax starts JAX's backend, and qjax must not
    # do that at import time (see qjax.use_cpu_cores).
    import gymnax

    env, params = gymnax.make("CartPole-v1")
    params = params.replace(max_steps_in_episode=max_steps)
    # The article's bounds: the observation space for position and angle
    # (twice the termination thresholds), and hand-picked ranges for the two
    # unbounded velocities: +-0.5 for the cart and +-50 degrees/s for the pole.
    # Gym's observation space is float32: use its bounds exactly.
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
    )


_REGISTRY = {
    # Gym's registrations: CartPole-v0 has a 200-step limit and is solved at an
    # average return of 195 over 100 episodes; CartPole-v1 has 500 and 475.
    "CartPole-v0": lambda: _cartpole("CartPole-v0", 200, 195.0),
    "CartPole-v1": lambda: _cartpole("CartPole-v1", 500, 475.0),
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
